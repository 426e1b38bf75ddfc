#include "drumlab/thermography/experiment_frames.h"

#include <gtest/gtest.h>

#include <fstream>
#include <unistd.h>

#include "drumlab/core/config.h"
#include "drumlab/core/errors.h"

namespace drumlab::thermography {
namespace {

ExperimentCurve ThreeRepeats() {
  ExperimentCurve c;
  c.condition = "rpm35_n600";
  c.rpm = 35;
  c.particles = 600;
  c.time_s = {0, 300, 600, 900};
  c.repeats_K = {{0.0, 0.8, 1.4, 1.8}, {0.0, 0.9, 1.5, 2.0}, {0.0, 0.7, 1.3, 1.7}};
  c.AggregateRepeats(1);
  return c;
}

SceneOptions SmallScene() {
  SceneOptions s;
  s.width = 128;
  s.height = 96;
  s.drum = DrumCircle{64.0, 48.0, 40.0};
  s.ring_width_px = 4.0;
  s.netd_K = 0.03;
  return s;
}

// Rendered camera files read back by the import pipeline give the curves they were made from.
TEST(ExperimentFrames, RoundTripThroughEveryMultiFrameFormat) {
  const ExperimentCurve truth = ThreeRepeats();
  for (SynthFormat format : {SynthFormat("seq"), SynthFormat("csq"), SynthFormat("flir-jpeg")}) {
    const auto dir = std::filesystem::temp_directory_path() /
                     ("drumlab_expframes_" + std::to_string(::getpid()) + "_" + ToString(format));
    WriteConditionRecordings(truth, SmallScene(), format, dir);
    const ExperimentCurve back = ImportConditionRecordings(dir, "", 0, 0);
    EXPECT_EQ(back.condition, "rpm35_n600");
    EXPECT_DOUBLE_EQ(back.rpm, 35.0);
    EXPECT_EQ(back.particles, 600);
    EXPECT_EQ(back.repeats, 3);
    ASSERT_EQ(back.time_s, truth.time_s);
    for (std::size_t k = 0; k < truth.time_s.size(); ++k) {
      // ROI mean of ~1600 pixels with 30 mK NETD: the mean is good to a few mK.
      EXPECT_NEAR(back.temperature_rise_K[k], truth.temperature_rise_K[k], 0.01) << ToString(format) << " k=" << k;
      EXPECT_NEAR(back.std_K[k], truth.std_K[k], 0.01) << ToString(format) << " k=" << k;
    }
    std::filesystem::remove_all(dir);
  }
}

TEST(ExperimentFrames, MissingPiecesAreNamed) {
  const auto dir = std::filesystem::temp_directory_path() / ("drumlab_expframes_bad_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  EXPECT_THROW(ImportConditionRecordings(dir, "c", 15, 600), InputError);
  WriteConditionRecordings(ThreeRepeats(), SmallScene(), SynthFormat("seq"), dir);
  std::filesystem::remove_all(dir / "repeat_2");
  try {
    ImportConditionRecordings(dir, "c", 15, 600);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("repeat_2: missing repeat folder"), std::string::npos) << e.what();
  }
  { std::ofstream(dir / "recording.toml", std::ios::app) << "roii = \"1,2,3,4\"\n"; }
  EXPECT_THROW(ImportConditionRecordings(dir, "c", 15, 600), config::ConfigError);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace drumlab::thermography

// Issue #5's contract of `drumlab import`, through the executable: `--roi X,Y,W,H --out DIR`
// writes DIR/roi.csv (frame,time_s,mean_K,std_K,median_K,pixels,min_K,max_K; one row per frame; X,Y the
// 0-based column and row of the top-left pixel), and --emissivity, --reflected-K and
// --window-transmission replace the file's object parameters. Expected values are computed here
// pixel by pixel from the library's reader and converter, on a SEQ the synth writer renders.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "drumlab/core/curves.h"
#include "drumlab/thermography/convert.h"
#include "drumlab/thermography/experiment_frames.h"
#include "drumlab/thermography/readers.h"
#include "drumlab/thermography/synth.h"
#include "run_drumlab.h"

namespace drumlab::thermography {
namespace {

int RunDrumlab(const std::string& args, std::string* output) {
  return testing::RunShell(std::string(DRUMLAB_BINARY_DIR) + "/drumlab " + args, output);
}

struct Row {
  double frame, time_s, mean_K, std_K, median_K, pixels, min_K, max_K;
};

// The roi.csv rows; fails the test on a wrong header.
std::vector<Row> ReadRoiCsv(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "frame,time_s,mean_K,std_K,median_K,pixels,min_K,max_K") << path;
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream s(line);
    Row r{};
    s >> r.frame >> r.time_s >> r.mean_K >> r.std_K >> r.median_K >> r.pixels >> r.min_K >> r.max_K;
    EXPECT_TRUE(s && s.eof()) << line;
    rows.push_back(r);
  }
  return rows;
}

class ImportContract : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::path(DRUMLAB_BINARY_DIR) / "test-tmp" / "cli" / ("import_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    scene_.width = 160;
    scene_.height = 120;
    scene_.drum = {80.0, 60.0, 50.0};
    scene_.ring_width_px = 4.0;
    scene_.scene.window_transmission = 0.8;  // the mesh, colder than the bed
    scene_.scene.window_K = 293.15;
    files_ = RenderRecording(scene_, {0.0, 1.0, 2.0}, [](double t) { return 310.0 + 0.5 * t; }, SynthFormat("seq"),
                             dir_ / "in")
                 .files;
    ASSERT_EQ(files_.size(), 1u);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // `drumlab import` with `extra` options; the rows of roi.csv.
  std::vector<Row> Import(const std::string& name, const std::string& extra) {
    std::string out;
    const auto d = dir_ / name;
    const int rc =
        RunDrumlab("import " + files_[0].string() + " --roi " + kRoi + " --out " + d.string() + " " + extra, &out);
    EXPECT_EQ(rc, 0) << out;
    return ReadRoiCsv(d / "roi.csv");
  }

  // What the rows must be: the file's frames converted with `overrides`, statistics over pixel
  // (column x, row y) for X <= x < X + W, Y <= y < Y + H.
  std::vector<Row> Expected(const ObjectOverrides& overrides) const {
    ConversionOptions c;
    c.overrides = overrides;
    TemperatureConverter conv(c);
    const MultiFrameFile seq = MultiFrameFile::Open(files_[0]);
    std::vector<Row> rows;
    std::vector<float> kelvin;
    for (std::size_t i = 0; i < seq.size(); ++i) {
      const Frame f = seq.Read(i);
      conv.Convert(f, &kelvin);
      std::vector<double> v;
      for (int y = kY; y < kY + kH; ++y)
        for (int x = kX; x < kX + kW; ++x) v.push_back(kelvin[static_cast<std::size_t>(y) * f.width + x]);
      double mean = 0, ss = 0;
      for (double t : v) mean += t / v.size();
      for (double t : v) ss += (t - mean) * (t - mean);
      std::sort(v.begin(), v.end());
      const double median = 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);  // even count
      rows.push_back(
          {double(i), double(i), mean, std::sqrt(ss / v.size()), median, double(v.size()), v.front(), v.back()});
    }
    return rows;
  }

  static void ExpectRowsEqual(const std::vector<Row>& got, const std::vector<Row>& want, const std::string& what) {
    ASSERT_EQ(got.size(), want.size()) << what;
    for (std::size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].frame, want[i].frame) << what;
      EXPECT_NEAR(got[i].time_s, want[i].time_s, 1e-3) << what;  // millisecond time stamps
      EXPECT_NEAR(got[i].mean_K, want[i].mean_K, 2e-6) << what << " frame " << i;
      EXPECT_NEAR(got[i].std_K, want[i].std_K, 2e-6) << what << " frame " << i;
      EXPECT_NEAR(got[i].median_K, want[i].median_K, 2e-6) << what << " frame " << i;
      EXPECT_EQ(got[i].pixels, want[i].pixels) << what;
      EXPECT_NEAR(got[i].min_K, want[i].min_K, 2e-6) << what << " frame " << i;
      EXPECT_NEAR(got[i].max_K, want[i].max_K, 2e-6) << what << " frame " << i;
    }
  }

  // Inside the bed, and not symmetric in X/Y: swapped coordinates would read other pixels.
  static constexpr int kX = 70, kY = 92, kW = 20, kH = 6;
  const std::string kRoi = "70,92,20,6";
  std::filesystem::path dir_;
  SceneOptions scene_;
  std::vector<std::filesystem::path> files_;
};

TEST_F(ImportContract, RoiCsvOneRowPerFrameColumnRowOrigin) {
  const std::vector<Row> rows = Import("plain", "");
  ExpectRowsEqual(rows, Expected({}), "file's parameters");
  // The bed's imposed temperature (310 K + 0.5 K/s) comes back through the file's own parameters.
  for (std::size_t i = 0; i < rows.size(); ++i) EXPECT_NEAR(rows[i].mean_K, 310.0 + 0.5 * i, 0.05) << i;
}

// FLIR tools show °C: `--unit C` writes the same statistics in degrees Celsius (a std is the same).
TEST_F(ImportContract, UnitCelsiusWritesTheSameStatisticsInDegreesCelsius) {
  const std::vector<Row> kelvin = Import("kelvin", "");
  std::string out;
  const auto d = dir_ / "celsius";
  ASSERT_EQ(RunDrumlab("import " + files_[0].string() + " --roi " + kRoi + " --out " + d.string() + " --unit C", &out),
            0)
      << out;
  std::ifstream in(d / "roi.csv");
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header, "frame,time_s,mean_C,std_C,median_C,pixels,min_C,max_C");
  for (const Row& k : kelvin) {
    std::string line;
    ASSERT_TRUE(std::getline(in, line));
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream s(line);
    Row c{};
    s >> c.frame >> c.time_s >> c.mean_K >> c.std_K >> c.median_K >> c.pixels >> c.min_K >> c.max_K;
    EXPECT_NEAR(c.mean_K, k.mean_K - 273.15, 2e-6);
    EXPECT_NEAR(c.std_K, k.std_K, 2e-6);
    EXPECT_NEAR(c.min_K, k.min_K - 273.15, 2e-6);
    EXPECT_NEAR(c.max_K, k.max_K - 273.15, 2e-6);
    EXPECT_LE(c.min_K, c.mean_K);
    EXPECT_GE(c.max_K, c.mean_K);
  }
  EXPECT_EQ(RunDrumlab("import " + files_[0].string() + " --roi " + kRoi + " --out " + d.string() + " --unit F", &out),
            2);
}

TEST_F(ImportContract, ObjectParameterOverridesReplaceTheFilesAndMoveTheExpectedWay) {
  const std::vector<Row> base = Import("plain", "");
  ASSERT_EQ(base.size(), 3u);
  struct Case {
    std::string option;
    ObjectOverrides overrides;
    double sign;  // expected sign of the change of every mean
  };
  std::vector<Case> cases(3);
  // A more emissive object explains the same signal with a lower temperature (bed warmer than
  // its surroundings); so does a warmer reflected background; a less transparent mesh, colder
  // than the bed, hides more of it, so the bed must be warmer.
  cases[0] = {"--emissivity 0.5", {}, -1};
  cases[0].overrides.emissivity = 0.5;
  cases[1] = {"--reflected-K 303.15", {}, -1};
  cases[1].overrides.reflected_K = 303.15;
  cases[2] = {"--window-transmission 0.7", {}, +1};
  cases[2].overrides.window_transmission = 0.7;
  for (std::size_t k = 0; k < cases.size(); ++k) {
    const std::vector<Row> rows = Import("override_" + std::to_string(k), cases[k].option);
    ExpectRowsEqual(rows, Expected(cases[k].overrides), cases[k].option);
    for (std::size_t i = 0; i < rows.size() && i < base.size(); ++i)
      EXPECT_GT(cases[k].sign * (rows[i].mean_K - base[i].mean_K), 0.1) << cases[k].option << " frame " << i;
  }
}

// `--drum` writes the flow observables beside roi.csv: flow.csv per frame, flow.json the summary
// (3 frames: too few for a blocked error, which is null); `--rotation cw` mirrors the signs.
TEST_F(ImportContract, DrumWritesFlowCsvAndFlowJson) {
  for (const std::string rotation : {"ccw", "cw"}) {
    std::string out;
    const auto d = dir_ / ("flow_" + rotation);
    ASSERT_EQ(RunDrumlab("import " + files_[0].string() + " --roi " + kRoi + " --out " + d.string() +
                             " --drum 80,60,50 --rotation " + rotation,
                         &out),
              0)
        << out;
    std::ifstream csv(d / "flow.csv");
    std::string line;
    std::getline(csv, line);
    EXPECT_EQ(line,
              "frame,time_s,found,dynamic_angle_deg,centre_of_mass_angle_deg,surface_curvature_deg,area_in_flight,"
              "reason");
    int rows = 0;
    while (std::getline(csv, line)) ++rows;
    EXPECT_EQ(rows, 3);
    const nlohmann::json j = nlohmann::json::parse(std::ifstream(d / "flow.json"));
    EXPECT_EQ(j.at("frames"), 3);
    EXPECT_EQ(j.at("frames_used"), 3);
    EXPECT_EQ(j.at("rotation"), rotation);
    const nlohmann::json& angle = j.at("observables").at("dynamic_angle_deg");
    EXPECT_NEAR(angle.at("mean").get<double>(), rotation == "ccw" ? 30.0 : -30.0, 1.5) << angle;
    EXPECT_TRUE(angle.at("standard_error").is_null()) << angle;
    EXPECT_TRUE(std::filesystem::exists(d / "bed.csv"));  // kept as it was
  }
}

// Through the executable's own import hook: a job on a frame folder with a flow recording takes
// its observables from the frames, so the same observable typed in the job is refused, naming
// the job file and the table's line.
TEST_F(ImportContract, AJobRefusesATypedObservableItsFramesMeasure) {
  ExperimentCurve curve;
  curve.condition = "rpm15_n600";
  curve.rpm = 15;
  curve.particles = 600;
  curve.time_s = {0, 300};
  curve.repeats_K = {{0.0, 1.0}};
  curve.AggregateRepeats(1);
  const auto folder = dir_ / "job" / "frames";
  WriteConditionRecordings(curve, scene_, SynthFormat("seq"), folder);
  std::vector<double> times;
  for (int k = 0; k < 8; ++k) times.push_back(k / 30.0);
  RenderRecording(scene_, times, [](double) { return 310.0; }, SynthFormat("seq"), folder / "flow");
  std::ofstream(folder / "recording.toml", std::ios::app) << "flow = \"flow\"\nflow_frame_rate_hz = 30\nflow_frames = 8\n";
  const auto job = dir_ / "job" / "job.toml";
  std::ofstream(job) << "name = \"frames\"\n[experiments.a]\nframes = \"frames\"\n"
                        "[experiments.a.observables.dynamic_angle_deg]\nvalue = 30.0\nstd = 0.5\n";  // line 4
  std::string out;
  EXPECT_EQ(RunDrumlab("calibrate " + job.string() + " --out " + (dir_ / "job" / "out").string(), &out), 2) << out;
  EXPECT_NE(out.find("job.toml:4"), std::string::npos) << out;
  EXPECT_NE(out.find("ambiguous"), std::string::npos) << out;
}

}  // namespace
}  // namespace drumlab::thermography

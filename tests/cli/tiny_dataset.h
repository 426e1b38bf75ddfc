// A dataset folder for whole-job tests: the embedded drum with 30 particles and a 0.1 s window
// after 0.1 s of rotation, so that a `drumlab reproduce` runs in seconds.
#ifndef DRUMLAB_TESTS_CLI_TINY_DATASET_H_
#define DRUMLAB_TESTS_CLI_TINY_DATASET_H_

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace drumlab::testing {

inline std::string ReplaceOnce(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// DIR/drum.toml, DIR/curves.csv with the conditions rpm15_n30 (and rpm45_n30 when `two`), and
// DIR/job.toml: its name, drum config and `job` (the experiments and the fit's tables).
inline std::filesystem::path TinyDataset(const std::filesystem::path& dir, const std::string& job, bool two = false) {
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir / "mechanics");
  std::ifstream in(std::string(DRUMLAB_SOURCE_DIR) + "/data/embedded/drum.toml");
  std::stringstream drum;
  drum << in.rdbuf();
  std::string toml = ReplaceOnce(drum.str(), "settle_max_s = 3.0", "settle_max_s = 0.2");
  toml = ReplaceOnce(toml, "window_length_s = 1.0", "window_length_s = 0.1");
  toml = ReplaceOnce(toml, "window_start_s = 2.0", "window_start_s = 0.1");
  std::ofstream(dir / "drum.toml") << toml;
  std::ofstream csv(dir / "curves.csv");
  csv << "condition,rpm,particles,time_s,temperature_rise_K,std_K,repeats\n"
         "rpm15_n30,15,30,0,0,0.1,3\nrpm15_n30,15,30,900,0.006,0.1,3\nrpm15_n30,15,30,1800,0.01,0.1,3\n";
  if (two) csv << "rpm45_n30,45,30,0,0,0.1,3\nrpm45_n30,45,30,900,0.02,0.1,3\nrpm45_n30,45,30,1800,0.03,0.1,3\n";
  csv.close();
  std::ofstream(dir / "job.toml") << "name = \"tiny\"\ndrum_config = \"drum.toml\"\n" << job;
  return dir;
}

// The one-condition job of a tiny dataset: its experiment, λ shared.
inline const char* kTinyExperiment = "[experiments.rpm15_n30]\ncurves = \"curves.csv\"\nrpm = 15\nparticles = 30\n";

}  // namespace drumlab::testing

#endif  // DRUMLAB_TESTS_CLI_TINY_DATASET_H_

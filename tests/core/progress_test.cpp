// Progress lines as a log (not a terminal) shows them: a bound the work may stop before is not a
// percentage that ends short of 100 %, and the last line says how much was done.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <unistd.h>

#include <gtest/gtest.h>

#include "drumlab/core/progress.h"

namespace drumlab {
namespace {

// Runs `body` with stderr sent to a file and returns what it printed.
template <class F>
std::string Stderr(F body) {
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / ("drumlab_progress_" + std::to_string(::getpid()) + ".txt");
  std::fflush(stderr);
  const int saved = ::dup(::fileno(stderr));
  FILE* file = std::fopen(path.c_str(), "w");
  ::dup2(::fileno(file), ::fileno(stderr));
  body();
  std::fflush(stderr);
  ::dup2(saved, ::fileno(stderr));
  ::close(saved);
  std::fclose(file);
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  std::filesystem::remove(path);
  return text.str();
}

TEST(Progress, ABoundTheWorkStopsBeforeIsShownAsABoundNotAPercentage) {
  Progress::SetQuiet(false);
  const std::string text = Stderr([] {
    Progress p("settle [s]", 3.0, 0.0, Progress::End::kAtMost);
    p.Update(0.52, "KE 1e-8 J");
    p.Finish("KE 1e-8 J");
  });
  EXPECT_NE(text.find("settle [s]: 0.52 (at most 3)"), std::string::npos) << text;
  EXPECT_NE(text.find("done in"), std::string::npos) << text;
  EXPECT_NE(text.find("at 0.52 (at most 3)  KE 1e-8 J"), std::string::npos) << text;
  EXPECT_EQ(text.find('%'), std::string::npos) << text;
}

TEST(Progress, WorkThatEndsAtItsTotalEndsAtOneHundredPercent) {
  Progress::SetQuiet(false);
  const std::string text = Stderr([] {
    Progress p("frames", 10.0, 0.0);
    p.Update(5.0);
    p.Finish();
  });
  EXPECT_NE(text.find("frames:  50.0% (5/10)"), std::string::npos) << text;
  EXPECT_NE(text.find("frames: 100.0% done in"), std::string::npos) << text;
}

}  // namespace
}  // namespace drumlab

#include "drumlab/core/files.h"

#include <gtest/gtest.h>

#include "drumlab/core/errors.h"
#include "drumlab/core/run_info.h"

namespace drumlab {
namespace {

TEST(Files, AtomicWriteReplacesWholeFileAndLeavesNoTemporary) {
  const auto dir = std::filesystem::temp_directory_path() / ("drumlab_files_" + std::to_string(::getpid()));
  const auto path = dir / "nested" / "summary.json";
  WriteJsonAtomically(path, {{"a", 1}});
  WriteJsonAtomically(path, {{"a", 2}, {"meta", RunMetadata()}});
  const auto json = nlohmann::json::parse(ReadFile(path));
  EXPECT_EQ(json["a"], 2);
  EXPECT_EQ(json["meta"]["version"], Version());
  int entries = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(path.parent_path())) ++entries;
  EXPECT_EQ(entries, 1);  // no *.tmp left behind
  std::filesystem::remove_all(dir);
}

TEST(Files, AppendOnlyLogNeverTruncates) {
  const auto path = std::filesystem::temp_directory_path() / ("drumlab_log_" + std::to_string(::getpid()) + ".jsonl");
  { AppendOnlyLog(path).Append("one"); }
  { AppendOnlyLog(path).Append("two"); }
  EXPECT_EQ(ReadFile(path), "one\ntwo\n");
  std::filesystem::remove(path);
}

TEST(Files, MissingFileNamesThePath) {
  try {
    ReadFile("/nonexistent/drumlab.txt");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/drumlab.txt"), std::string::npos);
  }
}

}  // namespace
}  // namespace drumlab

// What the report tests share: a test's own folder, removed when it passed, and the page read
// back with pugixml (text of a node, rows of a table by id).
#ifndef DRUMLAB_TESTS_REPORTS_PAGE_H_
#define DRUMLAB_TESTS_REPORTS_PAGE_H_

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <pugixml.hpp>

namespace drumlab::reports::testing {

namespace fs = std::filesystem;

inline fs::path TestDir(const std::string& name) {
  const fs::path dir = fs::path(DRUMLAB_BINARY_DIR) / "tests" / "reports_tmp" / fmt::format("{}-{}", name, ::getpid());
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// Removes a test's folder when the test passed (kept for inspection when it failed).
struct CleanUpIfPassed {
  fs::path dir;
  ~CleanUpIfPassed() {
    if (!::testing::Test::HasFailure()) {
      std::error_code ec;
      fs::remove_all(dir, ec);
    }
  }
};

inline bool HasProgram(const std::string& name) {
  return std::system(fmt::format("command -v {} > /dev/null 2>&1", name).c_str()) == 0;
}

inline std::string AllText(const pugi::xml_node& node) {
  std::string s;
  for (const auto& n : node.select_nodes(".//text()")) s += n.node().value();
  return s;
}

// Rows of a table (by id) as text cells.
inline std::vector<std::vector<std::string>> TableRows(const pugi::xml_document& doc, const std::string& id) {
  std::vector<std::vector<std::string>> rows;
  const auto table = doc.select_node(fmt::format("//table[@id='{}']", id).c_str()).node();
  for (const auto& tr : table.select_nodes("./tbody/tr")) {
    std::vector<std::string> row;
    for (const auto& td : tr.node().children("td")) row.push_back(AllText(td));
    rows.push_back(row);
  }
  return rows;
}

inline const std::vector<std::string>* FindRow(const std::vector<std::vector<std::string>>& rows, const std::string& first) {
  for (const auto& r : rows)
    if (!r.empty() && r[0] == first) return &r;
  return nullptr;
}

inline pugi::xml_document ParseOrFail(const fs::path& path) {
  pugi::xml_document doc;
  const auto result = doc.load_file(path.c_str());
  EXPECT_TRUE(result) << path << ": " << result.description() << " at offset " << result.offset;
  return doc;
}

}  // namespace drumlab::reports::testing

#endif  // DRUMLAB_TESTS_REPORTS_PAGE_H_

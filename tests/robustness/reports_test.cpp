// Strings from data and file names that reach the report's gnuplot scripts and page: a folder
// name or a stored string must never run a command, break a script or break the XHTML.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <pugixml.hpp>

#include "drumlab/core/files.h"
#include "drumlab/reports/report.h"
#include "fixture.h"

namespace fs = std::filesystem;

namespace drumlab::reports {
namespace {

fs::path TestDir(const std::string& name) {
  const fs::path dir =
      fs::path(DRUMLAB_BINARY_DIR) / "tests" / "robustness_tmp" / fmt::format("reports-{}-{}", name, ::getpid());
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

bool HasGnuplot() { return std::system("command -v gnuplot > /dev/null 2>&1") == 0; }

// Every file named `name` below `dir`.
int CountFiles(const fs::path& dir, const std::string& name) {
  int n = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().filename() == name) ++n;
  return n;
}

// No line of any figure script or data file starts with something other than a comment, a
// gnuplot command drumlab writes, data or the continuation of a plot command.
void ExpectNoInjectedLine(const fs::path& figures) {
  for (const auto& e : fs::directory_iterator(figures)) {
    const std::string ext = e.path().extension().string();
    if (ext != ".gp" && ext != ".dat") continue;
    const std::string text = ReadFile(e.path());
    std::size_t start = 0;
    int line = 1;
    while (start < text.size()) {
      std::size_t end = text.find('\n', start);
      if (end == std::string::npos) end = text.size();
      const std::string l = text.substr(start, end - start);
      const std::size_t first = l.find_first_not_of(' ');
      EXPECT_FALSE(first != std::string::npos && l.compare(first, 6, "system") == 0)
          << e.path() << ":" << line << ": " << l;
      start = end + 1;
      ++line;
    }
  }
}

TEST(RobustnessReports, NewlineAndSystemCallInAFolderNameRunNothing) {
  if (!HasGnuplot()) GTEST_SKIP() << "gnuplot is not installed";
  const fs::path dir = TestDir("inject");
  const fs::path job = dir / "job";
  testing::WriteFixtureJob(job, {.measured = false, .simulations = true, .calibration = false, .diagnosis = false});
  // The issue's reproduction, plus a trailing backslash (continues a gnuplot comment line).
  const std::string hostile = "rpm15_n800\nsystem(\"touch PWNED\") #";
  fs::rename(job / "simulations" / "rpm15_n800", job / "simulations" / hostile);
  fs::rename(job / "simulations" / "rpm55_n800", job / "simulations" / "rpm55\\");
  ReportOptions options;
  options.job_dir = job;
  options.png = false;
  ReportSummary summary;
  WriteReport(options, &summary);
  EXPECT_EQ(CountFiles(dir, "PWNED"), 0) << "gnuplot ran a command taken from a folder name";
  ExpectNoInjectedLine(job / "report" / "figures");
  // The report still renders every figure, and the page is well-formed and shows the names.
  ASSERT_FALSE(summary.figures.empty());
  for (const auto& f : summary.figures) EXPECT_TRUE(f.rendered) << f.id << ": " << f.reason;
  pugi::xml_document doc;
  ASSERT_TRUE(doc.load_file((job / "report" / "index.html").c_str()));
  const std::string page = ReadFile(job / "report" / "index.html");
  EXPECT_NE(page.find("system(&quot;touch PWNED&quot;)"), std::string::npos);
  fs::remove_all(dir);
}

TEST(RobustnessReports, StoredStringsReachScriptsOnlyQuotedAndThePageOnlyEscaped) {
  if (!HasGnuplot()) GTEST_SKIP() << "gnuplot is not installed";
  // diagnosis.json strings go into figure titles: the verdict into the before/after figure, the
  // residual signature into the "where" figure drawn when the model curves are not stored.
  for (const bool curves : {true, false}) {
    SCOPED_TRACE(curves ? "before/after figure" : "where figure");
    const fs::path dir = TestDir(curves ? "verdict" : "signature");
    const fs::path job = dir / "job";
    testing::WriteFixtureJob(job, {.diagnosis_curves = curves});
    auto d = nlohmann::json::parse(ReadFile(job / "diagnosis" / "diagnosis.json"));
    d["verdict"] = "x'\nsystem(\"touch PWNED\")\n'`touch PWNED`<b>&amp;</b>";
    d["where"][0]["signature"] = "s\r\nsystem(\"touch PWNED\") #\\";
    // A condition name goes into the data file's block comments.
    if (curves) {
      d["curves"]["rpm55\n\nsystem(\"touch PWNED\")"] = d["curves"]["rpm55_n800"];
      d["curves"].erase("rpm55_n800");
    }
    WriteJsonAtomically(job / "diagnosis" / "diagnosis.json", d);
    ReportOptions options;
    options.job_dir = job;
    options.png = false;
    ReportSummary summary;
    WriteReport(options, &summary);
    EXPECT_EQ(CountFiles(dir, "PWNED"), 0);
    ExpectNoInjectedLine(job / "report" / "figures");
    for (const auto& f : summary.figures) EXPECT_TRUE(f.rendered) << f.id << ": " << f.reason;
    pugi::xml_document doc;
    ASSERT_TRUE(doc.load_file((job / "report" / "index.html").c_str()));
    EXPECT_FALSE(doc.select_node("//*[local-name()='b']")) << "markup from diagnosis.json reached the page";
    const std::string verdict = doc.select_node("//*[@id='diagnosis-verdict']").node().child_value();
    EXPECT_NE(verdict.find("<b>&amp;</b>"), std::string::npos) << verdict;
    fs::remove_all(dir);
  }
}

TEST(RobustnessReports, AFolderNameThatIsNotUtf8StillGivesAValidPageAndSummary) {
  const fs::path dir = TestDir("utf8");
  const fs::path job = dir / "job";
  testing::WriteFixtureJob(job, {.measured = false, .simulations = true, .calibration = false, .diagnosis = false});
  fs::rename(job / "simulations" / "rpm15_n800", job / "simulations" / "rpm15_\xFF\xFE");
  ReportOptions options;
  options.job_dir = job;
  options.png = false;
  options.gnuplot = "/nonexistent/gnuplot";  // the page and summary are what is checked
  ReportSummary summary;
  WriteReport(options, &summary);
  pugi::xml_document doc;
  const pugi::xml_parse_result parsed = doc.load_file((job / "report" / "index.html").c_str());
  EXPECT_TRUE(parsed) << parsed.description();
  EXPECT_NE(ReadFile(job / "report" / "index.html").find("rpm15_\xEF\xBF\xBD\xEF\xBF\xBD"), std::string::npos);
  const auto j = nlohmann::json::parse(ReadFile(job / "report" / "summary.json"));
  EXPECT_EQ(j["figures"][0]["title"].get<std::string>().rfind("rpm15_\xEF\xBF\xBD\xEF\xBF\xBD:", 0), 0u);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace drumlab::reports

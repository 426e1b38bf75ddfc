// The report of a small fixture job: well-formed XHTML, every figure present (inline SVG, PNG,
// data, script), the stored values in the tables, Fig. 5's stack summing to 1, graceful
// degradation of missing or broken inputs, and a non-blank headless-Chromium screenshot.
#include "drumlab/reports/report.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <pugixml.hpp>

#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/run_info.h"
#include "drumlab/reports/results.h"
#include "fixture.h"
#include "page.h"

namespace fs = std::filesystem;

namespace drumlab::reports {
namespace {

using testing::AllText;
using testing::CleanUpIfPassed;
using testing::FindRow;
using testing::HasProgram;
using testing::ParseOrFail;
using testing::TableRows;
using testing::TestDir;
using testing::WriteFixtureJob;

bool XmllintAccepts(const fs::path& file, std::string* output) {
  const fs::path log = file.parent_path() / "xmllint.log";
  const int rc = std::system(fmt::format("xmllint --noout '{}' > '{}' 2>&1", file.string(), log.string()).c_str());
  *output = ReadFile(log);
  fs::remove(log);
  return rc == 0;
}

// Share of pixels that differ from white by more than a little, and the number of distinct
// (quantised) colours: a blank or single-colour image fails both.
struct PixelStats {
  double non_white = 0.0;
  std::size_t colours = 0;
};
PixelStats Pixels(const fs::path& png) {
  const cv::Mat image = cv::imread(png.string(), cv::IMREAD_COLOR);
  PixelStats stats;
  if (image.empty()) return stats;
  std::size_t non_white = 0;
  std::set<int> colours;
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec3b p = image.at<cv::Vec3b>(y, x);
      if (p[0] < 235 || p[1] < 235 || p[2] < 235) ++non_white;
      colours.insert((p[0] / 16) * 256 + (p[1] / 16) * 16 + p[2] / 16);
    }
  stats.non_white = static_cast<double>(non_white) / static_cast<double>(image.total());
  stats.colours = colours.size();
  return stats;
}

class ReportsFixtureJob : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(TestDir("fixture"));
    WriteFixtureJob(*dir_ / "job");
    ReportOptions options;
    options.job_dir = *dir_ / "job";
    summary_ = new ReportSummary;
    WriteReport(options, summary_);
    doc_ = new pugi::xml_document;
    parse_ = doc_->load_file((*dir_ / "job" / "report" / "index.html").c_str());
  }
  static void TearDownTestSuite() {
    const auto* suite = ::testing::UnitTest::GetInstance()->current_test_suite();
    std::error_code ec;
    if (suite && !suite->Failed()) fs::remove_all(*dir_, ec);
    delete doc_;
    delete summary_;
    delete dir_;
  }
  static fs::path report() { return *dir_ / "job" / "report"; }

  static fs::path* dir_;
  static ReportSummary* summary_;
  static pugi::xml_document* doc_;
  static pugi::xml_parse_result parse_;
};
fs::path* ReportsFixtureJob::dir_ = nullptr;
ReportSummary* ReportsFixtureJob::summary_ = nullptr;
pugi::xml_document* ReportsFixtureJob::doc_ = nullptr;
pugi::xml_parse_result ReportsFixtureJob::parse_;

TEST_F(ReportsFixtureJob, PageIsWellFormedXhtmlWithoutScriptsOrExternalResources) {
  ASSERT_TRUE(parse_) << parse_.description() << " at offset " << parse_.offset;
  const auto html = doc_->child("html");
  ASSERT_TRUE(html);
  EXPECT_STREQ(html.attribute("xmlns").value(), "http://www.w3.org/1999/xhtml");
  EXPECT_TRUE(doc_->select_nodes("//script").empty());
  EXPECT_TRUE(doc_->select_nodes("//link").empty());
  EXPECT_TRUE(doc_->select_nodes("//img").empty());
  const std::string page = ReadFile(report() / "index.html");
  EXPECT_EQ(page.find("http://fonts"), std::string::npos);
  EXPECT_EQ(page.find("@import"), std::string::npos);
  EXPECT_EQ(page.find("@@DRUMLAB_FIGURE"), std::string::npos);
  // Inlined SVGs keep their ids apart.
  std::map<std::string, int> ids;
  for (const auto& n : doc_->select_nodes("//*[@id]")) ++ids[n.node().attribute("id").value()];
  for (const auto& [id, count] : ids) EXPECT_EQ(count, 1) << "duplicate id " << id;
  if (HasProgram("xmllint")) {
    std::string output;
    EXPECT_TRUE(XmllintAccepts(report() / "index.html", &output)) << output;
  }
}

TEST_F(ReportsFixtureJob, EveryFigureIsInlinedAndHasItsFilesBeside) {
  if (!HasProgram("gnuplot")) GTEST_SKIP() << "gnuplot not installed";
  const std::vector<std::string> expected = {
      "fig2_measured", "fig3_comparison",         "fig4_particles_rpm15_n800",  "fig5_heat",
      "fig5_heat_power", "fig6_calibration_convergence", "fig7_parameter_traces", "fig7_parameter_corner",
      "fig8_diagnosis_before_after"};
  const auto j = nlohmann::json::parse(ReadFile(report() / "summary.json"));
  EXPECT_EQ(j["kind"], "drumlab report");
  std::vector<std::string> listed;
  for (const auto& f : j["figures"]) {
    listed.push_back(f["id"]);
    EXPECT_TRUE(f["rendered"].get<bool>()) << f.dump();
    for (const char* key : {"svg", "png", "data", "script"}) {
      const fs::path p = report() / f[key].get<std::string>();
      EXPECT_TRUE(fs::is_regular_file(p)) << p;
      EXPECT_GT(fs::file_size(p), 100u) << p;
    }
    const auto svg = doc_->select_node(fmt::format("//figure[@id='{}']//svg", f["id"].get<std::string>()).c_str());
    EXPECT_TRUE(svg) << "figure " << f["id"] << " not inlined";
    const PixelStats png = Pixels(report() / f["png"].get<std::string>());
    EXPECT_GT(png.non_white, 0.01) << f["png"];
    EXPECT_GT(png.colours, 3u) << f["png"];
  }
  EXPECT_EQ(listed, expected);
  // The script re-renders the figure from its folder, as a user would restyle it.
  const fs::path copy = *dir_ / "rerender";
  fs::create_directories(copy);
  for (const char* ext : {".dat", ".gp"})
    fs::copy_file(report() / "figures" / (std::string("fig3_comparison") + ext), copy / (std::string("fig3_comparison") + ext),
                  fs::copy_options::overwrite_existing);
  ASSERT_EQ(std::system(fmt::format("cd '{}' && gnuplot fig3_comparison.gp", copy.string()).c_str()), 0);
  EXPECT_GT(fs::file_size(copy / "fig3_comparison.svg"), 1000u);
  EXPECT_GT(fs::file_size(copy / "fig3_comparison.png"), 1000u);
  std::cout << "fixture report: " << summary_->figures.size() << " figures in " << summary_->wall_s << " s\n";
  EXPECT_LT(summary_->wall_s, 5.0) << "rendering the fixture took " << summary_->wall_s << " s";
}

TEST_F(ReportsFixtureJob, ComparisonMetricsMatchTheStoredCurves) {
  const auto rows = TableRows(*doc_, "comparison-metrics");
  ASSERT_EQ(rows.size(), 2u);
  // rpm15: simulated = measured + 0.1 K at every measured time. The measured values are the ones
  // stored in curves.csv (rounded by the CSV writer), not the fixture's formula.
  const auto* r15 = FindRow(rows, "15 rpm, 800 particles");
  ASSERT_NE(r15, nullptr);
  const auto curves = ReadCurvesCsv(*dir_ / "job" / "curves.csv");
  const ExperimentCurve& m15 = curves[0];
  const ExperimentCurve& m55 = curves[1];
  ASSERT_EQ(m15.condition, "rpm15_n800");
  ASSERT_EQ(m55.condition, "rpm55_n800");
  double mean = 0.0;
  for (double v : m15.temperature_rise_K) mean += v / 31.0;
  double ss_tot = 0.0, ss_res = 0.0;
  for (std::size_t k = 0; k < 31; ++k) {
    ss_tot += std::pow(m15.temperature_rise_K[k] - mean, 2);
    ss_res += std::pow(m15.temperature_rise_K[k] - testing::SimulatedRise15(m15.time_s[k]), 2);
  }
  EXPECT_EQ((*r15)[1], "31");
  EXPECT_EQ((*r15)[2], "0.1");   // RMSE
  EXPECT_EQ((*r15)[3], "0.1");   // MAE
  EXPECT_EQ((*r15)[4], "0.1");   // max |Δ|
  EXPECT_EQ((*r15)[5], FormatNumber(1.0 - ss_res / ss_tot, 4));
  EXPECT_EQ((*r15)[6], "-0.1");  // bias
  EXPECT_EQ((*r15)[7], FormatNumber(m15.temperature_rise_K.back()));
  EXPECT_EQ((*r15)[8], FormatNumber(testing::SimulatedRise15(1800.0)));
  // rpm55: simulated = 0.9 x the formula.
  const auto* r55 = FindRow(rows, "55 rpm, 800 particles");
  ASSERT_NE(r55, nullptr);
  double sq = 0.0, mx = 0.0;
  for (std::size_t k = 0; k < 31; ++k) {
    const double r = m55.temperature_rise_K[k] - testing::SimulatedRise55(m55.time_s[k]);
    sq += r * r;
    mx = std::max(mx, std::abs(r));
  }
  EXPECT_EQ((*r55)[2], FormatNumber(std::sqrt(sq / 31.0), 4));
  EXPECT_EQ((*r55)[4], FormatNumber(mx, 4));
  // The residual column of the figure's data holds measured - simulated.
  const std::string data = ReadFile(report() / "figures" / "fig3_comparison.dat");
  std::istringstream in(data);
  std::string line;
  std::size_t checked = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream row(line);
    double time = 0, measured = 0, sd = 0, sim = 0, residual = 0;
    if (!(row >> time >> measured >> sd >> sim >> residual)) break;  // first block only
    ASSERT_LT(checked, m15.time_s.size());
    EXPECT_DOUBLE_EQ(measured, m15.temperature_rise_K[checked]);
    EXPECT_DOUBLE_EQ(sd, m15.std_K[checked]);
    EXPECT_NEAR(sim, testing::SimulatedRise15(time), 1e-12);
    EXPECT_NEAR(residual, measured - sim, 1e-12);
    ++checked;
  }
  EXPECT_EQ(checked, 31u);
}

TEST_F(ReportsFixtureJob, StoredValuesAppearInTheTables) {
  // Measured curves.
  const auto measured = TableRows(*doc_, "measured-table");
  ASSERT_EQ(measured.size(), 3u);
  const auto* m35 = FindRow(measured, "35 rpm, 600 particles");
  ASSERT_NE(m35, nullptr);
  EXPECT_EQ((*m35)[3], "5");
  EXPECT_EQ((*m35)[8], FormatNumber(0.12 + 0.002 * 30));
  // Simulation metadata.
  const auto meta = TableRows(*doc_, "metadata-table");
  const auto* s15 = FindRow(meta, "simulation of 15 rpm, 800 particles");
  ASSERT_NE(s15, nullptr);
  EXPECT_EQ((*s15)[1], "0.1.0");
  EXPECT_EQ((*s15)[2], "fixture-git");
  EXPECT_EQ((*s15)[4], "123.456");
  EXPECT_EQ((*s15)[9], "1.1664e+07");
  EXPECT_EQ((*s15)[10], "0.00123");
  EXPECT_EQ((*s15)[12], "rolling");
  EXPECT_NE(FindRow(meta, "calibration"), nullptr);
  const std::string page = ReadFile(report() / "index.html");
  EXPECT_NE(page.find("inner_diameter_m = 0.2"), std::string::npos);  // the stored config
  // Mean heat power from the summary.json totals over the 1800 s run, and the p-p share:
  // (12.5 + 2.5 + 5) / 25; sliding 15 J > viscous 6.25 J > rolling 3.75 J.
  const auto heat = TableRows(*doc_, "heat-table");
  ASSERT_EQ(heat.size(), 2u);
  EXPECT_EQ(heat[0][0], "15 rpm, 800 particles");
  EXPECT_EQ(heat[0][2], "1800");
  EXPECT_EQ(heat[0][3], FormatNumber(12.5 / 1800.0, 4));  // sliding p-p
  EXPECT_EQ(heat[0][4], FormatNumber(2.5 / 1800.0, 4));   // sliding p-w
  EXPECT_EQ(heat[0][9], "0.8");
  EXPECT_EQ(heat[0][10], "0.2");
  EXPECT_EQ(heat[0][11], "sliding > viscous > rolling");
  // Calibration.
  const auto cal = TableRows(*doc_, "calibration-summary");
  ASSERT_EQ(cal.size(), 1u);
  EXPECT_EQ(cal[0][0], "converged");
  EXPECT_EQ(cal[0][1], "17.25");
  EXPECT_EQ(cal[0][2], "42");
  EXPECT_EQ(cal[0][6], "321.5");
  EXPECT_EQ(cal[0][7], "shared");
  const auto per = TableRows(*doc_, "calibration-conditions");
  ASSERT_EQ(per.size(), 2u);
  EXPECT_EQ(per[0], (std::vector<std::string>{"15 rpm, 800 particles", "8.5", "0.0875", "31", "0.25"}));
  const auto observed = TableRows(*doc_, "calibration-observables");
  ASSERT_EQ(observed.size(), 1u);
  EXPECT_EQ(observed[0], (std::vector<std::string>{"15 rpm, 800 particles", "dynamic_angle_deg", "41", "0.6", "40",
                                                    "0.8", "1"}));
  const auto best = TableRows(*doc_, "calibration-best");
  ASSERT_NE(FindRow(best, "dynamic_friction"), nullptr);
  EXPECT_EQ((*FindRow(best, "dynamic_friction"))[1], "0.3125");
  const auto unc = TableRows(*doc_, "calibration-uncertainty");
  ASSERT_EQ(unc.size(), 3u);
  EXPECT_EQ(unc[1][0], "λ");
  EXPECT_EQ(unc[2][0], "rolling_friction");
  EXPECT_EQ(unc[2][1], "-");
  EXPECT_EQ(unc[2][3], "0.0042");
  EXPECT_EQ(unc[2][4], "0.0084");
  EXPECT_EQ(unc[0][5], "4");  // 100 * 0.0125 / 0.3125
  EXPECT_EQ(unc[1][6], "0.006");  // λ's model windows' part
  EXPECT_EQ(unc[0][6], "—");
  const auto corr = TableRows(*doc_, "calibration-correlation");
  ASSERT_EQ(corr.size(), 3u);
  EXPECT_EQ(corr[0][2], "-0.61");
  // Diagnosis.
  EXPECT_EQ(AllText(doc_->select_node("//*[@id='diagnosis-verdict']").node()), "convection");
  const auto ranking = TableRows(*doc_, "diagnosis-ranking");
  ASSERT_EQ(ranking.size(), 2u);
  EXPECT_EQ(ranking[0][1], "convection");
  EXPECT_EQ(ranking[0][2], "-42.5");
  EXPECT_EQ(ranking[0][3], "0.1811");
  EXPECT_EQ(ranking[0][4], "0.1592");
  EXPECT_EQ(ranking[0][5], "63.2");
  EXPECT_EQ(ranking[0][6], "0.41");
  EXPECT_EQ(ranking[0][7], "convection.h_W_m2K = 7.5 ± 0.8");
  EXPECT_EQ(ranking[1][8], "emissivity at its upper bound");
  const auto where = TableRows(*doc_, "diagnosis-where");
  ASSERT_EQ(where.size(), 2u);
  EXPECT_EQ(where[0][1], "curvature_asymptote");
  EXPECT_EQ(where[0][5], "20 – 30");
  EXPECT_EQ(where[1][6], "4.5");
  EXPECT_EQ(where[0][4], "1e-06");
  EXPECT_EQ(where[0][8], "6.25");
  const auto baseline = TableRows(*doc_, "diagnosis-baseline");
  ASSERT_EQ(baseline.size(), 3u);
  EXPECT_EQ(baseline[0][1], "0.4321");
  EXPECT_EQ(baseline[0][3], "0.27 ± 0.015");
  EXPECT_EQ(baseline[0][5], "0.5125");
  EXPECT_EQ(baseline[2][3], "0.19 (alone)");
  EXPECT_EQ(baseline[2][5], "0.535");
  // Particles: 200 at 304 + 0.01 j K (mean 304.045 K), a stored mean rise of 4.1 K: initial
  // temperature 299.945 K, rises 4.055 to 4.145 K.
  const auto particles = TableRows(*doc_, "particles-table");
  ASSERT_EQ(particles.size(), 1u);
  EXPECT_EQ(particles[0][1], "200");
  EXPECT_EQ(particles[0][2], "4");
  EXPECT_EQ(particles[0][3], "30");
  EXPECT_EQ(particles[0][4], FormatNumber(304.045 - 4.1));
  EXPECT_EQ(particles[0][5], "4.1");
  EXPECT_EQ(particles[0][6], FormatNumber(304.0 - (304.045 - 4.1)));
  EXPECT_EQ(particles[0][7], FormatNumber(304.09 - (304.045 - 4.1)));
}

TEST_F(ReportsFixtureJob, HeatSharesSumToOneAndMatchTheStoredSeries) {
  // One block per condition, in the order of the panels: time_s and the six shares.
  const std::string data = ReadFile(report() / "figures" / "fig5_heat.dat");
  std::istringstream in(data);
  std::string line;
  std::vector<int> rows(2, 0);
  int block = -1;
  while (std::getline(in, line)) {
    if (line.rfind("# block ", 0) == 0) ++block;
    if (line.empty() || line[0] == '#') continue;
    ASSERT_GE(block, 0);
    ASSERT_LT(block, 2);
    std::istringstream row(line);
    std::vector<double> v;
    double x;
    while (row >> x) v.push_back(x);
    ASSERT_EQ(v.size(), 7u) << line;
    const int k = static_cast<int>(std::lround(v[0] / 90.0));
    double total = 0.0, sum = 0.0;
    for (int s = 0; s < 6; ++s) total += block == 0 ? testing::Heat15(s, k) : testing::Heat55(s, k);
    for (int s = 0; s < 6; ++s) {
      const double e = block == 0 ? testing::Heat15(s, k) : testing::Heat55(s, k);
      EXPECT_NEAR(v[static_cast<std::size_t>(s) + 1], e / total, 1e-12) << "block " << block << " t=" << v[0];
      sum += v[static_cast<std::size_t>(s) + 1];
    }
    EXPECT_NEAR(sum, 1.0, 1e-12);
    ++rows[static_cast<std::size_t>(block)];
  }
  // The sample without heat is left out, 20 remain per condition.
  EXPECT_EQ(rows, (std::vector<int>{20, 20}));
}

TEST_F(ReportsFixtureJob, PartlyMissingInputsAreNamed) {
  // rpm55 has no particle state: its Fig. 4 is "not available" with the reason, rpm15's is there.
  const auto section = doc_->select_node("//section[@id='particles']").node();
  const std::string text = AllText(section);
  EXPECT_NE(text.find("not available: 55 rpm, 800 particles: results.h5: no final particle positions "
                      "(/thermal/final/position_m)"),
            std::string::npos)
      << text;
  // rpm35 has a measured curve and no simulation: it is simply not compared.
  EXPECT_EQ(FindRow(TableRows(*doc_, "comparison-metrics"), "35 rpm, 600 particles"), nullptr);
  for (const auto& s : summary_->sections) EXPECT_TRUE(s.available) << s.id;
}

TEST_F(ReportsFixtureJob, ConditionsAreNamedBySpeedAndFilling) {
  // Figs. 2-5 and their tables say "15 rpm, 800 particles", never the folder name rpm15_n800 (in
  // the text, the table cells and the inlined SVGs' legends and panel titles alike).
  for (const char* id : {"measured", "comparison", "particles", "heat"}) {
    const std::string text = AllText(doc_->select_node(fmt::format("//section[@id='{}']", id).c_str()).node());
    for (const char* folder : {"rpm15_n800", "rpm55_n800", "rpm35_n600"})
      EXPECT_EQ(text.find(folder), std::string::npos) << id << " shows " << folder;
    EXPECT_NE(text.find("15 rpm, 800 particles"), std::string::npos) << id;
  }
  EXPECT_NE(AllText(doc_->select_node("//section[@id='measured']").node()).find("35 rpm, 600 particles"),
            std::string::npos);
}

TEST_F(ReportsFixtureJob, ParticlePictureStatesBothTimesAndColoursTheRise) {
  const auto figure = doc_->select_node("//figure[@id='fig4_particles_rpm15_n800']").node();
  ASSERT_TRUE(figure);
  const std::string caption = AllText(figure.child("figcaption"));
  // The DEM stopped at 4 s; the temperatures are those at the end of the 30 min thermal curve.
  EXPECT_NE(caption.find("Positions: the last stored state of the DEM run, at t = 4 s"), std::string::npos) << caption;
  EXPECT_NE(caption.find("at t = 30 min, the end of the thermal curve"), std::string::npos) << caption;
  EXPECT_NE(caption.find("temperature rise above the initial temperature"), std::string::npos) << caption;
  EXPECT_EQ(caption.find("0.06667"), std::string::npos) << caption;
  // The colour is the rise (column 5: 4.055 to 4.145 K), and the SVG carries the colour bar's label.
  const std::string script = ReadFile(report() / "figures" / "fig4_particles_rpm15_n800.gp");
  EXPECT_NE(script.find("($3*1e3):5 with circles lc palette"), std::string::npos) << script;
  if (!HasProgram("gnuplot")) GTEST_SKIP() << "gnuplot not installed";
  const std::string svg = ReadFile(report() / "figures" / "fig4_particles_rpm15_n800.svg");
  EXPECT_NE(svg.find("<text>temperature rise above the initial temperature [K]</text>"), std::string::npos);
  EXPECT_NE(svg.find("<text> 4.1"), std::string::npos) << "colour bar ticks in K of rise";
  EXPECT_EQ(svg.find("<text> 304"), std::string::npos) << "colour bar in absolute temperature";
}

TEST_F(ReportsFixtureJob, HeatFigureHasBothSpeedsInSecondsAndTheTotals) {
  const std::string script = ReadFile(report() / "figures" / "fig5_heat.gp");
  EXPECT_NE(script.find("'time [s]'"), std::string::npos);
  EXPECT_EQ(script.find("$1/60"), std::string::npos) << "time in minutes";
  EXPECT_NE(script.find("set title '15 rpm, 800 particles'"), std::string::npos);
  EXPECT_NE(script.find("set title '55 rpm, 800 particles'"), std::string::npos);
  for (int k = 0; k < 6; ++k) EXPECT_NE(script.find(fmt::format("using 1:(100*${})", k + 2)), std::string::npos);
  // The totals: one bar per mechanism and pair per condition, and the table that orders them.
  const std::string bars = ReadFile(report() / "figures" / "fig5_heat_power.gp");
  EXPECT_NE(bars.find("set xtics ('15 rpm, 800 particles' 0, '55 rpm, 800 particles' 1)"), std::string::npos) << bars;
  EXPECT_NE(bars.find("'mean rate of heat generation [W]'"), std::string::npos);
  const auto heat = TableRows(*doc_, "heat-table");
  ASSERT_EQ(heat.size(), 2u);
  EXPECT_EQ(heat[1][0], "55 rpm, 800 particles");
  if (!HasProgram("gnuplot")) GTEST_SKIP() << "gnuplot not installed";
  const std::string svg = ReadFile(report() / "figures" / "fig5_heat.svg");
  EXPECT_NE(svg.find("<text>time [s]</text>"), std::string::npos);
  EXPECT_NE(svg.find("<text>15 rpm, 800 particles</text>"), std::string::npos);
  EXPECT_NE(svg.find("<text>55 rpm, 800 particles</text>"), std::string::npos);
}

TEST_F(ReportsFixtureJob, ThePageCountsTheSectionsWithoutDataHonestly) {
  // Every section shows something; the particle picture misses rpm55 (no positions stored).
  const std::string text = AllText(doc_->select_node("//p[@id='sections-without-data']").node());
  EXPECT_EQ(text, "0 of 8 sections without data; 1 with part of their data missing (particles). Each says what is "
                  "missing and why.");
  const auto j = nlohmann::json::parse(ReadFile(report() / "summary.json"));
  for (const auto& s : j["sections"]) EXPECT_EQ(s["partial"].get<bool>(), s["id"] == "particles") << s.dump();
  EXPECT_NE(AllText(doc_->select_node("//nav").node()).find("(paper Fig. 4) (partly not available)"),
            std::string::npos);
}

// Runs headless Chromium on the report with `mode` (--screenshot=... or --dump-dom) and its stdout
// into `stdout_file`. Chromium itself sometimes hangs before its first frame on a loaded CI machine
// (seen once in 90 s on a fresh Debian 12 CI clone, never locally: the run takes 2.5 s). So each
// attempt gets its own timeout and a fresh profile (a killed browser can leave its profile locked),
// and the test fails only when all three attempts fail; a page that hangs the browser still fails.
// Returns an empty string on success, else every attempt's log.
std::string RunHeadlessChromium(const fs::path& work, const fs::path& page, const std::string& mode,
                                const fs::path& stdout_file) {
  const std::string chromium = HasProgram("chromium") ? "chromium" : "chromium-browser";
  std::string logs;
  for (int attempt = 1; attempt <= 3; ++attempt) {
    const fs::path profile = work / fmt::format("chromium-profile-{}-{}", stdout_file.stem().string(), attempt);
    const fs::path log = work / fmt::format("chromium-{}-{}.log", stdout_file.stem().string(), attempt);
    const std::string command = fmt::format(
        "timeout -k 5 45 {} --headless --no-sandbox --disable-gpu --disable-dev-shm-usage "
        "--disable-background-networking --disable-component-update --disable-sync --no-first-run "
        "--hide-scrollbars --user-data-dir='{}' {} 'file://{}' > '{}' 2> '{}'",
        chromium, profile.string(), mode, page.string(), stdout_file.string(), log.string());
    const int rc = std::system(command.c_str());
    if (rc == 0) {
      if (attempt > 1) std::cout << "chromium succeeded on attempt " << attempt << "\n" << logs;
      return {};
    }
    logs += fmt::format("attempt {} (status {}):\n{}\n", attempt, rc, ReadFile(log));
  }
  return logs;
}

bool HasChromium() { return HasProgram("chromium") || HasProgram("chromium-browser"); }

TEST_F(ReportsFixtureJob, HeadlessChromiumScreenshotIsNotBlank) {
  if (!HasChromium()) GTEST_SKIP() << "chromium not installed";
  const fs::path shot = *dir_ / "screenshot.png";
  const std::string failed = RunHeadlessChromium(
      *dir_, report() / "index.html", fmt::format("--window-size=1280,2400 --screenshot='{}'", shot.string()),
      *dir_ / "screenshot-stdout.txt");
  ASSERT_EQ(failed, "");
  ASSERT_TRUE(fs::exists(shot));
  const PixelStats stats = Pixels(shot);
  EXPECT_GT(stats.non_white, 0.05) << "screenshot is (nearly) blank";
  EXPECT_GT(stats.colours, 20u) << "screenshot has almost no colours: the figures did not draw";
}

// Where gnuplot put a text in an SVG: the translate() of the group that holds it.
struct PlacedText {
  bool found = false;
  double x = 0.0, y = 0.0;
};
PlacedText FindText(const std::string& svg, const std::string& text) {
  PlacedText t;
  const std::size_t at = svg.find("<text>" + text + "</text>");
  if (at == std::string::npos) return t;
  const std::size_t translate = svg.rfind("translate(", at);
  if (translate == std::string::npos) return t;
  t.found = std::sscanf(svg.c_str() + translate, "translate(%lf,%lf)", &t.x, &t.y) == 2;
  return t;
}

TEST_F(ReportsFixtureJob, HeadlessChromiumShowsEveryAxisLabelWithItsUnitInsideItsFigure) {
  if (!HasChromium()) GTEST_SKIP() << "chromium not installed";
  if (!HasProgram("gnuplot")) GTEST_SKIP() << "gnuplot not installed";
  // The page as the browser built it (the DOM after parsing the XHTML and its inline SVGs).
  const fs::path dom = *dir_ / "dom.html";
  ASSERT_EQ(RunHeadlessChromium(*dir_, report() / "index.html", "--dump-dom", dom), "");
  const std::string page = ReadFile(dom);
  // Each figure of Figs. 2-5 and the axis labels it must show, each with its unit ("condition"
  // names a categorical axis).
  const std::map<std::string, std::vector<std::string>> labels = {
      {"fig2_measured", {"time [min]", "temperature rise [K]"}},
      {"fig3_comparison", {"time [min]", "temperature rise [K]", "measured - simulated [K]"}},
      {"fig4_particles_rpm15_n800", {"x [mm]", "y [mm]", "temperature rise above the initial temperature [K]"}},
      {"fig5_heat", {"time [s]", "share of the heat generated [%]"}},
      {"fig5_heat_power", {"condition", "mean rate of heat generation [W]"}}};
  for (const auto& [id, expected] : labels) {
    const std::size_t begin = page.find(fmt::format("<figure id=\"{}\"", id));
    ASSERT_NE(begin, std::string::npos) << id;
    const std::string figure = page.substr(begin, page.find("</figure>", begin) - begin);
    double width = 0.0, height = 0.0;
    const std::size_t view_box = figure.find("viewBox=\"");
    ASSERT_NE(view_box, std::string::npos) << id;
    ASSERT_EQ(std::sscanf(figure.c_str() + view_box, "viewBox=\"0 0 %lf %lf\"", &width, &height), 2) << id;
    for (const std::string& label : expected) {
      const PlacedText t = FindText(figure, label);
      ASSERT_TRUE(t.found) << id << ": no axis label '" << label << "'";
      EXPECT_TRUE(label == "condition" || (label.find(" [") != std::string::npos && label.back() == ']'))
          << id << ": '" << label << "' has no unit";
      EXPECT_GT(t.x, 0.0) << id << ": '" << label << "' left of the figure";
      EXPECT_LT(t.x, width) << id << ": '" << label << "' right of the figure";
      EXPECT_GT(t.y, 0.0) << id << ": '" << label << "' above the figure";
      EXPECT_LT(t.y, height) << id << ": '" << label << "' below the figure";
    }
  }
}

// ---------------------------------------------------------------------------------------------

TEST(ReportsDegrade, EmptyJobDirectoryGivesAReportOfMissingSections) {
  const fs::path dir = TestDir("empty");
  CleanUpIfPassed cleanup{dir};
  fs::create_directories(dir / "job");
  ReportOptions options;
  options.job_dir = dir / "job";
  ReportSummary summary;
  WriteReport(options, &summary);
  EXPECT_TRUE(summary.figures.empty());
  ASSERT_EQ(summary.sections.size(), 8u);
  for (const auto& s : summary.sections) {
    EXPECT_FALSE(s.available) << s.id;
    EXPECT_FALSE(s.missing.empty()) << s.id;
  }
  const auto doc = ParseOrFail(dir / "job" / "report" / "index.html");
  const auto na = doc.select_nodes("//p[@class='na']");
  EXPECT_GE(na.size(), 8u);
  EXPECT_NE(AllText(doc.select_node("//section[@id='measured']").node()).find("curves.csv"), std::string::npos);
  const auto j = nlohmann::json::parse(ReadFile(dir / "job" / "report" / "summary.json"));
  EXPECT_TRUE(j["figures"].empty());
  EXPECT_EQ(j["sections"].size(), 8u);
}

TEST(ReportsDegrade, SectionsWithoutDataAreCountedAndSayWhy) {
  const fs::path dir = TestDir("counted");
  CleanUpIfPassed cleanup{dir};
  WriteFixtureJob(dir / "job", {.measured = true, .simulations = false, .calibration = false, .diagnosis = false});
  ReportOptions options;
  options.job_dir = dir / "job";
  options.png = false;
  ReportSummary summary;
  WriteReport(options, &summary);
  const auto doc = ParseOrFail(dir / "job" / "report" / "index.html");
  const std::string text = AllText(doc.select_node("//p[@id='sections-without-data']").node());
  EXPECT_NE(text.find("6 of 8 sections without data (comparison, particles, heat, calibration, diagnosis, metadata); "
                      "1 with part of their data missing (summary)."),
            std::string::npos)
      << text;
  for (const auto& s : summary.sections) {
    if (s.available) continue;
    EXPECT_FALSE(s.missing.empty()) << s.id;
    EXPECT_FALSE(doc.select_nodes(fmt::format("//section[@id='{}']/p[@class='na']", s.id).c_str()).empty()) << s.id;
  }
}

TEST(ReportsDegrade, ReplayedConditionsShareOneReasonThatSaysWhy) {
  // Two conditions whose thermal model was only replayed on a stored window (no DEM "steps" in
  // their summaries, thermal_mode = replay): neither stores particle positions.
  const fs::path dir = TestDir("replayed");
  CleanUpIfPassed cleanup{dir};
  const fs::path job = dir / "job";
  WriteFixtureJob(job, {.measured = true, .simulations = true, .calibration = false, .diagnosis = false});
  fs::copy(job / "simulations" / "rpm55_n800", job / "simulations" / "rpm35_n600", fs::copy_options::recursive);
  for (const char* name : {"rpm55_n800", "rpm35_n600"}) {
    const fs::path path = job / "simulations" / name / "summary.json";
    auto summary = nlohmann::json::parse(ReadFile(path));
    summary.erase("steps");
    WriteJsonAtomically(path, summary);
  }
  ReportOptions options;
  options.job_dir = job;
  options.png = false;
  ReportSummary summary;
  WriteReport(options, &summary);
  const auto doc = ParseOrFail(job / "report" / "index.html");
  const auto boxes = doc.select_nodes("//section[@id='particles']/p[@class='na']");
  ASSERT_EQ(boxes.size(), 1u) << "one box for both replayed conditions";
  const std::string box = AllText(boxes.first().node());
  EXPECT_NE(box.find("not available: 35 rpm, 600 particles; 55 rpm, 800 particles: results.h5: no final particle "
                     "positions (/thermal/final/position_m) (the DEM was not run: the thermal model was replayed on "
                     "a stored mechanics window, thermal_mode = replay"),
            std::string::npos)
      << box;
  for (const auto& s : summary.sections) {
    if (s.id == "particles") {
      EXPECT_EQ(s.missing.size(), 1u);
    }
  }
}

TEST(ReportsDegrade, BrokenInputsAreReportedWithFileAndLine) {
  const fs::path dir = TestDir("broken");
  CleanUpIfPassed cleanup{dir};
  const fs::path job = dir / "job";
  WriteFixtureJob(job);
  WriteFileAtomically(job / "curves.csv",
                      "condition,rpm,particles,time_s,temperature_rise_K,std_K,repeats\nrpm15_n800,15,800,0,0.1,0.1,5\n"
                      "rpm15_n800,15,800,sixty,0.2,0.1,5\n");
  WriteFileAtomically(job / "diagnosis" / "diagnosis.json", "{\"verdict\": ");
  WriteFileAtomically(job / "simulations" / "rpm55_n800" / "results.h5", "this is not an HDF5 file");
  WriteFileAtomically(job / "calibration" / "evaluations.jsonl", "{\"objective\": 1}\nnot json\n{\"objective\": 2}\n");
  ReportOptions options;
  options.job_dir = job;
  ReportSummary summary;
  WriteReport(options, &summary);
  const auto doc = ParseOrFail(job / "report" / "index.html");
  const std::string measured = AllText(doc.select_node("//section[@id='measured']").node());
  EXPECT_NE(measured.find("curves.csv:3"), std::string::npos) << measured;
  EXPECT_NE(measured.find("time_s"), std::string::npos) << measured;
  const std::string diagnosis = AllText(doc.select_node("//section[@id='diagnosis']").node());
  EXPECT_NE(diagnosis.find("diagnosis.json: not valid JSON"), std::string::npos) << diagnosis;
  const std::string heat = AllText(doc.select_node("//section[@id='heat']").node());
  EXPECT_NE(heat.find("55 rpm, 800 particles: results.h5"), std::string::npos) << heat;
  const std::string cal = AllText(doc.select_node("//section[@id='calibration']").node());
  EXPECT_NE(cal.find("evaluations.jsonl:2"), std::string::npos) << cal;
  // What is intact still shows: rpm15's heat panel (the only one) and the calibration summary.
  bool heat15 = false;
  for (const auto& f : summary.figures) heat15 = heat15 || f.id == "fig5_heat";
  EXPECT_TRUE(heat15);
  const std::string heat_data = ReadFile(job / "report" / "figures" / "fig5_heat.dat");
  EXPECT_NE(heat_data.find("# block 0: rpm15_n800"), std::string::npos);
  EXPECT_EQ(heat_data.find("# block 1"), std::string::npos);
  EXPECT_EQ(TableRows(doc, "calibration-summary").size(), 1u);
}

TEST(ReportsDegrade, WithoutGnuplotTheDataAndScriptsAreStillWritten) {
  const fs::path dir = TestDir("nognuplot");
  CleanUpIfPassed cleanup{dir};
  WriteFixtureJob(dir / "job", {.measured = true, .simulations = false, .calibration = false, .diagnosis = false});
  ReportOptions options;
  options.job_dir = dir / "job";
  options.gnuplot = "/nonexistent/gnuplot";
  ReportSummary summary;
  WriteReport(options, &summary);
  ASSERT_EQ(summary.figures.size(), 1u);
  EXPECT_FALSE(summary.figures[0].rendered);
  EXPECT_NE(summary.figures[0].reason.find("gnuplot not found"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir / "job" / "report" / "figures" / "fig2_measured.dat"));
  EXPECT_TRUE(fs::exists(dir / "job" / "report" / "figures" / "fig2_measured.gp"));
  const auto doc = ParseOrFail(dir / "job" / "report" / "index.html");
  const std::string text = AllText(doc.select_node("//figure[@id='fig2_measured']").node());
  EXPECT_NE(text.find("not available: figure not rendered: gnuplot not found"), std::string::npos) << text;
  EXPECT_EQ(TableRows(doc, "measured-table").size(), 3u);  // the numbers still show
}

TEST(ReportsDegrade, RegeneratingReplacesTheReportAndUnrelatedFoldersAreRefused) {
  const fs::path dir = TestDir("regenerate");
  CleanUpIfPassed cleanup{dir};
  WriteFixtureJob(dir / "job", {.measured = true, .simulations = false, .calibration = false, .diagnosis = false});
  ReportOptions options;
  options.job_dir = dir / "job";
  options.out_dir = dir / "out";
  options.png = false;
  ReportSummary summary;
  WriteReport(options, &summary);
  const std::string first_page = ReadFile(dir / "out" / "index.html");
  WriteFileAtomically(dir / "out" / "stale.txt", "left from an older report");
  WriteReport(options, &summary);
  // The same stored results give the same page: no clock on it (the time is in summary.json).
  EXPECT_EQ(ReadFile(dir / "out" / "index.html"), first_page);
  EXPECT_EQ(first_page.find(UtcTimestamp().substr(0, 13)), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "out" / "stale.txt"));
  EXPECT_FALSE(fs::exists(dir / "out" / "figures" / "fig2_measured.png"));
  for (const auto& entry : fs::directory_iterator(dir))  // no staging folder left behind
    EXPECT_EQ(entry.path().filename().string().find(".out."), std::string::npos) << entry.path();
  // A folder that is not a report is never replaced.
  fs::create_directories(dir / "precious");
  WriteFileAtomically(dir / "precious" / "data.txt", "keep me");
  options.out_dir = dir / "precious";
  EXPECT_THROW(WriteReport(options, &summary), UsageError);
  EXPECT_TRUE(fs::exists(dir / "precious" / "data.txt"));
  options.job_dir = dir / "does-not-exist";
  EXPECT_THROW(WriteReport(options, &summary), UsageError);
}

TEST(ReportsDegrade, CommandLineWritesTheReportAndMapsErrorsToExitCodes) {
  const fs::path drumlab = fs::path(DRUMLAB_BINARY_DIR) / "drumlab";
  if (!fs::exists(drumlab)) GTEST_SKIP() << "drumlab executable not built";
  const fs::path dir = TestDir("cli");
  CleanUpIfPassed cleanup{dir};
  WriteFixtureJob(dir / "job", {.measured = true, .simulations = true, .calibration = false, .diagnosis = false});
  const int ok = std::system(fmt::format("'{}' -q report '{}' --out '{}' > /dev/null 2>&1", drumlab.string(),
                                         (dir / "job").string(), (dir / "r").string()).c_str());
  EXPECT_EQ(WEXITSTATUS(ok), 0);
  EXPECT_TRUE(fs::exists(dir / "r" / "index.html"));
  EXPECT_TRUE(fs::exists(dir / "r" / "summary.json"));
  const int missing = std::system(
      fmt::format("'{}' -q report '{}' > /dev/null 2>&1", drumlab.string(), (dir / "nothing-here").string()).c_str());
  EXPECT_EQ(WEXITSTATUS(missing), 2);
  fs::create_directories(dir / "precious");
  WriteFileAtomically(dir / "precious" / "x", "x");
  const int refused = std::system(fmt::format("'{}' -q report '{}' --out '{}' > /dev/null 2>&1", drumlab.string(),
                                              (dir / "job").string(), (dir / "precious").string()).c_str());
  EXPECT_EQ(WEXITSTATUS(refused), 2);
}

TEST(ReportsDegrade, AMistypedResultValueIsNamedWithItsFileAndJsonPath) {
  const fs::path dir = TestDir("mistyped");
  CleanUpIfPassed cleanup{dir};
  const fs::path job = dir / "job";
  WriteFixtureJob(job, {.simulations = false});
  nlohmann::json d = nlohmann::json::parse(ReadFile(job / "diagnosis" / "diagnosis.json"));
  d["ranking"][1]["params"][0]["std"] = "0.05";
  WriteJsonAtomically(job / "diagnosis" / "diagnosis.json", d);
  nlohmann::json c = nlohmann::json::parse(ReadFile(job / "calibration" / "summary.json"));
  c.erase("lambda");
  WriteJsonAtomically(job / "calibration" / "summary.json", c);
  ReportOptions options;
  options.job_dir = job;
  options.png = false;
  ReportSummary summary;
  WriteReport(options, &summary);
  const auto doc = ParseOrFail(job / "report" / "index.html");
  const std::string diagnosis = AllText(doc.select_node("//section[@id='diagnosis']").node());
  EXPECT_NE(diagnosis.find("diagnosis.json: ranking[1].params[0].std: expected a number, got a string"),
            std::string::npos)
      << diagnosis;
  EXPECT_EQ(TableRows(doc, "diagnosis-ranking").size(), 0u);  // nothing of a file that does not read
  const std::string cal = AllText(doc.select_node("//section[@id='calibration']").node());
  EXPECT_NE(cal.find("summary.json: lambda: missing"), std::string::npos) << cal;
}

TEST(ReportsDegrade, WithoutStoredModelCurvesTheDiagnosisShowsWhereOnTheMeasuredCurves) {
  const fs::path dir = TestDir("nocurves");
  CleanUpIfPassed cleanup{dir};
  testing::FixtureParts parts;
  parts.simulations = false;
  parts.calibration = false;
  parts.diagnosis_curves = false;
  WriteFixtureJob(dir / "job", parts);
  ReportOptions options;
  options.job_dir = dir / "job";
  ReportSummary summary;
  WriteReport(options, &summary);
  std::vector<std::string> ids;
  for (const auto& f : summary.figures) ids.push_back(f.id);
  EXPECT_EQ(ids, (std::vector<std::string>{"fig2_measured", "fig8_diagnosis_where"}));
  const std::string script = ReadFile(dir / "job" / "report" / "figures" / "fig8_diagnosis_where.gp");
  EXPECT_NE(script.find("rect from 20, graph 0 to 30, graph 1"), std::string::npos) << script;  // 1200-1800 s
  EXPECT_NE(script.find("rect from 0, graph 0 to 5, graph 1"), std::string::npos) << script;    // 0-300 s
  EXPECT_NE(script.find("15 rpm, 800 particles (curvature_asymptote)"), std::string::npos);
  const auto doc = ParseOrFail(dir / "job" / "report" / "index.html");
  const std::string text = AllText(doc.select_node("//section[@id='diagnosis']").node());
  EXPECT_NE(text.find("not available: before/after curves: diagnosis.json \"curves\" is empty"), std::string::npos)
      << text;
  EXPECT_EQ(TableRows(doc, "diagnosis-ranking").size(), 2u);
}

TEST(ReportsDegrade, ConditionNamesThatCollideAsFileNamesGetDistinctFigures) {
  const fs::path dir = TestDir("collide");
  CleanUpIfPassed cleanup{dir};
  testing::FixtureParts parts;
  parts.measured = false;
  parts.calibration = false;
  parts.diagnosis = false;
  WriteFixtureJob(dir / "job", parts);
  // Both with particles, so both have a Fig. 4 (one figure per condition).
  fs::copy_file(dir / "job" / "simulations" / "rpm15_n800" / "results.h5",
                dir / "job" / "simulations" / "rpm55_n800" / "results.h5", fs::copy_options::overwrite_existing);
  fs::rename(dir / "job" / "simulations" / "rpm55_n800", dir / "job" / "simulations" / "a b");
  fs::rename(dir / "job" / "simulations" / "rpm15_n800", dir / "job" / "simulations" / "a_b");
  ReportOptions options;
  options.job_dir = dir / "job";
  options.png = false;
  ReportSummary summary;
  WriteReport(options, &summary);
  std::vector<std::string> ids;
  for (const auto& f : summary.figures) ids.push_back(f.id);
  EXPECT_EQ(ids, (std::vector<std::string>{"fig4_particles_a_b", "fig4_particles_a_b_2", "fig5_heat", "fig5_heat_power"}));
  const auto doc = ParseOrFail(dir / "job" / "report" / "index.html");
  EXPECT_TRUE(doc.select_node("//figure[@id='fig4_particles_a_b']"));
  EXPECT_TRUE(doc.select_node("//figure[@id='fig4_particles_a_b_2']"));
  // Each figure shows its own condition: "a b" sorts first and keeps the plain id.
  EXPECT_NE(AllText(doc.select_node("//figure[@id='fig4_particles_a_b']").node()).find("a b:"), std::string::npos);
  EXPECT_NE(AllText(doc.select_node("//figure[@id='fig4_particles_a_b_2']").node()).find("a_b:"), std::string::npos);
  EXPECT_EQ(ReadFile(dir / "job" / "report" / "index.html").find("@@DRUMLAB_FIGURE"), std::string::npos);
}

TEST(ReportsMeasured, ThePapersFiveConditionsGiveItsTwoPanels) {
  const fs::path dir = TestDir("paper5");
  CleanUpIfPassed cleanup{dir};
  std::vector<ExperimentCurve> curves;
  for (auto [rpm, n] : std::vector<std::pair<double, int>>{{15, 600}, {35, 600}, {55, 600}, {35, 400}, {35, 800}}) {
    ExperimentCurve c;
    c.condition = ConditionName(rpm, n);
    c.rpm = rpm;
    c.particles = n;
    c.repeats = 5;
    c.time_s = testing::Grid(120.0, 1800.0);
    for (double t : c.time_s) {
      c.temperature_rise_K.push_back(rpm / 10.0 * (1.0 - std::exp(-t / 600.0)));
      c.std_K.push_back(0.1);
    }
    curves.push_back(c);
  }
  fs::create_directories(dir / "job");
  WriteCurvesCsv(dir / "job" / "curves.csv", curves);
  ReportOptions options;
  options.job_dir = dir / "job";
  ReportSummary summary;
  WriteReport(options, &summary);
  const std::string script = ReadFile(dir / "job" / "report" / "figures" / "fig2_measured.gp");
  EXPECT_NE(script.find("set multiplot\n"), std::string::npos);
  EXPECT_NE(script.find("(a) 600 particles, different speeds"), std::string::npos);
  EXPECT_NE(script.find("(b) 35 rpm, different particle counts"), std::string::npos);
  // Panel (a) plots blocks 0-2 (n = 600), panel (b) blocks 1, 3, 4 (35 rpm).
  const std::size_t b = script.find("(b) 35 rpm");
  EXPECT_NE(script.find("index 2 "), std::string::npos);
  EXPECT_EQ(script.find("index 3 "), script.find("index 3 ", b));
  EXPECT_NE(script.find("index 1 ", b), std::string::npos);
  if (HasProgram("gnuplot")) {
    ASSERT_EQ(summary.figures.size(), 1u);
    EXPECT_TRUE(summary.figures[0].rendered) << summary.figures[0].reason;
  }
}

TEST(ReportsResults, LoaderReadsTheFixtureAsStored) {
  const fs::path dir = TestDir("loader");
  CleanUpIfPassed cleanup{dir};
  WriteFixtureJob(dir / "job");
  const JobResults job = LoadJobResults(dir / "job");
  ASSERT_EQ(job.measured.size(), 3u);
  ASSERT_EQ(job.simulations.size(), 2u);
  const SimulationResult& s15 = job.simulations[0];
  EXPECT_EQ(s15.condition, "rpm15_n800");
  ASSERT_EQ(s15.time_s.size(), 61u);
  EXPECT_DOUBLE_EQ(s15.mean_rise_K[10], testing::SimulatedRise15(300.0));
  EXPECT_EQ(s15.curve_dataset, "/thermal/curve/measured_rise_K");
  // [time, mechanism, partner] unpacked to the mechanism-major series.
  ASSERT_EQ(s15.heat_time_s.size(), 21u);
  for (int s = 0; s < 6; ++s)
    for (int k = 0; k < 21; ++k)
      EXPECT_DOUBLE_EQ(s15.heat_J[static_cast<std::size_t>(s)][static_cast<std::size_t>(k)], testing::Heat15(s, k));
  EXPECT_EQ(s15.x_m.size(), 200u);
  EXPECT_DOUBLE_EQ(s15.drum_radius_m, 0.1);  // from the stored config's inner_diameter_m
  EXPECT_DOUBLE_EQ(s15.snapshot_time_s, 4.0);
  const SimulationResult& s55 = job.simulations[1];
  EXPECT_FALSE(s55.has_particles());
  EXPECT_NE(s55.particles_error.find("results.h5"), std::string::npos);
  EXPECT_NEAR(s55.heat_J[0][3], testing::Heat55(0, 3), 1e-12);
  // The log skips its header and the torn last line, and keeps the failed evaluation flagged.
  ASSERT_EQ(job.calibration.evaluations.size(), 42u);
  EXPECT_FALSE(job.calibration.evaluations[7].ok);
  EXPECT_EQ(job.calibration.evaluations[20].phase, "local0");
  ASSERT_TRUE(job.diagnosis.file.has_value()) << job.diagnosis.error;
  EXPECT_EQ(job.diagnosis.file->summary.ranking.size(), 2u);
  EXPECT_EQ(job.metadata.size(), 4u);  // two simulations, calibration, diagnosis
}

// ---------------------------------------------------------------------------------------------
// The summary at the top, the calibration and diagnosis figures, and the names on the page.

std::string SummaryItem(const pugi::xml_document& doc, const std::string& id) {
  return AllText(doc.select_node(fmt::format("//dd[@id='summary-{}']", id).c_str()).node());
}

TEST_F(ReportsFixtureJob, SummaryOpensThePageWithTheAnswer) {
  const auto body = doc_->child("html").child("body");
  const auto first = body.find_child([](const pugi::xml_node& n) { return std::string(n.name()) == "section"; });
  EXPECT_STREQ(first.attribute("id").value(), "summary");
  // Before the page's own introduction and its table of contents.
  EXPECT_LT(first.offset_debug(), body.child("nav").offset_debug());
  EXPECT_EQ(SummaryItem(*doc_, "verdict"),
            "convection explains the gap: convection.h_W_m2K = 7.5 ± 0.8 W/(m² K), 2σ profile interval 5.9 – 9.1 — "
            "largest AICc gain and held-out RMSE gain above the thresholds, most of it at 55 rpm, 800 particles");
  EXPECT_EQ(SummaryItem(*doc_, "gap"),
            "RMSE 0.4321 K → 0.1592 K, χ² 512.5 → 70.25 (calibrated baseline → with convection, each at its fitted "
            "shared λ; RMS measurement noise 0.05 K)");
  EXPECT_EQ(SummaryItem(*doc_, "lambda"),
            "calibration: λ = 0.25 ± 0.01; diagnosis: λ = 0.27 ± 0.015 (baseline) → λ = 0.41 ± 0.02 (with convection)");
  const std::string fitted = SummaryItem(*doc_, "fitted");
  EXPECT_NE(fitted.find("dynamic_friction = 0.3125 ± 0.013; λ = 0.25 ± 0.01; rolling_friction = 0.0421 ± 0.0042, "
                        "λ shared (calibration status: converged, 42 evaluations). Held fixed: every other parameter"),
            std::string::npos)
      << fitted;
  const std::string data = SummaryItem(*doc_, "data");
  EXPECT_NE(data.find("measured, imported camera files: imported from the FLIR recordings"), std::string::npos) << data;
  // Measured data: no warning.
  EXPECT_FALSE(doc_->select_node("//*[@id='synthetic-data-warning']"));
  for (const auto& s : summary_->sections) {
    if (s.id != "summary") continue;
    EXPECT_TRUE(s.available);
    EXPECT_TRUE(s.missing.empty()) << (s.missing.empty() ? std::string() : s.missing.front());
  }
}

TEST(ReportsSummary, SyntheticDataAreAnnouncedByABanner) {
  const fs::path dir = TestDir("synthetic");
  CleanUpIfPassed cleanup{dir};
  WriteFixtureJob(dir / "job", {.provenance = testing::FixtureParts::Provenance::kSynthetic});
  ReportOptions options;
  options.job_dir = dir / "job";
  options.gnuplot = "no-such-gnuplot";
  ReportSummary summary;
  WriteReport(options, &summary);
  const auto doc = ParseOrFail(dir / "job" / "report" / "index.html");
  const auto banner = doc.select_node("//section[@id='summary']/p[@id='synthetic-data-warning']").node();
  ASSERT_TRUE(banner);
  EXPECT_NE(AllText(banner).find("not measured on a drum"), std::string::npos);
  EXPECT_EQ(SummaryItem(doc, "data").rfind("synthetic, imported camera files: synthetic experiment made by drumlab "
                                           "synth experiment", 0),
            0u)
      << SummaryItem(doc, "data");
}

TEST(ReportsSummary, WithoutDiagnosisOrProvenanceTheSummarySaysWhy) {
  const fs::path dir = TestDir("nodiagnosis");
  CleanUpIfPassed cleanup{dir};
  WriteFixtureJob(dir / "job", {.provenance = testing::FixtureParts::Provenance::kNone, .diagnosis = false});
  ReportOptions options;
  options.job_dir = dir / "job";
  options.gnuplot = "no-such-gnuplot";
  ReportSummary summary;
  WriteReport(options, &summary);
  const auto doc = ParseOrFail(dir / "job" / "report" / "index.html");
  const std::string file = (dir / "job" / "diagnosis" / "diagnosis.json").string();
  EXPECT_EQ(SummaryItem(doc, "verdict"), "not available: diagnosis: no file " + file);
  EXPECT_EQ(SummaryItem(doc, "gap"), "not available: diagnosis: no file " + file);
  EXPECT_EQ(SummaryItem(doc, "lambda"), "calibration: λ = 0.25 ± 0.01");  // what is there still shows
  EXPECT_NE(SummaryItem(doc, "data").find("not available: provenance not recorded: no provenance.json"),
            std::string::npos);
  EXPECT_FALSE(doc.select_node("//*[@id='synthetic-data-warning']"));
  // The summary counts as partly missing, with one reason per missing item.
  const SectionRecord& box = summary.sections.front();
  ASSERT_EQ(box.id, "summary");
  EXPECT_TRUE(box.available);
  EXPECT_EQ(box.missing.size(), 3u);
  const std::string count = AllText(doc.select_node("//p[@id='sections-without-data']").node());
  EXPECT_NE(count.find("1 of 8 sections without data (diagnosis); 2 with part of their data missing (summary, "
                       "particles)"),
            std::string::npos)
      << count;
}

// The axis labels every figure of the fixture's report must show, each with its unit.
const std::map<std::string, std::vector<std::string>>& FixtureAxisLabels() {
  static const std::map<std::string, std::vector<std::string>> labels = {
      {"fig2_measured", {"time [min]", "temperature rise [K]"}},
      {"fig3_comparison", {"time [min]", "temperature rise [K]", "measured - simulated [K]"}},
      {"fig4_particles_rpm15_n800", {"x [mm]", "y [mm]", "temperature rise above the initial temperature [K]"}},
      {"fig5_heat", {"time [s]", "share of the heat generated [%]"}},
      {"fig5_heat_power", {"condition", "mean rate of heat generation [W]"}},
      {"fig6_calibration_convergence", {"evaluation number, completion order [-]", "objective, weighted χ² [-]"}},
      {"fig7_parameter_traces",
       {"evaluation number, completion order [-]", "dynamic_friction [-]", "rolling_friction [-]", "λ [-]"}},
      {"fig7_parameter_corner",
       {"dynamic_friction [-]", "rolling_friction [-]", "λ [-]", "objective, weighted χ² [-]"}},
      {"fig8_diagnosis_before_after", {"time [min]", "temperature rise [K]"}}};
  return labels;
}

TEST_F(ReportsFixtureJob, EveryFigureHasAxisLabelsWithUnitsInItsSvg) {
  if (!HasProgram("gnuplot")) GTEST_SKIP() << "gnuplot not installed";
  for (const FigureRecord& f : summary_->figures) {
    const auto it = FixtureAxisLabels().find(f.id);
    ASSERT_NE(it, FixtureAxisLabels().end()) << f.id << ": a figure without its expected axis labels";
    const std::string svg = ReadFile(report() / "figures" / f.svg);
    double width = 0.0, height = 0.0;
    const std::size_t view_box = svg.find("viewBox=\"");
    ASSERT_NE(view_box, std::string::npos) << f.id;
    ASSERT_EQ(std::sscanf(svg.c_str() + view_box, "viewBox=\"0 0 %lf %lf\"", &width, &height), 2) << f.id;
    for (const std::string& label : it->second) {
      const PlacedText t = FindText(svg, label);
      ASSERT_TRUE(t.found) << f.id << ": no axis label '" << label << "'";
      EXPECT_TRUE(label == "condition" || (label.find(" [") != std::string::npos && label.back() == ']'))
          << f.id << ": '" << label << "' has no unit";
      EXPECT_TRUE(t.x > 0.0 && t.x < width && t.y > 0.0 && t.y < height) << f.id << ": '" << label << "' outside";
    }
  }
}

TEST_F(ReportsFixtureJob, ConvergenceFigureMarksTheFailedEvaluationAndUsesALogAxis) {
  const std::string script = ReadFile(report() / "figures" / "fig6_calibration_convergence.gp");
  // The objective falls from 417 to 27: more than a decade.
  EXPECT_NE(script.find("set logscale y"), std::string::npos);
  EXPECT_NE(script.find("set label 1 '' at first 7, graph 0.97 point"), std::string::npos) << script;
  EXPECT_NE(script.find("title 'failed (penalised)'"), std::string::npos);
  EXPECT_NE(script.find("with steps lw 2 lc rgb '#ff7f0e' title 'best so far'"), std::string::npos);
  const std::string caption =
      AllText(doc_->select_node("//figure[@id='fig6_calibration_convergence']/figcaption").node());
  EXPECT_NE(caption.find("41 successful: 26 local0, 15 screen; 1 failed"), std::string::npos) << caption;
}

TEST_F(ReportsFixtureJob, ParameterTracesAndCornerPlotShowTheFitWithItsSigma) {
  const std::string traces = ReadFile(report() / "figures" / "fig7_parameter_traces.gp");
  // One panel per fitted quantity, the final value ± σ as a band: dynamic_friction 0.3125 ± 0.0125.
  for (const char* title : {"set title 'dynamic_friction = 0.3125 ± 0.013'", "set title 'rolling_friction = 0.0421 ± 0.0042'",
                            "set title 'λ = 0.25 ± 0.01'"})
    EXPECT_NE(traces.find(title), std::string::npos) << title << "\n" << traces;
  EXPECT_NE(traces.find("rect from graph 0, first 0.29999999999999999 to graph 1, first 0.32500000000000001"),
            std::string::npos)
      << traces;
  // The λ column is the log's projected λ: 0.25 + 0.05 / (1 + k) at evaluation k = 3.
  std::istringstream data(ReadFile(report() / "figures" / "fig7_parameter_traces.dat"));
  std::string line;
  bool found = false;
  while (std::getline(data, line)) {
    std::istringstream row(line);
    double sequence = 0, friction = 0, rolling = 0, lambda = 0;
    if (line.empty() || line[0] == '#' || !(row >> sequence >> friction >> rolling >> lambda) || sequence != 3) continue;
    EXPECT_DOUBLE_EQ(friction, 0.3125 + 0.2 / 4 * std::cos(3));
    EXPECT_DOUBLE_EQ(lambda, 0.25 + 0.05 / 4);
    found = true;
  }
  EXPECT_TRUE(found) << "no row of evaluation 3";
  // Three pairs, each with its covariance ellipse from the stored σ and correlation.
  const std::string corner = ReadFile(report() / "figures" / "fig7_parameter_corner.dat");
  EXPECT_NE(corner.find("1σ ellipse of dynamic_friction (x) and rolling_friction (y), correlation -0.61"),
            std::string::npos);
  EXPECT_NE(corner.find("1σ ellipse of dynamic_friction (x) and lambda (y), correlation 0.2"), std::string::npos);
  EXPECT_NE(corner.find("1σ ellipse of rolling_friction (x) and lambda (y), correlation 0.1"), std::string::npos);
  const std::string script = ReadFile(report() / "figures" / "fig7_parameter_corner.gp");
  EXPECT_NE(script.find("with points pt 7 ps 0.8 lc palette"), std::string::npos);
  EXPECT_NE(script.find("17.25 + ((x - 0.3125) / 0.012500000000000001)**2"), std::string::npos) << "diagonal profile";
}

TEST(ReportsCalibration, OneFittedQuantityGetsItsProfileInsteadOfAnEmptyCornerPlot) {
  // The main job's calibration: λ only, projected out, one evaluation.
  const fs::path dir = TestDir("lambdaonly");
  CleanUpIfPassed cleanup{dir};
  WriteFixtureJob(dir / "job", {.simulations = false, .diagnosis = false});
  const fs::path cal = dir / "job" / "calibration";
  auto summary_file = record::ReadJsonFile<calibration::SummaryFile>(cal / "summary.json");
  summary_file.best.clear();
  summary_file.uncertainty = {{"lambda", {0.2414, 0.0028, 0.011, 0.0028, 0.0028}}};
  summary_file.correlation = {{"lambda"}, {{1.0}}};
  summary_file.objective = 520.25;
  summary_file.evaluations = 1;
  record::WriteJsonFile(cal / "summary.json", summary_file);
  WriteFileAtomically(cal / "evaluations.jsonl",
                      R"({"type": "header", "parameters": [], "conditions": ["rpm15_n800", "rpm55_n800"]})" "\n"
                      R"({"sequence": 0, "ok": true, "objective": 520.25, "phase": "screen", "x": [], )"
                      R"("lambda": [0.2414, 0.2414]})" "\n");
  ReportOptions options;
  options.job_dir = dir / "job";
  ReportSummary summary;
  WriteReport(options, &summary);
  const auto doc = ParseOrFail(dir / "job" / "report" / "index.html");
  const auto figure = doc.select_node("//figure[@id='fig7_parameter_corner']").node();
  ASSERT_TRUE(figure);
  EXPECT_FALSE(doc.select_node("//figure[@id='fig7_parameter_traces']")) << "a trace of one point";
  const std::string caption = AllText(figure.child("figcaption"));
  EXPECT_NE(caption.find("One fitted quantity (λ), so there are no pairs to draw"), std::string::npos) << caption;
  // One evaluation is no search: Fig. 6 splits its objective over the conditions instead.
  EXPECT_NE(AllText(doc.select_node("//figure[@id='fig6_calibration_convergence']/figcaption").node())
                .find("One evaluation only (evaluations.jsonl): with no mechanical parameter fitted"),
            std::string::npos);
  const std::string convergence = ReadFile(dir / "job" / "report" / "figures" / "fig6_calibration_convergence.gp");
  EXPECT_NE(convergence.find("set xtics ('15 rpm, 800 particles' 0, '55 rpm, 800 particles' 1)"), std::string::npos)
      << convergence;
  EXPECT_NE(convergence.find("'χ² of the temperature curve at the fit [-]'"), std::string::npos);
  const std::string script = ReadFile(dir / "job" / "report" / "figures" / "fig7_parameter_corner.gp");
  EXPECT_NE(script.find("520.25 + ((x - 0.2414) / 0.0028)**2"), std::string::npos) << script;
  EXPECT_NE(SummaryItem(doc, "fitted").find("λ = 0.2414 ± 0.0028, λ shared (calibration status: converged, 1 "
                                            "evaluation). Held fixed: every mechanical parameter (none was fitted)"),
            std::string::npos)
      << SummaryItem(doc, "fitted");
}

TEST_F(ReportsFixtureJob, DiagnosisFigureHasItsLegendOutsideAndTheModelsAsCurves) {
  const std::string script = ReadFile(report() / "figures" / "fig8_diagnosis_before_after.gp");
  // Dense models (block 1: 241 times) drawn as lines, the readings as markers (block 0).
  EXPECT_NE(script.find("datafile index 1 using ($1/60):2 with lines"), std::string::npos) << script;
  EXPECT_NE(script.find("datafile index 0 using ($1/60):2:3 with yerrorbars"), std::string::npos);
  const std::string caption =
      AllText(doc_->select_node("//figure[@id='fig8_diagnosis_before_after']/figcaption").node());
  EXPECT_NE(caption.find("the models on a dense time grid"), std::string::npos) << caption;
  EXPECT_NE(caption.find("Error bars: ± 1 SD over the repeats, as in Fig. 2"), std::string::npos) << caption;
  EXPECT_NE(caption.find("about SD/√n"), std::string::npos) << caption;
  if (!HasProgram("gnuplot")) GTEST_SKIP() << "gnuplot not installed";
  // The legend lies above every panel: its entries' text is higher in the SVG than every panel title.
  const std::string svg = ReadFile(report() / "figures" / "fig8_diagnosis_before_after.svg");
  const PlacedText legend = FindText(svg, "calibrated baseline");
  ASSERT_TRUE(legend.found);
  for (const char* title : {"15 rpm, 800 particles", "55 rpm, 800 particles"}) {
    const PlacedText t = FindText(svg, title);
    ASSERT_TRUE(t.found) << title;
    EXPECT_LT(legend.y, t.y) << "legend not above the panel " << title;
  }
}

TEST(ReportsDiagnosis, AnOlderDiagnosisWithoutDenseModelsIsDrawnThroughTheReadingsAndSaysSo) {
  const fs::path dir = TestDir("sparse");
  CleanUpIfPassed cleanup{dir};
  WriteFixtureJob(dir / "job", {.simulations = false, .calibration = false, .dense_models = false});
  ReportOptions options;
  options.job_dir = dir / "job";
  options.gnuplot = "no-such-gnuplot";
  ReportSummary summary;
  WriteReport(options, &summary);
  const std::string script = ReadFile(dir / "job" / "report" / "figures" / "fig8_diagnosis_before_after.gp");
  EXPECT_NE(script.find("datafile index 0 using ($1/60):4 with lines"), std::string::npos) << script;
  const auto doc = ParseOrFail(dir / "job" / "report" / "index.html");
  EXPECT_NE(AllText(doc.select_node("//figure[@id='fig8_diagnosis_before_after']/figcaption").node())
                .find("stores the models at the readings only"),
            std::string::npos);
}

// Issue 28: a set verdict names its members, the next-measurement table follows, and the section
// ends with the sentence that says what to do.
TEST(ReportsDiagnosis, ASetVerdictEndsWithTheMeasurementThatTellsItsMembersApart) {
  const fs::path dir = TestDir("tie");
  CleanUpIfPassed cleanup{dir};
  WriteFixtureJob(dir / "job", {.simulations = false, .calibration = false, .tie = true});
  ReportOptions options;
  options.job_dir = dir / "job";
  options.gnuplot = "no-such-gnuplot";
  ReportSummary summary;
  WriteReport(options, &summary);
  const auto doc = ParseOrFail(dir / "job" / "report" / "index.html");
  const pugi::xml_node section = doc.select_node("//section[@id='diagnosis']").node();
  ASSERT_TRUE(section);
  EXPECT_TRUE(doc.select_node("//table[@id='diagnosis-next-measurement']"));
  const pugi::xml_node last = section.last_child();
  EXPECT_EQ(std::string(last.attribute("id").value()), "diagnosis-next");
  EXPECT_EQ(AllText(last).rfind("to tell convection/radiation apart: repeat", 0), 0u) << AllText(last);
  EXPECT_NE(AllText(doc.select_node("//dd[@id='summary-verdict']").node()).find("radiation: emissivity in range"),
            std::string::npos);
}

// The page's text without file paths (<code>) and raw stored values (<details>, which show the
// stored keys as they are).
std::string ReadersText(const pugi::xml_node& node) {
  std::string s;
  for (pugi::xml_node child = node.first_child(); child; child = child.next_sibling()) {
    if (child.type() == pugi::node_pcdata || child.type() == pugi::node_cdata) s += child.value();
    else if (std::string(child.name()) != "code" && std::string(child.name()) != "details") s += ReadersText(child);
  }
  return s;
}

TEST_F(ReportsFixtureJob, ConditionsAreNamedByLabelEverywhereOnThePage) {
  // Every section, its tables, captions, legends and panel titles (the inlined SVGs' text).
  const std::string text = ReadersText(doc_->child("html").child("body"));
  for (const char* id : {"rpm15_n800", "rpm55_n800", "rpm35_n600"})
    EXPECT_EQ(text.find(id), std::string::npos) << id << " near: " << text.substr(text.find(id) > 200 ? text.find(id) - 200 : 0, 400);
  for (const char* section : {"calibration", "diagnosis", "metadata"})
    EXPECT_NE(AllText(doc_->select_node(fmt::format("//section[@id='{}']", section).c_str()).node())
                  .find("15 rpm, 800 particles"),
              std::string::npos)
        << section;
}

}  // namespace
}  // namespace drumlab::reports

// The report's part on a calibration on an emulator: the design, the emulators' leave-one-out
// error with its marker, the rounds' fit, the posterior's corner plot and quantiles and the
// confirmation, from an emulator.json shaped as calibration::EmulatorRunJson writes it (written
// here, small); a damaged file is named and the rest of the report still comes; names from the
// file are escaped.
#include <cmath>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <pugixml.hpp>

#include "drumlab/core/files.h"
#include "drumlab/reports/report.h"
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

// An output's emulator as EmulatedModel::Describe stores it (the keys the report does not read
// included, as the writer has them).
nlohmann::json OutputFit(double loo_rmse, double noise_std, double standardised) {
  return {{"loo_rmse", loo_rmse},           {"noise_std", noise_std},   {"loo_rms_standardised", standardised},
          {"loo_latent_std", 0.5 * noise_std}, {"length_scales", {1.0, 2.0}}, {"warnings", nlohmann::json::array()}};
}

// Two rounds: the first confirmation fails (|z| 4.5 on `output` of `odd`), the refit passes.
nlohmann::json EmulatorJson(const std::string& odd, const std::string& output) {
  nlohmann::json conditions = {
      {"rpm15_n800",
       {{"design_points", 16},
        {"reference_point", 3},
        {"beds", 4},
        {"outputs",
         {{"log_unit_rise", OutputFit(0.05, 0.04, 0.9)},
          {"dynamic_angle_deg", [] {
             nlohmann::json o = OutputFit(1.0, 1.25, 0.8);
             o["bed_to_bed_std"] = 1.5;  // the beds' scatter, where EmulatedModel::ToJson writes it
             o["bed_shift"] = -0.5;
             return o;
           }()}}}}},
      {odd, {{"design_points", 16}, {"outputs", {{output, OutputFit(0.5, 0.1, 3.5)}}}}}};
  // A deterministic cloud around (0.31, 0.25) for the corner plot.
  nlohmann::json chain = nlohmann::json::array();
  for (int k = 0; k < 240; ++k)
    chain.push_back({0.31 + 0.02 * std::sin(1.3 * k), 0.25 + 0.01 * std::cos(0.7 * k) + 0.005 * std::sin(1.3 * k)});
  nlohmann::json posterior = {
      {"names", {"dynamic_friction", "lambda"}},
      {"mean", {0.31, 0.25}},
      {"std", {0.014, 0.0075}},
      {"map", {0.3125, 0.2525}},
      {"covariance", {{1.96e-4, 5e-5}, {5e-5, 5.6e-5}}},
      {"quantiles_percent", {2.5, 16.0, 50.0, 84.0, 97.5}},
      {"quantiles", {{0.285, 0.296, 0.3101, 0.324, 0.3345}, {0.236, 0.2426, 0.2502, 0.2575, 0.264}}},
      {"chain", chain},
      {"acceptance", 0.41},
      {"autocorrelation_steps", {20.0, 22.5}},
      {"walkers", 16},
      {"steps", 1500},
      {"burn_in", 500},
      {"warning", ""}};
  auto row = [](const std::string& c, const std::string& o, double dem, double emu, double z) {
    return nlohmann::json{{"condition", c}, {"output", o},   {"dem", dem}, {"dem_std", 0.1},
                          {"emulator", emu}, {"emulator_std", 0.05}, {"z", z}};
  };
  nlohmann::json confirmations = {
      {{"x", {0.3}}, {"max_abs_z", 4.5}, {"passed", false},
       {"rows", {row("rpm15_n800", "log_unit_rise", 1.2, 1.15, 0.45), row(odd, output, 2.0, 1.5, 4.5)}}},
      {{"x", {0.31}}, {"max_abs_z", 0.24}, {"passed", true},
       {"rows", {row("rpm15_n800", "log_unit_rise", 1.21, 1.2, 0.089), row(odd, output, 2.0, 1.97, 0.24)}}}};
  return {{"rounds", 2},
          {"design_points_per_condition", 22},
          {"dem_windows_per_condition", 24},
          {"wall_s", {{"design", 1234.5}, {"fit", 6.25}, {"confirmation", 98.75}}},
          {"emulator", {{"parameters", {"dynamic_friction"}}, {"lower", {0.1}}, {"upper", {0.6}}, {"conditions", conditions}}},
          {"posterior", posterior},
          {"confirmations", confirmations}};
}

// A round's NLopt log on the emulator: the header and `n` evaluations converging on 17.25.
std::string RoundLog(int n, double start) {
  std::string log = R"({"type": "header", "fingerprint": 7, "parameters": ["dynamic_friction"], )"
                    R"("conditions": ["rpm15_n800", "rpm55_n800"]})" "\n";
  for (int k = 0; k < n; ++k)
    log += nlohmann::json({{"sequence", k}, {"ok", true}, {"objective", 17.25 + start / (1.0 + k)},
                           {"phase", k < 8 ? "screen" : "local0"}, {"x", {0.31 + 0.1 / (1.0 + k)}},
                           {"lambda", {0.25, 0.25}}})
               .dump() +
           "\n";
  return log;
}

// The fixture job with a calibration on an emulator beside its direct log.
fs::path WriteEmulatorJob(const fs::path& dir, const std::string& odd = "rpm55_n800",
                          const std::string& output = "fraction_in_flight") {
  const fs::path job = dir / "job";
  testing::WriteFixtureJob(job);
  WriteJsonAtomically(job / "calibration" / "emulator.json", EmulatorJson(odd, output));
  WriteFileAtomically(job / "calibration" / "emulator_round0.jsonl", RoundLog(20, 400.0));
  WriteFileAtomically(job / "calibration" / "emulator_round1.jsonl", RoundLog(12, 40.0));
  return job;
}

ReportSummary Report(const fs::path& job) {
  ReportOptions options;
  options.job_dir = job;
  options.png = false;
  ReportSummary summary;
  WriteReport(options, &summary);
  return summary;
}

const FigureRecord* FindFigure(const ReportSummary& summary, const std::string& id) {
  for (const auto& f : summary.figures)
    if (f.id == id) return &f;
  return nullptr;
}

TEST(ReportsEmulator, TheCalibrationShowsTheDesignFitPosteriorAndConfirmation) {
  const fs::path dir = TestDir("emulator");
  CleanUpIfPassed cleanup{dir};
  const fs::path job = WriteEmulatorJob(dir);
  const ReportSummary summary = Report(job);
  const auto doc = ParseOrFail(job / "report" / "index.html");
  ASSERT_TRUE(doc.select_node("//section[@id='calibration']//h3[@id='calibration-emulator']"));

  const auto design = TableRows(doc, "emulator-design");
  ASSERT_EQ(design.size(), 1u);
  EXPECT_EQ(design[0], (std::vector<std::string>{"2", "22", "24", "1234.5", "6.25", "98.75"}));

  // Leave-one-out error per condition and output; the marker only where it is 5 × the noise.
  const auto loo = TableRows(doc, "emulator-loo");
  ASSERT_EQ(loo.size(), 3u);
  EXPECT_EQ(loo[0], (std::vector<std::string>{"15 rpm, 800 particles", "16", "dynamic_angle_deg", "1", "1.25", "0.8",
                                              "0.8", "1.5", "—"}));
  EXPECT_EQ(loo[1][2], "log_unit_rise");
  EXPECT_EQ(loo[1][7], "—");  // no bed-to-bed scatter stated for it
  EXPECT_EQ(loo[1][8], "—");
  EXPECT_EQ(loo[2][0], "55 rpm, 800 particles");
  EXPECT_EQ(loo[2][5], "5");
  EXPECT_EQ(loo[2][6], "3.5");
  EXPECT_EQ(loo[2][8], "▲ LOO error 5 × the window noise");
  EXPECT_EQ(doc.select_nodes("//table[@id='emulator-loo']//span[@class='flag']").size(), 1u);

  // The posterior: mean, σ, the fit and the five quantiles per quantity.
  const auto posterior = TableRows(doc, "emulator-posterior");
  ASSERT_EQ(posterior.size(), 2u);
  EXPECT_EQ(posterior[0], (std::vector<std::string>{"dynamic_friction", "-", "0.31", "0.014", "0.3125", "0.285", "0.296",
                                                    "0.3101", "0.324", "0.3345"}));
  EXPECT_EQ(posterior[1][0], "λ");

  // Every confirmation row with DEM ± error, emulator ± error, z and whether it passed.
  const auto confirmation = TableRows(doc, "emulator-confirmation");
  ASSERT_EQ(confirmation.size(), 4u);
  EXPECT_EQ(confirmation[1], (std::vector<std::string>{"0", "55 rpm, 800 particles", "fraction_in_flight", "2 ± 0.1",
                                                       "1.5 ± 0.05", "4.5", "no"}));
  EXPECT_EQ(confirmation[3][6], "yes");
  const std::string confirmed = AllText(doc.select_node("//p[@id='emulator-confirmed']").node());
  EXPECT_NE(confirmed.find("round 0: max |z| 4.5, not confirmed; round 1: max |z| 0.24, confirmed"), std::string::npos)
      << confirmed;

  // The rounds' fit: one block per round log, every evaluation in it.
  const FigureRecord* rounds = FindFigure(summary, "fig6_emulator_rounds");
  ASSERT_NE(rounds, nullptr);
  EXPECT_EQ(rounds->section, "calibration");
  const std::string rounds_data = ReadFile(job / "report" / "figures" / rounds->data);
  EXPECT_NE(rounds_data.find("# block 1: round 1, emulator_round1.jsonl"), std::string::npos);
  EXPECT_NE(rounds_data.find("\n11 20.583333333333332 20.583333333333332\n"), std::string::npos) << rounds_data;
  // The direct log stays the calibration's own (Fig. 6 reads evaluations.jsonl, not a round's).
  const std::string convergence = AllText(doc.select_node("//figure[@id='fig6_calibration_convergence']").node());
  EXPECT_NE(convergence.find("each evaluation in evaluations.jsonl"), std::string::npos) << convergence;

  // The corner plot: the chain, one histogram per quantity (its density integrates to 1), the
  // quantiles drawn on the diagonal.
  const FigureRecord* corner = FindFigure(summary, "fig7_emulator_posterior");
  ASSERT_NE(corner, nullptr);
  const std::string data = ReadFile(job / "report" / "figures" / corner->data);
  const std::string script = ReadFile(job / "report" / "figures" / corner->script);
  EXPECT_NE(data.find("# block 2: histogram of lambda"), std::string::npos);
  // The median (the third stored quantile) of dynamic_friction on its histogram.
  const std::size_t median = script.find("set arrow 3 from first ");
  ASSERT_NE(median, std::string::npos) << script;
  EXPECT_NEAR(std::stod(script.substr(median + 23, 24)), 0.3101, 1e-12);
  EXPECT_NE(script.find("using 1:2 with points"), std::string::npos);  // λ against dynamic_friction
  double integral = 0.0, last_centre = std::nan(""), width = std::nan("");
  const std::size_t at = data.find("# block 1:");
  std::istringstream lines(data.substr(data.find('\n', at) + 1));
  for (std::string line; std::getline(lines, line) && !line.empty();) {
    double centre = 0.0, density = 0.0;
    std::istringstream(line) >> centre >> density;
    if (std::isfinite(last_centre)) width = centre - last_centre;
    last_centre = centre;
    integral += density;
  }
  EXPECT_NEAR(integral * width, 1.0, 1e-9);
  if (HasProgram("gnuplot")) {
    EXPECT_TRUE(rounds->rendered) << rounds->reason;
    EXPECT_TRUE(corner->rendered) << corner->reason;
    EXPECT_TRUE(doc.select_node("//figure[@id='fig7_emulator_posterior']//svg"));
  }
}

TEST(ReportsEmulator, ADamagedEmulatorFileIsNamedAndTheRestOfTheReportStays) {
  const fs::path dir = TestDir("emulator-damaged");
  CleanUpIfPassed cleanup{dir};
  const fs::path job = WriteEmulatorJob(dir);
  nlohmann::json damaged = EmulatorJson("rpm55_n800", "fraction_in_flight");
  damaged["posterior"]["quantiles"][1] = "0.25";
  WriteJsonAtomically(job / "calibration" / "emulator.json", damaged);
  const ReportSummary summary = Report(job);
  const auto doc = ParseOrFail(job / "report" / "index.html");
  const std::string cal = AllText(doc.select_node("//section[@id='calibration']").node());
  EXPECT_NE(cal.find("not available: calibration on an emulator: "), std::string::npos) << cal;
  EXPECT_NE(cal.find("emulator.json: posterior.quantiles[1]: expected a list"), std::string::npos) << cal;
  EXPECT_FALSE(doc.select_node("//table[@id='emulator-loo']"));
  EXPECT_FALSE(FindFigure(summary, "fig7_emulator_posterior"));
  // The rounds' logs are still drawn, and the rest of the report is all there.
  EXPECT_TRUE(FindFigure(summary, "fig6_emulator_rounds"));
  EXPECT_EQ(TableRows(doc, "calibration-summary").size(), 1u);
  EXPECT_TRUE(doc.select_node("//table[@id='comparison-metrics']"));
  EXPECT_TRUE(doc.select_node("//table[@id='diagnosis-ranking']"));

  // A file that is not JSON at all; one whose shapes disagree (3 quantiles for 5 percents).
  WriteFileAtomically(job / "calibration" / "emulator.json", "{\"rounds\": 2, ");
  Report(job);
  std::string text = AllText(ParseOrFail(job / "report" / "index.html").select_node("//section[@id='calibration']").node());
  EXPECT_NE(text.find("emulator.json: not valid JSON"), std::string::npos) << text;
  damaged = EmulatorJson("rpm55_n800", "fraction_in_flight");
  damaged["posterior"]["quantiles"][1] = {0.23, 0.25, 0.27};
  WriteJsonAtomically(job / "calibration" / "emulator.json", damaged);
  Report(job);
  text = AllText(ParseOrFail(job / "report" / "index.html").select_node("//section[@id='calibration']").node());
  EXPECT_NE(text.find("emulator.json: posterior.quantiles[1]: 3 values for 5 quantiles_percent"), std::string::npos)
      << text;
}

TEST(ReportsEmulator, WithoutTheEmulatorFileTheRoundsSayWhatIsMissing) {
  const fs::path dir = TestDir("emulator-missing");
  CleanUpIfPassed cleanup{dir};
  const fs::path job = WriteEmulatorJob(dir);
  fs::remove(job / "calibration" / "emulator.json");
  fs::remove(job / "calibration" / "evaluations.jsonl");
  const ReportSummary summary = Report(job);
  const auto doc = ParseOrFail(job / "report" / "index.html");
  const std::string cal = AllText(doc.select_node("//section[@id='calibration']").node());
  EXPECT_NE(cal.find(fmt::format("calibration on an emulator: no file {}", (job / "calibration" / "emulator.json").string())),
            std::string::npos)
      << cal;
  EXPECT_NE(cal.find("writes it when it ends: the design, the emulators' leave-one-out errors"), std::string::npos);
  EXPECT_TRUE(FindFigure(summary, "fig6_emulator_rounds"));
  // Without a direct log, Fig. 6 and 7 show the last round's, the round summary.json describes.
  const std::string convergence = AllText(doc.select_node("//figure[@id='fig6_calibration_convergence']").node());
  EXPECT_NE(convergence.find("each evaluation in emulator_round1.jsonl"), std::string::npos) << convergence;
  const auto files = doc.select_nodes("//ul[@class='inputs']/li[code='calibration/emulator_round1.jsonl']");
  EXPECT_EQ(files.size(), 1u);
  // A direct calibration (no emulator file, no round's log) shows no emulator part at all.
  fs::rename(job / "calibration" / "emulator_round1.jsonl", job / "calibration" / "evaluations.jsonl");
  fs::remove(job / "calibration" / "emulator_round0.jsonl");
  Report(job);
  EXPECT_FALSE(ParseOrFail(job / "report" / "index.html").select_node("//h3[@id='calibration-emulator']"));
}

TEST(ReportsEmulator, NamesFromTheFileAreEscaped) {
  const fs::path dir = TestDir("emulator-escape");
  CleanUpIfPassed cleanup{dir};
  const std::string odd = "cond<b>&\"'x";
  const std::string output = "out<script>&amp;";
  const fs::path job = WriteEmulatorJob(dir, odd, output);
  Report(job);
  const std::string page = ReadFile(job / "report" / "index.html");
  EXPECT_EQ(page.find("<b>"), std::string::npos);
  EXPECT_EQ(page.find("<script>"), std::string::npos);
  const auto doc = ParseOrFail(job / "report" / "index.html");
  const auto loo = TableRows(doc, "emulator-loo");
  ASSERT_NE(FindRow(loo, odd), nullptr);
  EXPECT_EQ((*FindRow(loo, odd))[2], output);
  const auto confirmation = TableRows(doc, "emulator-confirmation");
  ASSERT_EQ(confirmation.size(), 4u);
  EXPECT_EQ(confirmation[1][1], odd);
  EXPECT_EQ(confirmation[1][2], output);
}

}  // namespace
}  // namespace drumlab::reports

// `drumlab report DIR`: regenerates DIR/report/index.html and its figures from stored results.
//
//   ReportOptions options;
//   options.job_dir = "runs/paper";           // out_dir defaults to job_dir / "report"
//   ReportSummary summary;
//   WriteReport(options, &summary);           // index.html, figures/, summary.json
//
// Every figure is rendered by gnuplot (SVG for the page, PNG beside it) from a data file and a
// .gp script written next to it, so `cd report/figures && gnuplot fig3_comparison.gp` re-renders
// it after restyling. The page is self-contained, well-formed XHTML (SVGs inlined, no scripts, no
// external fonts). Nothing is simulated: every number comes from the files under job_dir. The
// whole report is built in a sibling staging folder and swapped in, so a reader never sees a
// half-written report.
#ifndef DRUMLAB_REPORTS_REPORT_H_
#define DRUMLAB_REPORTS_REPORT_H_

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace drumlab::reports {

struct ReportOptions {
  std::filesystem::path job_dir;
  std::filesystem::path out_dir;   // empty = job_dir / "report"
  std::string gnuplot = "gnuplot";  // program name (looked up on PATH) or path
  double gnuplot_timeout_s = 60.0;  // per figure
  bool png = true;                  // also render PNGs
  std::string title;                // page title; empty = "drumlab report: <job dir name>"

  // Empty string or the reason the options cannot be used.
  std::string Validate() const;
};

struct FigureRecord {
  std::string id;       // file stem, e.g. "fig3_comparison"
  std::string section;  // id of the section that shows it
  std::string title;
  std::string data;     // file names relative to the figures folder
  std::string script;
  std::string svg;
  std::string png;      // empty when PNGs are off
  bool rendered = false;
  std::string reason;   // why it was not rendered (gnuplot missing, gnuplot error ...)
};

struct SectionRecord {
  std::string id;  // "summary", "measured", "comparison", "particles", "heat", "calibration", "diagnosis", "metadata"
  std::string title;
  bool available = false;
  std::vector<std::string> missing;  // "not available" reasons shown in the section
};

struct ReportSummary {
  std::filesystem::path index_html;
  std::vector<FigureRecord> figures;
  std::vector<SectionRecord> sections;
  std::vector<std::string> warnings;
  double wall_s = 0.0;
  nlohmann::json ToJson() const;  // what DIR/report/summary.json holds (plus run metadata)
};

// Throws UsageError for invalid options (job_dir missing, out_dir not a report folder) and
// RuntimeFailure when the report cannot be written. Missing inputs are not errors.
void WriteReport(const ReportOptions& options, ReportSummary* summary);

// Number formatting used in every table of the page: up to `digits` significant digits, no
// trailing zeros ("0.1234", "1.5e-07", "42"); "nan"/"inf" spelled out.
std::string FormatNumber(double value, int digits = 6);

}  // namespace drumlab::reports

#endif  // DRUMLAB_REPORTS_REPORT_H_

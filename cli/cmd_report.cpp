// drumlab report DIR [--out REPORTDIR]: regenerates the comparison report from stored results.
#include <iostream>
#include <memory>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "commands.h"
#include "drumlab/reports/report.h"
#include "pipeline.h"

namespace drumlab::cli {

namespace {
struct ReportArgs {
  std::string job_dir;
  std::string out_dir;
  std::string gnuplot = "gnuplot";
  bool no_png = false;
  std::string title;
};
}  // namespace

void AddReport(CLI::App& root, Action& action) {
  auto* app = root.add_subcommand("report", "regenerate the comparison report from stored results");
  auto args = std::make_shared<ReportArgs>();
  app->add_option("dir", args->job_dir, "job directory (curves.csv, simulations/, calibration/, diagnosis/)")
      ->required()
      ->check(CLI::ExistingDirectory);
  app->add_option("--out", args->out_dir, "report folder (default DIR/report)");
  app->add_option("--gnuplot", args->gnuplot, "gnuplot program used to render the figures");
  app->add_flag("--no-png", args->no_png, "render SVG figures only");
  app->add_option("--title", args->title, "page title");
  app->callback([&action, args] {
    action = [args] {
      reports::ReportOptions options;
      options.job_dir = args->job_dir;
      options.out_dir = args->out_dir;
      options.gnuplot = args->gnuplot;
      options.png = !args->no_png;
      options.title = args->title;
      reports::ReportSummary summary;
      Report(options, &summary);
      int rendered = 0;
      for (const auto& f : summary.figures) rendered += f.rendered ? 1 : 0;
      int unavailable = 0, partly = 0;  // counted as the page counts them
      for (const auto& s : summary.sections) {
        unavailable += s.available ? 0 : 1;
        partly += s.available && !s.missing.empty() ? 1 : 0;
      }
      for (const auto& w : summary.warnings) spdlog::warn("{}", w);
      for (const auto& s : summary.sections)
        for (const auto& m : s.missing) spdlog::info("{}: not available: {}", s.id, m);
      std::cout << fmt::format(
          "report: {} ({} of {} figures rendered, {} of {} sections without data, {} with part of their data missing, "
          "{:.2f} s)\n",
          summary.index_html.string(), rendered, summary.figures.size(), unavailable, summary.sections.size(), partly,
          summary.wall_s);
      return 0;
    };
  });
}

}  // namespace drumlab::cli

#include "drumlab/reports/report.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <set>
#include <system_error>

#include <fmt/format.h>

#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/run_info.h"
#include "drumlab/reports/results.h"
#include "figures.h"
#include "sections.h"

namespace fs = std::filesystem;

namespace drumlab::reports {

std::string FormatNumber(double value, int digits) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  if (value == 0.0) return "0";  // also turns -0 into 0
  return fmt::format("{:.{}g}", value, digits);
}

std::string ReportOptions::Validate() const {
  if (job_dir.empty()) return "no job directory given";
  std::error_code ec;
  if (!fs::is_directory(job_dir, ec)) return fmt::format("{}: not a directory", job_dir.string());
  if (gnuplot.empty()) return "gnuplot program name is empty";
  if (!(gnuplot_timeout_s > 0.0)) return fmt::format("gnuplot timeout must be positive, got {}", gnuplot_timeout_s);
  return {};
}

nlohmann::json ReportSummary::ToJson() const {
  nlohmann::json j;
  j["kind"] = "drumlab report";
  j["index"] = index_html.filename().string();
  j["figures"] = nlohmann::json::array();
  for (const auto& f : figures) {
    nlohmann::json e = {{"id", f.id},         {"section", f.section}, {"title", f.title},
                        {"data", "figures/" + f.data}, {"script", "figures/" + f.script},
                        {"svg", "figures/" + f.svg},   {"png", f.png.empty() ? "" : "figures/" + f.png},
                        {"rendered", f.rendered}};
    if (!f.rendered) e["reason"] = f.reason;
    j["figures"].push_back(std::move(e));
  }
  j["sections"] = nlohmann::json::array();
  for (const auto& s : sections)
    j["sections"].push_back({{"id", s.id},
                             {"title", s.title},
                             {"available", s.available},
                             {"partial", s.available && !s.missing.empty()},
                             {"not_available", s.missing}});
  j["warnings"] = warnings;
  j["wall_time_s"] = wall_s;
  return j;
}

namespace {

constexpr const char* kStyle = R"css(
body { font-family: sans-serif; margin: 0 auto; max-width: 1120px; padding: 1em 2em; color: #222; background: #fff; }
h1 { font-size: 1.6em; border-bottom: 2px solid #1f77b4; padding-bottom: 0.2em; }
h2 { font-size: 1.3em; margin-top: 2em; border-bottom: 1px solid #ccc; }
h3 { font-size: 1.05em; }
nav ol { columns: 2; }
figure { margin: 1em 0; }
figure div.svg svg { width: 100%; height: auto; display: block; }
figcaption { font-size: 0.9em; color: #444; margin-top: 0.4em; }
figcaption a { margin-right: 0.6em; }
table.data { border-collapse: collapse; margin: 0.8em 0; font-size: 0.88em; }
table.data th, table.data td { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: right; vertical-align: top; }
table.data th { background: #f0f3f7; }
table.data td:first-child, table.data th:first-child { text-align: left; }
table.corr span.cell { display: block; padding: 0.1em 0.3em; }
span.flag { color: #d62728; font-weight: bold; }
section#summary { background: #f5f9ff; border: 1px solid #1f77b4; padding: 0.1em 1em 0.8em; margin-top: 1em; }
section#summary h2 { margin-top: 0.6em; }
dl.summary dt { font-weight: bold; margin-top: 0.6em; }
dl.summary dd { margin-left: 1.5em; }
p.banner { background: #fde8e8; border: 2px solid #d62728; color: #8b0000; font-weight: bold; padding: 0.6em 1em; }
p.na { background: #fff4e5; border-left: 4px solid #ff7f0e; padding: 0.4em 0.8em; }
p.verdict { font-size: 1.1em; }
pre { background: #f7f7f7; padding: 0.6em; overflow-x: auto; font-size: 0.85em; }
details { margin: 0.5em 0; }
footer { margin-top: 3em; font-size: 0.8em; color: #666; }
)css";

// The figure element; a figure whose SVG cannot be inlined is marked not rendered in `f`.
std::string FigureHtml(FigureRecord* record, const std::string& caption, const fs::path& figures_dir,
                       std::vector<std::string>* warnings) {
  FigureRecord& f = *record;
  std::string links = fmt::format("<a href=\"figures/{0}\">SVG</a>{1}<a href=\"figures/{2}\">data</a>"
                                  "<a href=\"figures/{3}\">gnuplot script</a>",
                                  internal::Escape(f.svg),
                                  f.png.empty() ? std::string() : fmt::format("<a href=\"figures/{}\">PNG</a>", internal::Escape(f.png)),
                                  internal::Escape(f.data), internal::Escape(f.script));
  std::string inner;
  if (f.rendered) {
    try {
      inner = "<div class=\"svg\">" + internal::InlineSvg(ReadFile(figures_dir / f.svg), f.id + "-") + "</div>\n";
    } catch (const std::exception& e) {
      f.rendered = false;
      f.reason = e.what();
    }
  }
  if (inner.empty()) {
    warnings->push_back(fmt::format("figure {} not rendered: {}", f.id, f.reason));
    inner = fmt::format("<p class=\"na\">not available: figure not rendered: {}</p>\n", internal::Escape(f.reason));
    links = fmt::format("<a href=\"figures/{}\">data</a><a href=\"figures/{}\">gnuplot script</a>",
                        internal::Escape(f.data), internal::Escape(f.script));
  }
  return fmt::format("<figure id=\"{}\" class=\"figure{}\">\n{}<figcaption><strong>{}.</strong> {} {}</figcaption>\n</figure>\n",
                     internal::Escape(f.id), f.rendered ? "" : " not-rendered", inner,
                     internal::Escape(f.title), caption, links);
}

// The page's account of missing data: sections that show nothing and sections that show only
// part of what they would (some conditions without the stored part), each counted.
std::string SectionsWithoutData(const std::vector<internal::Section>& sections) {
  std::string none, partly;
  std::size_t none_count = 0, partly_count = 0;
  for (const auto& s : sections) {
    const std::string link = fmt::format("<a href=\"#{}\">{}</a>", s.record.id, internal::Escape(s.record.id));
    if (!s.record.available) {
      none += (none.empty() ? "" : ", ") + link;
      ++none_count;
    } else if (!s.record.missing.empty()) {
      partly += (partly.empty() ? "" : ", ") + link;
      ++partly_count;
    }
  }
  return fmt::format("<p id=\"sections-without-data\">{} of {} sections without data{}; {} with part of their data "
                     "missing{}. Each says what is missing and why.</p>\n",
                     none_count, sections.size(), none.empty() ? "" : " (" + none + ")", partly_count,
                     partly.empty() ? "" : " (" + partly + ")");
}

void CheckOutDir(const fs::path& out) {
  std::error_code ec;
  if (!fs::exists(out, ec)) return;
  if (!fs::is_directory(out, ec)) throw UsageError(fmt::format("{}: exists and is not a directory", out.string()));
  if (fs::is_empty(out, ec)) return;
  // Only a folder that holds an earlier report is replaced, never an unrelated one.
  const fs::path marker = out / "summary.json";
  try {
    const auto j = ParseJson(ReadFile(marker), marker.string());
    if (j.is_object() && j.value("kind", "") == "drumlab report") return;
  } catch (const std::exception&) {
  }
  throw UsageError(fmt::format("{}: exists and is not a drumlab report folder (no summary.json with kind \"drumlab "
                               "report\"); refusing to replace it",
                               out.string()));
}

}  // namespace

void WriteReport(const ReportOptions& options, ReportSummary* summary) {
  const auto start = std::chrono::steady_clock::now();
  if (const std::string problem = options.Validate(); !problem.empty()) throw UsageError("report: " + problem);
  *summary = ReportSummary{};
  const fs::path out = fs::absolute(options.out_dir.empty() ? options.job_dir / "report" : options.out_dir);
  CheckOutDir(out);

  const JobResults job = LoadJobResults(options.job_dir);

  // Build everything in a sibling staging folder, then swap it in.
  std::error_code ec;
  fs::create_directories(out.parent_path(), ec);
  const fs::path staging = out.parent_path() / fmt::format(".{}.tmp-{}", out.filename().string(), ::getpid());
  fs::remove_all(staging, ec);
  const fs::path figures_dir = staging / "figures";
  if (!fs::create_directories(figures_dir, ec) && ec)
    throw RuntimeFailure(fmt::format("{}: cannot create: {}", figures_dir.string(), ec.message()));

  try {
    std::vector<internal::Section> sections;
    sections.push_back(internal::SummarySection(job));
    sections.push_back(internal::MeasuredSection(job));
    sections.push_back(internal::ComparisonSection(job));
    sections.push_back(internal::ParticlesSection(job));
    sections.push_back(internal::HeatSection(job));
    sections.push_back(internal::CalibrationSection(job));
    sections.push_back(internal::DiagnosisSection(job));
    sections.push_back(internal::MetadataSection(job));

    std::vector<FigureRecord> figures;
    std::vector<std::string> captions;
    // Figure ids are file stems: two conditions whose names differ only in characters that
    // SafeName replaces would collide, so later ones get a numeric suffix.
    std::set<std::string> used_ids;
    for (auto& s : sections)
      for (auto& f : s.figures) {
        const std::string base = f.id;
        for (int k = 2; used_ids.count(f.id) > 0; ++k) f.id = fmt::format("{}_{}", base, k);
        used_ids.insert(f.id);
        if (f.id != base) {
          const std::string placeholder = internal::FigurePlaceholder(base);
          // The figure that kept the plain id comes first in its section; this one is the next.
          auto pos = s.html.find(placeholder);
          if (const auto next = pos == std::string::npos ? pos : s.html.find(placeholder, pos + 1);
              next != std::string::npos)
            pos = next;
          if (pos != std::string::npos) s.html.replace(pos, placeholder.size(), internal::FigurePlaceholder(f.id));
        }
        figures.push_back(internal::WriteFigureFiles(figures_dir, f, options.png));
        captions.push_back(f.caption);
      }
    internal::RenderFigures(figures_dir, options.gnuplot, options.gnuplot_timeout_s, &figures);

    const std::string job_name = fs::absolute(options.job_dir).lexically_normal().filename().string();
    const std::string title = options.title.empty() ? "drumlab report: " + job_name : options.title;
    std::string page;
    page += "<!DOCTYPE html>\n";
    page += "<html xmlns=\"http://www.w3.org/1999/xhtml\" lang=\"en\" xml:lang=\"en\">\n<head>\n";
    page += "<meta charset=\"utf-8\"/>\n<meta name=\"generator\" content=\"drumlab " + internal::Escape(Version()) + "\"/>\n";
    page += "<title>" + internal::Escape(title) + "</title>\n<style>" + kStyle + "</style>\n</head>\n<body>\n";
    page += "<h1>" + internal::Escape(title) + "</h1>\n";
    // The sections with their figures; the first, the summary, opens the page.
    std::vector<std::string> bodies;
    std::size_t next_figure = 0;
    for (const auto& s : sections) {
      std::string html = s.html;
      for (std::size_t k = 0; k < s.figures.size(); ++k, ++next_figure) {
        const std::string placeholder = internal::FigurePlaceholder(s.figures[k].id);
        const auto pos = html.find(placeholder);
        const std::string figure_html =
            FigureHtml(&figures[next_figure], captions[next_figure], figures_dir, &summary->warnings);
        if (pos == std::string::npos) html += figure_html;
        else html.replace(pos, placeholder.size(), figure_html);
      }
      bodies.push_back(std::move(html));
      summary->sections.push_back(s.record);
    }
    page += bodies.front();
    // No generation time on the page (it is in summary.json): the same stored results give the
    // same page, byte for byte.
    page += fmt::format("<p>Job directory <code>{}</code>. Generated by drumlab {} ({}) from stored results only; "
                        "no simulation was run.</p>\n",
                        internal::Escape(fs::absolute(options.job_dir).lexically_normal().string()),
                        internal::Escape(Version()), internal::Escape(GitDescribe()));
    page += SectionsWithoutData(sections);
    page += "<nav><ol>\n";
    for (const auto& s : sections)
      page += fmt::format("<li><a href=\"#{}\">{}</a>{}</li>\n", s.record.id, internal::Escape(s.record.title),
                          !s.record.available       ? " (not available)"
                          : s.record.missing.empty() ? ""
                                                     : " (partly not available)");
    page += "</ol></nav>\n";
    for (std::size_t k = 1; k < bodies.size(); ++k) page += bodies[k];
    page += "<footer>drumlab " + internal::Escape(Version()) + " — every figure was rendered by gnuplot from the data "
            "file and script linked under it; edit the script and run <code>gnuplot &lt;figure&gt;.gp</code> in "
            "<code>figures/</code> to restyle it.</footer>\n</body>\n</html>\n";
    WriteFileAtomically(staging / "index.html", page);

    summary->figures = figures;
    summary->index_html = out / "index.html";
    summary->wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    nlohmann::json j = summary->ToJson();
    j["job_dir"] = fs::absolute(options.job_dir).lexically_normal().string();
    j["inputs"] = nlohmann::json::array();
    for (const auto& p : job.inputs) j["inputs"].push_back(fs::relative(p, options.job_dir, ec).string());
    j["metadata"] = RunMetadata();
    WriteJsonAtomically(staging / "summary.json", j);
  } catch (...) {
    fs::remove_all(staging, ec);
    throw;
  }

  // Swap: the old report (if any) moves aside, the new one takes its name, the old one goes.
  const fs::path old = out.parent_path() / fmt::format(".{}.old-{}", out.filename().string(), ::getpid());
  fs::remove_all(old, ec);
  if (fs::exists(out, ec)) {
    fs::rename(out, old, ec);
    if (ec) {
      const std::string why = ec.message();  // before remove_all resets `ec`
      fs::remove_all(staging, ec);
      throw RuntimeFailure(fmt::format("{}: cannot move the previous report aside: {}", out.string(), why));
    }
  }
  fs::rename(staging, out, ec);
  if (ec) {
    const std::string why = ec.message();
    std::error_code ignored;
    if (fs::exists(old, ignored)) fs::rename(old, out, ignored);
    fs::remove_all(staging, ignored);
    throw RuntimeFailure(fmt::format("{}: cannot move the new report into place: {}", out.string(), why));
  }
  fs::remove_all(old, ec);
}

}  // namespace drumlab::reports

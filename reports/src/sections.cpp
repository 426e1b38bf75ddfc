#include "sections.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <optional>
#include <string_view>
#include <utility>

#include <fmt/format.h>

#include "drumlab/core/record.h"
#include "drumlab/core/text.h"
#include "drumlab/reports/metrics.h"
#include "conditions.h"

namespace drumlab::reports::internal {

namespace {

constexpr const char* kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd",
                                    "#8c564b", "#e377c2", "#17becf", "#7f7f7f", "#bcbd22"};
const char* Colour(std::size_t k) { return kColours[k % (sizeof(kColours) / sizeof(kColours[0]))]; }

std::string Num(double v, int digits = 6) { return FormatNumber(v, digits); }

// Data-file number: full precision so the figure shows exactly the stored values.
std::string Dat(double v) {
  if (std::isnan(v)) return "NaN";
  return fmt::format("{:.17g}", v);
}

std::string NotAvailable(const std::string& reason) {
  return fmt::format("<p class=\"na\">not available: {}</p>\n", Escape(reason));
}

std::string SectionOpen(const std::string& id, const std::string& title) {
  return fmt::format("<section id=\"{}\">\n<h2>{}</h2>\n", id, Escape(title));
}

struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;  // cells already escaped (may hold markup)
  std::string css_class = "data";
  std::string id;
  std::string Html() const {
    std::string s = fmt::format("<table class=\"{}\"{}>\n<thead><tr>", css_class,
                                id.empty() ? std::string() : fmt::format(" id=\"{}\"", id));
    for (const auto& h : header) s += "<th>" + h + "</th>";
    s += "</tr></thead>\n<tbody>\n";
    for (const auto& row : rows) {
      s += "<tr>";
      for (const auto& c : row) s += "<td>" + c + "</td>";
      s += "</tr>\n";
    }
    return s + "</tbody>\n</table>\n";
  }
};

const ExperimentCurve* FindMeasured(const JobResults& job, const std::string& condition) {
  for (const auto& c : job.measured)
    if (c.condition == condition) return &c;
  return nullptr;
}

// Key lookup in a JSON object, tolerant of the value being absent or of another type.
const nlohmann::json* Get(const nlohmann::json& j, const std::string& key) {
  if (!j.is_object()) return nullptr;
  auto it = j.find(key);
  return it == j.end() || it->is_null() ? nullptr : &*it;
}
double GetNumber(const nlohmann::json& j, const std::string& key) {
  const auto* v = Get(j, key);
  return v && v->is_number() ? v->get<double>() : std::numeric_limits<double>::quiet_NaN();
}
// A string of a simulation's summary ("" when absent or not a string).
std::string GetString(const nlohmann::json& j, const std::string& key) {
  const auto* v = Get(j, key);
  return v && v->is_string() ? v->get<std::string>() : std::string();
}
// A stored value as shown in a table: numbers formatted, strings escaped, "—" when absent.
std::string Cell(const nlohmann::json* v) {
  if (!v) return "—";
  if (v->is_number()) return Num(v->get<double>());
  if (v->is_string()) return Escape(v->get<std::string>());
  if (v->is_boolean()) return v->get<bool>() ? "true" : "false";
  if (v->is_array() && v->size() <= 16) {
    std::string s;
    for (const auto& e : *v) s += (s.empty() ? "" : ", ") + Cell(&e);
    return "[" + s + "]";
  }
  if (v->is_object() && v->size() <= 16 &&
      std::all_of(v->begin(), v->end(), [](const nlohmann::json& e) { return e.is_primitive(); })) {
    std::string s;
    for (auto it = v->begin(); it != v->end(); ++it) s += (s.empty() ? "" : ", ") + Escape(it.key()) + " = " + Cell(&*it);
    return s;
  }
  return Escape(v->dump());
}
// A number of a result record as shown in a table: "—" when not finite (stored as null).
std::string Value(double v) { return std::isfinite(v) ? Num(v) : "—"; }
std::string Value(int v) { return Num(static_cast<double>(v)); }

// Every scalar (and short numeric array) of a JSON object, flattened to dotted keys; the
// "config" entry and long arrays are left out (shown elsewhere or too long for a table).
void Flatten(const nlohmann::json& j, const std::string& prefix, int depth,
             std::vector<std::vector<std::string>>* rows) {
  if (!j.is_object()) return;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string key = prefix.empty() ? it.key() : prefix + "." + it.key();
    if (it.key() == "config" || it.key() == "history") continue;
    if (it->is_object()) {
      if (depth > 0) Flatten(*it, key, depth - 1, rows);
    } else if (it->is_array()) {
      if (it->size() <= 16 && std::all_of(it->begin(), it->end(), [](const auto& e) { return e.is_primitive(); }))
        rows->push_back({Escape(key), Cell(&*it)});
    } else {
      rows->push_back({Escape(key), Cell(&*it)});
    }
  }
}

std::string StoredValuesTable(const nlohmann::json& j, const std::string& title) {
  Table t;
  t.header = {"stored key", "value"};
  Flatten(j, "", 3, &t.rows);
  if (t.rows.empty()) return {};
  return fmt::format("<details><summary>{}</summary>\n{}</details>\n", Escape(title), t.Html());
}

std::string Pluralise(std::size_t n, const char* word) { return fmt::format("{} {}{}", n, word, n == 1 ? "" : "s"); }

}  // namespace

std::string Escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  // The page is XHTML: a single invalid UTF-8 byte (a folder name may hold any) would make a
  // browser refuse the whole page.
  for (char c : ValidUtf8(text)) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default:
        // Control characters other than tab and newline are not allowed in XML 1.0.
        if (static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\n' && c != '\r') out += "?";
        else out += c;
    }
  }
  return out;
}

std::string FigurePlaceholder(const std::string& id) { return "@@DRUMLAB_FIGURE:" + id + "@@"; }

std::string SafeName(const std::string& name) {
  std::string out;
  for (char c : name) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_') ? c : '_';
  return out.empty() ? "unnamed" : out;
}

// ---------------------------------------------------------------------------------------------
// What the Figs. 2-5 sections share: the reasons a condition's part is missing, and the colours.

namespace {

// The reasons a section shows nothing for some conditions, one box per distinct reason naming
// every condition it applies to: four replayed conditions make one box, not four.
class MissingParts {
 public:
  void Add(const std::string& condition, const std::string& reason) {
    for (auto& [known, conditions] : reasons_)
      if (known == reason) {
        conditions.push_back(ConditionLabel(condition));
        return;
      }
    reasons_.push_back({reason, {ConditionLabel(condition)}});
  }
  // Text for SectionRecord::missing and the boxes: "15 rpm, 600 particles; 55 rpm, ...: reason".
  std::vector<std::string> Lines() const {
    std::vector<std::string> out;
    for (const auto& [reason, conditions] : reasons_) {
      std::string names;
      for (const auto& c : conditions) names += (names.empty() ? "" : "; ") + c;
      out.push_back(names + ": " + reason);
    }
    return out;
  }

 private:
  std::vector<std::pair<std::string, std::vector<std::string>>> reasons_;
};

// Why a condition's results.h5 lacks a part, as the page says it: the file named relative to its
// condition (so the reason reads the same for every condition), and for a condition whose thermal
// model was only replayed on a stored mechanics window (the summary holds no DEM "steps"), that
// only a DEM run stores the particles themselves.
std::string MissingReason(const SimulationResult& sim, std::string reason, bool needs_dem) {
  const std::string file = (sim.dir / "results.h5").string();
  for (std::size_t at = reason.find(file); at != std::string::npos; at = reason.find(file, at))
    reason.replace(at, file.size(), "results.h5");
  const std::string mode = GetString(sim.summary, "thermal_mode");
  if (needs_dem && !Get(sim.summary, "steps") && (mode == "replay" || mode == "lumped"))
    reason += fmt::format(" (the DEM was not run: the thermal model was replayed on a stored mechanics window, "
                          "thermal_mode = {}, and only a DEM run stores the particles and the heat of each interval)",
                          mode);
  return reason;
}

void ShowMissing(const MissingParts& missing, Section* s) {
  for (const auto& line : missing.Lines()) {
    s->record.missing.push_back(line);
    s->html += NotAvailable(line);
  }
}

// The columns of a grid of one panel per condition: the paper's two side by side, at most three.
int GridColumns(std::size_t panels) { return static_cast<int>(std::clamp<std::size_t>(panels, 1, 3)); }

// Fig. 5's colours: one hue per mechanism, dark for particle-particle, light for particle-wall.
constexpr const char* kMechanismColours[kHeatSeries] = {"#08519c", "#6baed6", "#006d2c",
                                                        "#74c476", "#a63603", "#fd8d3c"};
std::string SeriesLabel(int series) {
  return fmt::format("{}, {}", kHeatMechanisms[series / 2], series % 2 == 0 ? "particle-particle" : "particle-wall");
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Fig. 2: measured curves ± std.

namespace {

// The paper's Fig. 2 has two panels: (a) speeds at the common particle count, (b) particle counts
// at the common speed. Returns the two groups (indices into `curves`) when the data have that
// shape (each group >= 2 curves, together covering all), else empty groups.
struct Fig2Panels {
  std::vector<std::size_t> by_rpm, by_particles;
  int particles = 0;
  double rpm = 0.0;
};
Fig2Panels PaperPanels(const std::vector<ExperimentCurve>& curves) {
  Fig2Panels p;
  std::map<int, int> per_count;
  std::map<double, int> per_rpm;
  for (const auto& c : curves) {
    ++per_count[c.particles];
    ++per_rpm[c.rpm];
  }
  auto most = [](const auto& m) {
    auto best = m.begin();
    for (auto it = m.begin(); it != m.end(); ++it)
      if (it->second > best->second) best = it;
    return best->first;
  };
  p.particles = most(per_count);
  p.rpm = most(per_rpm);
  std::size_t covered = 0;
  for (std::size_t k = 0; k < curves.size(); ++k) {
    const bool a = curves[k].particles == p.particles, b = curves[k].rpm == p.rpm;
    if (a) p.by_rpm.push_back(k);
    if (b) p.by_particles.push_back(k);
    if (a || b) ++covered;
  }
  if (p.by_rpm.size() < 2 || p.by_particles.size() < 2 || covered != curves.size()) {
    p.by_rpm.clear();
    p.by_particles.clear();
  }
  return p;
}

std::string MeasuredPlot(const std::vector<ExperimentCurve>& curves, const std::vector<std::size_t>& which) {
  std::string plot;
  for (std::size_t k : which) {
    const ExperimentCurve& c = curves[k];
    const std::string title = GnuplotQuote(ConditionLabel(c.condition));
    plot += fmt::format("{}datafile index {} using ($1/60):($2-$3):($2+$3) with filledcurves fc rgb '{}' "
                        "fs transparent solid 0.18 noborder notitle, \\\n",
                        plot.empty() ? "plot " : "     ", k, Colour(k));
    if (c.time_s.size() <= 40)
      plot += fmt::format("     datafile index {} using ($1/60):2:3 with yerrorlines lc rgb '{}' pt 7 ps 0.6 lw 1.5 "
                          "title {}, \\\n", k, Colour(k), title);
    else
      plot += fmt::format("     datafile index {} using ($1/60):2 with lines lc rgb '{}' lw 2 title {}, \\\n", k,
                          Colour(k), title);
  }
  plot.resize(plot.size() - 4);  // drop the last ", \\\n"
  return plot + "\n";
}

// "set xrange" over [0, last time] in minutes, so every panel of a grid shares the time axis; a
// little wider, so the markers at both ends are not cut in half by the border.
std::string TimeRangeMinutes(double last_s) {
  return fmt::format("set xrange [{}:{}]\n", Dat(-0.02 * last_s / 60.0), Dat(1.02 * last_s / 60.0));
}

// A round axis step (1, 2 or 5 times a power of ten) near `about`.
double RoundStep(double about) {
  if (!(about > 0.0) || !std::isfinite(about)) return 1.0;
  const double decade = std::pow(10.0, std::floor(std::log10(about)));
  for (double m : {1.0, 2.0, 5.0})
    if (m * decade >= about) return m * decade;
  return 10.0 * decade;
}

}  // namespace

Section MeasuredSection(const JobResults& job) {
  Section s;
  s.record = {"measured", "Measured temperature rise (paper Fig. 2)", false, {}};
  s.html = SectionOpen(s.record.id, s.record.title);
  if (job.measured.empty()) {
    s.record.missing.push_back(job.measured_error);
    s.html += NotAvailable(job.measured_error) + "</section>\n";
    return s;
  }
  s.record.available = true;
  FigureSpec f;
  f.id = "fig2_measured";
  f.section = s.record.id;
  f.title = "Measured temperature rise, mean ± 1 SD over the repeats";
  f.columns = "Columns: time_s temperature_rise_K std_K; one block (gnuplot index) per condition, in the order "
              "of the table.";
  Table t;
  t.id = "measured-table";
  t.header = {"condition", "rpm", "particles", "repeats (n)", "points", "duration [min]", "final rise [K]",
              "SD at end [K]", "largest SD [K]"};
  std::vector<std::size_t> all;
  double last_s = 0.0;
  for (std::size_t k = 0; k < job.measured.size(); ++k) {
    const ExperimentCurve& c = job.measured[k];
    all.push_back(k);
    last_s = std::max(last_s, c.time_s.back());
    f.data += GnuplotComment(fmt::format("block {}: {}", k, c.condition));
    for (std::size_t i = 0; i < c.time_s.size(); ++i)
      f.data += fmt::format("{} {} {}\n", Dat(c.time_s[i]), Dat(c.temperature_rise_K[i]), Dat(c.std_K[i]));
    f.data += "\n\n";
    const double largest = c.std_K.empty() ? 0.0 : *std::max_element(c.std_K.begin(), c.std_K.end());
    t.rows.push_back({Escape(ConditionLabel(c.condition)), Num(c.rpm), std::to_string(c.particles),
                      std::to_string(c.repeats), std::to_string(c.time_s.size()), Num(c.time_s.back() / 60.0, 4),
                      Num(c.temperature_rise_K.back()), Num(c.std_K.back()), Num(largest)});
  }
  PanelGrid grid;
  grid.x_label = "time [min]";
  grid.row_labels = {"temperature rise [K]"};
  grid.row_heights = {1.0};
  grid.settings = "set grid\n" + TimeRangeMinutes(last_s);
  grid.key_width_px = 200;
  const Fig2Panels panels = PaperPanels(job.measured);
  std::string layout;
  if (!panels.by_rpm.empty()) {
    grid.columns = 2;
    grid.cells = {{{fmt::format("(a) {} particles, different speeds", panels.particles), "",
                    MeasuredPlot(job.measured, panels.by_rpm), {}}},
                  {{fmt::format("(b) {} rpm, different particle counts", Num(panels.rpm)), "",
                    MeasuredPlot(job.measured, panels.by_particles), {}}}};
    f.width_px = 1200;
    f.height_px = 500;
    layout = fmt::format(" As in the paper: (a) the speeds at {} particles, (b) the particle counts at {} rpm.",
                         panels.particles, Num(panels.rpm));
  } else {
    grid.cells = {{{"all measured conditions", "", MeasuredPlot(job.measured, all), {}}}};
    f.width_px = 900;
    f.height_px = 520;
  }
  f.body = MultiPanelPlot(grid, f.width_px, f.height_px);
  const int ddof = job.measured.front().ddof;
  f.caption = Escape(fmt::format(
      "Measured temperature rise of each condition: mean over the repeats (line) and ± 1 sample standard "
      "deviation (ddof = {}) as band{}; the number of repeats is in the table.{}",
      ddof, job.measured.front().time_s.size() <= 40 ? " and error bars" : "", layout));
  s.html += FigurePlaceholder(f.id) + t.Html() + "</section>\n";
  s.figures.push_back(std::move(f));
  return s;
}

// ---------------------------------------------------------------------------------------------
// Fig. 3: simulated against measured, residuals, metrics.

Section ComparisonSection(const JobResults& job) {
  Section s;
  s.record = {"comparison", "Simulated against measured (paper Fig. 3)", false, {}};
  s.html = SectionOpen(s.record.id, s.record.title);
  struct Pair {
    const SimulationResult* sim;
    const ExperimentCurve* measured;
    CurveMetrics metrics;
  };
  std::vector<Pair> pairs;
  std::vector<std::string> general;  // reasons that concern no single condition
  MissingParts missing;
  if (job.measured.empty()) general.push_back("measured curves: " + job.measured_error);
  if (job.simulations.empty()) general.push_back("simulations: " + job.simulations_error);
  for (const auto& sim : job.simulations) {
    if (!sim.has_curve()) {
      missing.Add(sim.condition, MissingReason(sim, sim.curve_error, false));
      continue;
    }
    const ExperimentCurve* m = FindMeasured(job, sim.condition);
    if (!m) {
      if (!job.measured.empty()) missing.Add(sim.condition, "no measured curve of this condition in curves.csv");
      continue;
    }
    Pair p{&sim, m, CompareCurves(m->time_s, m->temperature_rise_K, sim.time_s, sim.mean_rise_K)};
    if (p.metrics.points == 0) {
      missing.Add(sim.condition, "simulated and measured curves do not overlap in time");
      continue;
    }
    pairs.push_back(std::move(p));
  }
  for (const auto& reason : general) {
    s.record.missing.push_back(reason);
    s.html += NotAvailable(reason);
  }
  if (pairs.empty()) {
    if (general.empty() && missing.Lines().empty()) {
      s.record.missing.push_back("no simulated condition to compare");
      s.html += NotAvailable(s.record.missing.back());
    }
    ShowMissing(missing, &s);
    s.html += "</section>\n";
    return s;
  }
  s.record.available = true;
  FigureSpec f;
  f.id = "fig3_comparison";
  f.section = s.record.id;
  f.title = "Simulated bed-mean temperature rise against the measured one, with residuals";
  f.columns = "Blocks 2k: time_s measured_K std_K simulated_at_time_K residual_K (measured - simulated, NaN "
              "outside the simulated time range); blocks 2k+1: time_s simulated_K (the stored simulated curve).";
  Table t;
  t.id = "comparison-metrics";
  t.header = {"condition", "points", "RMSE [K]", "MAE [K]", "max |Δ| [K]", "R²", "bias [K]",
              "measured final [K]", "simulated final [K]"};
  PanelGrid grid;
  grid.columns = GridColumns(pairs.size());
  grid.x_label = "time [min]";
  grid.row_labels = {"temperature rise [K]", "measured - simulated [K]"};
  grid.row_heights = {0.68, 0.32};
  // The same styles in every panel, so one legend above the grid names them all.
  const bool bars =
      std::all_of(pairs.begin(), pairs.end(), [](const Pair& p) { return p.measured->time_s.size() <= 60; });
  const std::string measured_style =
      fmt::format("with {} lc rgb '{}' pt 7 ps 0.6", bars ? "yerrorbars" : "points", Colour(0));
  const std::string simulated_style = fmt::format("with lines lc rgb '{}' lw 2", Colour(1));
  const std::string band_style = "with filledcurves fc rgb '#bbbbbb' fs solid 0.6 noborder";
  const std::string residual_style = fmt::format("with linespoints lc rgb '{}' pt 7 ps 0.5", Colour(0));
  grid.legend = {{measured_style, bars ? "measured, mean ± 1 SD of the repeats" : "measured mean"},
                 {simulated_style, "simulated bed mean"},
                 {residual_style, "residual, measured - simulated"},
                 {band_style, "± 1 SD of the measurement"}};
  double last_s = 0.0;
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const Pair& p = pairs[k];
    const ExperimentCurve& m = *p.measured;
    last_s = std::max({last_s, m.time_s.back(), p.sim->time_s.back()});
    f.data += GnuplotComment(fmt::format("block {}: {} measured and residuals", 2 * k, m.condition));
    for (std::size_t i = 0; i < m.time_s.size(); ++i)
      f.data += fmt::format("{} {} {} {} {}\n", Dat(m.time_s[i]), Dat(m.temperature_rise_K[i]), Dat(m.std_K[i]),
                            Dat(p.metrics.simulated_K[i]), Dat(p.metrics.residual_K[i]));
    f.data += "\n\n" + GnuplotComment(fmt::format("block {}: {} simulated", 2 * k + 1, m.condition));
    for (std::size_t i = 0; i < p.sim->time_s.size(); ++i)
      f.data += fmt::format("{} {}\n", Dat(p.sim->time_s[i]), Dat(p.sim->mean_rise_K[i]));
    f.data += "\n\n";
    Panel curve;
    curve.title = ConditionLabel(m.condition);
    curve.plot = fmt::format(
        "plot datafile index {} using ($1/60):2{} {} notitle, \\\n     datafile index {} using ($1/60):2 {} notitle\n",
        2 * k, bars ? ":3" : "", measured_style, 2 * k + 1, simulated_style);
    // The residual axis symmetric about zero and wide enough for the band, with a few round ticks.
    double reach = 0.0;
    for (std::size_t i = 0; i < m.time_s.size(); ++i) {
      if (std::isfinite(p.metrics.residual_K[i])) reach = std::max(reach, std::abs(p.metrics.residual_K[i]));
      if (std::isfinite(m.std_K[i])) reach = std::max(reach, m.std_K[i]);
    }
    const double tick = RoundStep(reach / 2.0);
    const double edge = tick * std::ceil(1.05 * reach / tick);
    Panel residual;
    residual.settings =
        fmt::format("set yrange [{}:{}]\nset ytics {}\n", Dat(-edge), Dat(edge), Dat(tick)) +
        "set arrow 1 from graph 0, first 0 to graph 1, first 0 nohead lc rgb 'black' dt 2 front\n";
    residual.plot = fmt::format(
        "plot datafile index {0} using ($1/60):(-$3):3 {1} notitle, \\\n"
        "     datafile index {0} using ($1/60):5 {2} notitle\n",
        2 * k, band_style, residual_style);
    grid.cells.push_back({curve, residual});
    const CurveMetrics& x = p.metrics;
    const double sim_final = p.sim->mean_rise_K.back();
    t.rows.push_back({Escape(ConditionLabel(m.condition)),
                      fmt::format("{}{}", x.points, x.outside ? fmt::format(" ({} outside)", x.outside) : ""),
                      Num(x.rmse_K, 4), Num(x.mae_K, 4), Num(x.max_abs_K, 4), Num(x.r2, 4), Num(x.bias_K, 4),
                      Num(m.temperature_rise_K.back()), Num(sim_final)});
  }
  grid.settings = "set grid\n" + TimeRangeMinutes(last_s);
  const std::size_t cell_rows = (pairs.size() + static_cast<std::size_t>(grid.columns) - 1) /
                                static_cast<std::size_t>(grid.columns);
  f.width_px = 1200;
  f.height_px = static_cast<int>(70 + 400 * cell_rows);
  f.body = MultiPanelPlot(grid, f.width_px, f.height_px);
  f.caption = Escape(
      "One panel per condition. Top: measured mean rise (markers, ± 1 SD of the repeats) and the stored simulated "
      "bed-mean rise (line). Bottom: residual measured - simulated at the measured times (simulated curve "
      "interpolated linearly; measured points outside the simulated time range are not compared), with the ± 1 SD "
      "band of the measurement around zero: a residual inside the band is within the scatter of the repeats. "
      "Table: RMSE, MAE, largest absolute residual and R² = 1 - SS_res/SS_tot over the compared points.");
  std::vector<std::string> datasets;
  for (const auto& p : pairs)
    if (std::find(datasets.begin(), datasets.end(), p.sim->curve_dataset) == datasets.end())
      datasets.push_back(p.sim->curve_dataset);
  std::string used;
  for (const auto& d : datasets) used += (used.empty() ? "" : ", ") + d;
  f.caption += Escape(fmt::format(" Simulated curve read from results.h5 {}{}.", used,
                                  used.find("measured_rise_K") != std::string::npos
                                      ? " (the bed-mean rise with the camera gain applied, as the camera sees it)"
                                      : ""));
  s.html += FigurePlaceholder(f.id) + t.Html();
  ShowMissing(missing, &s);
  s.html += "</section>\n";
  s.figures.push_back(std::move(f));
  return s;
}

// ---------------------------------------------------------------------------------------------
// Fig. 4: particles coloured by their temperature rise.

Section ParticlesSection(const JobResults& job) {
  Section s;
  s.record = {"particles", "Particles in the drum coloured by their temperature rise (paper Fig. 4)", false, {}};
  s.html = SectionOpen(s.record.id, s.record.title);
  if (job.simulations.empty()) {
    s.record.missing.push_back("simulations: " + job.simulations_error);
    s.html += NotAvailable(s.record.missing.back()) + "</section>\n";
    return s;
  }
  Table t;
  t.id = "particles-table";
  t.header = {"condition", "particles", "positions at t [s]", "temperatures at t [min]", "initial T [K]",
              "mean rise [K]", "min rise [K]", "max rise [K]", "SD of T [K]"};
  std::string body;
  MissingParts missing;
  for (const auto& sim : job.simulations) {
    if (!sim.has_particles()) {
      missing.Add(sim.condition, MissingReason(sim, sim.particles_error, true));
      continue;
    }
    const std::string name = ConditionLabel(sim.condition);
    const std::size_t n = sim.x_m.size();
    double sum = 0.0;
    for (double v : sim.temperature_K) sum += v;
    const double mean = sum / static_cast<double>(n);
    // The initial temperature is the bed mean less the stored mean rise (solver: mean_temperature_rise_K
    // is the true bed-mean rise at the end of the curve, where the particle temperatures are taken).
    const double stored_rise = GetNumber(sim.summary, "mean_temperature_rise_K");
    const bool rise_known = std::isfinite(stored_rise);
    const double initial = rise_known ? mean - stored_rise : 0.0;
    double lo = sim.temperature_K[0] - initial, hi = lo, sq = 0.0;
    FigureSpec f;
    f.id = "fig4_particles_" + SafeName(sim.condition);
    f.section = s.record.id;
    f.columns = "Columns: x_m y_m radius_m temperature_K rise_K (drum frame, rotation axis along z, projected on "
                "the rotation plane; rise = temperature - initial temperature).";
    for (std::size_t i = 0; i < n; ++i) {
      const double rise = sim.temperature_K[i] - initial;
      f.data += fmt::format("{} {} {} {} {}\n", Dat(sim.x_m[i]), Dat(sim.y_m[i]), Dat(sim.radius_m[i]),
                            Dat(sim.temperature_K[i]), Dat(rise));
      lo = std::min(lo, rise);
      hi = std::max(hi, rise);
      sq += (sim.temperature_K[i] - mean) * (sim.temperature_K[i] - mean);
    }
    const double sd = n > 1 ? std::sqrt(sq / static_cast<double>(n - 1)) : 0.0;
    // Positions come from the end of the DEM run, temperatures from the end of the thermal curve
    // (the thermal model runs on, replaying the stored mechanics, long after the DEM stopped).
    const bool thermal_end_known = sim.has_curve();
    const std::string temperatures_at =
        thermal_end_known ? fmt::format("t = {} min", Num(sim.time_s.back() / 60.0, 4)) : "the end of the thermal run";
    const std::string positions_at = fmt::format("t = {} s", Num(sim.snapshot_time_s, 4));
    f.title = fmt::format("{}: particle temperature rise at {}, positions at {}", name, temperatures_at, positions_at);
    f.width_px = 800;
    f.height_px = 640;
    const std::string colour_label =
        rise_known ? "temperature rise above the initial temperature [K]" : "particle temperature [K]";
    // gnuplot 5.4's SVG terminal drops the cblabel of a 2D plot: the colour box and its label are
    // placed by hand.
    std::string b = "set size ratio -1\nset xlabel 'x [mm]'\nset ylabel 'y [mm]'\n"
                    "set lmargin at screen 0.10\nset rmargin at screen 0.78\n"
                    "set colorbox user origin screen 0.82, screen 0.15 size screen 0.03, screen 0.70\n" +
                    fmt::format("set label 1 {} at screen 0.96, screen 0.5 center rotate by 90\n",
                                GnuplotQuote(colour_label)) +
                    "set palette defined (0 '#440154', 1 '#3b528b', 2 '#21918c', 3 '#5ec962', 4 '#fde725')\n";
    // A uniform bed still needs a colour range gnuplot accepts.
    if (hi - lo < 1e-9) b += fmt::format("set cbrange [{}:{}]\n", Dat(lo - 0.5), Dat(hi + 0.5));
    if (sim.drum_radius_m > 0.0) {
      const double r_mm = sim.drum_radius_m * 1e3;
      b += fmt::format("set xrange [{}:{}]\nset yrange [{}:{}]\n", Dat(-1.05 * r_mm), Dat(1.05 * r_mm),
                       Dat(-1.05 * r_mm), Dat(1.05 * r_mm));
      b += fmt::format("set object 1 circle at 0,0 size {} fs empty border lc rgb 'black' lw 2 front\n", Dat(r_mm));
    }
    b += fmt::format("plot datafile using ($1*1e3):($2*1e3):($3*1e3):{} with circles lc palette fs solid 1.0 "
                     "noborder notitle\n",
                     rise_known ? 5 : 4);
    f.body = b;
    f.caption = Escape(fmt::format(
        "{}: {} particles projected on the rotation plane, circles at the particle radius. Positions: the last "
        "stored state of the DEM run, at {}. Colour (viridis): each particle's {} at {}, the end of the thermal "
        "curve.{}{}",
        name, n, positions_at,
        rise_known ? fmt::format("temperature rise above the initial temperature ({} K)", Num(initial))
                   : "absolute temperature (no stored mean rise, so the initial temperature is unknown)",
        temperatures_at, sim.drum_radius_m > 0.0 ? " Black circle: drum wall." : " Drum diameter not stored.",
        hi - lo < 1e-9 ? " The bed is uniform: the colour range is widened by ± 0.5 K." : ""));
    body += FigurePlaceholder(f.id);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    t.rows.push_back({Escape(name), std::to_string(n), Num(sim.snapshot_time_s, 4),
                      thermal_end_known ? Num(sim.time_s.back() / 60.0, 4) : "—", rise_known ? Num(initial) : "—",
                      Num(rise_known ? stored_rise : nan), Num(rise_known ? lo : nan), Num(rise_known ? hi : nan),
                      Num(sd, 4)});
    s.figures.push_back(std::move(f));
  }
  s.record.available = !s.figures.empty();
  s.html += body + (t.rows.empty() ? std::string() : t.Html());
  ShowMissing(missing, &s);
  s.html += "</section>\n";
  return s;
}

// ---------------------------------------------------------------------------------------------
// Fig. 5: heat generated per mechanism and contact pair.

namespace {

// heat_generated_J from a summary: {"sliding": {"particle_particle": x, ...}} or flat keys
// "sliding_particle_particle". NaN where absent.
std::array<double, kHeatSeries> StoredHeat(const nlohmann::json& summary, const char* key) {
  std::array<double, kHeatSeries> out;
  out.fill(std::numeric_limits<double>::quiet_NaN());
  const auto* h = Get(summary, key);
  if (!h || !h->is_object()) return out;
  for (int s = 0; s < kHeatSeries; ++s) {
    const char* m = kHeatMechanisms[s / 2];
    const char* p = kHeatPartners[s % 2];
    if (const auto* mech = Get(*h, m); mech && mech->is_object()) out[static_cast<std::size_t>(s)] = GetNumber(*mech, p);
    else out[static_cast<std::size_t>(s)] = GetNumber(*h, HeatSeriesName(s));
  }
  return out;
}

// Mean rate of heat generation of each series over the time it was stored for [W]. A replayed
// condition stores the heat of its mechanics window (summary "thermal.window"), a DEM run that too
// and the heat over the whole run; the window is preferred, so every condition is measured alike.
struct MeanHeatPower {
  std::array<double, kHeatSeries> power_W{};
  double duration_s = 0.0;
  std::string source;
};
std::optional<MeanHeatPower> StoredMeanPower(const nlohmann::json& summary) {
  auto from = [](const nlohmann::json* holder, double duration_s, std::string source) -> std::optional<MeanHeatPower> {
    if (!holder || !(duration_s > 0.0)) return std::nullopt;
    const auto heat = StoredHeat(*holder, "heat_generated_J");
    if (!std::all_of(heat.begin(), heat.end(), [](double v) { return std::isfinite(v); })) return std::nullopt;
    MeanHeatPower p;
    for (std::size_t k = 0; k < heat.size(); ++k) p.power_W[k] = heat[k] / duration_s;
    p.duration_s = duration_s;
    p.source = std::move(source);
    return p;
  };
  const nlohmann::json* thermal = Get(summary, "thermal");
  const nlohmann::json* window = thermal ? Get(*thermal, "window") : nullptr;
  if (auto p = from(window, window ? GetNumber(*window, "length_s") : 0.0,
                    "summary.json thermal.window (the stored mechanics window)"))
    return p;
  return from(&summary, GetNumber(summary, "simulated_time_s"), "summary.json heat_generated_J over the DEM run");
}

// Mechanisms by their mean power, largest first: "sliding > viscous > rolling".
std::string MechanismOrder(const std::array<double, kHeatSeries>& power_W) {
  std::vector<int> order = {0, 1, 2};
  auto total = [&](int m) {
    return power_W[static_cast<std::size_t>(2 * m)] + power_W[static_cast<std::size_t>(2 * m + 1)];
  };
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return total(a) > total(b); });
  std::string s;
  for (int m : order) s += (s.empty() ? "" : " > ") + std::string(kHeatMechanisms[m]);
  return s;
}

}  // namespace

Section HeatSection(const JobResults& job) {
  Section s;
  s.record = {"heat", "Heat generation per mechanism and contact pair (paper Fig. 5)", false, {}};
  s.html = SectionOpen(s.record.id, s.record.title);
  if (job.simulations.empty()) {
    s.record.missing.push_back("simulations: " + job.simulations_error);
    s.html += NotAvailable(s.record.missing.back()) + "</section>\n";
    return s;
  }
  MissingParts missing;
  // Over time: one panel per condition that stores the heat of each interval.
  FigureSpec shares_fig;
  shares_fig.id = "fig5_heat";
  shares_fig.section = s.record.id;
  shares_fig.title = "Relative contribution of each mechanism and contact pair to the heat generated";
  std::string names;
  for (int k = 0; k < kHeatSeries; ++k) names += " share_" + HeatSeriesName(k);
  shares_fig.columns = "Columns: time_s" + names +
                       " (share = heat of the series in the interval ending at time_s / heat of all series in it); "
                       "one block (gnuplot index) per condition, in the order of the panels.";
  PanelGrid grid;
  grid.x_label = "time [s]";
  grid.row_labels = {"share of the heat generated [%]"};
  grid.row_heights = {1.0};
  double last_s = 0.0;
  int dropped = 0;
  for (int k = 0; k < kHeatSeries; ++k)
    grid.legend.push_back({fmt::format("with lines lc rgb '{}' lw 2 dt {}", kMechanismColours[k], k % 2 == 0 ? 1 : 2),
                           SeriesLabel(k)});
  for (const auto& sim : job.simulations) {
    if (!sim.has_heat()) {
      missing.Add(sim.condition, MissingReason(sim, sim.heat_error, true));
      continue;
    }
    const HeatShares shares = ComputeHeatShares(sim.heat_time_s, sim.heat_J);
    if (shares.time_s.empty()) {
      missing.Add(sim.condition, "the stored heat series are all zero");
      continue;
    }
    dropped += shares.dropped;
    const std::size_t block = grid.cells.size();
    shares_fig.data += GnuplotComment(fmt::format("block {}: {}", block, sim.condition));
    for (std::size_t i = 0; i < shares.time_s.size(); ++i) {
      shares_fig.data += Dat(shares.time_s[i]);
      for (int k = 0; k < kHeatSeries; ++k)
        shares_fig.data += fmt::format(" {}", Dat(shares.share[static_cast<std::size_t>(k)][i]));
      shares_fig.data += "\n";
    }
    shares_fig.data += "\n\n";
    last_s = std::max(last_s, shares.time_s.back());
    std::string plot;
    for (int k = 0; k < kHeatSeries; ++k)
      plot += fmt::format("{}datafile index {} using 1:(100*${}) {} notitle{}", k == 0 ? "plot " : "     ", block, k + 2,
                          grid.legend[static_cast<std::size_t>(k)].style, k + 1 < kHeatSeries ? ", \\\n" : "\n");
    grid.cells.push_back({{ConditionLabel(sim.condition), "set yrange [0:*]\n", plot, {}}});
  }
  // Totals: the mean power of every series of every condition that stores them.
  FigureSpec power_fig;
  power_fig.id = "fig5_heat_power";
  power_fig.section = s.record.id;
  power_fig.title = "Mean rate of heat generation per mechanism and contact pair";
  std::string power_names;
  for (int k = 0; k < kHeatSeries; ++k) power_names += " " + HeatSeriesName(k) + "_W";
  power_fig.columns = "Columns: condition_index" + power_names + "; one row per condition, in the order of the table.";
  Table table;
  table.id = "heat-table";
  table.header = {"condition", "source", "over [s]"};
  for (int k = 0; k < kHeatSeries; ++k) table.header.push_back(Escape(SeriesLabel(k)) + " [W]");
  table.header.insert(table.header.end(), {"particle-particle share", "particle-wall share", "mechanisms by power"});
  std::string xtics;
  for (const auto& sim : job.simulations) {
    const auto power = StoredMeanPower(sim.summary);
    if (!power) {
      missing.Add(sim.condition, "summary.json holds no heat per mechanism (heat_generated_J) with its duration");
      continue;
    }
    const std::size_t row = table.rows.size();
    std::vector<std::string> cells = {Escape(ConditionLabel(sim.condition)), Escape(power->source),
                                      Num(power->duration_s, 4)};
    double pp = 0.0, pw = 0.0;
    power_fig.data += std::to_string(row);
    for (int k = 0; k < kHeatSeries; ++k) {
      const double v = power->power_W[static_cast<std::size_t>(k)];
      cells.push_back(Num(v, 4));
      (k % 2 == 0 ? pp : pw) += v;
      power_fig.data += fmt::format(" {}", Dat(v));
    }
    power_fig.data += "\n";
    cells.push_back(pp + pw > 0.0 ? Num(pp / (pp + pw), 4) : "—");
    cells.push_back(pp + pw > 0.0 ? Num(pw / (pp + pw), 4) : "—");
    cells.push_back(MechanismOrder(power->power_W));
    table.rows.push_back(std::move(cells));
    xtics += fmt::format("{}{} {}", xtics.empty() ? "" : ", ", GnuplotQuote(ConditionLabel(sim.condition)), row);
  }
  if (!grid.cells.empty()) {
    grid.columns = GridColumns(grid.cells.size());
    grid.settings = fmt::format("set grid\nset xrange [0:{}]\n", Dat(last_s));
    const std::size_t cell_rows = (grid.cells.size() + static_cast<std::size_t>(grid.columns) - 1) /
                                  static_cast<std::size_t>(grid.columns);
    shares_fig.width_px = 1200;
    shares_fig.height_px = static_cast<int>(70 + 360 * cell_rows);
    shares_fig.body = MultiPanelPlot(grid, shares_fig.width_px, shares_fig.height_px);
    shares_fig.caption = Escape(fmt::format(
        "One panel per condition whose run stores the heat of each interval: the share of each mechanism and "
        "contact pair in the heat generated during the interval ending at the time shown (paper: \"the ratio of "
        "heat generated by a particular mechanism to the sum of all mechanisms\"). Colour: mechanism; solid: "
        "particle-particle, dashed: particle-wall.{}",
        dropped > 0 ? fmt::format(" {} without any heat left out.", Pluralise(static_cast<std::size_t>(dropped), "interval"))
                    : std::string()));
    s.html += FigurePlaceholder(shares_fig.id);
    s.figures.push_back(std::move(shares_fig));
  }
  if (!table.rows.empty()) {
    power_fig.width_px = 1000;
    power_fig.height_px = 480;
    std::string plot;
    for (int k = 0; k < kHeatSeries; ++k)
      plot += fmt::format("{}datafile using ($1{:+.3f}):{} with boxes fc rgb '{}' fs solid 0.9 border lc rgb '#333333' "
                          "title {}{}",
                          k == 0 ? "plot " : "     ", 0.13 * (k - 2.5), k + 2, kMechanismColours[k],
                          GnuplotQuote(SeriesLabel(k)), k + 1 < kHeatSeries ? ", \\\n" : "\n");
    power_fig.body = fmt::format(
        "set xlabel 'condition'\nset ylabel 'mean rate of heat generation [W]'\nset grid ytics\n"
        "set key outside right top vertical Left reverse\nset boxwidth 0.12 absolute\nset yrange [0:*]\n"
        "set xrange [-0.6:{}]\nset xtics ({}) scale 0\n{}",
        Dat(static_cast<double>(table.rows.size()) - 0.4), xtics, plot);
    power_fig.caption = Escape(
        "Mean power of each heat-generation mechanism and contact pair (heat generated at the run's λ over the "
        "stored time, source in the table): the bars give the ordering of the mechanisms and of particle-particle "
        "against particle-wall contacts for every condition, the panels above how the shares evolve.");
    s.html += FigurePlaceholder(power_fig.id) + table.Html();
    s.figures.push_back(std::move(power_fig));
  }
  s.record.available = !s.figures.empty();
  ShowMissing(missing, &s);
  s.html += "</section>\n";
  return s;
}

// ---------------------------------------------------------------------------------------------
// Calibration: convergence (Fig. 6), the fitted quantities over the evaluations (Fig. 7) and
// their pairs (corner plot).

namespace {

// "0.2414 ± 0.0028", or the value alone when σ is not known.
std::string PlusMinus(double value, double std) {
  return std::isfinite(std) ? Num(value, 4) + " ± " + Num(std, 2) : Num(value, 4);
}

// A fitted quantity's axis label: "λ [-]", "dynamic_friction [-]", "h_W_m2K [W/(m² K)]".
std::string ParameterAxis(const std::string& name) {
  return fmt::format("{} [{}]", ParameterLabel(name), ParameterUnit(name));
}

const char* kEvaluationAxis = "evaluation number, completion order [-]";
const char* kObjectiveAxis = "objective, weighted χ² [-]";

// One calibrated quantity as the log traces it: a mechanical parameter (the log's x) or λ (the
// log's "lambda", projected out at every evaluation), with its fit from summary.json.
struct FittedTrace {
  std::string name;           // as summary.json's "uncertainty" names it
  std::vector<double> value;  // one per evaluation of the log (NaN where not logged)
  const calibration::ParameterStd* fit = nullptr;  // null when summary.json holds no σ for it
};

std::vector<FittedTrace> FittedTraces(const CalibrationResult& cal) {
  std::vector<FittedTrace> traces;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const auto& evaluations = cal.evaluations;
  for (std::size_t i = 0; i < cal.header.parameters.size(); ++i) {
    FittedTrace t{cal.header.parameters[i], {}, nullptr};
    for (const Evaluation& e : evaluations) t.value.push_back(i < e.x.size() ? e.x[i] : nan);
    traces.push_back(std::move(t));
  }
  // λ as summary.json names it: one shared value ("lambda") or one per condition; "fixed" is
  // not fitted.
  const std::string mode = cal.summary ? cal.summary->lambda_mode : std::string();
  if (mode == "shared") {
    FittedTrace t{"lambda", {}, nullptr};
    for (const Evaluation& e : evaluations) t.value.push_back(e.lambda.empty() ? nan : e.lambda.front());
    traces.push_back(std::move(t));
  } else if (mode == "per_condition") {
    for (std::size_t c = 0; c < cal.header.conditions.size(); ++c) {
      FittedTrace t{"lambda_" + cal.header.conditions[c], {}, nullptr};
      for (const Evaluation& e : evaluations) t.value.push_back(c < e.lambda.size() ? e.lambda[c] : nan);
      traces.push_back(std::move(t));
    }
  }
  if (cal.summary)
    for (FittedTrace& t : traces)
      if (const auto it = cal.summary->uncertainty.find(t.name); it != cal.summary->uncertainty.end())
        t.fit = &it->second;
  return traces;
}

// " name1 name2 ...": the traces' data-file columns.
std::string TraceColumns(const std::vector<FittedTrace>& traces) {
  std::string names;
  for (const auto& t : traces) names += fmt::format(" {}", SafeName(t.name));
  return names;
}

// The stored correlation of two quantities; NaN when not stored.
double StoredCorrelation(const calibration::Correlation& corr, const std::string& a, const std::string& b) {
  const auto at = [&](const std::string& n) {
    return static_cast<std::size_t>(std::find(corr.names.begin(), corr.names.end(), n) - corr.names.begin());
  };
  const std::size_t i = at(a), j = at(b);
  if (i >= corr.names.size() || j >= corr.names.size() || i >= corr.matrix.size() || j >= corr.matrix[i].size())
    return std::numeric_limits<double>::quiet_NaN();
  return corr.matrix[i][j];
}

// [lo, hi] padded for an axis; a single value gets a width of its own.
std::pair<double, double> AxisRange(double lo, double hi, bool log) {
  if (log) return {lo / 1.6, hi * 1.6};
  const double pad = hi > lo ? 0.06 * (hi - lo) : std::max(1e-12, 0.05 * std::abs(lo) + (lo == 0.0 ? 1.0 : 0.0));
  return {lo - pad, hi + pad};
}

// Fig. 6: the objective of every evaluation, the best so far, and where evaluations failed.
std::optional<FigureSpec> ConvergenceFigure(const CalibrationResult& cal, std::string* missing) {
  FigureSpec f;
  f.id = "fig6_calibration_convergence";
  f.section = "calibration";
  f.title = "Calibration convergence: objective of each evaluation";
  f.columns = "Columns: sequence objective best_so_far (successful evaluations, completion order).";
  double best = std::numeric_limits<double>::infinity(), lo = best, hi = -best;
  std::vector<long long> failed;
  std::map<std::string, int> phases;
  for (const auto& e : cal.evaluations) {
    if (!e.ok || !std::isfinite(e.objective)) {
      failed.push_back(e.sequence);
      continue;
    }
    best = std::min(best, e.objective);
    lo = std::min(lo, e.objective);
    hi = std::max(hi, e.objective);
    ++phases[e.phase.empty() ? "unnamed" : e.phase];
    f.data += fmt::format("{} {} {}\n", e.sequence, Dat(e.objective), Dat(best));
  }
  const std::size_t used = cal.evaluations.size() - failed.size();
  if (used == 0) {
    *missing = "convergence: every logged evaluation failed";
    return std::nullopt;
  }
  if (used == 1 && failed.empty() && cal.summary && !cal.summary->conditions.empty()) {
    // One evaluation is no search: what it can show is how its objective splits over the conditions.
    f.title = "Calibration objective of its one evaluation, per condition";
    f.columns = "Columns: condition_index chi2 rmse_K (calibration/summary.json \"conditions\", in the order of the "
                "axis).";
    f.data.clear();
    std::string xtics;
    double total = 0.0, tallest = 0.0;
    int k = 0;
    for (const auto& [name, fit] : cal.summary->conditions) {
      f.data += fmt::format("{} {} {}\n", k, Dat(fit.chi2), Dat(fit.rmse_K));
      xtics += fmt::format("{}{} {}", xtics.empty() ? "" : ", ", GnuplotQuote(ConditionLabel(name)), k++);
      total += fit.chi2;
      if (std::isfinite(fit.chi2)) tallest = std::max(tallest, fit.chi2);
    }
    f.body = fmt::format("set xlabel 'condition'\nset ylabel 'χ² of the temperature curve at the fit [-]'\n"
                         "set grid ytics\nset boxwidth 0.6\nset style fill solid 0.8 noborder\nset yrange [0:{}]\n"
                         "set xrange [-0.6:{}]\nset xtics ({}) scale 0\nunset key\n"
                         "plot datafile using 1:2 with boxes lc rgb '#1f77b4' notitle\n",
                         tallest > 0.0 ? Dat(1.1 * tallest) : std::string("*"), Dat(k - 0.4), xtics);
    f.caption = Escape(fmt::format(
        "One evaluation only ({}): with no mechanical parameter fitted, λ is projected out exactly at the stored "
        "mechanics, so there is no search to converge. Instead, the χ² of each condition's temperature curve at "
        "the fit, from calibration/summary.json (sum {}; objective {}, the flow observables' χ² {}).",
        cal.log_path.filename().string(), Num(total, 4), Num(cal.summary->objective, 4),
        Num(cal.summary->chi2_observables, 4)));
    return f;
  }
  // Log scale where the objective spans more than a decade, as a screen's far points do.
  const bool log = lo > 0.0 && hi / lo > 10.0;
  const auto [y0, y1] = AxisRange(lo, hi, log);
  const auto [x0, x1] = AxisRange(static_cast<double>(cal.evaluations.front().sequence),
                                  static_cast<double>(cal.evaluations.back().sequence), false);
  std::string body = fmt::format("set xlabel '{}'\nset ylabel '{}'\nset grid\n{}set xrange [{}:{}]\nset yrange [{}:{}]\n"
                                 "set key outside right top vertical Left reverse\n",
                                 kEvaluationAxis, kObjectiveAxis, log ? "set logscale y\n" : "",
                                 Dat(std::min(x0, x1 - 1.0)), Dat(std::max(x1, x0 + 1.0)), Dat(y0), Dat(y1));
  // A failed run's objective is the penalty (calibration failure_penalty), off any useful axis:
  // each is marked at the top edge instead.
  for (std::size_t k = 0; k < failed.size(); ++k)
    body += fmt::format("set label {} '' at first {}, graph 0.97 point pt 2 ps 1.2 lc rgb '#d62728'\n", k + 1,
                        failed[k]);
  body += "plot datafile using 1:2 with points pt 7 ps 0.7 lc rgb '#1f77b4' title 'evaluation', \\\n"
          "     datafile using 1:3 with steps lw 2 lc rgb '#ff7f0e' title 'best so far'";
  if (!failed.empty()) body += ", \\\n     keyentry with points pt 2 ps 1.2 lc rgb '#d62728' title 'failed (penalised)'";
  f.body = body + "\n";
  std::string phase_text;
  for (const auto& [phase, n] : phases) phase_text += fmt::format("{}{} {}", phase_text.empty() ? "" : ", ", n, phase);
  f.caption = Escape(fmt::format(
      "Objective (the weighted χ² of the temperature curves, plus the flow observables where targeted) of each "
      "evaluation in {} against its number in completion order, with the best value so far ({} successful: {}{}){}.",
      cal.log_path.filename().string(), used, phase_text,
      failed.empty() ? std::string() : fmt::format("; {} failed, marked × at the top: their objective is the penalty",
                                                   failed.size()),
      log ? "; logarithmic objective axis" : ""));
  return f;
}

// The shared styles of Fig. 7's panels and its legend.
const std::string kTraceStyle = "with linespoints pt 7 ps 0.5 lw 1 lc rgb '#1f77b4'";
const std::string kFittedStyle = "with lines lw 2 dt 2 lc rgb '#d62728'";
const std::string kBandStyle = "with filledcurves fc rgb '#d62728' fs transparent solid 0.15 noborder";

// Fig. 7: each fitted quantity over the evaluations with its final value ± σ.
FigureSpec TraceFigure(const CalibrationResult& cal, const std::vector<FittedTrace>& traces) {
  FigureSpec f;
  f.id = "fig7_parameter_traces";
  f.section = "calibration";
  f.title = "Fitted quantities over the evaluations, with the final value ± 1σ";
  f.columns = "Columns: sequence" + TraceColumns(traces) + " (successful evaluations, completion order).";
  for (std::size_t k = 0; k < cal.evaluations.size(); ++k) {
    const Evaluation& e = cal.evaluations[k];
    if (!e.ok || !std::isfinite(e.objective)) continue;
    f.data += std::to_string(e.sequence);
    for (const auto& t : traces) f.data += fmt::format(" {}", Dat(t.value[k]));
    f.data += "\n";
  }
  PanelGrid grid;
  grid.x_label = kEvaluationAxis;
  grid.row_heights = {1.0};
  const auto [x0, x1] = AxisRange(static_cast<double>(cal.evaluations.front().sequence),
                                  static_cast<double>(cal.evaluations.back().sequence), false);
  grid.settings = fmt::format("set grid\nset xrange [{}:{}]\n", Dat(std::min(x0, x1 - 1.0)), Dat(std::max(x1, x0 + 1.0)));
  grid.legend = {{kTraceStyle, "value at each evaluation"}, {kFittedStyle, "final value"}, {kBandStyle, "± 1σ"}};
  for (std::size_t i = 0; i < traces.size(); ++i) {
    const FittedTrace& t = traces[i];
    Panel p;
    p.y_label = ParameterAxis(t.name);
    p.title = ParameterLabel(t.name) + (t.fit ? " = " + PlusMinus(t.fit->value, t.fit->std) : std::string(" (σ not stored)"));
    if (t.fit) {
      const double v = t.fit->value, sd = t.fit->std;
      if (std::isfinite(sd) && sd > 0.0)
        p.settings += fmt::format("set object 1 rect from graph 0, first {} to graph 1, first {} fc rgb '#d62728' fs "
                                  "transparent solid 0.15 noborder behind\n",
                                  Dat(v - sd), Dat(v + sd));
      p.settings += fmt::format("set arrow 1 from graph 0, first {0} to graph 1, first {0} nohead lw 2 dt 2 "
                                "lc rgb '#d62728' front\n",
                                Dat(v));
      // The band stays in view with the points.
      double lo = v - (std::isfinite(sd) ? sd : 0.0), hi = v + (std::isfinite(sd) ? sd : 0.0);
      for (double x : t.value)
        if (std::isfinite(x)) lo = std::min(lo, x), hi = std::max(hi, x);
      const auto [y0, y1] = AxisRange(lo, hi, false);
      p.settings += fmt::format("set yrange [{}:{}]\n", Dat(y0), Dat(y1));
    }
    p.plot = fmt::format("plot datafile using 1:{} {} notitle\n", i + 2, kTraceStyle);
    grid.cells.push_back({p});
  }
  f.width_px = 1000;
  f.height_px = static_cast<int>(100 + 230 * traces.size());
  f.body = MultiPanelPlot(grid, f.width_px, f.height_px);
  f.caption = Escape(
      "One panel per fitted quantity: its value at each successful evaluation (mechanical parameters as the search "
      "set them, λ as projected out at that point) and the final value with its ± 1σ band from "
      "calibration/summary.json (σ: the larger of the Jacobian and the response-surface estimate).");
  return f;
}

// The corner plot: every pair of fitted quantities over the evaluated points, coloured by the
// objective, with the fit ± 1σ and the 1σ covariance ellipse; the diagonal the objective against
// each quantity with the profile its σ implies.
FigureSpec CornerFigure(const CalibrationResult& cal, const std::vector<FittedTrace>& traces) {
  const std::size_t p = traces.size();
  FigureSpec f;
  f.id = "fig7_parameter_corner";
  f.section = "calibration";
  f.title = p == 1 ? "Objective against the one fitted quantity" : "Pairs of the fitted quantities (corner plot)";
  f.columns = "Block 0: sequence objective" + TraceColumns(traces) +
              " (successful evaluations); then for each pair (row > column, row-major) a block with the fit "
              "(x y σx σy) and one with its 1σ ellipse (x y).";
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (std::size_t k = 0; k < cal.evaluations.size(); ++k) {
    const Evaluation& e = cal.evaluations[k];
    if (!e.ok || !std::isfinite(e.objective)) continue;
    lo = std::min(lo, e.objective);
    hi = std::max(hi, e.objective);
    f.data += fmt::format("{} {}", e.sequence, Dat(e.objective));
    for (const auto& t : traces) f.data += fmt::format(" {}", Dat(t.value[k]));
    f.data += "\n";
  }
  f.data += "\n\n";
  const bool log = lo > 0.0 && hi / lo > 10.0;
  // Each quantity's axis: the evaluated values and the fit ± 2σ.
  std::vector<std::pair<double, double>> range(p);
  for (std::size_t i = 0; i < p; ++i) {
    double a = std::numeric_limits<double>::infinity(), b = -a;
    for (double x : traces[i].value)
      if (std::isfinite(x)) a = std::min(a, x), b = std::max(b, x);
    if (const auto* fit = traces[i].fit; fit && std::isfinite(fit->std)) {
      a = std::min(a, fit->value - 2.0 * fit->std);
      b = std::max(b, fit->value + 2.0 * fit->std);
    }
    range[i] = std::isfinite(a) ? AxisRange(a, b, false) : std::pair<double, double>{0.0, 1.0};
  }
  const calibration::Correlation& corr = cal.summary->correlation;
  PanelGrid grid;
  grid.columns = static_cast<int>(p);
  grid.row_heights = {1.0};
  for (const auto& t : traces) grid.column_labels.push_back(ParameterAxis(t.name));
  grid.settings = "set grid\nset palette defined (0 '#440154', 1 '#3b528b', 2 '#21918c', 3 '#5ec962', 4 '#fde725')\n" +
                  fmt::format("set cbrange [{}:{}]\n{}", Dat(lo), Dat(hi > lo ? hi : lo + 1.0),
                              log ? "set logscale cb\n" : "") +
                  "set colorbox user origin screen 0.86, screen 0.55 size screen 0.025, screen 0.35\n";
  const std::string point_style = "with points pt 7 ps 0.8 lc palette";
  const std::string fit_style = "with xyerrorbars pt 6 ps 1.6 lw 2 lc rgb '#d62728'";
  const std::string ellipse_style = "with lines lw 2 lc rgb '#d62728'";
  const std::string interval_style = "with filledcurves fc rgb '#d62728' fs transparent solid 0.12 noborder";
  if (p == 1)
    grid.legend = {{"with points pt 7 ps 0.8 lc rgb '#21918c'", "evaluated point"},
                   {interval_style, "± 1σ interval"},
                   {ellipse_style, "profile χ²_min + ((x − x̂)/σ)²"}};
  else
    grid.legend = {{"with points pt 7 ps 0.8 lc rgb '#21918c'", "evaluated point (pairs: colour is the objective)"},
                   {fit_style, "fit ± 1σ"},
                   {ellipse_style, "1σ covariance ellipse; diagonal: profile χ²_min + ((x − x̂)/σ)²"},
                   {interval_style, "± 1σ interval"}};
  int block = 1, ellipses = 0;
  const double chi2_min = cal.summary->objective;
  for (std::size_t i = 0; i < p; ++i)
    for (std::size_t j = 0; j < p; ++j) {
      Panel panel;
      const FittedTrace& row = traces[i];
      const FittedTrace& col = traces[j];
      if (j == 0) panel.y_label = i == 0 ? kObjectiveAxis : ParameterAxis(row.name);
      // A few round ticks: a narrow cell has no room for gnuplot's default count.
      auto ticks = [&](const char* axis, std::size_t k) {
        return fmt::format("set {}tics {}\n", axis, Dat(RoundStep((range[k].second - range[k].first) / 4.0)));
      };
      std::string settings =
          fmt::format("set xrange [{}:{}]\n", Dat(range[j].first), Dat(range[j].second)) + ticks("x", j);
      if (j > i) {
        grid.cells.push_back({panel});  // the upper triangle stays empty
        continue;
      }
      if (i == j) {
        panel.title = "objective against " + ParameterLabel(row.name);
        std::string plot = fmt::format("plot datafile index 0 using {}:2 with points pt 7 ps 0.8 lc rgb '#21918c' notitle",
                                       i + 3);
        if (log) settings += "set logscale y\n";
        else settings += "unset logscale y\n";
        if (row.fit && std::isfinite(row.fit->std) && row.fit->std > 0.0) {
          const double v = row.fit->value, sd = row.fit->std;
          settings += fmt::format("set object 1 rect from first {}, graph 0 to first {}, graph 1 fc rgb '#d62728' fs "
                                  "transparent solid 0.12 noborder behind\n",
                                  Dat(v - sd), Dat(v + sd));
          plot += fmt::format(", \\\n     {} + ((x - {}) / {})**2 {} notitle", Dat(chi2_min), Dat(v), Dat(sd),
                              ellipse_style);
        }
        panel.settings = settings + "set samples 200\n";
        panel.plot = plot + "\n";
        grid.cells.push_back({panel});
        continue;
      }
      settings += fmt::format("unset logscale y\nset yrange [{}:{}]\n", Dat(range[i].first), Dat(range[i].second)) +
                  ticks("y", i);
      std::string plot = fmt::format("plot datafile index 0 using {}:{}:2 {} notitle", j + 3, i + 3, point_style);
      if (row.fit && col.fit) {
        f.data += GnuplotComment(fmt::format("block {}: fit of {} (x) and {} (y) with their σ", block, col.name, row.name));
        f.data += fmt::format("{} {} {} {}\n\n\n", Dat(col.fit->value), Dat(row.fit->value), Dat(col.fit->std),
                              Dat(row.fit->std));
        plot += fmt::format(", \\\n     datafile index {} using 1:2:3:4 {} notitle", block++, fit_style);
        const double r = StoredCorrelation(corr, col.name, row.name);
        if (std::isfinite(r) && std::isfinite(col.fit->std) && std::isfinite(row.fit->std)) {
          // x = x̂ + σx cos t, y = ŷ + σy (r cos t + √(1 − r²) sin t): the covariance's Cholesky factor.
          f.data += GnuplotComment(fmt::format("block {}: 1σ ellipse of {} (x) and {} (y), correlation {}", block,
                                               col.name, row.name, Num(r, 4)));
          for (int k = 0; k <= 100; ++k) {
            const double t = 2.0 * std::numbers::pi * k / 100.0;
            const double rc = std::clamp(r, -1.0, 1.0);
            f.data += fmt::format("{} {}\n", Dat(col.fit->value + col.fit->std * std::cos(t)),
                                  Dat(row.fit->value + row.fit->std * (rc * std::cos(t) + std::sqrt(1.0 - rc * rc) * std::sin(t))));
          }
          f.data += "\n\n";
          plot += fmt::format(", \\\n     datafile index {} using 1:2 {} notitle", block++, ellipse_style);
          ++ellipses;
        }
      }
      if (i + 1 == p && j + 1 == i)  // the colour bar's label, once (gnuplot's SVG drops cblabel)
        settings += fmt::format("set label 2001 {} at screen 0.94, screen 0.725 center rotate by 90\n",
                                GnuplotQuote(kObjectiveAxis));
      panel.settings = settings;
      panel.plot = plot + "\n";
      grid.cells.push_back({panel});
    }
  f.width_px = static_cast<int>(std::min<std::size_t>(1100, 160 + 300 * p));
  f.height_px = static_cast<int>(std::min<std::size_t>(1000, 130 + 280 * p));
  if (p == 1) {
    // No colour bar without pairs.
    grid.settings += "unset colorbox\n";
    f.width_px = 800;
    f.height_px = 480;
  }
  f.body = MultiPanelPlot(grid, f.width_px, f.height_px);
  std::string failed_note;
  const std::size_t failed = static_cast<std::size_t>(std::count_if(
      cal.evaluations.begin(), cal.evaluations.end(), [](const Evaluation& e) { return !e.ok || !std::isfinite(e.objective); }));
  if (failed > 0) failed_note = fmt::format(" {} failed evaluations (penalised) are left out.", failed);
  const std::string diagonal =
      "the objective of each evaluation against the quantity, with the ± 1σ interval shaded and the profile "
      "χ²_min + ((x − x̂)/σ)² that the stated σ implies";
  if (p == 1)
    f.caption = Escape(fmt::format(
        "One fitted quantity ({}), so there are no pairs to draw: {}.{}", ParameterLabel(traces[0].name), diagonal,
        failed_note));
  else
    f.caption = Escape(fmt::format(
        "Below the diagonal: every pair of fitted quantities at the successful evaluations, coloured by the objective{}, "
        "with the fit ± 1σ and {}. Diagonal: {}.{}",
        log ? " (logarithmic colour scale)" : "",
        ellipses > 0 ? "the 1σ covariance ellipse from the stored σ and correlation"
                     : "no covariance ellipse (summary.json stores no correlation of the pair)",
        diagonal, failed_note));
  return f;
}

}  // namespace

Section CalibrationSection(const JobResults& job) {
  Section s;
  s.record = {"calibration", "Calibration: convergence and parameter uncertainty", false, {}};
  s.html = SectionOpen(s.record.id, s.record.title);
  const CalibrationResult& cal = job.calibration;
  const std::optional<calibration::SummaryFile>& sum = cal.summary;
  if (!sum && cal.evaluations.empty()) {
    s.record.missing.push_back("calibration: " + cal.summary_error);
    s.html += NotAvailable(s.record.missing.back()) + "</section>\n";
    return s;
  }
  s.record.available = true;
  auto missing = [&](const std::string& reason) {
    s.record.missing.push_back(reason);
    s.html += NotAvailable(reason);
  };
  if (sum) {
    Table t;
    t.id = "calibration-summary";
    t.header = {"status", "objective", "evaluations", "new", "cached", "failed", "wall time [s]", "λ mode"};
    t.rows.push_back({Escape(sum->status), Value(sum->objective), Value(sum->evaluations), Value(sum->new_evaluations),
                      Value(sum->cached_evaluations), Value(sum->failed_evaluations), Value(sum->wall_s),
                      Escape(sum->lambda_mode)});
    s.html += t.Html();
    Table best;
    best.id = "calibration-best";
    best.header = {"parameter", "best value"};
    for (const auto& [name, value] : sum->best) best.rows.push_back({Escape(ParameterLabel(name)), Value(value)});
    if (!best.rows.empty()) s.html += best.Html();
  } else {
    missing("calibration summary: " + cal.summary_error);
  }

  if (cal.evaluations.empty()) {
    missing("convergence: " + cal.log_error);
  } else if (std::string why; auto f = ConvergenceFigure(cal, &why)) {
    s.html += FigurePlaceholder(f->id);
    s.figures.push_back(std::move(*f));
  } else {
    missing(why);
  }

  // Parameter uncertainty (calibration::ParameterStd by name) and the fitted quantities' traces.
  if (sum && !sum->uncertainty.empty()) {
    Table t;
    t.id = "calibration-uncertainty";
    t.header = {"fitted", "unit", "value", "σ", "σ scaled", "relative σ [%]", "model windows' part of σ"};
    for (const auto& [name, u] : sum->uncertainty) {
      const bool lambda = name == "lambda" || name.rfind("lambda_", 0) == 0;
      t.rows.push_back({Escape(ParameterLabel(name)), Escape(ParameterUnit(name)), Num(u.value), Num(u.std),
                        Num(u.std_scaled),
                        std::abs(u.value) > 0.0 ? Num(100.0 * u.std / std::abs(u.value), 4) : std::string("—"),
                        lambda ? Num(u.window_std) : std::string("—")});
    }
    s.html += t.Html();
    s.html += fmt::format("<p>σ: the larger of the Jacobian ((JᵀJ)⁻¹ at the optimum) and the response-surface "
                          "estimate; σ scaled: times sqrt(max(1, χ²/dof)). Model windows' part: the DEM windows' "
                          "own error in λ that σ holds (each window is one realisation of the flow, and λ scales "
                          "its heat source), the larger of the packings' spread (or one window's blocked error) "
                          "and the scatter of λ over the evaluations.{}</p>\n",
                          sum->uncertainty_valid ? ""
                                                 : " The stored uncertainty is flagged as not valid "
                                                   "(uncertainty_valid = false).");
  } else {
    missing(sum ? "parameter uncertainty: calibration/summary.json holds none (\"uncertainty\" is empty)"
                : "parameter uncertainty: " + cal.summary_error);
  }
  const std::vector<FittedTrace> traces = FittedTraces(cal);
  if (cal.evaluations.empty()) {
    // Said above (convergence).
  } else if (traces.empty()) {
    missing(sum ? "parameter traces: the log names no fitted parameter and λ is not fitted (lambda_mode = " +
                      sum->lambda_mode + ")"
                : "parameter traces: without calibration/summary.json the log's λ cannot be named");
  } else if (std::none_of(cal.evaluations.begin(), cal.evaluations.end(),
                          [](const Evaluation& e) { return e.ok && std::isfinite(e.objective); })) {
    // Said above (convergence: every evaluation failed).
  } else {
    if (std::count_if(cal.evaluations.begin(), cal.evaluations.end(),
                      [](const Evaluation& e) { return e.ok && std::isfinite(e.objective); }) > 1) {
      FigureSpec traced = TraceFigure(cal, traces);
      s.html += FigurePlaceholder(traced.id);
      s.figures.push_back(std::move(traced));
    } else {
      // Nothing is missing: one evaluation simply has no trace; the profile below shows the fit.
      s.html += "<p>One evaluation: no trace of the fitted quantities over the evaluations to draw.</p>\n";
    }
    if (sum) {
      FigureSpec corner = CornerFigure(cal, traces);
      s.html += FigurePlaceholder(corner.id);
      s.figures.push_back(std::move(corner));
    } else {
      missing("corner plot: calibration/summary.json is needed for the fit and its σ: " + cal.summary_error);
    }
  }
  if (!sum) {
    s.html += "</section>\n";
    return s;
  }
  // Correlation matrix as a coloured table.
  const calibration::Correlation& corr = sum->correlation;
  if (!corr.names.empty() && corr.matrix.size() == corr.names.size()) {
    Table ct;
    ct.id = "calibration-correlation";
    ct.css_class = "data corr";
    ct.header = {"correlation"};
    for (const auto& n : corr.names) ct.header.push_back(Escape(ParameterLabel(n)));
    for (std::size_t i = 0; i < corr.matrix.size(); ++i) {
      std::vector<std::string> row = {Escape(ParameterLabel(corr.names[i]))};
      const std::vector<double>& line = corr.matrix[i];
      for (std::size_t j = 0; j < corr.names.size(); ++j) {
        const double r = j < line.size() ? line[j] : std::numeric_limits<double>::quiet_NaN();
        const int shade = std::isfinite(r) ? static_cast<int>(255 - 150 * std::min(1.0, std::abs(r))) : 255;
        const std::string colour = r >= 0 ? fmt::format("rgb({},{},255)", shade, shade)
                                          : fmt::format("rgb(255,{},{})", shade, shade);
        row.push_back(fmt::format("<span class=\"cell\" style=\"background:{}\">{}</span>", colour, Num(r, 3)));
      }
      ct.rows.push_back(std::move(row));
    }
    s.html += ct.Html();
  }
  // Best fit per condition.
  if (!sum->conditions.empty()) {
    Table t;
    t.id = "calibration-conditions";
    t.header = {"condition", "χ²", "RMSE [K]", "points", "λ"};
    for (const auto& [name, fit] : sum->conditions) {
      const auto lambda = sum->lambda.find(name);
      t.rows.push_back({Escape(ConditionLabel(name)), Value(fit.chi2), Value(fit.rmse_K), Value(fit.points),
                        lambda == sum->lambda.end() ? "—" : Value(lambda->second)});
    }
    s.html += "<h3>Best fit per condition</h3>\n" + t.Html();
  }
  if (!sum->warnings.empty()) {
    s.html += "<ul class=\"notes\">\n";
    std::vector<std::string> conditions;
    for (const auto& [name, fit] : sum->conditions) conditions.push_back(name);
    for (const auto& w : sum->warnings) s.html += "<li>" + Escape(WithConditionLabels(w, conditions)) + "</li>\n";
    s.html += "</ul>\n";
  }
  s.html += StoredValuesTable(record::ToJson(*sum), "all stored calibration values");
  s.html += "</section>\n";
  return s;
}

// ---------------------------------------------------------------------------------------------
// Diagnosis.

namespace {

struct DiagnosisCurve {
  std::string condition;
  std::vector<double> time_s, measured_K, std_K, before_K, after_K;
  std::vector<double> model_time_s, model_before_K, model_after_K;  // dense; empty in older files
};

// The before/after curves of diagnosis.json, by condition; *reason says why one cannot be drawn.
std::vector<DiagnosisCurve> DiagnosisCurves(const diagnosis::DiagnosisFile& file, std::string* reason) {
  std::vector<DiagnosisCurve> out;
  for (const auto& [name, c] : file.curves) {
    const std::size_t n = c.time_s.size();
    if (n == 0 || c.measured_K.size() != n || c.baseline_K.size() != n || c.best_K.size() != n) {
      *reason = c.best_K.empty() && n > 0
                    ? fmt::format("diagnosis.json curves of {}: no best_K (no verdict to draw)", name)
                    : fmt::format("diagnosis.json curves of {}: time_s, measured_K, baseline_K and best_K must have "
                                  "the same length",
                                  name);
      continue;
    }
    DiagnosisCurve d{name, c.time_s, c.measured_K, c.std_K, c.baseline_K, c.best_K, {}, {}, {}};
    if (d.std_K.size() != n) d.std_K.assign(n, 0.0);
    const std::size_t m = c.model_time_s.size();
    if (m > 0 && c.baseline_model_K.size() == m && c.best_model_K.size() == m) {
      d.model_time_s = c.model_time_s;
      d.model_before_K = c.baseline_model_K;
      d.model_after_K = c.best_model_K;
    }
    out.push_back(std::move(d));
  }
  if (out.empty() && reason->empty()) *reason = "diagnosis.json \"curves\" is empty";
  return out;
}

std::string ParamsCell(const diagnosis::CandidateResult& candidate) {
  std::string s;
  for (const diagnosis::FittedEffectParameter& p : candidate.params) {
    std::string text = Escape(p.key) + " = " + Value(p.value);
    if (std::isfinite(p.std)) text += " ± " + Value(p.std);
    s += (s.empty() ? "" : "<br/>") + text;
  }
  return s.empty() ? "—" : s;
}

}  // namespace

Section DiagnosisSection(const JobResults& job) {
  Section s;
  s.record = {"diagnosis", "Gap diagnosis: which unmodelled effect explains the residual", false, {}};
  s.html = SectionOpen(s.record.id, s.record.title);
  if (!job.diagnosis.file) {
    s.record.missing.push_back("diagnosis: " + job.diagnosis.error);
    s.html += NotAvailable(s.record.missing.back()) + "</section>\n";
    return s;
  }
  s.record.available = true;
  const diagnosis::DiagnosisSummary& d = job.diagnosis.file->summary;
  const std::string& verdict = d.verdict;
  s.html += fmt::format("<p class=\"verdict\">Verdict: <strong id=\"diagnosis-verdict\">{}</strong> — {}</p>\n",
                        verdict.empty() ? "—" : Escape(verdict), Escape(WithConditionLabels(d.verdict_reason, d.conditions)));

  // The baseline, shared λ over all conditions, then each condition with its own λ fitted alone.
  {
    const diagnosis::CandidateResult& b = d.baseline;
    Table t;
    t.id = "diagnosis-baseline";
    t.header = {"baseline", "RMSE [K]", "χ²", "λ", "AICc", "held-out RMSE [K]"};
    t.rows.push_back({"all conditions, shared λ", Value(b.rmse_K), Value(b.chi2),
                      Value(b.lambda) + (std::isfinite(b.lambda_std) ? " ± " + Value(b.lambda_std) : ""), Value(b.aicc),
                      Value(b.holdout_rmse_K)});
    auto per = [](const std::vector<double>& values, std::size_t c) {
      return c < values.size() ? Value(values[c]) : std::string("—");
    };
    for (std::size_t c = 0; c < d.conditions.size(); ++c)
      t.rows.push_back({Escape(ConditionLabel(d.conditions[c])), per(b.rmse_per_condition, c), per(b.chi2_per_condition, c),
                        per(b.lambda_per_condition, c) + " (alone)", "", per(b.holdout_rmse_per_condition, c)});
    s.html += t.Html();
    s.html += fmt::format("<p>Coefficient of variation of the per-condition λ: {}; RMS measurement noise: {} K.</p>\n",
                          Value(b.lambda_cv), Value(d.noise_rms_K));
  }

  // Worst windows of the baseline residual, shaded on the diagnosis figure.
  struct Window {
    double start_s, end_s;
    std::string signature;
  };
  std::map<std::string, Window> windows;
  for (const diagnosis::ConditionWhere& w : d.where)
    windows[w.condition] = {w.worst_window_start_s, w.worst_window_end_s, w.signature};
  // Before/after curves, or, without them, the measured curves with the worst windows. One panel
  // per condition with one legend above the grid, as Fig. 3.
  const std::string measured_style = fmt::format("with yerrorbars lc rgb '{}' pt 7 ps 0.6", Colour(0));
  const std::string window_style = "with filledcurves fc rgb '#7f7f7f' fs transparent solid 0.15 noborder";
  auto window_of = [&](const std::string& condition) {
    const auto it = windows.find(condition);
    if (it == windows.end()) return std::string();
    return fmt::format("set object 1 rect from {}, graph 0 to {}, graph 1 fc rgb '#7f7f7f' fs transparent solid 0.15 "
                       "noborder behind\n",
                       Dat(it->second.start_s / 60.0), Dat(it->second.end_s / 60.0));
  };
  auto grid_of = [&](std::size_t panels, double last_s) {
    PanelGrid grid;
    grid.columns = GridColumns(panels);
    grid.x_label = "time [min]";
    grid.row_labels = {"temperature rise [K]"};
    grid.row_heights = {1.0};
    grid.settings = "set grid\n" + TimeRangeMinutes(last_s);
    return grid;
  };
  auto size_of = [](FigureSpec* f, const PanelGrid& grid) {
    const std::size_t rows = (grid.cells.size() + static_cast<std::size_t>(grid.columns) - 1) /
                             static_cast<std::size_t>(grid.columns);
    f->width_px = 1200;
    f->height_px = static_cast<int>(90 + 360 * rows);
    f->body = MultiPanelPlot(grid, f->width_px, f->height_px);
  };
  const std::string error_bars =
      "Error bars: ± 1 SD over the repeats, as in Fig. 2 (diagnosis.json std_K). The fits weigh the mean curve by "
      "its own covariance instead (the standard error of the mean, about SD/√n, with the job's floor and the "
      "correlated gain and offset terms), so a model inside the bars can still be a poor fit: χ² is in the tables.";
  std::string reason;
  const std::vector<DiagnosisCurve> curves = DiagnosisCurves(*job.diagnosis.file, &reason);
  if (!curves.empty()) {
    FigureSpec f;
    f.id = "fig8_diagnosis_before_after";
    f.section = s.record.id;
    f.title = "Measured curves with the baseline model and with the winning effect";
    f.columns = "Blocks 2k: time_s measured_K std_K baseline_K best_K (at the readings); blocks 2k+1: time_s "
                "baseline_K best_K (the models on a dense time grid; empty in files without it). One pair per "
                "condition.";
    const std::string effect = verdict.empty() ? "best effect" : verdict;
    const std::string baseline_style = fmt::format("with lines lc rgb '{}' lw 2 dt 2", Colour(1));
    const std::string best_style = fmt::format("with lines lc rgb '{}' lw 2", Colour(2));
    bool all_dense = true;
    double last_s = 0.0;
    std::vector<std::vector<Panel>> cells;
    for (std::size_t k = 0; k < curves.size(); ++k) {
      const DiagnosisCurve& c = curves[k];
      last_s = std::max(last_s, c.time_s.back());
      f.data += GnuplotComment(fmt::format("block {}: {} at the readings", 2 * k, c.condition));
      for (std::size_t i = 0; i < c.time_s.size(); ++i)
        f.data += fmt::format("{} {} {} {} {}\n", Dat(c.time_s[i]), Dat(c.measured_K[i]), Dat(c.std_K[i]),
                              Dat(c.before_K[i]), Dat(c.after_K[i]));
      f.data += "\n\n" + GnuplotComment(fmt::format("block {}: {} models, dense", 2 * k + 1, c.condition));
      const bool dense = !c.model_time_s.empty();
      all_dense = all_dense && dense;
      for (std::size_t i = 0; i < c.model_time_s.size(); ++i)
        f.data += fmt::format("{} {} {}\n", Dat(c.model_time_s[i]), Dat(c.model_before_K[i]), Dat(c.model_after_K[i]));
      if (!dense) f.data += "NaN NaN NaN\n";  // gnuplot needs a block to exist
      f.data += "\n\n";
      // Without the dense models (older files) the lines join the models at the readings.
      const std::size_t model_block = dense ? 2 * k + 1 : 2 * k;
      const int before_col = dense ? 2 : 4, after_col = dense ? 3 : 5;
      Panel p;
      p.title = ConditionLabel(c.condition);
      p.settings = window_of(c.condition);
      p.plot = fmt::format("plot datafile index {0} using ($1/60):2:3 {1} notitle, \\\n"
                           "     datafile index {2} using ($1/60):{3} {4} notitle, \\\n"
                           "     datafile index {2} using ($1/60):{5} {6} notitle\n",
                           2 * k, measured_style, model_block, before_col, baseline_style, after_col, best_style);
      cells.push_back({p});
    }
    PanelGrid grid = grid_of(curves.size(), last_s);
    grid.cells = std::move(cells);
    grid.legend = {{measured_style, "measured, mean ± 1 SD of the repeats"},
                   {baseline_style, "calibrated baseline"},
                   {best_style, "with " + effect}};
    if (!windows.empty()) grid.legend.push_back({window_style, "worst window of the baseline residual"});
    size_of(&f, grid);
    f.caption = Escape(fmt::format(
        "One panel per condition: the measured mean rise (markers), the calibrated baseline (dashed) and the model "
        "with {} (solid), each at its own fitted shared λ, as stored in diagnosis.json{}. {}{}",
        effect,
        all_dense ? ", the models on a dense time grid"
                  : "; this diagnosis.json stores the models at the readings only (written before the dense model "
                    "curves), so the lines join those values",
        error_bars, windows.empty() ? "" : " Shaded: the worst time window of each condition's baseline residual."));
    s.html += FigurePlaceholder(f.id);
    s.figures.push_back(std::move(f));
  } else {
    s.record.missing.push_back("before/after curves: " + reason);
    s.html += NotAvailable(s.record.missing.back());
    // What is stored still locates the gap: the measured curves with the worst windows.
    std::vector<const ExperimentCurve*> measured;
    for (const auto& [condition, w] : windows)
      if (const ExperimentCurve* m = FindMeasured(job, condition)) measured.push_back(m);
    if (!measured.empty()) {
      FigureSpec f;
      f.id = "fig8_diagnosis_where";
      f.section = s.record.id;
      f.title = "Where the gap lies: worst window of the baseline residual on the measured curves";
      f.columns = "Columns: time_s temperature_rise_K std_K (curves.csv); one block (gnuplot index) per condition.";
      double last_s = 0.0;
      std::vector<std::vector<Panel>> cells;
      for (std::size_t k = 0; k < measured.size(); ++k) {
        const ExperimentCurve& c = *measured[k];
        last_s = std::max(last_s, c.time_s.back());
        f.data += GnuplotComment(fmt::format("block {}: {}", k, c.condition));
        for (std::size_t i = 0; i < c.time_s.size(); ++i)
          f.data += fmt::format("{} {} {}\n", Dat(c.time_s[i]), Dat(c.temperature_rise_K[i]), Dat(c.std_K[i]));
        f.data += "\n\n";
        Panel p;
        p.title = fmt::format("{} ({})", ConditionLabel(c.condition), windows[c.condition].signature);
        p.settings = window_of(c.condition);
        p.plot = fmt::format("plot datafile index {} using ($1/60):2:3 {} notitle\n", k, measured_style);
        cells.push_back({p});
      }
      PanelGrid grid = grid_of(measured.size(), last_s);
      grid.cells = std::move(cells);
      grid.legend = {{measured_style, "measured, mean ± 1 SD of the repeats"},
                     {window_style, "worst window of the baseline residual"}};
      size_of(&f, grid);
      f.caption = Escape("Measured mean rise of the diagnosed conditions with the worst time window of the calibrated "
                         "baseline's residual shaded and the residual signature in the panel title, from diagnosis.json "
                         "\"where\" (the model curves themselves are not stored). " + error_bars);
      s.html += FigurePlaceholder(f.id);
      s.figures.push_back(std::move(f));
    }
  }
  // Ranking.
  if (!d.ranking.empty()) {
    Table t;
    t.id = "diagnosis-ranking";
    t.header = {"rank", "effect", "ΔAICc", "held-out RMSE [K]", "RMSE [K]", "gap shrink [%]", "λ",
                "fitted parameters", "flags"};
    for (std::size_t k = 0; k < d.ranking.size(); ++k) {
      const diagnosis::CandidateResult& c = d.ranking[k];
      std::string flags;
      for (const diagnosis::CandidateFlag& f : c.flags)
        flags += (flags.empty() ? "" : "<br/>") + Escape(WithConditionLabels(f.text, d.conditions));
      t.rows.push_back({std::to_string(k + 1), Escape(c.effect), Value(c.delta_aicc), Value(c.holdout_rmse_K),
                        Value(c.rmse_K), Value(c.shrink_percent), Value(c.lambda), ParamsCell(c),
                        flags.empty() ? "—" : flags});
    }
    s.html += "<h3>Ranking of the candidate effects</h3>\n" + t.Html();
  } else {
    s.record.missing.push_back("ranking: diagnosis.json ranks no candidate");
    s.html += NotAvailable(s.record.missing.back());
  }

  // Where the gap lies, per condition.
  if (!d.where.empty()) {
    Table t;
    t.id = "diagnosis-where";
    t.header = {"condition", "signature", "χ²", "points", "p-value", "worst window [min]", "RMS residual/σ there",
                "z source", "z curvature"};
    for (const diagnosis::ConditionWhere& w : d.where) {
      const std::string window = Num(w.worst_window_start_s / 60.0, 4) + " – " + Num(w.worst_window_end_s / 60.0, 4);
      t.rows.push_back({Escape(ConditionLabel(w.condition)), Escape(w.signature), Value(w.chi2), Value(w.points), Value(w.chi2_p_value),
                        window, Value(w.worst_window_rms_sigma), Value(w.z_source), Value(w.z_curvature)});
    }
    s.html += "<h3>Where the gap lies</h3>\n" + t.Html();
  } else {
    s.record.missing.push_back("where: diagnosis.json locates no gap (\"where\" is empty)");
    s.html += NotAvailable(s.record.missing.back());
  }
  if (!d.notes.empty()) {
    s.html += "<ul class=\"notes\">\n";
    for (const auto& n : d.notes) s.html += "<li>" + Escape(WithConditionLabels(n, d.conditions)) + "</li>\n";
    s.html += "</ul>\n";
  }
  // What would tell the verdict's candidates apart (issue 28): the table, then the sentence the
  // section ends with.
  if (!d.next_measurements.empty()) {
    Table t;
    t.id = "diagnosis-next-measurement";
    t.header = {"measurement", "what to do", "expected ΔAICc", "ΔAICc if each is the truth", "note"};
    for (const diagnosis::NextMeasurement& m : d.next_measurements) {
      std::string each;
      for (double v : m.delta_aicc_if_true) each += (each.empty() ? "" : ", ") + Num(v, 3);
      t.rows.push_back({Escape(m.measurement), Escape(WithConditionLabels(m.description, d.conditions)),
                        m.feasible ? Value(m.expected_delta_aicc) : std::string("—"), each.empty() ? "—" : each,
                        m.note.empty() ? "—" : Escape(m.note)});
    }
    s.html += fmt::format("<h3>The next measurement: what would tell {} apart</h3>\n", Escape(d.next_measurements.front().candidates)) +
              t.Html();
  }
  if (!d.next_measurement_text.empty())
    s.html += "<p class=\"next-measurement\" id=\"diagnosis-next\">" +
              Escape(WithConditionLabels(d.next_measurement_text, d.conditions)) + "</p>\n";
  s.html += "</section>\n";
  return s;
}

// ---------------------------------------------------------------------------------------------
// The summary at the top of the page: the answer first, then what it rests on.

namespace {

// The verdict's model: its first member when the verdict is a set.
const diagnosis::CandidateResult* VerdictCandidate(const diagnosis::DiagnosisSummary& d) {
  const std::string& effect = d.members.empty() ? d.verdict : d.members.front().effect;
  for (const diagnosis::CandidateResult& c : d.ranking)
    if (c.effect == effect) return &c;
  return nullptr;
}

// "convection.h_W_m2K = 7.5 ± 0.8 W/(m² K), 2σ profile interval 5.9 – 9.1"
std::string EffectParameterText(const diagnosis::FittedEffectParameter& p) {
  const std::string unit = ParameterUnit(p.key);
  std::string text = p.key + " = " + PlusMinus(p.value, p.std) + (unit == "-" ? "" : " " + unit);
  if (std::isfinite(p.lower_2sigma) && std::isfinite(p.upper_2sigma) && p.upper_2sigma > p.lower_2sigma)
    text += fmt::format(", 2σ profile interval {} – {}", Num(p.lower_2sigma, 4), Num(p.upper_2sigma, 4));
  return text;
}

std::string LambdaText(const diagnosis::CandidateResult& c) { return "λ = " + PlusMinus(c.lambda, c.lambda_std); }

}  // namespace

Section SummarySection(const JobResults& job) {
  Section s;
  s.record = {"summary", "Summary", false, {}};
  s.html = SectionOpen(s.record.id, s.record.title);
  std::string items;
  auto item = [&](const char* id, const char* term, const std::string& html) {
    items += fmt::format("<dt>{}</dt>\n<dd id=\"summary-{}\">{}</dd>\n", term, id, html);
    s.record.available = true;
  };
  auto missing = [&](const char* id, const char* term, const std::string& reason) {
    s.record.missing.push_back(fmt::format("{}: {}", term, reason));
    items += fmt::format("<dt>{}</dt>\n<dd id=\"summary-{}\">{}</dd>\n", term, id, NotAvailable(reason));
  };

  // Synthetic data first of all: every number below then tests the method, not a drum.
  if (job.provenance && job.provenance->origin == DataOrigin::kSynthetic)
    s.html += "<p class=\"banner\" id=\"synthetic-data-warning\">Synthetic data: the measured curves of this job were "
              "made by drumlab's own forward model, not measured on a drum. The verdict and the fitted values test "
              "the method against a known truth; they say nothing about the real experiment.</p>\n";

  const diagnosis::DiagnosisSummary* d = job.diagnosis.file ? &job.diagnosis.file->summary : nullptr;
  const diagnosis::CandidateResult* winner = d ? VerdictCandidate(*d) : nullptr;
  if (!d) {
    missing("verdict", "Verdict", "diagnosis: " + job.diagnosis.error);
    missing("gap", "Gap before → after", "diagnosis: " + job.diagnosis.error);
  } else {
    const std::string reason = Escape(WithConditionLabels(d->verdict_reason, d->conditions));
    std::string verdict;
    switch (d->verdict_kind) {
      case diagnosis::VerdictKind::kEffect: {
        std::string params;
        if (winner)
          for (const diagnosis::FittedEffectParameter& p : winner->params)
            params += (params.empty() ? "" : "; ") + Escape(EffectParameterText(p));
        verdict = fmt::format("<strong>{}</strong> explains the gap{} — {}", Escape(d->verdict),
                              params.empty() ? "" : ": " + params, reason);
        break;
      }
      case diagnosis::VerdictKind::kIndistinguishable: {
        std::string members;
        for (const diagnosis::VerdictMember& m : d->members)
          members += (members.empty() ? "" : "; ") + Escape(m.text);
        verdict = fmt::format("<strong>{}</strong>: the data do not tell these apart ({}) — {}", Escape(d->verdict),
                              members, reason);
        break;
      }
      case diagnosis::VerdictKind::kNoGap: verdict = "<strong>no gap</strong> to explain — " + reason; break;
      case diagnosis::VerdictKind::kUnexplained:
        verdict = "<strong>unexplained</strong>: no candidate effect explains the gap — " + reason +
                  (d->partial.empty() ? std::string()
                                      : fmt::format(" Partly: {} removes {} % of it.", Escape(d->partial),
                                                    Num(d->partial_shrink_percent, 3)));
        break;
      case diagnosis::VerdictKind::kEnergy:
        verdict = "<strong>energy bound</strong>: the measured heating needs more heat than the drive delivers — " +
                  reason;
        break;
    }
    item("verdict", "Verdict", verdict);
    const diagnosis::CandidateResult& b = d->baseline;
    if (winner)
      item("gap", "Gap before → after",
           Escape(fmt::format("RMSE {} K → {} K, χ² {} → {} (calibrated baseline → with {}, each at its fitted shared "
                              "λ; RMS measurement noise {} K)",
                              Num(b.rmse_K, 4), Num(winner->rmse_K, 4), Num(b.chi2, 4), Num(winner->chi2, 4),
                              winner->effect, Num(d->noise_rms_K, 3))));
    else
      item("gap", "Gap before → after",
           Escape(fmt::format("RMSE {} K, χ² {} (the calibrated baseline; no effect was chosen, so there is no "
                              "after; RMS measurement noise {} K)",
                              Num(b.rmse_K, 4), Num(b.chi2, 4), Num(d->noise_rms_K, 3))));
  }

  // λ: as calibrated, and as the diagnosis refits it with the baseline and with the verdict.
  const std::optional<calibration::SummaryFile>& cal = job.calibration.summary;
  std::string lambda;
  if (cal)
    for (const auto& [name, u] : cal->uncertainty)
      if (name == "lambda" || name.rfind("lambda_", 0) == 0)
        lambda += (lambda.empty() ? "calibration: " : "; ") + ParameterLabel(name) + " = " + PlusMinus(u.value, u.std);
  if (cal && cal->lambda_mode == "fixed") lambda += (lambda.empty() ? "" : "; ") + std::string("calibration: λ held fixed");
  if (d)
    lambda += fmt::format("{}diagnosis: {} (baseline){}", lambda.empty() ? "" : "; ", LambdaText(d->baseline),
                          winner ? fmt::format(" → {} (with {})", LambdaText(*winner), winner->effect) : std::string());
  if (lambda.empty())
    missing("lambda", "λ", "neither calibration/summary.json nor diagnosis.json is readable (" +
                               job.calibration.summary_error + "; " + job.diagnosis.error + ")");
  else
    item("lambda", "λ", Escape(lambda));

  // What was fitted, and what was held.
  if (!cal) {
    missing("fitted", "Fitted", "calibration: " + job.calibration.summary_error);
  } else {
    std::string fitted;
    for (const auto& [name, u] : cal->uncertainty) {
      const std::string unit = ParameterUnit(name);
      fitted += (fitted.empty() ? "" : "; ") + ParameterLabel(name) + " = " + PlusMinus(u.value, u.std) +
                (unit == "-" ? "" : " " + unit);
    }
    for (const auto& [name, value] : cal->best)
      if (!cal->uncertainty.count(name))
        fitted += (fitted.empty() ? "" : "; ") + ParameterLabel(name) + " = " + Num(value, 4) + " (σ not stored)";
    std::error_code ec;
    const bool drum_stored = std::filesystem::exists(job.dir / "calibration" / "drum.toml", ec);
    const std::string drum = drum_stored ? "the drum configuration (calibration/drum.toml)" : "the drum configuration";
    const std::string held = cal->best.empty()
                                 ? fmt::format("every mechanical parameter (none was fitted), at its value in {}", drum)
                                 : fmt::format("every other parameter, at its value in {}", drum);
    item("fitted", "Fitted",
         Escape(fmt::format("{}{} (calibration status: {}, {}). Held fixed: {}.",
                            fitted.empty() ? "nothing with a stored σ" : fitted,
                            cal->lambda_mode.empty() ? "" : ", λ " + cal->lambda_mode, cal->status,
                            Pluralise(static_cast<std::size_t>(std::max(0, cal->evaluations)), "evaluation"), held)));
  }

  // Where the measured curves came from.
  if (job.provenance) {
    const DataProvenance& p = *job.provenance;
    const std::string origin = p.origin == DataOrigin::kSynthetic  ? "synthetic"
                               : p.origin == DataOrigin::kMeasured ? "measured"
                                                                   : "origin not known to the writer";
    const std::string form = p.form == DataForm::kCameraFiles ? "imported camera files" : "curves";
    item("data", "Data",
         fmt::format("<strong>{}</strong>, {}{}{}", Escape(origin), Escape(form),
                     p.description.empty() ? "" : ": " + Escape(p.description),
                     p.source.empty() ? "" : fmt::format(" (source <code>{}</code>)", Escape(p.source))));
  } else {
    missing("data", "Data",
            job.provenance_error.rfind("no file", 0) == 0
                ? "provenance not recorded: no provenance.json beside curves.csv (written by drumlab synth experiment "
                  "and drumlab reproduce since they record it; a curves.csv alone cannot tell measured from "
                  "synthetic data)"
                : "provenance not readable: " + job.provenance_error);
  }
  s.html += "<dl class=\"summary\">\n" + items + "</dl>\n</section>\n";
  return s;
}

// ---------------------------------------------------------------------------------------------
// Run metadata.

namespace {

// A metadata value at the top level or inside a nested run-info object.
const nlohmann::json* Meta(const nlohmann::json& j, const std::string& key) {
  if (const auto* v = Get(j, key)) return v;
  for (const char* nested : {"metadata", "run", "run_info", "mechanics", "timing"})
    if (const auto* n = Get(j, nested); n && n->is_object())
      if (const auto* v = Get(*n, key)) return v;
  return nullptr;
}

// "simulation of 15 rpm, 800 particles" for a simulation's summary, the label otherwise.
std::string MetadataLabel(const MetadataSource& m) {
  constexpr std::string_view kSimulations = "simulations/";
  if (m.label.rfind(kSimulations, 0) == 0) return "simulation of " + ConditionLabel(m.label.substr(kSimulations.size()));
  return m.label;
}

}  // namespace

Section MetadataSection(const JobResults& job) {
  Section s;
  s.record = {"metadata", "Run metadata: configuration, version, wall times", false, {}};
  s.html = SectionOpen(s.record.id, s.record.title);
  if (job.metadata.empty()) {
    s.record.missing.push_back("no summary.json found in the job directory");
    s.html += NotAvailable(s.record.missing.back());
  } else {
    s.record.available = true;
    Table t;
    t.id = "metadata-table";
    t.header = {"result", "version", "git", "created (UTC)", "wall time [s]", "threads", "particles", "steps",
                "simulated time [s]", "particle steps/s", "energy balance error", "thermal mode", "regime"};
    for (const auto& m : job.metadata) {
      const nlohmann::json& j = m.summary;
      // The whole run's wall time where it is stored (simulate: total_wall_s), else the part stored.
      const nlohmann::json* wall = Meta(j, "total_wall_s");
      if (!wall) wall = Meta(j, "wall_time_s");
      if (!wall) wall = Meta(j, "wall_s");
      t.rows.push_back({Escape(MetadataLabel(m)), Cell(Meta(j, "version")), Cell(Meta(j, "git")), Cell(Meta(j, "created_utc")),
                        Cell(wall), Cell(Meta(j, "threads")), Cell(Meta(j, "particles")), Cell(Meta(j, "steps")),
                        Cell(Meta(j, "simulated_time_s")), Cell(Meta(j, "particle_steps_per_s")),
                        Cell(Meta(j, "energy_balance_relative_error")), Cell(Meta(j, "thermal_mode")),
                        Cell(Meta(j, "regime"))});
    }
    s.html += t.Html();
    for (const auto& m : job.metadata) {
      const auto* config = Get(m.summary, "config");
      std::string text;
      if (config) text = config->is_string() ? config->get<std::string>() : config->dump(2);
      s.html += fmt::format("<details><summary>{}: configuration{}</summary>\n<pre>{}</pre>\n</details>\n",
                            Escape(MetadataLabel(m)), config ? "" : " (not stored)", Escape(text.empty() ? "—" : text));
      s.html += StoredValuesTable(m.summary, MetadataLabel(m) + ": all stored values");
    }
  }
  if (!job.inputs.empty()) {
    s.html += "<h3>Files read</h3>\n<ul class=\"inputs\">\n";
    for (const auto& p : job.inputs) {
      std::error_code ec;
      const auto rel = std::filesystem::relative(p, job.dir, ec);
      s.html += "<li><code>" + Escape(ec ? p.string() : rel.string()) + "</code></li>\n";
    }
    s.html += "</ul>\n";
  }
  s.html += "</section>\n";
  return s;
}

}  // namespace drumlab::reports::internal

#include "sections.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include <fmt/format.h>

#include "drumlab/core/record.h"
#include "drumlab/core/text.h"
#include "drumlab/reports/metrics.h"

namespace drumlab::reports::internal {

namespace {

constexpr const char* kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd",
                                    "#8c564b", "#e377c2", "#17becf", "#7f7f7f", "#bcbd22"};
const char* Colour(std::size_t k) { return kColours[k % (sizeof(kColours) / sizeof(kColours[0]))]; }

// Stack order of Fig. 5: particle-particle mechanisms first, then particle-wall; values are
// indices into the mechanism-major heat series (HeatIndex).
constexpr int kStackOrder[kHeatSeries] = {0, 2, 4, 1, 3, 5};
constexpr const char* kStackColours[kHeatSeries] = {"#08519c", "#4292c6", "#9ecae1",
                                                    "#a63603", "#f16913", "#fdae6b"};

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
// A map of numbers in one cell: "name = value, ...".
std::string Value(const std::map<std::string, double>& values) {
  std::string s;
  for (const auto& [name, v] : values) s += (s.empty() ? "" : ", ") + Escape(name) + " = " + Value(v);
  return s;
}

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
    const std::string title = GnuplotQuote(fmt::format("{} (n={})", c.condition, c.repeats));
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
  for (std::size_t k = 0; k < job.measured.size(); ++k) {
    const ExperimentCurve& c = job.measured[k];
    all.push_back(k);
    f.data += GnuplotComment(fmt::format("block {}: {}", k, c.condition));
    for (std::size_t i = 0; i < c.time_s.size(); ++i)
      f.data += fmt::format("{} {} {}\n", Dat(c.time_s[i]), Dat(c.temperature_rise_K[i]), Dat(c.std_K[i]));
    f.data += "\n\n";
    const double largest = c.std_K.empty() ? 0.0 : *std::max_element(c.std_K.begin(), c.std_K.end());
    t.rows.push_back({Escape(c.condition), Num(c.rpm), std::to_string(c.particles), std::to_string(c.repeats),
                      std::to_string(c.time_s.size()), Num(c.time_s.back() / 60.0, 4),
                      Num(c.temperature_rise_K.back()), Num(c.std_K.back()), Num(largest)});
  }
  const std::string common = "set xlabel 'time [min]'\nset ylabel 'temperature rise [K]'\nset grid\nset key left top\n";
  const Fig2Panels panels = PaperPanels(job.measured);
  std::string layout;
  if (!panels.by_rpm.empty()) {
    f.width_px = 1200;
    f.height_px = 520;
    f.body = "set multiplot layout 1,2\n" + common +
             fmt::format("set title {}\n", GnuplotQuote(fmt::format("(a) {} particles, different speeds", panels.particles))) +
             MeasuredPlot(job.measured, panels.by_rpm) +
             fmt::format("set title {}\n", GnuplotQuote(fmt::format("(b) {} rpm, different particle counts", Num(panels.rpm)))) +
             MeasuredPlot(job.measured, panels.by_particles) + "unset multiplot\n";
    layout = fmt::format(" As in the paper: (a) the speeds at {} particles, (b) the particle counts at {} rpm.",
                         panels.particles, Num(panels.rpm));
  } else {
    f.body = common + MeasuredPlot(job.measured, all);
  }
  const int ddof = job.measured.front().ddof;
  f.caption = Escape(fmt::format(
      "Measured temperature rise of each condition: mean over the repeats (line) and ± 1 sample standard "
      "deviation (ddof = {}) as band{}. n = number of repeats.{}",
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
  std::vector<std::string> missing;
  if (job.measured.empty()) missing.push_back("measured curves: " + job.measured_error);
  if (job.simulations.empty()) missing.push_back("simulations: " + job.simulations_error);
  for (const auto& sim : job.simulations) {
    if (!sim.has_curve()) {
      missing.push_back(fmt::format("{}: {}", sim.condition, sim.curve_error));
      continue;
    }
    const ExperimentCurve* m = FindMeasured(job, sim.condition);
    if (!m) {
      if (!job.measured.empty())
        missing.push_back(fmt::format("{}: no measured curve of this condition in curves.csv", sim.condition));
      continue;
    }
    Pair p{&sim, m, CompareCurves(m->time_s, m->temperature_rise_K, sim.time_s, sim.mean_rise_K)};
    if (p.metrics.points == 0) {
      missing.push_back(fmt::format("{}: simulated and measured curves do not overlap in time", sim.condition));
      continue;
    }
    pairs.push_back(std::move(p));
  }
  s.record.missing = missing;
  if (pairs.empty()) {
    if (missing.empty()) missing.push_back("no simulated condition to compare");
    s.record.missing = missing;
    for (const auto& reason : missing) s.html += NotAvailable(reason);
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
  f.height_px = 680;
  std::string top, bottom;
  Table t;
  t.id = "comparison-metrics";
  t.header = {"condition", "points", "RMSE [K]", "MAE [K]", "max |Δ| [K]", "R²", "bias [K]",
              "measured final [K]", "simulated final [K]"};
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const Pair& p = pairs[k];
    const ExperimentCurve& m = *p.measured;
    f.data += GnuplotComment(fmt::format("block {}: {} measured and residuals", 2 * k, m.condition));
    for (std::size_t i = 0; i < m.time_s.size(); ++i)
      f.data += fmt::format("{} {} {} {} {}\n", Dat(m.time_s[i]), Dat(m.temperature_rise_K[i]), Dat(m.std_K[i]),
                            Dat(p.metrics.simulated_K[i]), Dat(p.metrics.residual_K[i]));
    f.data += "\n\n" + GnuplotComment(fmt::format("block {}: {} simulated", 2 * k + 1, m.condition));
    for (std::size_t i = 0; i < p.sim->time_s.size(); ++i)
      f.data += fmt::format("{} {}\n", Dat(p.sim->time_s[i]), Dat(p.sim->mean_rise_K[i]));
    f.data += "\n\n";
    const bool bars = m.time_s.size() <= 60;
    top += fmt::format("{}datafile index {} using ($1/60):2{} with {} lc rgb '{}' pt 7 ps 0.6 title {}, \\\n",
                       top.empty() ? "plot " : "     ", 2 * k, bars ? ":3" : "", bars ? "yerrorbars" : "points",
                       Colour(k), GnuplotQuote(m.condition + " measured ± 1 SD"));
    top += fmt::format("     datafile index {} using ($1/60):2 with lines lc rgb '{}' lw 2 title {}, \\\n", 2 * k + 1,
                       Colour(k), GnuplotQuote(m.condition + " simulated"));
    bottom += fmt::format("{}datafile index {} using ($1/60):5 with linespoints lc rgb '{}' pt 7 ps 0.5 notitle, \\\n",
                          bottom.empty() ? "plot " : "     ", 2 * k, Colour(k));
    const CurveMetrics& x = p.metrics;
    const double sim_final = p.sim->mean_rise_K.back();
    t.rows.push_back({Escape(m.condition), fmt::format("{}{}", x.points, x.outside ? fmt::format(" ({} outside)", x.outside) : ""),
                      Num(x.rmse_K, 4), Num(x.mae_K, 4), Num(x.max_abs_K, 4), Num(x.r2, 4), Num(x.bias_K, 4),
                      Num(m.temperature_rise_K.back()), Num(sim_final)});
  }
  top.resize(top.size() - 4);
  bottom.resize(bottom.size() - 4);
  f.body = "set multiplot\n"
           "set lmargin 10\nset rmargin 3\n"
           "set origin 0,0.33\nset size 1,0.67\nset bmargin 1\nset format x ''\nset grid\n"
           "set ylabel 'temperature rise [K]'\nset key left top\n" + top + "\n" +
           "set origin 0,0\nset size 1,0.33\nset tmargin 0.5\nset bmargin 3.5\nset format x '%g'\n"
           "set xlabel 'time [min]'\nset ylabel 'measured - simulated [K]'\n"
           "set arrow 1 from graph 0, first 0 to graph 1, first 0 nohead lc rgb 'black' dt 2\n" + bottom + "\n" +
           "unset multiplot\n";
  f.caption = Escape(
      "Top: measured mean rise (markers, ± 1 SD of the repeats) and the stored simulated bed-mean rise (line). "
      "Bottom: residual measured - simulated at the measured times (simulated curve interpolated linearly; "
      "measured points outside the simulated time range are not compared). Table: RMSE, MAE, largest absolute "
      "residual and R² = 1 - SS_res/SS_tot over the compared points.");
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
  for (const auto& reason : missing) s.html += NotAvailable(reason);
  s.html += "</section>\n";
  s.figures.push_back(std::move(f));
  return s;
}

// ---------------------------------------------------------------------------------------------
// Fig. 4: particles coloured by temperature.

Section ParticlesSection(const JobResults& job) {
  Section s;
  s.record = {"particles", "Particles in the drum coloured by temperature (paper Fig. 4)", false, {}};
  s.html = SectionOpen(s.record.id, s.record.title);
  if (job.simulations.empty()) {
    s.record.missing.push_back("simulations: " + job.simulations_error);
    s.html += NotAvailable(s.record.missing.back()) + "</section>\n";
    return s;
  }
  Table t;
  t.id = "particles-table";
  t.header = {"condition", "particles", "snapshot time [min]", "mean T [K]", "min T [K]", "max T [K]",
              "SD of T [K]"};
  std::string body;
  for (const auto& sim : job.simulations) {
    if (!sim.has_particles()) {
      s.record.missing.push_back(fmt::format("{}: {}", sim.condition, sim.particles_error));
      body += NotAvailable(s.record.missing.back());
      continue;
    }
    FigureSpec f;
    f.id = "fig4_particles_" + SafeName(sim.condition);
    f.section = s.record.id;
    f.title = fmt::format("{}: particle temperatures at t = {} min", sim.condition, Num(sim.snapshot_time_s / 60.0, 4));
    f.columns = "Columns: x_m y_m radius_m temperature_K (drum frame, rotation axis along z, projected on the "
                "rotation plane).";
    f.width_px = 760;
    f.height_px = 640;
    const std::size_t n = sim.x_m.size();
    double lo = sim.temperature_K[0], hi = lo, sum = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      f.data += fmt::format("{} {} {} {}\n", Dat(sim.x_m[i]), Dat(sim.y_m[i]), Dat(sim.radius_m[i]),
                            Dat(sim.temperature_K[i]));
      lo = std::min(lo, sim.temperature_K[i]);
      hi = std::max(hi, sim.temperature_K[i]);
      sum += sim.temperature_K[i];
    }
    const double mean = sum / static_cast<double>(n);
    double sq = 0.0;
    for (double v : sim.temperature_K) sq += (v - mean) * (v - mean);
    const double sd = n > 1 ? std::sqrt(sq / static_cast<double>(n - 1)) : 0.0;
    std::string b = "set size ratio -1\nset xlabel 'x [mm]'\nset ylabel 'y [mm]'\n"
                    "set cblabel 'particle temperature [K]'\n"
                    "set palette defined (0 '#440154', 1 '#3b528b', 2 '#21918c', 3 '#5ec962', 4 '#fde725')\n";
    // A uniform bed still needs a colour range gnuplot accepts.
    if (hi - lo < 1e-9) b += fmt::format("set cbrange [{}:{}]\n", Dat(lo - 0.5), Dat(hi + 0.5));
    if (sim.drum_radius_m > 0.0) {
      const double r_mm = sim.drum_radius_m * 1e3;
      b += fmt::format("set xrange [{}:{}]\nset yrange [{}:{}]\n", Dat(-1.05 * r_mm), Dat(1.05 * r_mm),
                       Dat(-1.05 * r_mm), Dat(1.05 * r_mm));
      b += fmt::format("set object 1 circle at 0,0 size {} fs empty border lc rgb 'black' lw 2 front\n", Dat(r_mm));
    }
    b += "plot datafile using ($1*1e3):($2*1e3):($3*1e3):4 with circles lc palette fs solid 1.0 noborder notitle\n";
    f.body = b;
    f.caption = Escape(fmt::format(
        "{}: final stored particle state ({} particles) projected on the rotation plane, circles at the particle "
        "radius, viridis colour scale of the particle temperature.{}",
        sim.condition, n, sim.drum_radius_m > 0.0 ? " Black circle: drum wall." : " Drum diameter not stored."));
    body += FigurePlaceholder(f.id);
    t.rows.push_back({Escape(sim.condition), std::to_string(n), Num(sim.snapshot_time_s / 60.0, 4), Num(mean),
                      Num(lo), Num(hi), Num(sd, 4)});
    s.figures.push_back(std::move(f));
  }
  s.record.available = !s.figures.empty();
  s.html += body + (t.rows.empty() ? std::string() : t.Html()) + "</section>\n";
  return s;
}

// ---------------------------------------------------------------------------------------------
// Fig. 5: relative contribution of each heat-generation mechanism.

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

std::string SeriesLabel(int series) {
  return fmt::format("{} {}", kHeatMechanisms[series / 2], series % 2 == 0 ? "p-p" : "p-w");
}

}  // namespace

Section HeatSection(const JobResults& job) {
  Section s;
  s.record = {"heat", "Heat generation per mechanism, particle-particle against particle-wall (paper Fig. 5)",
              false, {}};
  s.html = SectionOpen(s.record.id, s.record.title);
  if (job.simulations.empty()) {
    s.record.missing.push_back("simulations: " + job.simulations_error);
    s.html += NotAvailable(s.record.missing.back()) + "</section>\n";
    return s;
  }
  Table stored;
  stored.id = "heat-table";
  stored.header = {"condition", "source"};
  for (int k : kStackOrder) stored.header.push_back(Escape(SeriesLabel(k)) + " [J]");
  stored.header.push_back("p-p share");
  stored.header.push_back("p-w share");
  std::string body;
  for (const auto& sim : job.simulations) {
    // Stored totals from summary.json (heat_generated_J), shown as stored.
    const auto totals = StoredHeat(sim.summary, "heat_generated_J");
    if (std::any_of(totals.begin(), totals.end(), [](double v) { return std::isfinite(v); })) {
      double pp = 0.0, pw = 0.0;
      std::vector<std::string> row = {Escape(sim.condition), "summary.json heat_generated_J"};
      for (int k : kStackOrder) row.push_back(Num(totals[static_cast<std::size_t>(k)]));
      for (int k = 0; k < kHeatSeries; ++k)
        if (std::isfinite(totals[static_cast<std::size_t>(k)])) (k % 2 == 0 ? pp : pw) += totals[static_cast<std::size_t>(k)];
      row.push_back(pp + pw > 0.0 ? Num(pp / (pp + pw), 4) : "—");
      row.push_back(pp + pw > 0.0 ? Num(pw / (pp + pw), 4) : "—");
      stored.rows.push_back(std::move(row));
    }
    if (!sim.has_heat()) {
      s.record.missing.push_back(fmt::format("{}: {}", sim.condition, sim.heat_error));
      body += NotAvailable(s.record.missing.back());
      continue;
    }
    const HeatShares shares = ComputeHeatShares(sim.heat_time_s, sim.heat_J);
    if (shares.time_s.empty()) {
      s.record.missing.push_back(fmt::format("{}: the stored heat series are all zero", sim.condition));
      body += NotAvailable(s.record.missing.back());
      continue;
    }
    // Time-series totals (sum over the intervals) beside the summary's totals.
    {
      double pp = 0.0, pw = 0.0;
      std::array<double, kHeatSeries> sum{};
      for (int k = 0; k < kHeatSeries; ++k)
        for (double v : sim.heat_J[static_cast<std::size_t>(k)])
          if (std::isfinite(v) && v > 0.0) sum[static_cast<std::size_t>(k)] += v;
      std::vector<std::string> row = {Escape(sim.condition), "results.h5 series, summed"};
      for (int k : kStackOrder) row.push_back(Num(sum[static_cast<std::size_t>(k)]));
      for (int k = 0; k < kHeatSeries; ++k) (k % 2 == 0 ? pp : pw) += sum[static_cast<std::size_t>(k)];
      row.push_back(Num(pp / (pp + pw), 4));
      row.push_back(Num(pw / (pp + pw), 4));
      stored.rows.push_back(std::move(row));
    }
    FigureSpec f;
    f.id = "fig5_heat_" + SafeName(sim.condition);
    f.section = s.record.id;
    f.title = fmt::format("{}: relative contribution of each heat-generation mechanism", sim.condition);
    std::string names;
    for (int k : kStackOrder) names += " share_" + HeatSeriesName(k);
    std::string cumulative;
    for (int k : kStackOrder) cumulative += " stack_" + HeatSeriesName(k);
    f.columns = "Columns: time_s" + names + cumulative +
                " (share = heat of the series in the interval ending at time_s / heat of all series in it; "
                "stack = running sum of the shares, the last one is 1).";
    f.width_px = 960;
    for (std::size_t i = 0; i < shares.time_s.size(); ++i) {
      f.data += Dat(shares.time_s[i]);
      for (int k : kStackOrder) f.data += fmt::format(" {}", Dat(shares.share[static_cast<std::size_t>(k)][i]));
      double running = 0.0;
      for (int k : kStackOrder) {
        running += shares.share[static_cast<std::size_t>(k)][i];
        f.data += fmt::format(" {}", Dat(running));
      }
      f.data += "\n";
    }
    std::string plot;
    for (int j = 0; j < kHeatSeries; ++j) {
      const std::string lower = j == 0 ? "(0)" : fmt::format("{}", 8 + j - 1);
      plot += fmt::format("{}datafile using ($1/60):{}:{} with filledcurves fc rgb '{}' fs solid 0.9 noborder "
                          "title {}, \\\n",
                          plot.empty() ? "plot " : "     ", lower, 8 + j, kStackColours[j],
                          GnuplotQuote(SeriesLabel(kStackOrder[j])));
    }
    plot += "     datafile using ($1/60):10 with lines lc rgb 'black' lw 1.5 title 'p-p | p-w boundary'\n";
    f.body = "set xlabel 'time [min]'\nset ylabel 'relative contribution [-]'\nset yrange [0:1]\n"
             "set key outside right top\nset grid front\n" + plot;
    f.caption = Escape(fmt::format(
        "{}: share of each mechanism and partner in the heat generated during each stored interval (paper: "
        "\"the ratio of heat generated by a particular mechanism to the sum of all mechanisms\"), stacked: "
        "particle-particle (blues) below the black line, particle-wall (oranges) above it.{}",
        sim.condition,
        shares.dropped > 0 ? fmt::format(" {} without any heat left out.", Pluralise(static_cast<std::size_t>(shares.dropped), "interval"))
                           : std::string()));
    body += FigurePlaceholder(f.id);
    s.figures.push_back(std::move(f));
  }
  s.record.available = !s.figures.empty() || !stored.rows.empty();
  s.html += body + (stored.rows.empty() ? std::string() : stored.Html()) + "</section>\n";
  return s;
}

// ---------------------------------------------------------------------------------------------
// Calibration: convergence and parameter uncertainty.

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
  if (sum) {
    Table t;
    t.id = "calibration-summary";
    t.header = {"status", "objective", "evaluations", "new", "cached", "failed", "wall time [s]", "lambda"};
    t.rows.push_back({Escape(sum->status), Value(sum->objective), Value(sum->evaluations), Value(sum->new_evaluations),
                      Value(sum->cached_evaluations), Value(sum->failed_evaluations), Value(sum->wall_s),
                      Value(sum->lambda)});
    s.html += t.Html();
    Table best;
    best.id = "calibration-best";
    best.header = {"parameter", "best value"};
    for (const auto& [name, value] : sum->best) best.rows.push_back({Escape(name), Value(value)});
    if (!best.rows.empty()) s.html += best.Html();
  } else {
    s.record.missing.push_back("calibration summary: " + cal.summary_error);
    s.html += NotAvailable(s.record.missing.back());
  }

  // Convergence from the evaluation log.
  if (!cal.evaluations.empty()) {
    FigureSpec f;
    f.id = "fig6_calibration_convergence";
    f.section = s.record.id;
    f.title = "Calibration convergence";
    f.columns = "Columns: sequence objective best_so_far (successful evaluations of the log, completion order).";
    double best = std::numeric_limits<double>::infinity();
    bool positive = true;
    int failed = 0, used = 0;
    for (const auto& e : cal.evaluations) {
      if (!e.ok || !std::isfinite(e.objective)) {
        ++failed;
        continue;
      }
      best = std::min(best, e.objective);
      positive = positive && e.objective > 0.0;
      f.data += fmt::format("{} {} {}\n", e.sequence, Dat(e.objective), Dat(best));
      ++used;
    }
    if (used == 0) {
      s.record.missing.push_back("convergence: every logged evaluation failed");
      s.html += NotAvailable(s.record.missing.back());
    } else {
      f.body = std::string("set xlabel 'evaluation (completion order)'\nset ylabel 'objective (chi-square)'\n") +
               (positive ? "set logscale y\n" : "") + "set grid\nset key right top\n"
               "plot datafile using 1:2 with points pt 7 ps 0.6 lc rgb '#7f7f7f' title 'evaluation', \\\n"
               "     datafile using 1:3 with steps lw 2 lc rgb '#d62728' title 'best so far'\n";
      f.caption = Escape(fmt::format("Objective of each evaluation in the log {} ({} used{}) and the best value so far.",
                                     cal.log_path.filename().string(), used,
                                     failed ? fmt::format(", {} failed left out", failed) : std::string()));
      s.html += FigurePlaceholder(f.id);
      s.figures.push_back(std::move(f));
    }
  } else {
    s.record.missing.push_back("convergence: " + cal.log_error);
    s.html += NotAvailable(s.record.missing.back());
  }

  // Parameter uncertainty (calibration::ParameterStd by name).
  struct Uncertain {
    std::string name;
    double value, std, std_scaled;
  };
  std::vector<Uncertain> params;
  if (sum)
    for (const auto& [name, u] : sum->uncertainty) params.push_back({name, u.value, u.std, u.std_scaled});
  if (!params.empty()) {
    Table t;
    t.id = "calibration-uncertainty";
    t.header = {"parameter", "value", "SD", "SD scaled", "relative SD [%]"};
    FigureSpec f;
    f.id = "fig7_parameter_uncertainty";
    f.section = s.record.id;
    f.title = "Parameter uncertainty";
    f.columns = "Columns: index name value std std_scaled relative_std_percent relative_std_scaled_percent.";
    f.height_px = 460;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (std::size_t k = 0; k < params.size(); ++k) {
      const Uncertain& p = params[k];
      const double rel = std::abs(p.value) > 0.0 ? 100.0 * p.std / std::abs(p.value) : nan;
      const double rel_s = std::abs(p.value) > 0.0 ? 100.0 * p.std_scaled / std::abs(p.value) : nan;
      t.rows.push_back({Escape(p.name), Num(p.value), Num(p.std), Num(p.std_scaled), Num(rel, 4)});
      f.data += fmt::format("{} \"{}\" {} {} {} {} {}\n", k, SafeName(p.name), Dat(p.value), Dat(p.std),
                            Dat(p.std_scaled), Dat(rel), Dat(rel_s));
    }
    // Headroom above the tallest bar (gnuplot's autoscale can end exactly at it).
    double tallest = 0.0;
    for (const Uncertain& p : params)
      if (std::abs(p.value) > 0.0)
        tallest = std::max({tallest, 100.0 * p.std / std::abs(p.value), 100.0 * p.std_scaled / std::abs(p.value)});
    const std::string y_range =
        tallest > 0.0 && std::isfinite(tallest) ? fmt::format("set yrange [0:{}]\n", Dat(1.15 * tallest)) : "set yrange [0:*]\n";
    const bool valid = sum->uncertainty_valid;
    f.body = "set style data histograms\nset style histogram clustered gap 1\nset style fill solid 0.8 noborder\n"
             "set ylabel 'relative standard deviation [%]'\n" + y_range + "set grid ytics\nset key left top\n"
             "set xtics rotate by -20\n"
             "plot datafile using 6:xtic(2) lc rgb '#1f77b4' title 'SD from the measured std', \\\n"
             "     datafile using 7 lc rgb '#ff7f0e' title 'SD scaled by sqrt(chi2/dof)'\n";
    f.caption = Escape(std::string("Standard deviation of each fitted parameter relative to its value, from the "
                                   "Jacobian at the optimum ((JᵀJ)⁻¹), unscaled and scaled by sqrt(max(1, χ²/dof)).") +
                       (valid ? "" : " The stored uncertainty is flagged as not valid (uncertainty_valid = false)."));
    s.html += FigurePlaceholder(f.id) + t.Html();
    s.figures.push_back(std::move(f));
  } else {
    s.record.missing.push_back(sum ? "parameter uncertainty: calibration/summary.json holds none (\"uncertainty\" is empty)"
                                   : "parameter uncertainty: " + cal.summary_error);
    s.html += NotAvailable(s.record.missing.back());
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
    for (const auto& n : corr.names) ct.header.push_back(Escape(n));
    for (std::size_t i = 0; i < corr.matrix.size(); ++i) {
      std::vector<std::string> row = {Escape(corr.names[i])};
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
      t.rows.push_back({Escape(name), Value(fit.chi2), Value(fit.rmse_K), Value(fit.points),
                        lambda == sum->lambda.end() ? "—" : Value(lambda->second)});
    }
    s.html += "<h3>Best fit per condition</h3>\n" + t.Html();
  }
  if (!sum->warnings.empty()) {
    s.html += "<ul class=\"notes\">\n";
    for (const auto& w : sum->warnings) s.html += "<li>" + Escape(w) + "</li>\n";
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
    DiagnosisCurve d{name, c.time_s, c.measured_K, c.std_K, c.baseline_K, c.best_K};
    if (d.std_K.size() != n) d.std_K.assign(n, 0.0);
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
                        verdict.empty() ? "—" : Escape(verdict), Escape(d.verdict_reason));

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
      t.rows.push_back({Escape(d.conditions[c]), per(b.rmse_per_condition, c), per(b.chi2_per_condition, c),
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
  auto shade = [&](const std::string& condition, std::size_t k) {
    const auto it = windows.find(condition);
    if (it == windows.end()) return std::string();
    return fmt::format("set object {} rect from {}, graph 0 to {}, graph 1 fc rgb '{}' fs transparent solid 0.10 "
                       "noborder behind\n",
                       k + 1, Dat(it->second.start_s / 60.0), Dat(it->second.end_s / 60.0), Colour(k));
  };
  const std::string shading_note =
      windows.empty() ? std::string() : " Shaded: the worst time window of each condition's baseline residual.";

  // Before/after curves, or, without them, the measured curves with the worst windows.
  std::string reason;
  const std::vector<DiagnosisCurve> curves = DiagnosisCurves(*job.diagnosis.file, &reason);
  if (!curves.empty()) {
    FigureSpec f;
    f.id = "fig8_diagnosis_before_after";
    f.section = s.record.id;
    f.title = "Measured curves with the baseline model and with the winning effect";
    f.columns = "Columns: time_s measured_K std_K baseline_K best_K; one block (gnuplot index) per condition.";
    std::string plot, objects;
    for (std::size_t k = 0; k < curves.size(); ++k) {
      const DiagnosisCurve& c = curves[k];
      objects += shade(c.condition, k);
      f.data += GnuplotComment(fmt::format("block {}: {}", k, c.condition));
      for (std::size_t i = 0; i < c.time_s.size(); ++i)
        f.data += fmt::format("{} {} {} {} {}\n", Dat(c.time_s[i]), Dat(c.measured_K[i]), Dat(c.std_K[i]),
                              Dat(c.before_K[i]), Dat(c.after_K[i]));
      f.data += "\n\n";
      plot += fmt::format("{}datafile index {} using ($1/60):2:3 with yerrorbars lc rgb '{}' pt 7 ps 0.5 title {}, \\\n",
                          plot.empty() ? "plot " : "     ", k, Colour(k), GnuplotQuote(c.condition + " measured"));
      plot += fmt::format("     datafile index {} using ($1/60):4 with lines lc rgb '{}' lw 1.5 dt 2 title {}, \\\n", k,
                          Colour(k), GnuplotQuote(c.condition + " baseline"));
      plot += fmt::format("     datafile index {} using ($1/60):5 with lines lc rgb '{}' lw 2 title {}, \\\n", k,
                          Colour(k), GnuplotQuote(c.condition + " with " + (verdict.empty() ? "best effect" : verdict)));
    }
    plot.resize(plot.size() - 4);
    f.body = "set xlabel 'time [min]'\nset ylabel 'temperature rise [K]'\nset grid\nset key left top\n" + objects +
             plot + "\n";
    f.caption = Escape("Measured mean rise (markers, ± uncertainty used in the fit), the calibrated baseline (dashed) "
                       "and the model with the winning effect (solid), as stored in diagnosis.json." + shading_note);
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
      std::string plot, objects;
      for (std::size_t k = 0; k < measured.size(); ++k) {
        const ExperimentCurve& c = *measured[k];
        objects += shade(c.condition, k);
        f.data += GnuplotComment(fmt::format("block {}: {}", k, c.condition));
        for (std::size_t i = 0; i < c.time_s.size(); ++i)
          f.data += fmt::format("{} {} {}\n", Dat(c.time_s[i]), Dat(c.temperature_rise_K[i]), Dat(c.std_K[i]));
        f.data += "\n\n";
        plot += fmt::format("{}datafile index {} using ($1/60):2:3 with yerrorlines lc rgb '{}' pt 7 ps 0.5 title {}, \\\n",
                            plot.empty() ? "plot " : "     ", k, Colour(k),
                            GnuplotQuote(fmt::format("{} ({})", c.condition, windows[c.condition].signature)));
      }
      plot.resize(plot.size() - 4);
      f.body = "set xlabel 'time [min]'\nset ylabel 'temperature rise [K]'\nset grid\nset key left top\n" + objects +
               plot + "\n";
      f.caption = Escape("Measured mean rise ± 1 SD of the diagnosed conditions with the worst time window of the "
                         "calibrated baseline's residual shaded and the residual signature in the legend, from "
                         "diagnosis.json \"where\" (the model curves themselves are not stored).");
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
      for (const diagnosis::CandidateFlag& f : c.flags) flags += (flags.empty() ? "" : "<br/>") + Escape(f.text);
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
      t.rows.push_back({Escape(w.condition), Escape(w.signature), Value(w.chi2), Value(w.points), Value(w.chi2_p_value),
                        window, Value(w.worst_window_rms_sigma), Value(w.z_source), Value(w.z_curvature)});
    }
    s.html += "<h3>Where the gap lies</h3>\n" + t.Html();
  } else {
    s.record.missing.push_back("where: diagnosis.json locates no gap (\"where\" is empty)");
    s.html += NotAvailable(s.record.missing.back());
  }
  if (!d.notes.empty()) {
    s.html += "<ul class=\"notes\">\n";
    for (const auto& n : d.notes) s.html += "<li>" + Escape(n) + "</li>\n";
    s.html += "</ul>\n";
  }
  s.html += "</section>\n";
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
      t.rows.push_back({Escape(m.label), Cell(Meta(j, "version")), Cell(Meta(j, "git")), Cell(Meta(j, "created_utc")),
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
                            Escape(m.label), config ? "" : " (not stored)", Escape(text.empty() ? "—" : text));
      s.html += StoredValuesTable(m.summary, m.label + ": all stored values");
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

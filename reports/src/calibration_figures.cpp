#include "calibration_figures.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>

#include <fmt/format.h>

#include "conditions.h"
#include "section_builder.h"
#include "section_common.h"

namespace drumlab::reports::internal {

std::string ParameterAxis(const std::string& name) {
  return fmt::format("{} [{}]", ParameterLabel(name), ParameterUnit(name));
}

std::pair<double, double> AxisRange(double lo, double hi, bool log) {
  if (log) return {lo / 1.6, hi * 1.6};
  const double pad = hi > lo ? 0.06 * (hi - lo) : std::max(1e-12, 0.05 * std::abs(lo) + (lo == 0.0 ? 1.0 : 0.0));
  return {lo - pad, hi + pad};
}

bool Succeeded(const Evaluation& e) { return e.ok && std::isfinite(e.objective); }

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

namespace {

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

// "set xrange" over the log's evaluation numbers.
std::string EvaluationRange(const CalibrationResult& cal) {
  const auto [x0, x1] = AxisRange(static_cast<double>(cal.evaluations.front().sequence),
                                  static_cast<double>(cal.evaluations.back().sequence), false);
  return fmt::format("set xrange [{}:{}]\n", Dat(std::min(x0, x1 - 1.0)), Dat(std::max(x1, x0 + 1.0)));
}

// One evaluation is no search: what it can show is how its objective splits over the conditions.
FigureSpec OneEvaluationFigure(const CalibrationResult& cal, FigureSpec f) {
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

}  // namespace

std::optional<FigureSpec> ConvergenceFigure(const CalibrationResult& cal, std::string* missing) {
  FigureSpec f;
  f.id = "fig6_calibration_convergence";
  f.title = "Calibration convergence: objective of each evaluation";
  f.columns = "Columns: sequence objective best_so_far (successful evaluations, completion order).";
  double best = std::numeric_limits<double>::infinity(), lo = best, hi = -best;
  std::vector<long long> failed;
  std::map<std::string, int> phases;
  for (const auto& e : cal.evaluations) {
    if (!Succeeded(e)) {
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
  if (used == 1 && failed.empty() && cal.summary && !cal.summary->conditions.empty())
    return OneEvaluationFigure(cal, std::move(f));
  // Log scale where the objective spans more than a decade, as a screen's far points do.
  const bool log = lo > 0.0 && hi / lo > 10.0;
  const auto [y0, y1] = AxisRange(lo, hi, log);
  std::string body = fmt::format("set xlabel '{}'\nset ylabel '{}'\nset grid\n{}{}set yrange [{}:{}]\n"
                                 "set key outside right top vertical Left reverse\n",
                                 kEvaluationAxis, kObjectiveAxis, log ? "set logscale y\n" : "",
                                 EvaluationRange(cal), Dat(y0), Dat(y1));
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

namespace {

// The shared styles of Fig. 7's panels and its legend.
const std::string kTraceStyle = "with linespoints pt 7 ps 0.5 lw 1 lc rgb '#1f77b4'";
const std::string kFittedStyle = "with lines lw 2 dt 2 lc rgb '#d62728'";
const std::string kBandStyle = "with filledcurves fc rgb '#d62728' fs transparent solid 0.15 noborder";

// A quantity's panel of Fig. 7: its trace, the fit and its ± 1σ band.
Panel TracePanel(const FittedTrace& t, std::size_t column) {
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
  p.plot = fmt::format("plot datafile using 1:{} {} notitle\n", column, kTraceStyle);
  return p;
}

}  // namespace

FigureSpec TraceFigure(const CalibrationResult& cal, const std::vector<FittedTrace>& traces) {
  FigureSpec f;
  f.id = "fig7_parameter_traces";
  f.title = "Fitted quantities over the evaluations, with the final value ± 1σ";
  f.columns = "Columns: sequence" + TraceColumns(traces) + " (successful evaluations, completion order).";
  for (std::size_t k = 0; k < cal.evaluations.size(); ++k) {
    const Evaluation& e = cal.evaluations[k];
    if (!Succeeded(e)) continue;
    f.data += std::to_string(e.sequence);
    for (const auto& t : traces) f.data += fmt::format(" {}", Dat(t.value[k]));
    f.data += "\n";
  }
  PanelGrid grid;
  grid.x_label = kEvaluationAxis;
  grid.row_heights = {1.0};
  grid.settings = "set grid\n" + EvaluationRange(cal);
  grid.legend = {{kTraceStyle, "value at each evaluation"}, {kFittedStyle, "final value"}, {kBandStyle, "± 1σ"}};
  for (std::size_t i = 0; i < traces.size(); ++i) grid.cells.push_back({TracePanel(traces[i], i + 2)});
  f.width_px = 1000;
  f.height_px = static_cast<int>(100 + 230 * traces.size());
  f.body = MultiPanelPlot(grid, f.width_px, f.height_px);
  f.caption = Escape(
      "One panel per fitted quantity: its value at each successful evaluation (mechanical parameters as the search "
      "set them, λ as projected out at that point) and the final value with its ± 1σ band from "
      "calibration/summary.json (σ: the larger of the Jacobian and the response-surface estimate).");
  return f;
}

// ---------------------------------------------------------------------------------------------
// The corner plot: every pair of fitted quantities over the evaluated points, coloured by the
// objective, with the fit ± 1σ and the 1σ covariance ellipse; the diagonal the objective against
// each quantity with the profile its σ implies.

namespace {

const std::string kPointStyle = "with points pt 7 ps 0.8 lc palette";
const std::string kFitStyle = "with xyerrorbars pt 6 ps 1.6 lw 2 lc rgb '#d62728'";
const std::string kEllipseStyle = "with lines lw 2 lc rgb '#d62728'";
const std::string kIntervalStyle = "with filledcurves fc rgb '#d62728' fs transparent solid 0.12 noborder";

struct Corner {
  const CalibrationResult& cal;
  const std::vector<FittedTrace>& traces;
  FigureSpec f;
  bool log = false;                               // of the objective
  std::vector<std::pair<double, double>> range;   // each quantity's axis
  int block = 1, ellipses = 0;                    // the data file's next block; ellipses drawn
};

// Block 0: the successful evaluations; the objective's range.
void CornerPoints(Corner* c, double* lo, double* hi) {
  *lo = std::numeric_limits<double>::infinity();
  *hi = -*lo;
  for (std::size_t k = 0; k < c->cal.evaluations.size(); ++k) {
    const Evaluation& e = c->cal.evaluations[k];
    if (!Succeeded(e)) continue;
    *lo = std::min(*lo, e.objective);
    *hi = std::max(*hi, e.objective);
    c->f.data += fmt::format("{} {}", e.sequence, Dat(e.objective));
    for (const auto& t : c->traces) c->f.data += fmt::format(" {}", Dat(t.value[k]));
    c->f.data += "\n";
  }
  c->f.data += "\n\n";
}

// Each quantity's axis: the evaluated values and the fit ± 2σ.
std::pair<double, double> CornerRange(const FittedTrace& t) {
  double a = std::numeric_limits<double>::infinity(), b = -a;
  for (double x : t.value)
    if (std::isfinite(x)) a = std::min(a, x), b = std::max(b, x);
  if (const auto* fit = t.fit; fit && std::isfinite(fit->std)) {
    a = std::min(a, fit->value - 2.0 * fit->std);
    b = std::max(b, fit->value + 2.0 * fit->std);
  }
  return std::isfinite(a) ? AxisRange(a, b, false) : std::pair<double, double>{0.0, 1.0};
}

// A few round ticks: a narrow cell has no room for gnuplot's default count.
std::string CornerTicks(const Corner& c, const char* axis, std::size_t k) {
  return fmt::format("set {}tics {}\n", axis, Dat(RoundStep((c.range[k].second - c.range[k].first) / 4.0)));
}

// The diagonal: the objective against quantity i, with the profile its σ implies.
Panel DiagonalPanel(const Corner& c, std::size_t i, std::string settings) {
  const FittedTrace& row = c.traces[i];
  Panel panel;
  panel.title = "objective against " + ParameterLabel(row.name);
  std::string plot = fmt::format("plot datafile index 0 using {}:2 with points pt 7 ps 0.8 lc rgb '#21918c' notitle",
                                 i + 3);
  if (c.log) settings += "set logscale y\n";
  else settings += "unset logscale y\n";
  if (row.fit && std::isfinite(row.fit->std) && row.fit->std > 0.0) {
    const double v = row.fit->value, sd = row.fit->std;
    settings += fmt::format("set object 1 rect from first {}, graph 0 to first {}, graph 1 fc rgb '#d62728' fs "
                            "transparent solid 0.12 noborder behind\n",
                            Dat(v - sd), Dat(v + sd));
    plot += fmt::format(", \\\n     {} + ((x - {}) / {})**2 {} notitle", Dat(c.cal.summary->objective), Dat(v), Dat(sd),
                        kEllipseStyle);
  }
  panel.settings = settings + "set samples 200\n";
  panel.plot = plot + "\n";
  return panel;
}

// The fit of a pair ± its σ and its 1σ ellipse, as data blocks and plot clauses.
std::string PairFit(Corner* c, const FittedTrace& col, const FittedTrace& row) {
  std::string& data = c->f.data;
  data += GnuplotComment(fmt::format("block {}: fit of {} (x) and {} (y) with their σ", c->block, col.name, row.name));
  data += fmt::format("{} {} {} {}\n\n\n", Dat(col.fit->value), Dat(row.fit->value), Dat(col.fit->std), Dat(row.fit->std));
  std::string plot = fmt::format(", \\\n     datafile index {} using 1:2:3:4 {} notitle", c->block++, kFitStyle);
  const double r = StoredCorrelation(c->cal.summary->correlation, col.name, row.name);
  if (!std::isfinite(r) || !std::isfinite(col.fit->std) || !std::isfinite(row.fit->std)) return plot;
  // x = x̂ + σx cos t, y = ŷ + σy (r cos t + √(1 − r²) sin t): the covariance's Cholesky factor.
  data += GnuplotComment(fmt::format("block {}: 1σ ellipse of {} (x) and {} (y), correlation {}", c->block, col.name,
                                     row.name, Num(r, 4)));
  for (int k = 0; k <= 100; ++k) {
    const double t = 2.0 * std::numbers::pi * k / 100.0;
    const double rc = std::clamp(r, -1.0, 1.0);
    data += fmt::format("{} {}\n", Dat(col.fit->value + col.fit->std * std::cos(t)),
                        Dat(row.fit->value + row.fit->std * (rc * std::cos(t) + std::sqrt(1.0 - rc * rc) * std::sin(t))));
  }
  data += "\n\n";
  ++c->ellipses;
  return plot + fmt::format(", \\\n     datafile index {} using 1:2 {} notitle", c->block++, kEllipseStyle);
}

// Below the diagonal: quantity j (x) against quantity i (y) at the evaluated points.
Panel PairPanel(Corner* c, std::size_t i, std::size_t j, std::string settings) {
  const FittedTrace& row = c->traces[i];
  const FittedTrace& col = c->traces[j];
  settings += fmt::format("unset logscale y\nset yrange [{}:{}]\n", Dat(c->range[i].first), Dat(c->range[i].second)) +
              CornerTicks(*c, "y", i);
  std::string plot = fmt::format("plot datafile index 0 using {}:{}:2 {} notitle", j + 3, i + 3, kPointStyle);
  if (row.fit && col.fit) plot += PairFit(c, col, row);
  if (i + 1 == c->traces.size() && j + 1 == i)  // the colour bar's label, once (gnuplot's SVG drops cblabel)
    settings += fmt::format("set label 2001 {} at screen 0.94, screen 0.725 center rotate by 90\n",
                            GnuplotQuote(kObjectiveAxis));
  Panel panel;
  panel.settings = settings;
  panel.plot = plot + "\n";
  return panel;
}

Panel CornerPanel(Corner* c, std::size_t i, std::size_t j) {
  Panel empty;
  if (j == 0) empty.y_label = i == 0 ? kObjectiveAxis : ParameterAxis(c->traces[i].name);
  if (j > i) return empty;  // the upper triangle stays empty
  const std::string settings = fmt::format("set xrange [{}:{}]\n", Dat(c->range[j].first), Dat(c->range[j].second)) +
                               CornerTicks(*c, "x", j);
  Panel panel = i == j ? DiagonalPanel(*c, i, settings) : PairPanel(c, i, j, settings);
  panel.y_label = empty.y_label;
  return panel;
}

std::vector<PanelGrid::LegendEntry> CornerLegend(std::size_t p) {
  if (p == 1)
    return {{"with points pt 7 ps 0.8 lc rgb '#21918c'", "evaluated point"},
            {kIntervalStyle, "± 1σ interval"},
            {kEllipseStyle, "profile χ²_min + ((x − x̂)/σ)²"}};
  return {{"with points pt 7 ps 0.8 lc rgb '#21918c'", "evaluated point (pairs: colour is the objective)"},
          {kFitStyle, "fit ± 1σ"},
          {kEllipseStyle, "1σ covariance ellipse; diagonal: profile χ²_min + ((x − x̂)/σ)²"},
          {kIntervalStyle, "± 1σ interval"}};
}

std::string CornerCaption(const Corner& c) {
  std::string failed_note;
  const auto& evaluations = c.cal.evaluations;
  const auto failed = static_cast<std::size_t>(
      std::count_if(evaluations.begin(), evaluations.end(), [](const Evaluation& e) { return !Succeeded(e); }));
  if (failed > 0) failed_note = fmt::format(" {} failed evaluations (penalised) are left out.", failed);
  const std::string diagonal =
      "the objective of each evaluation against the quantity, with the ± 1σ interval shaded and the profile "
      "χ²_min + ((x − x̂)/σ)² that the stated σ implies";
  if (c.traces.size() == 1)
    return Escape(fmt::format("One fitted quantity ({}), so there are no pairs to draw: {}.{}",
                              ParameterLabel(c.traces[0].name), diagonal, failed_note));
  return Escape(fmt::format(
      "Below the diagonal: every pair of fitted quantities at the successful evaluations, coloured by the objective{}, "
      "with the fit ± 1σ and {}. Diagonal: {}.{}",
      c.log ? " (logarithmic colour scale)" : "",
      c.ellipses > 0 ? "the 1σ covariance ellipse from the stored σ and correlation"
                     : "no covariance ellipse (summary.json stores no correlation of the pair)",
      diagonal, failed_note));
}

}  // namespace

FigureSpec CornerFigure(const CalibrationResult& cal, const std::vector<FittedTrace>& traces) {
  const std::size_t p = traces.size();
  Corner c{cal, traces, {}, false, {}, 1, 0};
  c.f.id = "fig7_parameter_corner";
  c.f.title = p == 1 ? "Objective against the one fitted quantity" : "Pairs of the fitted quantities (corner plot)";
  c.f.columns = "Block 0: sequence objective" + TraceColumns(traces) +
                " (successful evaluations); then for each pair (row > column, row-major) a block with the fit "
                "(x y σx σy) and one with its 1σ ellipse (x y).";
  double lo = 0.0, hi = 0.0;
  CornerPoints(&c, &lo, &hi);
  c.log = lo > 0.0 && hi / lo > 10.0;
  for (const auto& t : traces) c.range.push_back(CornerRange(t));
  PanelGrid grid;
  grid.columns = static_cast<int>(p);
  grid.row_heights = {1.0};
  for (const auto& t : traces) grid.column_labels.push_back(ParameterAxis(t.name));
  grid.settings = "set grid\nset palette defined (0 '#440154', 1 '#3b528b', 2 '#21918c', 3 '#5ec962', 4 '#fde725')\n" +
                  fmt::format("set cbrange [{}:{}]\n{}", Dat(lo), Dat(hi > lo ? hi : lo + 1.0),
                              c.log ? "set logscale cb\n" : "") +
                  "set colorbox user origin screen 0.86, screen 0.55 size screen 0.025, screen 0.35\n";
  grid.legend = CornerLegend(p);
  for (std::size_t i = 0; i < p; ++i)
    for (std::size_t j = 0; j < p; ++j) grid.cells.push_back({CornerPanel(&c, i, j)});
  c.f.width_px = static_cast<int>(std::min<std::size_t>(1100, 160 + 300 * p));
  c.f.height_px = static_cast<int>(std::min<std::size_t>(1000, 130 + 280 * p));
  if (p == 1) {
    // No colour bar without pairs.
    grid.settings += "unset colorbox\n";
    c.f.width_px = 800;
    c.f.height_px = 480;
  }
  c.f.body = MultiPanelPlot(grid, c.f.width_px, c.f.height_px);
  c.f.caption = CornerCaption(c);
  return std::move(c.f);
}

}  // namespace drumlab::reports::internal

// Fig. 3: simulated against measured, residuals, metrics.
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "drumlab/reports/metrics.h"
#include "conditions.h"
#include "section_common.h"
#include "sections.h"

namespace drumlab::reports::internal {

namespace {

struct Pair {
  const SimulationResult* sim;
  const ExperimentCurve* measured;
  CurveMetrics metrics;
};

// The simulated conditions with a measured curve they overlap; the others' reasons in `missing`.
std::vector<Pair> ComparedPairs(const JobResults& job, MissingParts* missing) {
  std::vector<Pair> pairs;
  for (const auto& sim : job.simulations) {
    if (!sim.has_curve()) {
      missing->Add(sim.condition, MissingReason(sim, sim.curve_error, false));
      continue;
    }
    const ExperimentCurve* m = FindMeasured(job, sim.condition);
    if (!m) {
      if (!job.measured.empty()) missing->Add(sim.condition, "no measured curve of this condition in curves.csv");
      continue;
    }
    Pair p{&sim, m, CompareCurves(m->time_s, m->temperature_rise_K, sim.time_s, sim.mean_rise_K)};
    if (p.metrics.points == 0) {
      missing->Add(sim.condition, "simulated and measured curves do not overlap in time");
      continue;
    }
    pairs.push_back(std::move(p));
  }
  return pairs;
}

// The same styles in every panel, so one legend above the grid names them all.
struct ComparisonStyles {
  bool bars;
  std::string measured, simulated, band, residual;
};
ComparisonStyles Styles(const std::vector<Pair>& pairs) {
  ComparisonStyles s;
  s.bars = std::all_of(pairs.begin(), pairs.end(), [](const Pair& p) { return p.measured->time_s.size() <= 60; });
  s.measured = fmt::format("with {} lc rgb '{}' pt 7 ps 0.6", s.bars ? "yerrorbars" : "points", Colour(0));
  s.simulated = fmt::format("with lines lc rgb '{}' lw 2", Colour(1));
  s.band = "with filledcurves fc rgb '#bbbbbb' fs solid 0.6 noborder";
  s.residual = fmt::format("with linespoints lc rgb '{}' pt 7 ps 0.5", Colour(0));
  return s;
}

// Blocks 2k and 2k+1 of the data file: the measured points with the residuals, the simulated curve.
std::string PairData(const Pair& p, std::size_t k) {
  const ExperimentCurve& m = *p.measured;
  std::string data = GnuplotComment(fmt::format("block {}: {} measured and residuals", 2 * k, m.condition));
  for (std::size_t i = 0; i < m.time_s.size(); ++i)
    data += fmt::format("{} {} {} {} {}\n", Dat(m.time_s[i]), Dat(m.temperature_rise_K[i]), Dat(m.std_K[i]),
                        Dat(p.metrics.simulated_K[i]), Dat(p.metrics.residual_K[i]));
  data += "\n\n" + GnuplotComment(fmt::format("block {}: {} simulated", 2 * k + 1, m.condition));
  for (std::size_t i = 0; i < p.sim->time_s.size(); ++i)
    data += fmt::format("{} {}\n", Dat(p.sim->time_s[i]), Dat(p.sim->mean_rise_K[i]));
  return data + "\n\n";
}

// A condition's cell: the curves above, the residual below.
std::vector<Panel> PairPanels(const Pair& p, std::size_t k, const ComparisonStyles& style) {
  const ExperimentCurve& m = *p.measured;
  Panel curve;
  curve.title = ConditionLabel(m.condition);
  curve.plot = fmt::format(
      "plot datafile index {} using ($1/60):2{} {} notitle, \\\n     datafile index {} using ($1/60):2 {} notitle\n",
      2 * k, style.bars ? ":3" : "", style.measured, 2 * k + 1, style.simulated);
  // The residual axis symmetric about zero and wide enough for the band, with a few round ticks.
  double reach = 0.0;
  for (std::size_t i = 0; i < m.time_s.size(); ++i) {
    if (std::isfinite(p.metrics.residual_K[i])) reach = std::max(reach, std::abs(p.metrics.residual_K[i]));
    if (std::isfinite(m.std_K[i])) reach = std::max(reach, m.std_K[i]);
  }
  const double tick = RoundStep(reach / 2.0);
  const double edge = tick * std::ceil(1.05 * reach / tick);
  Panel residual;
  residual.settings = fmt::format("set yrange [{}:{}]\nset ytics {}\n", Dat(-edge), Dat(edge), Dat(tick)) +
                      "set arrow 1 from graph 0, first 0 to graph 1, first 0 nohead lc rgb 'black' dt 2 front\n";
  residual.plot = fmt::format(
      "plot datafile index {0} using ($1/60):(-$3):3 {1} notitle, \\\n"
      "     datafile index {0} using ($1/60):5 {2} notitle\n",
      2 * k, style.band, style.residual);
  return {curve, residual};
}

Table MetricsTable(const std::vector<Pair>& pairs) {
  Table t;
  t.id = "comparison-metrics";
  t.header = {"condition", "points", "RMSE [K]", "MAE [K]", "max |Δ| [K]", "R²", "bias [K]",
              "measured final [K]", "simulated final [K]"};
  for (const Pair& p : pairs) {
    const CurveMetrics& x = p.metrics;
    t.rows.push_back({Escape(ConditionLabel(p.measured->condition)),
                      fmt::format("{}{}", x.points, x.outside ? fmt::format(" ({} outside)", x.outside) : ""),
                      Num(x.rmse_K, 4), Num(x.mae_K, 4), Num(x.max_abs_K, 4), Num(x.r2, 4), Num(x.bias_K, 4),
                      Num(p.measured->temperature_rise_K.back()), Num(p.sim->mean_rise_K.back())});
  }
  return t;
}

std::string ComparisonCaption(const std::vector<Pair>& pairs) {
  std::string caption = Escape(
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
  return caption + Escape(fmt::format(" Simulated curve read from results.h5 {}{}.", used,
                                      used.find("measured_rise_K") != std::string::npos
                                          ? " (the bed-mean rise with the camera gain applied, as the camera sees it)"
                                          : ""));
}

FigureSpec ComparisonFigure(const std::vector<Pair>& pairs) {
  FigureSpec f;
  f.id = "fig3_comparison";
  f.title = "Simulated bed-mean temperature rise against the measured one, with residuals";
  f.columns = "Blocks 2k: time_s measured_K std_K simulated_at_time_K residual_K (measured - simulated, NaN "
              "outside the simulated time range); blocks 2k+1: time_s simulated_K (the stored simulated curve).";
  PanelGrid grid;
  grid.columns = GridColumns(pairs.size());
  grid.x_label = "time [min]";
  grid.row_labels = {"temperature rise [K]", "measured - simulated [K]"};
  grid.row_heights = {0.68, 0.32};
  const ComparisonStyles style = Styles(pairs);
  grid.legend = {{style.measured, style.bars ? "measured, mean ± 1 SD of the repeats" : "measured mean"},
                 {style.simulated, "simulated bed mean"},
                 {style.residual, "residual, measured - simulated"},
                 {style.band, "± 1 SD of the measurement"}};
  double last_s = 0.0;
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    last_s = std::max({last_s, pairs[k].measured->time_s.back(), pairs[k].sim->time_s.back()});
    f.data += PairData(pairs[k], k);
    grid.cells.push_back(PairPanels(pairs[k], k, style));
  }
  grid.settings = "set grid\n" + TimeRangeMinutes(last_s);
  f.width_px = 1200;
  f.height_px = static_cast<int>(70 + 400 * GridRows(grid));
  f.body = MultiPanelPlot(grid, f.width_px, f.height_px);
  f.caption = ComparisonCaption(pairs);
  return f;
}

}  // namespace

Section ComparisonSection(const JobResults& job) {
  SectionBuilder s("comparison", "Simulated against measured (paper Fig. 3)");
  // Reasons that concern no single condition first.
  if (job.measured.empty()) s.Missing("measured curves: " + job.measured_error);
  if (job.simulations.empty()) s.Missing("simulations: " + job.simulations_error);
  const bool general = job.measured.empty() || job.simulations.empty();
  MissingParts missing;
  const std::vector<Pair> pairs = ComparedPairs(job, &missing);
  if (pairs.empty()) {
    if (!general && missing.Lines().empty()) s.Missing("no simulated condition to compare");
    s.Missing(missing);
    return s.Finish();
  }
  s.SetAvailable();
  s.AddFigure(ComparisonFigure(pairs));
  s.AddTable(MetricsTable(pairs));
  s.Missing(missing);
  return s.Finish();
}

}  // namespace drumlab::reports::internal

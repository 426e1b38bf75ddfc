// The calibration section's part on a calibration on an emulator of the DEM (docs/calibration.md,
// "Calibration on an emulator"): the design, the emulators' leave-one-out error against the
// windows' noise, the NLopt fit of each round on the emulator, the posterior (corner plot and
// quantiles) and the confirmation DEM runs.
#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "calibration_figures.h"
#include "conditions.h"
#include "section_common.h"
#include "sections.h"

namespace drumlab::reports::internal {

namespace {

// An emulator whose leave-one-out error is this many times the design windows' own noise misses
// structure of the response (an emulator as good as the data predicts a held-out window to about
// its noise), and its error, not the windows', then sets the fit's σ.
constexpr double kLooNoiseFlag = 2.0;

std::string MissingEmulator(const EmulatorResult& e) {
  if (e.error.rfind("no file", 0) == 0)
    return fmt::format("calibration on an emulator: {} (a calibration with [emulator] enabled = true writes it when "
                       "it ends: the design, the emulators' leave-one-out errors, the posterior and the confirmation "
                       "runs); only the rounds' logs emulator_round<k>.jsonl are here, so the run may have stopped "
                       "before its end",
                       e.error);
  return fmt::format("calibration on an emulator: {} (expected the record calibration writes, EmulatorRunJson: "
                     "rounds, design_points_per_condition, dem_windows_per_condition, wall_s, emulator.conditions, "
                     "posterior and confirmations)",
                     e.error);
}

Table DesignTable(const EmulatorFile& f) {
  Table t;
  t.id = "emulator-design";
  t.header = {"rounds", "design points per condition", "DEM windows per condition", "design wall time [s]",
              "fit wall time [s]", "confirmation wall time [s]"};
  t.rows.push_back({Value(f.rounds), Value(f.design_points_per_condition), Value(f.dem_windows_per_condition),
                    Value(f.wall_s.design_s), Value(f.wall_s.fit_s), Value(f.wall_s.confirmation_s)});
  return t;
}

std::string LooFlag(const EmulatorOutputFit& o) {
  const double ratio = o.loo_rmse / o.noise_std;
  if (!(ratio > kLooNoiseFlag)) return "—";
  return fmt::format("<span class=\"flag\">▲ LOO error {} × the window noise</span>", Num(ratio, 3));
}

Table LooTable(const EmulatorDescription& d) {
  Table t;
  t.id = "emulator-loo";
  t.header = {"condition", "design points", "output", "LOO RMSE", "window noise σ", "LOO RMSE / noise",
              "LOO RMS standardised", "bed-to-bed σ", "flag"};
  for (const auto& [condition, fit] : d.conditions)
    for (const auto& [output, o] : fit.outputs)
      t.rows.push_back({Escape(ConditionLabel(condition)), Value(fit.design_points), Escape(output),
                        Value(o.loo_rmse), Value(o.noise_std),
                        o.noise_std > 0.0 ? Num(o.loo_rmse / o.noise_std, 3) : std::string("—"),
                        Value(o.loo_rms_standardised),
                        std::isfinite(o.bed_to_bed_std) ? Value(o.bed_to_bed_std) : std::string("—"), LooFlag(o)});
  return t;
}

void AddDesign(const EmulatorFile& f, SectionBuilder* s) {
  s->AddTable(DesignTable(f));
  s->AddTable(LooTable(f.emulator), "Emulators: leave-one-out error against the design windows' noise");
  s->Add(fmt::format(
      "<p>Per condition and output, the emulator's leave-one-out error over the design (each design window "
      "predicted from the others) against the design windows' own sampling noise, in the output's unit; LOO RMS "
      "standardised: the held-out errors over the emulator's predictive σ (about 1 when its σ is honest); "
      "bed-to-bed σ: the error the design's reference point on other packings adds against a recording, which "
      "shows another bed than the design's (—: no beds). ▲: the "
      "LOO error exceeds {} times the window noise, so the emulator, not the windows, limits the fit there.</p>\n",
      Num(kLooNoiseFlag)));
}

// ---------------------------------------------------------------------------------------------
// The NLopt fit of each round on the emulator.

FigureSpec RoundsFigure(const std::vector<const EmulatorRoundLog*>& rounds) {
  FigureSpec f;
  f.id = "fig6_emulator_rounds";
  f.title = "Fit on the emulator: objective of each evaluation, per round";
  f.columns = "Columns: sequence objective best_so_far (successful evaluations of one round's log, completion "
              "order); one block (gnuplot index) per round.";
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  std::string plot, counts;
  for (std::size_t k = 0; k < rounds.size(); ++k) {
    const EmulatorRoundLog& r = *rounds[k];
    double best = std::numeric_limits<double>::infinity();
    std::size_t used = 0;
    f.data += GnuplotComment(fmt::format("block {}: round {}, {}", k, r.round, r.path.filename().string()));
    for (const Evaluation& e : r.evaluations) {
      if (!Succeeded(e)) continue;
      best = std::min(best, e.objective);
      lo = std::min(lo, e.objective);
      hi = std::max(hi, e.objective);
      ++used;
      f.data += fmt::format("{} {} {}\n", e.sequence, Dat(e.objective), Dat(best));
    }
    f.data += "\n\n";
    plot += fmt::format("{}datafile index {} using 1:2 with points pt 7 ps 0.5 lc rgb '{}' title 'round {}', \\\n"
                        "     datafile index {} using 1:3 with steps lw 2 lc rgb '{}' title 'round {}, best so far'{}",
                        k == 0 ? "plot " : "     ", k, Colour(k), r.round, k, Colour(k), r.round,
                        k + 1 < rounds.size() ? ", \\\n" : "\n");
    counts += fmt::format("{}round {}: {} of {} successful", counts.empty() ? "" : "; ", r.round, used,
                          r.evaluations.size());
  }
  // Log scale where the objective spans more than a decade, as the screens' far points do.
  const bool log = lo > 0.0 && hi / lo > 10.0;
  const auto [y0, y1] = AxisRange(lo, hi, log);
  f.body = fmt::format("set xlabel 'evaluation number in the round, completion order [-]'\nset ylabel '{}'\n"
                       "set grid\n{}set yrange [{}:{}]\nset key outside right top vertical Left reverse\n{}",
                       kObjectiveAxis, log ? "set logscale y\n" : "", Dat(y0), Dat(y1), plot);
  f.caption = Escape(fmt::format(
      "The NLopt fit (screen, local searches, profile) of each round on the emulator, from the rounds' logs "
      "emulator_round<k>.jsonl: the objective of each evaluation and the best so far ({}){}. Failed evaluations "
      "(the penalty) are left out.",
      counts, log ? "; logarithmic objective axis" : ""));
  return f;
}

void AddRounds(const EmulatorResult& e, SectionBuilder* s) {
  std::vector<const EmulatorRoundLog*> drawn;
  for (const EmulatorRoundLog& r : e.rounds) {
    if (!r.error.empty()) s->Missing(fmt::format("fit on the emulator, round {}: {}", r.round, r.error));
    else if (std::any_of(r.evaluations.begin(), r.evaluations.end(), Succeeded)) drawn.push_back(&r);
    else s->Missing(fmt::format("fit on the emulator, round {}: every logged evaluation failed", r.round));
  }
  if (e.rounds.empty()) s->Missing("fit on the emulator: no round's log (emulator_round<k>.jsonl) beside emulator.json");
  if (!drawn.empty()) s->AddFigure(RoundsFigure(drawn));
}

// ---------------------------------------------------------------------------------------------
// The posterior: quantiles and a corner plot of the sampler's thinned chain.

Table PosteriorTable(const EmulatorPosterior& p) {
  Table t;
  t.id = "emulator-posterior";
  t.header = {"quantity", "unit", "mean", "σ", "fit on the emulator"};
  for (double q : p.quantiles_percent) t.header.push_back(Escape(Num(q) + " %"));
  for (std::size_t i = 0; i < p.names.size(); ++i) {
    std::vector<std::string> row = {Escape(ParameterLabel(p.names[i])), Escape(ParameterUnit(p.names[i])),
                                    Value(p.mean[i]), Value(p.std[i]),
                                    i < p.map.size() ? Value(p.map[i]) : std::string("—")};
    for (double q : p.quantiles[i]) row.push_back(Value(q));
    t.rows.push_back(std::move(row));
  }
  return t;
}

std::string SamplerNote(const EmulatorPosterior& p) {
  std::string note = fmt::format(
      "<p>Affine-invariant ensemble sampler on the emulator: {} walkers, {} steps ({} burn-in), acceptance {}; "
      "flat priors on the search box and on λ's clamp.</p>\n",
      p.walkers, p.steps, p.burn_in, Value(p.acceptance));
  if (!p.warning.empty()) note += "<ul class=\"notes\">\n<li>" + Escape(p.warning) + "</li>\n</ul>\n";
  return note;
}

// The stored quantile of `percent`; NaN when not stored.
double Quantile(const EmulatorPosterior& p, std::size_t name, double percent) {
  for (std::size_t k = 0; k < p.quantiles_percent.size(); ++k)
    if (p.quantiles_percent[k] == percent) return p.quantiles[name][k];
  return std::numeric_limits<double>::quiet_NaN();
}

struct PosteriorCorner {
  const EmulatorPosterior& p;
  std::vector<std::pair<double, double>> range;  // of each quantity's samples, padded
};

// Block 1 + i: the histogram of quantity i as a density (bin centre, samples / (n × width)).
std::string Histogram(const PosteriorCorner& c, std::size_t i) {
  const std::size_t n = c.p.chain.size();
  const std::size_t bins = std::clamp<std::size_t>(static_cast<std::size_t>(std::sqrt(static_cast<double>(n))), 8, 40);
  const auto [lo, hi] = c.range[i];
  const double width = (hi - lo) / static_cast<double>(bins);
  std::vector<std::size_t> count(bins, 0);
  for (const auto& sample : c.p.chain) {
    const double at = std::floor((sample[i] - lo) / width);
    if (std::isfinite(at)) ++count[static_cast<std::size_t>(std::clamp(at, 0.0, static_cast<double>(bins - 1)))];
  }
  std::string data = GnuplotComment(fmt::format("block {}: histogram of {} (bin centre, density)", i + 1, c.p.names[i]));
  for (std::size_t b = 0; b < bins; ++b)
    data += fmt::format("{} {}\n", Dat(lo + (static_cast<double>(b) + 0.5) * width),
                        Dat(static_cast<double>(count[b]) / (static_cast<double>(n) * width)));
  return data + "\n\n";
}

// Block 0 (the samples) and the histograms; each quantity's axis range.
std::string ChainData(PosteriorCorner* c) {
  std::string data;
  for (const auto& sample : c->p.chain) {
    for (std::size_t i = 0; i < sample.size(); ++i) data += fmt::format("{}{}", i == 0 ? "" : " ", Dat(sample[i]));
    data += "\n";
  }
  data += "\n\n";
  for (std::size_t i = 0; i < c->p.names.size(); ++i) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const auto& sample : c->p.chain)
      if (std::isfinite(sample[i])) lo = std::min(lo, sample[i]), hi = std::max(hi, sample[i]);
    c->range.push_back(std::isfinite(lo) ? AxisRange(lo, hi, false) : std::pair<double, double>{0.0, 1.0});
  }
  for (std::size_t i = 0; i < c->p.names.size(); ++i) data += Histogram(*c, i);
  return data;
}

std::string Ticks(const PosteriorCorner& c, const char* axis, std::size_t k) {
  return fmt::format("set {}tics {}\n", axis, Dat(RoundStep((c.range[k].second - c.range[k].first) / 4.0)));
}

Panel DiagonalPanel(const PosteriorCorner& c, std::size_t i, std::string settings) {
  Panel panel;
  const double median = Quantile(c.p, i, 50.0);
  panel.title = ParameterLabel(c.p.names[i]) + (std::isfinite(median) ? " median " + Num(median, 4) : std::string());
  settings += "set yrange [0:*]\nunset ytics\n";
  for (std::size_t k = 0; k < c.p.quantiles_percent.size(); ++k)
    settings += fmt::format("set arrow {} from first {}, graph 0 to first {}, graph 1 nohead lc rgb '#d62728' lw {} "
                            "dt {} front\n",
                            k + 1, Dat(c.p.quantiles[i][k]), Dat(c.p.quantiles[i][k]),
                            c.p.quantiles_percent[k] == 50.0 ? 2 : 1, c.p.quantiles_percent[k] == 50.0 ? 1 : 2);
  panel.settings = settings;
  panel.plot = fmt::format("plot datafile index {} using 1:2 with boxes fs solid 0.5 lc rgb '#1f77b4' notitle\n", i + 1);
  return panel;
}

Panel CornerCell(const PosteriorCorner& c, std::size_t i, std::size_t j) {
  Panel panel;
  if (j > i) return panel;  // the upper triangle stays empty
  const std::string settings = fmt::format("set xrange [{}:{}]\n", Dat(c.range[j].first), Dat(c.range[j].second)) +
                               Ticks(c, "x", j);
  if (i == j) panel = DiagonalPanel(c, i, settings);
  else {
    panel.settings = settings + fmt::format("set yrange [{}:{}]\n", Dat(c.range[i].first), Dat(c.range[i].second)) +
                     Ticks(c, "y", i);
    panel.plot = fmt::format("plot datafile index 0 using {}:{} with points pt 7 ps 0.3 lc rgb '#a01f77b4' notitle\n",
                             j + 1, i + 1);
  }
  return panel;
}

// The density axis of the first diagonal cell: per unit of its quantity.
std::string DensityAxis(const std::string& name) {
  const std::string unit = ParameterUnit(name);
  return unit == "-" ? "posterior density [-]" : fmt::format("posterior density [1/({})]", unit);
}

FigureSpec PosteriorCornerFigure(const EmulatorPosterior& p) {
  PosteriorCorner c{p, {}};
  FigureSpec f;
  f.id = "fig7_emulator_posterior";
  f.title = "Posterior on the emulator (corner plot)";
  std::string columns;
  for (const auto& name : p.names) columns += fmt::format(" {}", SafeName(name));
  f.columns = "Block 0:" + columns + " (the sampler's thinned chain, one sample per row); blocks 1.." +
              std::to_string(p.names.size()) + ": each quantity's histogram (bin centre, density).";
  f.data = ChainData(&c);
  const std::size_t n = p.names.size();
  PanelGrid grid;
  grid.columns = static_cast<int>(n);
  grid.row_heights = {1.0};
  grid.settings = "set grid\n";
  for (const auto& name : p.names) grid.column_labels.push_back(ParameterAxis(name));
  grid.legend = {{"with boxes fs solid 0.5 lc rgb '#1f77b4'", "histogram of the samples (diagonal)"},
                 {"with points pt 7 ps 0.5 lc rgb '#1f77b4'", "samples (pairs)"},
                 {"with lines lw 2 lc rgb '#d62728'", "median"},
                 {"with lines lw 1 dt 2 lc rgb '#d62728'", "the other stored quantiles"}};
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) {
      Panel cell = CornerCell(c, i, j);
      if (j == 0) cell.y_label = i == 0 ? DensityAxis(p.names[0]) : ParameterAxis(p.names[i]);
      grid.cells.push_back({cell});
    }
  f.width_px = static_cast<int>(std::min<std::size_t>(1100, 160 + 260 * n));
  f.height_px = static_cast<int>(std::min<std::size_t>(1000, 130 + 240 * n));
  f.body = MultiPanelPlot(grid, f.width_px, f.height_px);
  std::string percents;
  for (double q : p.quantiles_percent) percents += (percents.empty() ? "" : ", ") + Num(q);
  f.caption = Escape(fmt::format(
      "The posterior of the fitted quantities from the ensemble sampler on the emulator ({} thinned samples of "
      "emulator.json posterior.chain). Diagonal: each quantity's histogram as a density, with the stored quantiles "
      "({} %; the median solid). Below it: every pair of quantities, one point per sample.",
      p.chain.size(), percents));
  return f;
}

void AddPosterior(const EmulatorPosterior& p, SectionBuilder* s) {
  s->AddTable(PosteriorTable(p), "Posterior on the emulator");
  s->Add(SamplerNote(p));
  if (p.chain.empty())
    s->Missing("posterior corner plot: emulator.json stores no posterior.chain (the sampler's thinned samples)");
  else
    s->AddFigure(PosteriorCornerFigure(p));
}

// ---------------------------------------------------------------------------------------------
// The confirmation DEM runs at each round's fit.

// Whether a row stayed within the bound: known from confirm_z, or, in files without it, from a
// round that passed (every |z| within it) or from the row that set a failed round's max |z|.
std::string RowPassed(const EmulatorFile& f, const EmulatorConfirmation& c, const EmulatorConfirmationRow& r) {
  if (std::isfinite(f.confirm_z)) return std::abs(r.z) <= f.confirm_z ? "yes" : "<strong>no</strong>";
  if (c.passed) return "yes";
  return std::abs(r.z) >= c.max_abs_z ? "<strong>no</strong>" : "not stored";
}

Table ConfirmationTable(const EmulatorFile& f) {
  Table t;
  t.id = "emulator-confirmation";
  t.header = {"round", "condition", "output", "DEM ± window error", "emulator ± its error", "z", "passed"};
  for (std::size_t k = 0; k < f.confirmations.size(); ++k)
    for (const EmulatorConfirmationRow& r : f.confirmations[k].rows)
      t.rows.push_back({std::to_string(k), Escape(ConditionLabel(r.condition)), Escape(r.output),
                        Num(r.dem, 4) + " ± " + Num(r.dem_std, 2), Num(r.emulator, 4) + " ± " + Num(r.emulator_std, 2),
                        Value(r.z), RowPassed(f, f.confirmations[k], r)});
  return t;
}

void AddConfirmations(const EmulatorFile& f, SectionBuilder* s) {
  if (f.confirmations.empty()) {
    s->Missing("confirmation: emulator.json holds no confirmation run");
    return;
  }
  s->AddTable(ConfirmationTable(f), "Confirmation: a DEM window at each round's fit against the emulator");
  std::string rounds;
  for (std::size_t k = 0; k < f.confirmations.size(); ++k)
    rounds += fmt::format("{}round {}: max |z| {}, {}", rounds.empty() ? "" : "; ", k, Num(f.confirmations[k].max_abs_z, 3),
                          f.confirmations[k].passed ? "confirmed" : "not confirmed");
  const std::string bound =
      std::isfinite(f.confirm_z) ? " = " + Num(f.confirm_z) : std::string(" (not stored in this emulator.json)");
  s->Add("<p id=\"emulator-confirmed\">" +
         Escape(fmt::format("z = (DEM − emulator) / √(window error² + emulator variance); a round is confirmed when "
                            "every |z| is within confirm_z{} ({}).",
                            bound, rounds)) +
         "</p>\n");
}

}  // namespace

void AddEmulatorPart(const EmulatorResult& emulator, SectionBuilder* s) {
  if (!emulator.expected()) return;
  s->AddHeading("Calibration on an emulator of the DEM", "calibration-emulator");
  if (!emulator.file) {
    s->Missing(MissingEmulator(emulator));
    AddRounds(emulator, s);
    return;
  }
  s->SetAvailable();
  AddDesign(*emulator.file, s);
  AddRounds(emulator, s);
  AddPosterior(emulator.file->posterior, s);
  AddConfirmations(*emulator.file, s);
}

}  // namespace drumlab::reports::internal

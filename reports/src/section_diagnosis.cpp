// The gap diagnosis: verdict, baseline, the curves before and after the winning effect (Fig. 8),
// the ranking of the candidate effects, where the gap lies and the next measurement.
#include <algorithm>
#include <cmath>
#include <map>
#include <optional>

#include <fmt/format.h>

#include "conditions.h"
#include "section_common.h"
#include "sections.h"

namespace drumlab::reports::internal {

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

// The baseline, shared λ over all conditions, then each condition with its own λ fitted alone.
void AddBaseline(const diagnosis::DiagnosisSummary& d, SectionBuilder* s) {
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
  s->AddTable(t);
  s->Add(fmt::format("<p>Coefficient of variation of the per-condition λ: {}; RMS measurement noise: {} K.</p>\n",
                     Value(b.lambda_cv), Value(d.noise_rms_K)));
}

// The figure of the diagnosis: one panel per condition with one legend above the grid, as Fig. 3,
// with the worst window of the baseline residual of each condition shaded.
struct DiagnosisFigures {
  struct Window {
    double start_s, end_s;
    std::string signature;
  };
  std::map<std::string, Window> windows;
  std::string measured_style = fmt::format("with yerrorbars lc rgb '{}' pt 7 ps 0.6", Colour(0));
  std::string window_style = "with filledcurves fc rgb '#7f7f7f' fs transparent solid 0.15 noborder";
  std::string error_bars =
      "Error bars: ± 1 SD over the repeats, as in Fig. 2 (diagnosis.json std_K). The fits weigh the mean curve by "
      "its own covariance instead (the standard error of the mean, about SD/√n, with the job's floor and the "
      "correlated gain and offset terms), so a model inside the bars can still be a poor fit: χ² is in the tables.";

  explicit DiagnosisFigures(const diagnosis::DiagnosisSummary& d) {
    for (const diagnosis::ConditionWhere& w : d.where)
      windows[w.condition] = {w.worst_window_start_s, w.worst_window_end_s, w.signature};
  }
  std::string WindowOf(const std::string& condition) const {
    const auto it = windows.find(condition);
    if (it == windows.end()) return std::string();
    return fmt::format("set object 1 rect from {}, graph 0 to {}, graph 1 fc rgb '#7f7f7f' fs transparent solid 0.15 "
                       "noborder behind\n",
                       Dat(it->second.start_s / 60.0), Dat(it->second.end_s / 60.0));
  }
  static PanelGrid Grid(std::vector<std::vector<Panel>> cells, double last_s) {
    PanelGrid grid;
    grid.columns = GridColumns(cells.size());
    grid.x_label = "time [min]";
    grid.row_labels = {"temperature rise [K]"};
    grid.row_heights = {1.0};
    grid.settings = "set grid\n" + TimeRangeMinutes(last_s);
    grid.cells = std::move(cells);
    return grid;
  }
  static void Draw(const PanelGrid& grid, FigureSpec* f) {
    f->width_px = 1200;
    f->height_px = static_cast<int>(90 + 360 * GridRows(grid));
    f->body = MultiPanelPlot(grid, f->width_px, f->height_px);
  }
};

// Blocks 2k, 2k+1 of the before/after figure and the condition's panel.
Panel BeforeAfterPanel(const DiagnosisFigures& figs, const DiagnosisCurve& c, std::size_t k,
                       const std::string& baseline_style, const std::string& best_style, std::string* data) {
  *data += GnuplotComment(fmt::format("block {}: {} at the readings", 2 * k, c.condition));
  for (std::size_t i = 0; i < c.time_s.size(); ++i)
    *data += fmt::format("{} {} {} {} {}\n", Dat(c.time_s[i]), Dat(c.measured_K[i]), Dat(c.std_K[i]),
                         Dat(c.before_K[i]), Dat(c.after_K[i]));
  *data += "\n\n" + GnuplotComment(fmt::format("block {}: {} models, dense", 2 * k + 1, c.condition));
  const bool dense = !c.model_time_s.empty();
  for (std::size_t i = 0; i < c.model_time_s.size(); ++i)
    *data += fmt::format("{} {} {}\n", Dat(c.model_time_s[i]), Dat(c.model_before_K[i]), Dat(c.model_after_K[i]));
  if (!dense) *data += "NaN NaN NaN\n";  // gnuplot needs a block to exist
  *data += "\n\n";
  // Without the dense models (older files) the lines join the models at the readings.
  const std::size_t model_block = dense ? 2 * k + 1 : 2 * k;
  const int before_col = dense ? 2 : 4, after_col = dense ? 3 : 5;
  Panel p;
  p.title = ConditionLabel(c.condition);
  p.settings = figs.WindowOf(c.condition);
  p.plot = fmt::format("plot datafile index {0} using ($1/60):2:3 {1} notitle, \\\n"
                       "     datafile index {2} using ($1/60):{3} {4} notitle, \\\n"
                       "     datafile index {2} using ($1/60):{5} {6} notitle\n",
                       2 * k, figs.measured_style, model_block, before_col, baseline_style, after_col, best_style);
  return p;
}

FigureSpec BeforeAfterFigure(const DiagnosisFigures& figs, const std::vector<DiagnosisCurve>& curves,
                             const std::string& verdict) {
  FigureSpec f;
  f.id = "fig8_diagnosis_before_after";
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
    last_s = std::max(last_s, curves[k].time_s.back());
    all_dense = all_dense && !curves[k].model_time_s.empty();
    cells.push_back({BeforeAfterPanel(figs, curves[k], k, baseline_style, best_style, &f.data)});
  }
  PanelGrid grid = DiagnosisFigures::Grid(std::move(cells), last_s);
  grid.legend = {{figs.measured_style, "measured, mean ± 1 SD of the repeats"},
                 {baseline_style, "calibrated baseline"},
                 {best_style, "with " + effect}};
  if (!figs.windows.empty()) grid.legend.push_back({figs.window_style, "worst window of the baseline residual"});
  DiagnosisFigures::Draw(grid, &f);
  f.caption = Escape(fmt::format(
      "One panel per condition: the measured mean rise (markers), the calibrated baseline (dashed) and the model "
      "with {} (solid), each at its own fitted shared λ, as stored in diagnosis.json{}. {}{}",
      effect,
      all_dense ? ", the models on a dense time grid"
                : "; this diagnosis.json stores the models at the readings only (written before the dense model "
                  "curves), so the lines join those values",
      figs.error_bars, figs.windows.empty() ? "" : " Shaded: the worst time window of each condition's baseline residual."));
  return f;
}

// Without the model curves, what is stored still locates the gap: the measured curves with the
// worst windows. Null when no condition of "where" has a measured curve.
std::optional<FigureSpec> WhereFigure(const JobResults& job, const DiagnosisFigures& figs) {
  std::vector<const ExperimentCurve*> measured;
  for (const auto& [condition, w] : figs.windows)
    if (const ExperimentCurve* m = FindMeasured(job, condition)) measured.push_back(m);
  if (measured.empty()) return std::nullopt;
  FigureSpec f;
  f.id = "fig8_diagnosis_where";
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
    p.title = fmt::format("{} ({})", ConditionLabel(c.condition), figs.windows.at(c.condition).signature);
    p.settings = figs.WindowOf(c.condition);
    p.plot = fmt::format("plot datafile index {} using ($1/60):2:3 {} notitle\n", k, figs.measured_style);
    cells.push_back({p});
  }
  PanelGrid grid = DiagnosisFigures::Grid(std::move(cells), last_s);
  grid.legend = {{figs.measured_style, "measured, mean ± 1 SD of the repeats"},
                 {figs.window_style, "worst window of the baseline residual"}};
  DiagnosisFigures::Draw(grid, &f);
  f.caption = Escape("Measured mean rise of the diagnosed conditions with the worst time window of the calibrated "
                     "baseline's residual shaded and the residual signature in the panel title, from diagnosis.json "
                     "\"where\" (the model curves themselves are not stored). " + figs.error_bars);
  return f;
}

void AddFigures(const JobResults& job, SectionBuilder* s) {
  const diagnosis::DiagnosisSummary& d = job.diagnosis.file->summary;
  const DiagnosisFigures figs(d);
  std::string reason;
  const std::vector<DiagnosisCurve> curves = DiagnosisCurves(*job.diagnosis.file, &reason);
  if (!curves.empty()) {
    s->AddFigure(BeforeAfterFigure(figs, curves, d.verdict));
    return;
  }
  s->Missing("before/after curves: " + reason);
  if (auto f = WhereFigure(job, figs)) s->AddFigure(std::move(*f));
}

void AddRanking(const diagnosis::DiagnosisSummary& d, SectionBuilder* s) {
  if (d.ranking.empty()) {
    s->Missing("ranking: diagnosis.json ranks no candidate");
    return;
  }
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
  s->AddTable(t, "Ranking of the candidate effects");
}

// Where the gap lies, per condition.
void AddWhere(const diagnosis::DiagnosisSummary& d, SectionBuilder* s) {
  if (d.where.empty()) {
    s->Missing("where: diagnosis.json locates no gap (\"where\" is empty)");
    return;
  }
  Table t;
  t.id = "diagnosis-where";
  t.header = {"condition", "signature", "χ²", "points", "p-value", "worst window [min]", "RMS residual/σ there",
              "z source", "z curvature"};
  for (const diagnosis::ConditionWhere& w : d.where) {
    const std::string window = Num(w.worst_window_start_s / 60.0, 4) + " – " + Num(w.worst_window_end_s / 60.0, 4);
    t.rows.push_back({Escape(ConditionLabel(w.condition)), Escape(w.signature), Value(w.chi2), Value(w.points),
                      Value(w.chi2_p_value), window, Value(w.worst_window_rms_sigma), Value(w.z_source),
                      Value(w.z_curvature)});
  }
  s->AddTable(t, "Where the gap lies");
}

// What would tell the verdict's candidates apart (issue 28): the table, then the sentence the
// section ends with.
void AddNextMeasurement(const diagnosis::DiagnosisSummary& d, SectionBuilder* s) {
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
    s->AddTable(t, fmt::format("The next measurement: what would tell {} apart", d.next_measurements.front().candidates));
  }
  if (!d.next_measurement_text.empty())
    s->Add("<p class=\"next-measurement\" id=\"diagnosis-next\">" +
           Escape(WithConditionLabels(d.next_measurement_text, d.conditions)) + "</p>\n");
}

}  // namespace

Section DiagnosisSection(const JobResults& job) {
  SectionBuilder s("diagnosis", "Gap diagnosis: which unmodelled effect explains the residual");
  if (!job.diagnosis.file) return s.Unavailable("diagnosis: " + job.diagnosis.error);
  s.SetAvailable();
  const diagnosis::DiagnosisSummary& d = job.diagnosis.file->summary;
  s.Add(fmt::format("<p class=\"verdict\">Verdict: <strong id=\"diagnosis-verdict\">{}</strong> — {}</p>\n",
                    d.verdict.empty() ? "—" : Escape(d.verdict),
                    Escape(WithConditionLabels(d.verdict_reason, d.conditions))));
  AddBaseline(d, &s);
  AddFigures(job, &s);
  AddRanking(d, &s);
  AddWhere(d, &s);
  if (!d.notes.empty()) {
    s.Add("<ul class=\"notes\">\n");
    for (const auto& n : d.notes) s.Add("<li>" + Escape(WithConditionLabels(n, d.conditions)) + "</li>\n");
    s.Add("</ul>\n");
  }
  AddNextMeasurement(d, &s);
  return s.Finish();
}

}  // namespace drumlab::reports::internal

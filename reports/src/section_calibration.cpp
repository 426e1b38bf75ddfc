// Calibration: the summary, convergence (Fig. 6), parameter uncertainty, the fitted quantities
// over the evaluations (Fig. 7) and their pairs, correlations, the fit per condition, and the
// emulator's part when the calibration ran on one (section_emulator.cpp).
#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "drumlab/core/record.h"
#include "calibration_figures.h"
#include "conditions.h"
#include "sections.h"

namespace drumlab::reports::internal {

namespace {

void AddSummaryTables(const calibration::SummaryFile& sum, SectionBuilder* s) {
  Table t;
  t.id = "calibration-summary";
  t.header = {"status", "objective", "evaluations", "new", "cached", "failed", "wall time [s]", "λ mode"};
  t.rows.push_back({Escape(sum.status), Value(sum.objective), Value(sum.evaluations), Value(sum.new_evaluations),
                    Value(sum.cached_evaluations), Value(sum.failed_evaluations), Value(sum.wall_s),
                    Escape(sum.lambda_mode)});
  s->AddTable(t);
  Table best;
  best.id = "calibration-best";
  best.header = {"parameter", "best value"};
  for (const auto& [name, value] : sum.best) best.rows.push_back({Escape(ParameterLabel(name)), Value(value)});
  if (!best.rows.empty()) s->AddTable(best);
}

void AddConvergence(const CalibrationResult& cal, SectionBuilder* s) {
  if (cal.evaluations.empty()) {
    s->Missing("convergence: " + cal.log_error);
  } else if (std::string why; auto f = ConvergenceFigure(cal, &why)) {
    s->AddFigure(std::move(*f));
  } else {
    s->Missing(why);
  }
}

// Parameter uncertainty (calibration::ParameterStd by name).
void AddUncertainty(const CalibrationResult& cal, SectionBuilder* s) {
  const std::optional<calibration::SummaryFile>& sum = cal.summary;
  if (!sum || sum->uncertainty.empty()) {
    s->Missing(sum ? "parameter uncertainty: calibration/summary.json holds none (\"uncertainty\" is empty)"
                   : "parameter uncertainty: " + cal.summary_error);
    return;
  }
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
  s->AddTable(t);
  s->Add(fmt::format("<p>σ: the larger of the Jacobian ((JᵀJ)⁻¹ at the optimum) and the response-surface "
                     "estimate; σ scaled: times sqrt(max(1, χ²/dof)). Model windows' part: the DEM windows' "
                     "own error in λ that σ holds (each window is one realisation of the flow, and λ scales "
                     "its heat source), the larger of the packings' spread (or one window's blocked error) "
                     "and the scatter of λ over the evaluations.{}</p>\n",
                     sum->uncertainty_valid ? ""
                                            : " The stored uncertainty is flagged as not valid "
                                              "(uncertainty_valid = false)."));
}

// The fitted quantities' traces and their corner plot.
void AddTraces(const CalibrationResult& cal, SectionBuilder* s) {
  const std::optional<calibration::SummaryFile>& sum = cal.summary;
  const std::vector<FittedTrace> traces = FittedTraces(cal);
  const auto succeeded = std::count_if(cal.evaluations.begin(), cal.evaluations.end(), Succeeded);
  // No evaluations, or none that succeeded: said above (convergence).
  if (cal.evaluations.empty()) return;
  if (traces.empty()) {
    s->Missing(sum ? "parameter traces: the log names no fitted parameter and λ is not fitted (lambda_mode = " +
                         sum->lambda_mode + ")"
                   : "parameter traces: without calibration/summary.json the log's λ cannot be named");
    return;
  }
  if (succeeded == 0) return;
  if (succeeded > 1)
    s->AddFigure(TraceFigure(cal, traces));
  else  // Nothing is missing: one evaluation simply has no trace; the profile below shows the fit.
    s->Add("<p>One evaluation: no trace of the fitted quantities over the evaluations to draw.</p>\n");
  if (sum) s->AddFigure(CornerFigure(cal, traces));
  else s->Missing("corner plot: calibration/summary.json is needed for the fit and its σ: " + cal.summary_error);
}

// The correlation matrix as a coloured table.
void AddCorrelation(const calibration::Correlation& corr, SectionBuilder* s) {
  if (corr.names.empty() || corr.matrix.size() != corr.names.size()) return;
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
  s->AddTable(ct);
}

// The best fit per condition and the calibration's warnings.
void AddConditions(const calibration::SummaryFile& sum, SectionBuilder* s) {
  if (!sum.conditions.empty()) {
    Table t;
    t.id = "calibration-conditions";
    t.header = {"condition", "χ²", "RMSE [K]", "points", "λ"};
    for (const auto& [name, fit] : sum.conditions) {
      const auto lambda = sum.lambda.find(name);
      t.rows.push_back({Escape(ConditionLabel(name)), Value(fit.chi2), Value(fit.rmse_K), Value(fit.points),
                        lambda == sum.lambda.end() ? "—" : Value(lambda->second)});
    }
    s->AddTable(t, "Best fit per condition");
  }
  if (!sum.observables.empty()) {
    Table t;
    t.id = "calibration-observables";
    t.header = {"condition", "flow observable", "measured", "σ", "model", "σ", "z"};
    for (const calibration::ObservableFit& o : sum.observables) {
      t.rows.push_back({Escape(ConditionLabel(o.condition)), Escape(o.name), Num(o.measured), Num(o.measured_std),
                        Num(o.model), Num(o.model_std), Num(o.z, 3)});
    }
    s->AddTable(t, "Flow observables at the best fit (z = (measured − model) / √(σ² + σ²): which pull the fit)");
  }
  if (sum.warnings.empty()) return;
  s->Add("<ul class=\"notes\">\n");
  std::vector<std::string> conditions;
  for (const auto& [name, fit] : sum.conditions) conditions.push_back(name);
  for (const auto& w : sum.warnings) s->Add("<li>" + Escape(WithConditionLabels(w, conditions)) + "</li>\n");
  s->Add("</ul>\n");
}

}  // namespace

Section CalibrationSection(const JobResults& job) {
  SectionBuilder s("calibration", "Calibration: convergence and parameter uncertainty");
  const CalibrationResult& cal = job.calibration;
  const std::optional<calibration::SummaryFile>& sum = cal.summary;
  if (!sum && cal.evaluations.empty()) {
    s.Missing("calibration: " + cal.summary_error);
    AddEmulatorPart(cal.emulator, &s);
    return s.Finish();
  }
  s.SetAvailable();
  if (sum) AddSummaryTables(*sum, &s);
  else s.Missing("calibration summary: " + cal.summary_error);
  AddConvergence(cal, &s);
  AddUncertainty(cal, &s);
  AddTraces(cal, &s);
  if (sum) {
    AddCorrelation(sum->correlation, &s);
    AddConditions(*sum, &s);
    s.Add(StoredValuesTable(record::ToJson(*sum), "all stored calibration values"));
  }
  AddEmulatorPart(cal.emulator, &s);
  return s.Finish();
}

}  // namespace drumlab::reports::internal

// The calibration section's figures: convergence (Fig. 6), the fitted quantities over the
// evaluations (Fig. 7) and their pairs (corner plot), and what the emulator's figures share with
// them. Internal.
#ifndef DRUMLAB_REPORTS_SRC_CALIBRATION_FIGURES_H_
#define DRUMLAB_REPORTS_SRC_CALIBRATION_FIGURES_H_

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "drumlab/reports/results.h"
#include "figures.h"

namespace drumlab::reports::internal {

inline constexpr const char* kEvaluationAxis = "evaluation number, completion order [-]";
inline constexpr const char* kObjectiveAxis = "objective, weighted χ² [-]";

// A fitted quantity's axis label: "λ [-]", "dynamic_friction [-]", "h_W_m2K [W/(m² K)]".
std::string ParameterAxis(const std::string& name);
// [lo, hi] padded for an axis; a single value gets a width of its own.
std::pair<double, double> AxisRange(double lo, double hi, bool log);
// A logged evaluation that gave an objective (a failed one holds the penalty).
bool Succeeded(const Evaluation& e);

// One calibrated quantity as the log traces it: a mechanical parameter (the log's x) or λ (the
// log's "lambda", projected out at every evaluation), with its fit from summary.json.
struct FittedTrace {
  std::string name;           // as summary.json's "uncertainty" names it
  std::vector<double> value;  // one per evaluation of the log (NaN where not logged)
  const calibration::ParameterStd* fit = nullptr;  // null when summary.json holds no σ for it
};
std::vector<FittedTrace> FittedTraces(const CalibrationResult& cal);

// Fig. 6: the objective of every evaluation, the best so far, and where evaluations failed; null
// with `*missing` set when every evaluation failed.
std::optional<FigureSpec> ConvergenceFigure(const CalibrationResult& cal, std::string* missing);
// Fig. 7: each fitted quantity over the evaluations with its final value ± σ.
FigureSpec TraceFigure(const CalibrationResult& cal, const std::vector<FittedTrace>& traces);
// The corner plot of the evaluated points (needs cal.summary).
FigureSpec CornerFigure(const CalibrationResult& cal, const std::vector<FittedTrace>& traces);

}  // namespace drumlab::reports::internal

#endif  // DRUMLAB_REPORTS_SRC_CALIBRATION_FIGURES_H_

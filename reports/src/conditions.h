// How the page names a condition and a fitted parameter. Internal.
#ifndef DRUMLAB_REPORTS_SRC_CONDITIONS_H_
#define DRUMLAB_REPORTS_SRC_CONDITIONS_H_

#include <string>
#include <vector>

namespace drumlab::reports::internal {

// The reader's name of a condition: "15 rpm, 600 particles" for the project's condition names
// (core ConditionName: "rpm15_n600"); any other name (a user's folder) is returned as it is. The
// result is plain text: escape it for the page, quote it for gnuplot.
std::string ConditionLabel(const std::string& condition);

// `text` (a stored reason or note) with every name of `conditions` in it replaced by its label.
std::string WithConditionLabels(std::string text, const std::vector<std::string>& conditions);

// The reader's name of a calibrated quantity: "λ" for "lambda", "λ (15 rpm, 600 particles)" for
// "lambda_rpm15_n600" (calibration::ParameterUncertainty names), any other name as it is.
std::string ParameterLabel(const std::string& name);
// The SI unit of a parameter or config key from its name's unit suffix, the project's naming rule
// ("h_W_m2K" -> "W/(m² K)", "depth_m" -> "m"); "-" (dimensionless) for a name without one, as the
// friction and restitution coefficients and λ are.
std::string ParameterUnit(const std::string& name);

}  // namespace drumlab::reports::internal

#endif  // DRUMLAB_REPORTS_SRC_CONDITIONS_H_

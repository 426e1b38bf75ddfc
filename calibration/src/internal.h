// Internal helpers shared by the calibration sources (not part of the public API).
#ifndef DRUMLAB_CALIBRATION_SRC_INTERNAL_H_
#define DRUMLAB_CALIBRATION_SRC_INTERNAL_H_

#include <utility>
#include <vector>

#include "drumlab/calibration/calibrate.h"

namespace drumlab::calibration {

// EvaluatePoint that also returns the model responses (for the log and the Jacobian).
std::pair<EvaluationRecord, std::vector<ConditionResponse>> EvaluatePointWithResponses(
    const Problem& problem, const std::vector<double>& x, int threads, double failure_penalty);

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_SRC_INTERNAL_H_

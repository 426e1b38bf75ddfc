// Internal helpers shared by the calibration sources (not part of the public API).
#ifndef DRUMLAB_CALIBRATION_SRC_INTERNAL_H_
#define DRUMLAB_CALIBRATION_SRC_INTERNAL_H_

#include <utility>
#include <vector>

#include "drumlab/calibration/calibrate.h"
#include "drumlab/solver/dem.h"

namespace drumlab::calibration {

// EvaluatePoint that also returns the model responses (for the log and the Jacobian).
std::pair<EvaluationRecord, std::vector<ConditionResponse>> EvaluatePointWithResponses(
    const Problem& problem, const std::vector<double>& x, int threads, double failure_penalty);

// The flow observables a job may target, by name, and where each is in the solver's
// FlowObservables: the one table behind FlowObservableNames() and the DEM window's sampling.
struct FlowObservableField {
  const char* name;
  double solver::FlowObservables::*member;
};
const std::vector<FlowObservableField>& FlowObservableFields();

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_SRC_INTERNAL_H_

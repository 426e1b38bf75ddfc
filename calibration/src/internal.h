// Internal helpers shared by the calibration sources (not part of the public API).
#ifndef DRUMLAB_CALIBRATION_SRC_INTERNAL_H_
#define DRUMLAB_CALIBRATION_SRC_INTERNAL_H_

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "drumlab/calibration/calibrate.h"
#include "drumlab/solver/dem.h"

namespace drumlab::calibration {

// EvaluatePoint that also returns the model responses (for the log and the Jacobian).
std::pair<EvaluationRecord, std::vector<ConditionResponse>> EvaluatePointWithResponses(
    const Problem& problem, const std::vector<double>& x, int threads, double failure_penalty);

// The record of point x from its responses, one per condition: `errors[c]` non-empty where
// condition c failed (joined into record.error, each after its condition's name); otherwise λ
// projected out. Failed records carry `failure_penalty`.
EvaluationRecord ProjectedRecord(const Problem& problem, const std::vector<double>& x,
                                 const std::vector<ConditionResponse>& responses,
                                 const std::vector<std::string>& errors, double failure_penalty);

// Holds in problem->data the model's sampling error at x (HoldModelVariance on the responses
// there), for every θ of a fit or a posterior: a covariance that moved with θ would reward
// parameters whose windows scatter more. "" or why the evaluation at x failed (nothing held).
std::string HoldModelVarianceAt(Problem* problem, const std::vector<double>& x, int threads, double failure_penalty);

// A model response as the evaluation log and the design store keep it (its curves, powers,
// observables with their errors, and the heat source's sampling variance).
nlohmann::json ResponseToJson(const ConditionResponse& r);
ConditionResponse ResponseFromJson(const nlohmann::json& j, const Condition& c);

// The flow observables a job may target, by name, and where each is in the solver's
// FlowObservables: the one table behind FlowObservableNames() and the DEM window's sampling.
struct FlowObservableField {
  const char* name;
  double solver::FlowObservables::*member;
};
const std::vector<FlowObservableField>& FlowObservableFields();

// An uncertainty of the mechanical parameters that does not assume the objective is linear at
// the best point (along a noisy, nearly degenerate valley the Jacobian's is optimistic), from
// the evaluations already logged — no extra model runs:
//  - a quadratic response surface of the objective (a χ²) fitted to the evaluations within
//    Δχ² ≤ 25 of the best (5σ of one parameter; 100, 400, all of them when the noise there hides
//    the curvature); its Hessian H gives cov = 2 H⁻¹ (Δχ² = 1 at 1σ). Each
//    principal curvature is lowered by its regression standard error (a curvature the noise of the
//    evaluations cannot confirm is no curvature); a direction whose σ would exceed the box's own
//    (range/√12) is flat: the targets do not constrain it;
//  - the distance from the best point to the surface's minimum (where the noise put the best
//    point), added in quadrature;
//  - never less than the likelihood-ratio set: the farthest evaluation within Δχ² ≤ 1 of the best.
struct ProfileEstimate {
  std::vector<double> std;                      // per mechanical parameter, job units
  std::vector<std::vector<double>> covariance;  // job units
  std::vector<double> likelihood_ratio_half_width;
  std::vector<std::vector<double>> lambda_gradient;  // dλ_c/dx_i over the surface's points
  std::vector<double> lambda_scatter;                // residual std of λ_c*(x) about a quadratic in x
  std::vector<double> flat_direction;                // unit vector in range-normalised coordinates
  bool flat = false;
  int points = 0;  // 0 = too few evaluations near the best for a surface (std: the likelihood-ratio set)
};
ProfileEstimate ProfileFromEvaluations(const std::vector<FittedParameter>& parameters,
                                       const std::vector<EvaluationRecord>& evaluations,
                                       const std::vector<double>& best_x, double best_objective);

// Halton points in [0,1)^dims with a seeded Cranley–Patterson rotation.
std::vector<std::vector<double>> HaltonDesign(int points, int dims, std::uint64_t seed);

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_SRC_INTERNAL_H_

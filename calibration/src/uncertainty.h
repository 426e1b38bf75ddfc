// The uncertainty of the calibration's best point (uncertainty.cpp). Not part of the public API.
#ifndef DRUMLAB_CALIBRATION_SRC_UNCERTAINTY_H_
#define DRUMLAB_CALIBRATION_SRC_UNCERTAINTY_H_

#include <vector>

#include "drumlab/calibration/calibrate.h"
#include "evaluator.h"

namespace drumlab::calibration {

// Weighted residual vector r = (y - model)/σ (and the observables), and its Jacobian in
// (θ, λ), from responses at θ and at θ ± h (calibration notes §5.2, §8 item 7); then the profile
// from every evaluation (ProfileFromEvaluations). The larger σ of the two is reported.
void ComputeUncertainty(const Options& options, const Problem& problem, Evaluator& evaluator,
                        const std::vector<double>& x, const std::vector<double>& lambda, double objective,
                        Summary* summary, int threads);

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_SRC_UNCERTAINTY_H_

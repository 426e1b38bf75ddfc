// The rise residual of one condition, y − offset − λ·unit (issue 17 item 1): the one expression
// behind every fit of the λ-free responses, in calibration (the joint Jacobian) and in the
// diagnosis (candidate fits, uncertainty, leave-one-out, residual signature).
//
//   std::vector<double> r = RiseResidual(data, response, lambda);
//   for (double z : Whiten(data, r)) chi2 += z * z;
#ifndef DRUMLAB_CALIBRATION_RESIDUAL_H_
#define DRUMLAB_CALIBRATION_RESIDUAL_H_

#include <vector>

#include "drumlab/calibration/forward_model.h"
#include "drumlab/calibration/job.h"

namespace drumlab::calibration {

// Measured rise minus the model's rise at λ, reading by reading (data.rise_K.size() entries;
// the response holds at least as many). Not whitened: Whiten(data, r) gives the weighted form.
std::vector<double> RiseResidual(const ConditionData& data, const ConditionResponse& response, double lambda);

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_RESIDUAL_H_

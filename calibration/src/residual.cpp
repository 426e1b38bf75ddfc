// The rise residual y − offset − λ·unit (residual.h).
#include "drumlab/calibration/residual.h"

namespace drumlab::calibration {

std::vector<double> RiseResidual(const ConditionData& data, const ConditionResponse& response, double lambda) {
  std::vector<double> r(data.rise_K.size());
  for (std::size_t k = 0; k < r.size(); ++k) {
    r[k] = data.rise_K[k] - response.offset_K[k] - lambda * response.unit_K[k];
  }
  return r;
}

}  // namespace drumlab::calibration

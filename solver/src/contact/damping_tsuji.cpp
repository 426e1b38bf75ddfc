#include "contact/damping_tsuji.h"

#include <algorithm>
#include <cmath>

#include "contact_law.h"

namespace drumlab::solver {

double TsujiEta(double restitution) {
  if (restitution >= 1.0) return 0.0;
  const double ln_e = std::log(std::max(restitution, 1e-6));
  return -2.2664 * ln_e / std::sqrt(ln_e * ln_e + 10.1354);
}

double contact::TsujiDamping::Coefficient(double restitution) { return TsujiEta(restitution); }

}  // namespace drumlab::solver

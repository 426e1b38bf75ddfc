// The DEM engine's blow-up diagnostics: the particle, the cause and the numbers of a failed step.
#include <cmath>
#include <string>

#include <fmt/format.h>

#include "dem_engine_impl.h"

namespace drumlab::solver {

// Throws the BlowUpError of the failed step: the particle, the cause and the numbers.
[[noreturn]] void DemEngine::Impl::ThrowBlowUp() const {
  const int nt = cst.threads;
  int p = -1;
  BlowUpCause cause = BlowUpCause::kNotFinite;
  double ratio = 0.0, limit = 0.0;
  bool wall = false;
  for (int t = 0; t < nt && p < 0; ++t) {
    const ThreadScalars& q = Scalars(run.failed_step, t);
    if (q.fail_particle >= 0) {
      p = q.fail_particle;
      cause = q.fail_cause;
    }
  }
  for (int t = 0; t < nt && p < 0; ++t) {
    const ThreadScalars& q = Scalars(run.failed_step, t);
    if (q.max_ratio > opt.max_overlap_ratio) {
      p = q.max_ratio_particle;
      cause = BlowUpCause::kOverlap;
      ratio = q.max_ratio;
      limit = opt.max_overlap_ratio;
    } else if (q.max_ratio_wall > opt.max_wall_overlap_ratio) {
      p = q.max_ratio_particle_wall;
      cause = BlowUpCause::kOverlap;
      ratio = q.max_ratio_wall;
      limit = opt.max_wall_overlap_ratio;
      wall = true;
    }
  }
  // The scalars hold the step's index of the particle; the message names its index in the state.
  if (!s.order.empty()) p = s.order[static_cast<std::size_t>(p)];
  std::string what;
  const Vec3 x = s.x[p];
  switch (cause) {
    case BlowUpCause::kNotFinite:
      what = "position, velocity or angular velocity is not finite";
      break;
    case BlowUpCause::kLeftDrum:
      what = fmt::format("left the drum: at ({:.6g}, {:.6g}, {:.6g}) m, radius from the axis {:.6g} m, drum "
                         "radius {:.6g} m, z range [{:.6g}, {:.6g}] m",
                         x.x, x.y, x.z, std::hypot(x.x, x.y), opt.contain_radius_m, opt.contain_z_min_m,
                         opt.contain_z_max_m);
      break;
    case BlowUpCause::kOverlap:
      what = fmt::format("has a {} overlap of {:.3g} % of its radius, above the limit {:.3g} % (time step too "
                         "large or stiffness too low)",
                         wall ? "particle-wall" : "particle-particle", 100.0 * ratio, 100.0 * limit);
      break;
  }
  throw BlowUpError(fmt::format("DEM blow-up at step {} (t = {:.9g} s): particle {} {}; the last good state is "
                                "from step {}",
                                s.step, s.time_s, p, what, checkpoint.step),
                    s.step, p, cause);
}

}  // namespace drumlab::solver

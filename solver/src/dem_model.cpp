// The DEM engine's contact model: the sub-models resolved from the option names through the
// registry, and the contact constants per material pair and per (particle material, wall).
#include <algorithm>
#include <cmath>
#include <utility>

#include "dem_engine_impl.h"

namespace drumlab::solver {

using contact::ContactConst;

DemEngine::Impl::Impl(EngineOptions o) : opt(std::move(o)) {
  if (opt.threads < 1) opt.threads = 1;
  ResolveContactModel();
  nm = static_cast<int>(opt.materials.size());
  if (nm == 0) throw UsageError("DemEngine: no materials given");
  for (auto& h : s.heat_J) h.clear();
  BuildPairConstants();
}

ContactConst DemEngine::Impl::MakeConst(const Material& a, const Material& b, const PairCoefficients& pc,
                                        bool wall) const {
  ContactConst c;
  c.e_star = EffectiveYoung(a.youngs_modulus_Pa, a.poisson_ratio, b.youngs_modulus_Pa, b.poisson_ratio);
  c.g_star = EffectiveShear(a.youngs_modulus_Pa, a.poisson_ratio, b.youngs_modulus_Pa, b.poisson_ratio);
  c.damp = contact::DampingCoefficient(model, pc.restitution);
  c.mu_s = std::max(pc.static_friction, pc.dynamic_friction);
  c.mu_d = pc.dynamic_friction;
  c.mu_r = pc.rolling_friction;
  c.ct_ratio = std::sqrt(4.0 * c.g_star / c.e_star);
  if (opt.partition == "conductivity") {
    c.share_i = a.conductivity_W_mK / (a.conductivity_W_mK + b.conductivity_W_mK);
  } else {
    c.share_i = 0.5;
  }
  (void)wall;
  return c;
}

void DemEngine::Impl::BuildPairConstants() {
  pp_const.assign(static_cast<std::size_t>(nm * nm), {});
  for (int a = 0; a < nm; ++a)
    for (int b = 0; b < nm; ++b)
      pp_const[a * nm + b] = MakeConst(opt.materials[a], opt.materials[b], opt.particle_particle, false);
  const int nw = static_cast<int>(walls.size());
  pw_const.assign(static_cast<std::size_t>(nm * std::max(nw, 1)), {});
  for (int a = 0; a < nm; ++a)
    for (int w = 0; w < nw; ++w)
      pw_const[a * nw + w] =
          MakeConst(opt.materials[a], opt.materials[walls[w].material], opt.particle_wall, true);
}

// Energy stored in a contact's springs (normal model plus the Mindlin spring).
double DemEngine::Impl::SpringEnergy(const ContactConst& c, double r_eff, const ContactHistory& h) const {
  if (h.overlap_m <= 0.0) return 0.0;
  return elastic_energy(c.e_star, r_eff, h.overlap_m) + h.tangential_energy_J;
}

// Resolves the option names and the models' parameters through the registry and instantiates the
// contact phases for the chosen combination (SelectPhases); an unknown name or parameter, or a
// value out of range, is a UsageError naming the key.
void DemEngine::Impl::ResolveContactModel() {
  contact::ContactModelChoice names;
  names.normal = opt.normal;
  names.damping = opt.damping;
  names.friction = opt.friction;
  names.rolling = opt.rolling;
  names.rolling_lever_arm = opt.rolling_lever_arm;
  names.parameters = opt.model_parameters;
  std::string reason;
  if (!contact::ResolveContactModel(names, &model, &reason)) throw UsageError("DemEngine: " + reason);
  SelectPhases();
}

}  // namespace drumlab::solver

// Contact conductance: Batchelor & O'Brien (paper eq. 11) on a contact radius from the overlap
// (geometric circle or Hertz), corrected for the softened modulus (paper eq. 12).
#include <algorithm>
#include <cmath>

#include "drumlab/core/errors.h"
#include "contact_law.h"
#include "drumlab/solver/thermal.h"

namespace drumlab::solver {

ContactRadiusModel ParseContactRadiusModel(const std::string& name) {
  if (name == "geometric") return ContactRadiusModel::kGeometric;
  if (name == "hertz") return ContactRadiusModel::kHertz;
  throw UsageError("thermal.contact_radius: expected \"geometric\" or \"hertz\", got \"" + name + "\"");
}

RadiusCorrection ParseRadiusCorrection(const std::string& name) {
  if (name == "zhou") return RadiusCorrection::kZhou;
  if (name == "same_force") return RadiusCorrection::kSameForce;
  if (name == "none") return RadiusCorrection::kNone;
  throw UsageError("thermal.radius_correction: expected \"zhou\", \"same_force\" or \"none\", got \"" +
                   name + "\"");
}

double GeometricContactRadius(double r1, double r2, double overlap_m) {
  if (overlap_m <= 0.0) return 0.0;
  const double d = r1 + r2 - overlap_m;  // centre distance
  if (d <= 0.0) return std::min(r1, r2);
  // Distance from centre 1 to the plane of the intersection circle.
  const double x = (r1 * r1 - r2 * r2 + d * d) / (2.0 * d);
  return std::sqrt(std::abs(r1 * r1 - x * x));
}

double GeometricWallContactRadius(double r, double overlap_m) {
  if (overlap_m <= 0.0) return 0.0;
  const double delta = std::min(overlap_m, r);
  return std::sqrt(2.0 * r * delta - delta * delta);
}

double HertzContactRadius(double effective_radius_m, double overlap_m) {
  if (overlap_m <= 0.0) return 0.0;
  return std::sqrt(effective_radius_m * overlap_m);
}

double RadiusCorrectionFactor(RadiusCorrection correction, double effective_modulus_sim_Pa,
                              double effective_modulus_real_Pa) {
  const double ratio = effective_modulus_sim_Pa / effective_modulus_real_Pa;
  switch (correction) {
    case RadiusCorrection::kZhou: return std::pow(ratio, 0.2);
    case RadiusCorrection::kSameForce: return std::cbrt(ratio);
    case RadiusCorrection::kNone: return 1.0;
  }
  return 1.0;
}

double BatchelorOBrienConductance(double k1_W_mK, double k2_W_mK, double contact_radius_m) {
  const double sum = k1_W_mK + k2_W_mK;
  if (sum <= 0.0) return 0.0;
  return 4.0 * k1_W_mK * k2_W_mK / sum * contact_radius_m;
}

ConductanceTable::ConductanceTable(const ThermalGeometry& geometry, ContactRadiusModel radius,
                                   RadiusCorrection correction, bool adiabatic_walls)
    : radius_m_(geometry.radius_m), material_(geometry.material), radius_(radius) {
  materials_ = static_cast<int>(geometry.materials.size());
  walls_ = static_cast<int>(geometry.walls.size());
  if (materials_ == 0) throw UsageError("thermal geometry has no materials");
  for (std::size_t p = 0; p < geometry.material.size(); ++p) {
    if (geometry.material[p] < 0 || geometry.material[p] >= materials_) {
      throw UsageError("thermal geometry: particle " + std::to_string(p) + " has material index " +
                       std::to_string(geometry.material[p]) + ", expected 0.." +
                       std::to_string(materials_ - 1));
    }
  }
  auto factor = [&](const ThermalGeometry::MaterialProps& a, const ThermalGeometry::MaterialProps& b) {
    const double e_sim = EffectiveYoung(a.youngs_modulus_Pa, a.poisson_ratio, b.youngs_modulus_Pa, b.poisson_ratio);
    const double e_real =
        EffectiveYoung(a.youngs_modulus_real_Pa, a.poisson_ratio, b.youngs_modulus_real_Pa, b.poisson_ratio);
    return BatchelorOBrienConductance(a.conductivity_W_mK, b.conductivity_W_mK, 1.0) *
           RadiusCorrectionFactor(correction, e_sim, e_real);
  };
  pair_factor_.resize(static_cast<std::size_t>(materials_) * materials_);
  for (int a = 0; a < materials_; ++a) {
    for (int b = 0; b < materials_; ++b) {
      pair_factor_[static_cast<std::size_t>(a) * materials_ + b] =
          factor(geometry.materials[a], geometry.materials[b]);
    }
  }
  wall_factor_.resize(static_cast<std::size_t>(materials_) * walls_);
  for (int w = 0; w < walls_; ++w) {
    const int wm = geometry.walls[w].material;
    if (wm < 0 || wm >= materials_) {
      throw UsageError("thermal geometry: wall \"" + geometry.walls[w].name + "\" has material index " +
                       std::to_string(wm) + ", expected 0.." + std::to_string(materials_ - 1));
    }
    for (int a = 0; a < materials_; ++a) {
      wall_factor_[static_cast<std::size_t>(a) * walls_ + w] =
          adiabatic_walls ? 0.0 : factor(geometry.materials[a], geometry.materials[wm]);
    }
  }
}

double ConductanceTable::Factor(std::int32_t i, std::int32_t j) const {
  const int mi = material_[i];
  if (j >= 0) return pair_factor_[static_cast<std::size_t>(mi) * materials_ + material_[j]];
  const int w = -1 - j;
  if (w >= walls_) return 0.0;
  return wall_factor_[static_cast<std::size_t>(mi) * walls_ + w];
}

double ConductanceTable::SimulatedRadius(const ContactSample& c) const {
  const double ri = radius_m_[c.i];
  const double delta = c.overlap_m;
  if (c.is_wall()) {
    return radius_ == ContactRadiusModel::kGeometric ? GeometricWallContactRadius(ri, delta)
                                                     : HertzContactRadius(ri, delta);
  }
  const double rj = radius_m_[c.j];
  return radius_ == ContactRadiusModel::kGeometric ? GeometricContactRadius(ri, rj, delta)
                                                   : HertzContactRadius(ri * rj / (ri + rj), delta);
}

}  // namespace drumlab::solver

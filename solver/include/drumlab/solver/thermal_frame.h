// The contract between the mechanics and the thermal model. Heat does not act back on the motion
// (one-way coupling), so the mechanics hands the thermal side one ContactFrame per sampling
// interval: the contacts present at the end of the interval (for conduction, eq. 11-12) and the
// heat each particle absorbed during it (eqs. 6-10 at lambda = 1, after the partition rule).
// Direct mode consumes frames as they are produced; replay records a window and cycles it.
#ifndef DRUMLAB_SOLVER_THERMAL_FRAME_H_
#define DRUMLAB_SOLVER_THERMAL_FRAME_H_

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace drumlab::solver {

enum class Mechanism : int { kSliding = 0, kRolling = 1, kViscous = 2 };
enum class Partner : int { kParticleParticle = 0, kParticleWall = 1 };
inline constexpr int kMechanisms = 3;
inline constexpr int kPartners = 2;
inline constexpr int HeatIndex(Mechanism m, Partner p) {
  return static_cast<int>(m) * kPartners + static_cast<int>(p);
}
inline constexpr const char* kMechanismNames[kMechanisms] = {"sliding", "rolling", "viscous"};
inline constexpr const char* kPartnerNames[kPartners] = {"particle_particle", "particle_wall"};

// One contact at a sampling instant.
struct ContactSample {
  std::int32_t i = 0;  // particle index
  std::int32_t j = 0;  // other particle index, or -1 - wall_index for a wall contact
  float overlap_m = 0.0f;
  float normal_force_N = 0.0f;  // elastic normal force
  bool is_wall() const { return j < 0; }
  int wall() const { return -1 - j; }
};

struct ContactFrame {
  double time_s = 0.0;      // drum time at the end of the interval (0 = rotation start)
  double interval_s = 0.0;  // length of the interval the energies were accumulated over
  std::vector<ContactSample> contacts;
  // absorbed_J[HeatIndex(m, p)][i]: heat particle i absorbed during the interval from mechanism m
  // at contacts with partner kind p, at lambda = 1 and after the partition rule.
  std::array<std::vector<double>, kMechanisms * kPartners> absorbed_J;
  // The walls' share of the generated heat per mechanism (leaves the particle system) [J].
  std::array<double, kMechanisms> wall_share_J{};
  std::vector<float> speed_m_s;  // particle speed relative to the (still) air at the frame time
};

// Static data the thermal side needs alongside the frames.
struct ThermalGeometry {
  std::vector<double> radius_m;
  std::vector<double> mass_kg;
  std::vector<int> material;  // index into materials
  struct Wall {
    std::string name;  // "ring", "back_wall", "front_wall", or the STL file name
    int material = 0;
  };
  std::vector<Wall> walls;
  struct MaterialProps {
    std::string name;
    double youngs_modulus_Pa = 0.0;
    double youngs_modulus_real_Pa = 0.0;
    double poisson_ratio = 0.0;
    double conductivity_W_mK = 0.0;
    double heat_capacity_J_kgK = 0.0;
  };
  std::vector<MaterialProps> materials;
};

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_THERMAL_FRAME_H_

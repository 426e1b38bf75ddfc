// Heat leaving through the metal mesh front: the layer of particles touching the mesh (the drum's
// front wall, which the camera looks through) gives heat to the room air through the mesh's open
// area by natural convection. The front face of the bed is a vertical surface about the drum's
// diameter high, so h is that of a vertical plate in free convection: Churchill & Chu (1975),
// Int. J. Heat Mass Transfer 18, 1323, eq. 4: Nu_L = 0.68 + 0.670 Ra_L^(1/4) / [1 +
// (0.492/Pr)^(9/16)]^(4/9). For air at 20 °C, L = 0.25 m and a bed 2 K above the room,
// Ra_L = 3.2e6 and h = Nu_L k/L = 2.3 W/(m² K); h grows as ΔT^(1/4), which is linearised here
// (one h for the run). Free convection of gases spans 2-25 W/(m² K) (Incropera, Fundamentals of
// Heat and Mass Transfer, 6th ed., Table 1.1).
//
// The face a particle of the front layer shows to the mesh is its projected disc pi r², so the
// loss of particle i is h phi pi r_i² chi_i (T_i - T_room), chi_i the share of the time it touches
// the wall named "front_wall" (the analytic drum's front; in an STL drum the file front_wall.stl).
#ifndef DRUMLAB_SOLVER_EFFECTS_MESH_FRONT_H_
#define DRUMLAB_SOLVER_EFFECTS_MESH_FRONT_H_

#include <array>
#include <cstddef>
#include <numbers>
#include <string>
#include <vector>

#include "drumlab/solver/effects/effect.h"

namespace drumlab::solver {

// Whether a wall is the mesh: the analytic drum's front, or an STL wall from a file front_wall.stl
// (STL walls carry their file's name).
inline bool IsMeshFrontWall(const std::string& wall_name) {
  return wall_name == "front_wall" || wall_name == "front_wall.stl" || wall_name == "front_wall.STL";
}

struct MeshFrontEffect {
  bool enabled = false;
  double h_W_m2K = 2.5;            // Churchill & Chu (1975) at ΔT = 2 K: 2.3 W/(m² K)
  double open_fraction = 0.5;      // open share of the mesh (its transmission)
  double room_temperature_K = 293.15;
  template <class V>
  void Visit(V& v) {
    v.Field("enabled", enabled, "loss from the bed's front layer through the mesh front to the room");
    v.Field("h_W_m2K", h_W_m2K, "free-convection coefficient of the front face [W/(m2 K)]",
            config::NonNegative());
    v.Field("open_fraction", open_fraction, "open share of the mesh [-]", config::InRange(0.0, 1.0));
    v.Field("room_temperature_K", room_temperature_K, "room temperature in front of the mesh [K]",
            config::Positive());
  }
};

struct MeshFront : EffectDefaults {
  static constexpr const char* kName = "mesh_front";
  using Config = MeshFrontEffect;
  struct Slot {
    MeshFrontEffect mesh_front;
  };
  static Config& Of(Slot& s) { return s.mesh_front; }
  static const Config& Of(const Slot& s) { return s.mesh_front; }

  // Plausible h: free convection of gases, 1-25 W/(m² K) (Incropera Table 1.1; 1 for a bed less
  // than 1 K above the room, h ∝ ΔT^(1/4)). Searched in log space past both ends.
  static std::vector<EffectParameter> Parameters() { return {{"h_W_m2K", "", 0.1, 100.0, 3.0, true, 1.0, 25.0}}; }
  // Not in the default list: like fixed-h convection and radiation its loss is a constant
  // conductance to the room, so on temperature curves the three differ only in magnitude; it is
  // a candidate when the job names it.
  static constexpr bool kDefaultCandidate = false;

  static constexpr bool kLoss = true;
  static constexpr const char* kBalanceKey = "particles_through_mesh_J";
  static constexpr std::array<const char*, 1> kWeightNames = {"front_area_m2"};
  struct Weighting {
    explicit Weighting(const ThermalGeometry& g) {
      for (std::size_t w = 0; w < g.walls.size(); ++w)
        if (IsMeshFrontWall(g.walls[w].name)) front = static_cast<int>(w);
    }
    // pi r² chi: the particle's share of the bed's front face.
    std::array<double, 1> operator()(const ParticleExposure& x) const {
      const bool touches = front >= 0 && static_cast<std::size_t>(front) < x.wall_contact.size();
      return {touches ? std::numbers::pi * x.radius_m * x.radius_m * x.wall_contact[front] : 0.0};
    }
    int front = -1;  // index of the mesh among the geometry's walls (-1: none, no loss)
  };
  static std::array<double, 1> Coefficients(const Config& m) {
    return {m.enabled ? m.h_W_m2K * m.open_fraction : 0.0};
  }
  static double Reservoir_K(const Config& m) { return m.room_temperature_K; }

  static constexpr bool kAirExchange = true;  // free convection through the mesh's open area
  static std::vector<std::string> RegressionTerms() { return {"loss"}; }
};

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_EFFECTS_MESH_FRONT_H_

// The filling of the drum (internal): the particles' diameters from the configured distribution
// and their starting positions, deterministic for the seed.
#ifndef DRUMLAB_SOLVER_SRC_DEM_FILL_H_
#define DRUMLAB_SOLVER_SRC_DEM_FILL_H_

#include <vector>

#include "drumlab/solver/config.h"
#include "drumlab/solver/vec3.h"

namespace drumlab::solver::internal {

struct FillSite {
  Vec3 x;
  double diameter_m = 0.0;
};

// The smallest diameter the configured distribution draws.
double MinDiameter(const ParticlesConfig& p);

// The filling of a config: positions and diameters of every particle, deterministic for the seed.
std::vector<FillSite> FillSites(const SimulationConfig& c);

}  // namespace drumlab::solver::internal

#endif  // DRUMLAB_SOLVER_SRC_DEM_FILL_H_

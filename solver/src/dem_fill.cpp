// The filling of the drum: particle diameters from the configured distribution, positions on a
// hexagonal lattice or by random sequential insertion.
#include "dem_fill.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <unordered_map>

#include <fmt/format.h>

#include "drumlab/core/errors.h"

namespace drumlab::solver::internal {
namespace {

// splitmix64: a small portable generator, so a seed gives the same filling on every platform.
struct Rng {
  std::uint64_t state;
  std::uint64_t Next() {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }  // [0, 1)
  double Normal() {
    const double u1 = std::max(Uniform(), 1e-300), u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  }
};

double MaxDiameter(const ParticlesConfig& p) {
  if (p.size_distribution == "uniform") return p.diameter_m + p.diameter_spread_m;
  if (p.size_distribution == "normal") return p.diameter_m + 3.0 * p.diameter_spread_m;
  return p.diameter_m;
}

}  // namespace

double MinDiameter(const ParticlesConfig& p) {
  if (p.size_distribution == "uniform") return p.diameter_m - p.diameter_spread_m;
  if (p.size_distribution == "normal") return std::max(0.1 * p.diameter_m, p.diameter_m - 3.0 * p.diameter_spread_m);
  return p.diameter_m;
}

namespace {

// Diameter of the next particle from the configured distribution.
double DrawDiameter(const ParticlesConfig& p, Rng& rng) {
  double d = p.diameter_m;
  if (p.size_distribution == "uniform") {
    d += p.diameter_spread_m * (2.0 * rng.Uniform() - 1.0);
  } else if (p.size_distribution == "normal") {
    const double z = std::clamp(rng.Normal(), -3.0, 3.0);
    d = std::max(MinDiameter(p), d + p.diameter_spread_m * z);
  }
  return d;
}

// Hexagonal lattice sites inside the drum (spacing 1.02 d_max in the cross-section, layers spread
// over the depth), lowest first. In a drum two grains deep this gives two flat planes touching the
// end walls with zero overlap: fill = "lattice" only.
std::vector<Vec3> LatticePositions(const SimulationConfig& c) {
  const double d = MaxDiameter(c.particles);
  const double r = 0.5 * d;
  const double a = 1.02 * d;
  const double ring = 0.5 * c.drum.inner_diameter_m;
  const double inner = ring - r - 0.01 * d;
  const int layers = std::max(0, static_cast<int>(std::floor((c.drum.depth_m - d) / d + 1.0 + 1e-9)));
  std::vector<Vec3> sites;
  if (layers == 0 || inner <= 0) return sites;
  const double dz = layers > 1 ? (c.drum.depth_m - d) / (layers - 1) : 0.0;
  const double row = a * std::sqrt(3.0) / 2.0;
  for (int l = 0; l < layers; ++l) {
    const double z = layers > 1 ? r + l * dz : 0.5 * c.drum.depth_m;
    const double shift = (l % 2) * 0.5 * a;
    int k = 0;
    for (double y = -inner; y <= inner && sites.size() < static_cast<std::size_t>(c.particles.count); y += row, ++k) {
      const double half = std::sqrt(std::max(0.0, inner * inner - y * y));
      const double x0 = (k % 2) * 0.5 * a + shift;
      const double start = x0 - std::ceil((half + x0) / a) * a;
      for (double x = start; x <= half; x += a) {
        if (x * x + y * y <= inner * inner) sites.push_back({x, y, z});
      }
    }
  }
  std::stable_sort(sites.begin(), sites.end(), [](const Vec3& p, const Vec3& q) {
    if (p.y != q.y) return p.y < q.y;
    if (std::abs(p.x) != std::abs(q.x)) return std::abs(p.x) < std::abs(q.x);
    return p.z < q.z;
  });
  return sites;
}

// Random sequential insertion (the procedure of LIGGGHTS insert/pack): each particle at a uniform
// random point of the drum volume that keeps it clear of the walls and of every particle placed
// before it, up to particles.fill_attempts tries. Neighbours are found in a hashed cell grid, so
// memory is O(count) whatever the drum size.
std::vector<FillSite> RandomSites(const SimulationConfig& c, Rng& rng) {
  const ParticlesConfig& p = c.particles;
  const double d_max = MaxDiameter(p);
  const double gap = 0.005 * d_max;  // clear of the walls: no initial wall overlap
  const double ring = 0.5 * c.drum.inner_diameter_m;
  const double cell = d_max;
  auto cell_of = [&](double v) { return static_cast<std::int64_t>(std::floor(v / cell)); };
  auto key_of = [](std::int64_t ix, std::int64_t iy, std::int64_t iz) {
    return (ix & 0x1fffff) | ((iy & 0x1fffff) << 21) | ((iz & 0x1fffff) << 42);
  };
  std::unordered_map<std::int64_t, std::vector<int>> grid;
  std::vector<FillSite> sites;
  sites.reserve(static_cast<std::size_t>(p.count));
  for (int k = 0; k < p.count; ++k) {
    const double d = DrawDiameter(p, rng);
    const double r = 0.5 * d;
    const double radial = ring - r - gap;
    const double z_lo = r + gap, z_hi = c.drum.depth_m - r - gap;
    if (radial <= 0.0 || z_hi < z_lo) throw UsageError(fmt::format("particles.diameter_m: a particle of {} m does not fit in the drum", d));
    bool placed = false;
    for (int attempt = 0; attempt < p.fill_attempts && !placed; ++attempt) {
      // Uniform in the disc: radius from sqrt(u).
      const double rho = radial * std::sqrt(rng.Uniform());
      const double phi = 2.0 * std::numbers::pi * rng.Uniform();
      const Vec3 x{rho * std::cos(phi), rho * std::sin(phi), z_lo + (z_hi - z_lo) * rng.Uniform()};
      const std::int64_t cx = cell_of(x.x), cy = cell_of(x.y), cz = cell_of(x.z);
      bool clear = true;
      for (std::int64_t a = cx - 1; a <= cx + 1 && clear; ++a)
        for (std::int64_t b = cy - 1; b <= cy + 1 && clear; ++b)
          for (std::int64_t e = cz - 1; e <= cz + 1 && clear; ++e) {
            auto it = grid.find(key_of(a, b, e));
            if (it == grid.end()) continue;
            for (int j : it->second) {
              const double contact = r + 0.5 * sites[static_cast<std::size_t>(j)].diameter_m;
              if (Norm2(x - sites[static_cast<std::size_t>(j)].x) < contact * contact) {
                clear = false;
                break;
              }
            }
          }
      if (!clear) continue;
      grid[key_of(cx, cy, cz)].push_back(k);
      sites.push_back({x, d});
      placed = true;
    }
    if (!placed) {
      const double vol = std::numbers::pi * ring * ring * c.drum.depth_m;
      double solid = 0.0;
      for (const FillSite& s : sites) solid += std::numbers::pi / 6.0 * std::pow(s.diameter_m, 3);
      throw UsageError(fmt::format(
          "particles.count = {} overfills the drum: random insertion placed {} particles ({:.1f} % of the drum volume "
          "{:.4g} m3 as solid) and found no free place for the next one in particles.fill_attempts = {} tries; "
          "lower particles.count or raise particles.fill_attempts",
          p.count, k, 100.0 * solid / vol, vol, p.fill_attempts));
    }
  }
  return sites;
}

}  // namespace

// The filling of a config: positions and diameters of every particle, deterministic for the seed.
std::vector<FillSite> FillSites(const SimulationConfig& c) {
  Rng rng{c.particles.seed};
  if (c.particles.fill == "random") return RandomSites(c, rng);
  const std::vector<Vec3> lattice = LatticePositions(c);
  if (lattice.size() < static_cast<std::size_t>(c.particles.count)) {
    const double ring = 0.5 * c.drum.inner_diameter_m;
    const double vol = std::numbers::pi * ring * ring * c.drum.depth_m;
    const double solid = c.particles.count * std::numbers::pi / 6.0 * std::pow(c.particles.diameter_m, 3);
    throw UsageError(fmt::format(
        "particles.count = {} overfills the drum: {} particles of diameter {:.4g} m are {:.1f} % of the drum volume "
        "({:.4g} m3) as solid, but the filling lattice holds at most {} (spacing 1.02 d); try particles.fill = "
        "\"random\"",
        c.particles.count, c.particles.count, c.particles.diameter_m, 100.0 * solid / vol, vol, lattice.size()));
  }
  const double d_max = MaxDiameter(c.particles);
  std::vector<FillSite> sites;
  sites.reserve(static_cast<std::size_t>(c.particles.count));
  for (int k = 0; k < c.particles.count; ++k) {
    FillSite s{lattice[static_cast<std::size_t>(k)], DrawDiameter(c.particles, rng)};
    // In-plane jitter below the lattice gap (0.02 d).
    s.x.x += 0.009 * d_max * (2.0 * rng.Uniform() - 1.0);
    s.x.y += 0.009 * d_max * (2.0 * rng.Uniform() - 1.0);
    sites.push_back(s);
  }
  return sites;
}

}  // namespace drumlab::solver::internal

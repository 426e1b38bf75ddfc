// The paper's drum on top of the DEM engine: walls from the config, filling, rotation, frames for
// the thermal model, log table, time series, snapshots, restart, summary.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <random>
#include <unordered_map>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "dem_output.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/progress.h"
#include "contact/registry.h"
#include "drumlab/solver/dem.h"
#include "engine.h"
#include "drumlab/solver/observables.h"
#include "drumlab/solver/stl.h"
#include "thermal_io.h"

namespace drumlab::solver {
namespace {

constexpr double kGravity = 9.81;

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
double MinDiameter(const ParticlesConfig& p) {
  if (p.size_distribution == "uniform") return p.diameter_m - p.diameter_spread_m;
  if (p.size_distribution == "normal") return std::max(0.1 * p.diameter_m, p.diameter_m - 3.0 * p.diameter_spread_m);
  return p.diameter_m;
}

struct FillSite {
  Vec3 x;
  double diameter_m = 0.0;
};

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

double Omega(const SimulationConfig& c) { return c.drum.rpm * 2.0 * std::numbers::pi / 60.0; }

}  // namespace

// ---- ledger and summary JSON ---------------------------------------------------------------------

double EnergyLedger::Dissipated() const {
  double d = 0.0;
  for (double v : dissipated_J) d += v;
  return d;
}

double EnergyLedger::BalanceRelativeError() const {
  const double d = Dissipated();
  const double change = kinetic_J + potential_J + elastic_J - initial_mechanical_J;
  const double scale = std::max(std::abs(input_work_J), d);
  if (scale <= 0.0) return 0.0;
  return std::abs(input_work_J - change - d) / scale;
}

nlohmann::json ToJson(const EnergyLedger& e) {
  nlohmann::json j;
  j["input_work_J"] = e.input_work_J;
  j["kinetic_J"] = e.kinetic_J;
  j["potential_J"] = e.potential_J;
  j["elastic_J"] = e.elastic_J;
  j["initial_mechanical_J"] = e.initial_mechanical_J;
  j["dissipated_total_J"] = e.Dissipated();
  j["balance_relative_error"] = e.BalanceRelativeError();
  return j;
}

nlohmann::json ToJson(const MechanicsSummary& s) {
  nlohmann::json j;
  j["particles"] = s.particles;
  j["steps"] = s.steps;
  j["simulated_time_s"] = s.simulated_time_s;
  j["settle_time_s"] = s.settle_time_s;
  j["wall_time_s"] = s.wall_time_s;
  j["threads"] = s.threads;
  j["particle_steps_per_s"] = s.particle_steps_per_s;
  j["energy_balance_relative_error"] = s.energy_balance_relative_error;
  nlohmann::json d;
  for (int m = 0; m < kMechanisms; ++m)
    for (int p = 0; p < kPartners; ++p)
      d[kMechanismNames[m]][kPartnerNames[p]] =
          s.energy.dissipated_J[HeatIndex(static_cast<Mechanism>(m), static_cast<Partner>(p))];
  d["total"] = s.energy.Dissipated();
  j["dissipated_J"] = d;
  j["energy"] = ToJson(s.energy);
  j["dynamic_angle_of_repose_deg"] = s.dynamic_angle_of_repose_deg;
  j["centre_of_mass_angle_deg"] = s.centre_of_mass_angle_deg;
  j["surface_curvature_deg"] = s.surface_curvature_deg;
  j["fraction_in_flight"] = s.fraction_in_flight;
  j["froude_number"] = s.froude_number;
  j["regime"] = s.regime;
  j["critical_time_step_s"] = s.critical_time_step_s;
  j["time_step_s"] = s.time_step_s;
  j["mean_contacts_per_particle"] = s.mean_contacts_per_particle;
  j["max_overlap_ratio"] = s.max_overlap_ratio;
  j["max_wall_overlap_ratio"] = s.max_wall_overlap_ratio;
  j["neighbour_rebuilds"] = s.neighbour_rebuilds;
  if (s.have_settled_packing) j["settled_packing"] = ToJson(s.settled_packing);
  j["timing_s"] = {{"neighbour", s.timing.neighbour_s},
                   {"forces", s.timing.forces_s},
                   {"pair_forces", s.timing.pair_forces_s},
                   {"integrate", s.timing.integrate_s},
                   {"output", s.timing.output_s},
                   {"total", s.timing.total_s}};
  return j;
}

// The normal contact model supplies the critical steps; the run supplies the smallest particle,
// the wall materials and the reference impact speed.
TimeStepLimits ComputeTimeStepLimits(const SimulationConfig& c) {
  contact::ContactModelChoice names;
  names.normal = c.contact.normal;
  names.damping = c.contact.damping;
  names.friction = c.contact.friction;
  names.rolling = c.contact.rolling;
  names.rolling_lever_arm = c.contact.rolling_lever_arm;
  contact::ResolvedContactModel model;
  std::string reason;
  if (!contact::ResolveContactModel(names, &model, &reason)) throw UsageError(reason);
  contact::TimeStepInput in;
  in.particle = c.ParticleMaterial();
  in.radius_m = 0.5 * MinDiameter(c.particles);
  // Reference impact speed: twice the rim speed or a fall across the drum, whichever is larger.
  const double ring = 0.5 * c.drum.inner_diameter_m;
  in.reference_speed_m_s = std::max(2.0 * std::abs(Omega(c)) * ring, std::sqrt(2.0 * kGravity * 2.0 * ring));
  std::vector<const std::string*> walls;
  if (c.drum.geometry == "stl") {
    for (const std::string& w : c.drum.stl_materials) walls.push_back(&w);
  } else {
    walls = {&c.drum.ring.material, &c.drum.back_wall.material, &c.drum.front_wall.material};
  }
  for (const std::string* wall : walls) {
    auto it = c.materials.find(*wall);
    if (it != c.materials.end()) in.wall_materials.push_back(it->second);
  }
  return contact::NormalTimeStepLimits(model, in);
}

// ---- the simulation ---------------------------------------------------------------------------

struct DemSimulation::Impl {
  SimulationConfig cfg;
  std::vector<std::string> material_names;
  std::map<std::string, int> material_index;
  std::unique_ptr<DemEngine> engine;
  double omega = 0.0;
  double dt = 1e-5;
  double ring_radius = 0.0;
  std::vector<int> support_ignored_walls;  // discs: vertical walls do not carry a particle
  std::vector<std::string> wall_names;
  std::vector<int> wall_materials;
  TimeStepLimits limits;
  std::vector<FillSite> fill_sites;  // drawn at construction, placed by Fill()
  double settle_time_s = 0.0;
  bool have_settled_packing = false;
  PackingStatistics settled_packing;
  bool rotating = false;
  // frames
  FrameSink sink;
  std::int64_t frame_steps = 0;
  bool resumed = false;  // LoadRunState: the engine's frame accumulators hold the frame in progress
  // restart files of the run
  std::function<void()> restart_write;
  std::int64_t restart_steps = 0;
  // output
  std::filesystem::path out_dir;
  std::unique_ptr<AppendOnlyLog> timeseries;
  std::unique_ptr<internal::SnapshotWriter> snapshots;
  struct ExtraField {
    std::string name, unit;
    std::function<std::vector<double>()> provider;
  };
  std::vector<ExtraField> extra_fields;
  // summary
  std::vector<FlowObservables> samples;
  double rotation_wall_s = 0.0;
  double output_s = 0.0;
  std::int64_t rotation_steps_timed = 0;
  bool log_header_done = false;
  EnergyLedger last_log_ledger;
  double last_log_time = 0.0;
  double contacts_sum = 0.0;
  std::int64_t contacts_samples = 0;

  explicit Impl(const SimulationConfig& c) : cfg(c) {
    int k = 0;
    for (const auto& [name, m] : cfg.materials) {
      material_names.push_back(name);
      material_index[name] = k++;
    }
    auto material_of = [&](const std::string& key, const std::string& name) {
      auto it = material_index.find(name);
      if (it == material_index.end()) {
        throw UsageError(fmt::format("{}: unknown material \"{}\"", key, name));
      }
      return it->second;
    };
    dt = cfg.run.time_step_s;
    omega = Omega(cfg);
    ring_radius = 0.5 * cfg.drum.inner_diameter_m;
    const int particle_material = material_of("particles.material", cfg.particles.material);

    // Time step against the critical step (refused with the numbers).
    limits = ComputeTimeStepLimits(cfg);
    const double allowed = cfg.run.max_critical_fraction * limits.critical_s();
    if (dt > allowed) {
      throw UsageError(fmt::format(
          "run.time_step_s = {:.4g} s is unstable: it exceeds run.max_critical_fraction = {:.3g} of the critical "
          "step {:.4g} s (Rayleigh {:.4g} s for the smallest particle, Hertz {:.4g} s at an impact of {:.3g} m/s), "
          "i.e. the largest allowed step is {:.4g} s ({:.1f} % of critical requested)",
          dt, cfg.run.max_critical_fraction, limits.critical_s(), limits.rayleigh_s, limits.hertz_s,
          limits.reference_speed_m_s, allowed, 100.0 * dt / limits.critical_s()));
    }
    // The filling is drawn here, so an overfilled drum is refused before any step is run.
    fill_sites = FillSites(cfg);

    EngineOptions o;
    o.time_step_s = dt;
    const double tilt = cfg.drum.axis_tilt_deg * std::numbers::pi / 180.0;
    o.gravity_m_s2 = {0.0, -kGravity * std::cos(tilt), -kGravity * std::sin(tilt)};
    o.threads = cfg.run.threads;
    o.normal = cfg.contact.normal;
    o.damping = cfg.contact.damping;
    o.rolling = cfg.contact.rolling;
    o.wall_rotation_in_rolling = cfg.contact.wall_rotation_in_rolling;
    o.rolling_lever_arm = cfg.contact.rolling_lever_arm;
    o.friction = cfg.contact.friction;
    o.friction_decay_s_m = cfg.contact.friction_decay_s_m;
    o.partition = cfg.thermal.partition;
    o.skin_m = cfg.run.neighbour_skin_m;
    o.max_overlap_ratio = cfg.run.max_overlap_ratio;
    o.max_wall_overlap_ratio = cfg.run.max_wall_overlap_ratio;
    o.particle_particle = cfg.contact.particle_particle;
    o.particle_wall = cfg.contact.particle_wall;
    for (const auto& name : material_names) o.materials.push_back(cfg.materials.at(name));
    o.material_names = material_names;
    o.contain_radius_m = ring_radius * 1.02;
    o.contain_z_min_m = -0.02 * cfg.drum.depth_m;
    o.contain_z_max_m = 1.02 * cfg.drum.depth_m;
    engine = std::make_unique<DemEngine>(o);

    if (cfg.drum.geometry == "stl") {
      if (cfg.drum.stl_materials.size() != cfg.drum.stl_files.size()) {
        throw UsageError(fmt::format("drum.stl_materials: needs one material per STL file ({} files, {} materials)",
                                     cfg.drum.stl_files.size(), cfg.drum.stl_materials.size()));
      }
      for (std::size_t k = 0; k < cfg.drum.stl_files.size(); ++k) {
        std::filesystem::path p = cfg.drum.stl_files[k];
        if (p.is_relative() && !cfg.base_dir.empty()) p = std::filesystem::path(cfg.base_dir) / p;
        WallSpec w;
        w.kind = WallSpec::Kind::kMesh;
        w.mesh = ReadStl(p, cfg.drum.stl_scale);
        w.name = w.mesh.name;
        w.material = material_of("drum.stl_materials", cfg.drum.stl_materials[k]);
        AddWall(std::move(w));
      }
    } else {
      WallSpec ring;
      ring.kind = WallSpec::Kind::kCylinder;
      ring.name = "ring";
      ring.radius_m = ring_radius;
      ring.material = material_of("drum.ring.material", cfg.drum.ring.material);
      AddWall(ring);
      WallSpec back;
      back.kind = WallSpec::Kind::kPlane;
      back.name = "back_wall";
      back.point = {0, 0, 0};
      back.normal = {0, 0, 1};
      back.material = material_of("drum.back_wall.material", cfg.drum.back_wall.material);
      support_ignored_walls.push_back(AddWall(back));
      WallSpec front = back;
      front.name = "front_wall";
      front.point = {0, 0, cfg.drum.depth_m};
      front.normal = {0, 0, -1};
      front.material = material_of("drum.front_wall.material", cfg.drum.front_wall.material);
      support_ignored_walls.push_back(AddWall(front));
    }
    (void)particle_material;
  }

  int AddWall(WallSpec w) {
    // A mesh wall whose triangles all share one z is a disc: it does not carry particles.
    bool flat_z = w.kind == WallSpec::Kind::kMesh && !w.mesh.triangles.empty();
    if (flat_z) {
      const double z0 = w.mesh.triangles[0][0].z;
      for (const auto& t : w.mesh.triangles)
        for (const auto& v : t) flat_z = flat_z && std::abs(v.z - z0) < 1e-9;
    }
    wall_names.push_back(w.name);
    wall_materials.push_back(w.material);
    const int idx = engine->AddWall(std::move(w));
    if (flat_z) support_ignored_walls.push_back(idx);
    return idx;
  }

  std::vector<bool> InFlight() const {
    const auto counts = engine->ContactCounts(support_ignored_walls);
    std::vector<bool> f(counts.size());
    for (std::size_t i = 0; i < counts.size(); ++i) f[i] = counts[i] == 0;
    return f;
  }

  FlowObservables Observe() const {
    const auto& s = engine->state();
    FlowObservables o = ComputeFlowObservables(s.x, s.radius, s.mass, InFlight(), omega, ring_radius, kGravity, s.time_s);
    const auto all = engine->ContactCounts({});
    o.fraction_free = all.empty() ? 0.0
                                  : static_cast<double>(std::count(all.begin(), all.end(), 0)) /
                                        static_cast<double>(all.size());
    return o;
  }

  EnergyLedger Ledger() const {
    EnergyLedger e;
    const auto& s = engine->state();
    e.input_work_J = s.input_work_J;
    e.kinetic_J = engine->KineticEnergy();
    e.potential_J = engine->PotentialEnergy();
    e.elastic_J = engine->ElasticEnergy();
    e.initial_mechanical_J = s.initial_mechanical_J;
    e.dissipated_J = s.dissipated_total_J;
    return e;
  }

  void Fill() {
    const int pm = material_index.at(cfg.particles.material);
    for (const FillSite& site : fill_sites) engine->AddParticle(site.x, 0.5 * site.diameter_m, pm);
    fill_sites = {};
  }

  void WriteDem(h5::Group& g) const;
  // The engine state of a WriteDem group, checked against this config.
  EngineState ReadDem(const h5::Group& g) const;

  void LogHeader() {
    spdlog::info("{:>10} {:>10} {:>9} {:>11} {:>11} {:>11} {:>11} {:>9} {:>9}", "step", "t_s", "angle_deg", "KE_J",
                 "P_slide_W", "P_roll_W", "P_visc_W", "wall_s", "ETA_s");
    log_header_done = true;
  }
};

PackingStatistics DemSimulation::Packing() const {
  const Impl& m = *impl_;
  const auto& s = m.engine->state();
  PackingStatistics out;
  double solid = 0.0, weight = 0.0;
  const Vec3 g = m.engine->options().gravity_m_s2;
  const double g_norm = Norm(g);
  for (std::size_t i = 0; i < s.x.size(); ++i) {
    const double r = s.radius[i];
    solid += 4.0 / 3.0 * std::numbers::pi * r * r * r;
    weight += s.mass[i] * g_norm;
    const double tol = 2e-3 * r;
    const bool on_plane = std::abs(s.x[i].z - r) <= tol || std::abs(s.x[i].z - (m.cfg.drum.depth_m - r)) <= tol;
    if (!on_plane) out.off_plane_share += 1.0;
  }
  if (!s.x.empty()) out.off_plane_share /= static_cast<double>(s.x.size());
  out.solid_fraction_of_drum = solid / (std::numbers::pi * m.ring_radius * m.ring_radius * m.cfg.drum.depth_m);
  const std::vector<Vec3> forces = m.engine->ElasticWallForces();
  const Vec3 up = g_norm > 0.0 ? (-1.0 / g_norm) * g : Vec3{0.0, 1.0, 0.0};
  for (std::size_t w = 0; w < forces.size(); ++w) {
    WallLoad load{m.wall_names[w], forces[w], weight > 0.0 ? Dot(forces[w], up) / weight : 0.0};
    if (std::find(m.support_ignored_walls.begin(), m.support_ignored_walls.end(), static_cast<int>(w)) !=
        m.support_ignored_walls.end())
      out.end_wall_weight_share += load.weight_share;
    out.walls.push_back(std::move(load));
  }
  return out;
}

nlohmann::json ToJson(const PackingStatistics& p) {
  nlohmann::json walls = nlohmann::json::object();
  for (const WallLoad& w : p.walls) walls[w.wall] = w.weight_share;
  return {{"solid_fraction_of_drum", p.solid_fraction_of_drum},
          {"off_plane_share", p.off_plane_share},
          {"end_wall_weight_share", p.end_wall_weight_share},
          {"wall_weight_share", walls}};
}

DemSimulation::DemSimulation(const SimulationConfig& config) : impl_(std::make_unique<Impl>(config)) {}
DemSimulation::DemSimulation(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
DemSimulation::~DemSimulation() = default;
DemSimulation::DemSimulation(DemSimulation&&) noexcept = default;
DemSimulation& DemSimulation::operator=(DemSimulation&&) noexcept = default;

void DemSimulation::FillAndSettle() {
  Impl& m = *impl_;
  if (m.engine->particle_count() > 0) throw UsageError("FillAndSettle: the drum is already filled");
  m.Fill();
  m.engine->SetWallAngularVelocity(0.0);
  const auto t0 = std::chrono::steady_clock::now();
  const std::int64_t chunk = std::max<std::int64_t>(1, std::llround(0.01 / m.dt));
  const std::int64_t min_steps = std::llround(0.1 / m.dt);
  const std::int64_t max_steps = std::llround(m.cfg.run.settle_max_s / m.dt);
  Progress progress("settle [s]", m.cfg.run.settle_max_s, 10.0, Progress::End::kAtMost);
  std::int64_t steps = 0;
  double ke = 0.0;
  bool at_rest = false;
  try {
    while (steps < max_steps) {
      const std::int64_t n = std::min(chunk, max_steps - steps);
      m.engine->Step(n);
      steps += n;
      ke = m.engine->KineticEnergy();
      progress.Update(static_cast<double>(steps) * m.dt, fmt::format("KE {:.3e} J", ke));
      if (steps >= min_steps && ke < m.cfg.run.settle_kinetic_energy_J) {
        at_rest = true;
        break;
      }
    }
  } catch (const BlowUpError& e) {
    throw RuntimeFailure(fmt::format("while settling: {}", e.what()));
  }
  progress.Finish(fmt::format("KE {:.3e} J", ke));
  m.settle_time_s = static_cast<double>(steps) * m.dt;
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  m.settled_packing = Packing();
  m.have_settled_packing = true;
  spdlog::info("packing: {:.1f} % of the drum volume solid, {:.1f} % of the particles off the two wall planes, end "
               "walls carry {:.1f} % of the bed's weight{}",
               100.0 * m.settled_packing.solid_fraction_of_drum, 100.0 * m.settled_packing.off_plane_share,
               100.0 * m.settled_packing.end_wall_weight_share,
               at_rest ? "" : " (the bed is not at rest: the shares are no static balance)");
  if (at_rest) {
    spdlog::info("settled {} particles in {:.3f} s of drum time ({:.1f} s wall), KE {:.3e} J",
                 m.engine->particle_count(), m.settle_time_s, wall, ke);
  } else {
    spdlog::warn("settling stopped at run.settle_max_s = {} s with KE {:.3e} J above run.settle_kinetic_energy_J = "
                 "{:.3e} J; rotation starts anyway",
                 m.cfg.run.settle_max_s, ke, m.cfg.run.settle_kinetic_energy_J);
  }
  m.engine->ResetClock();
  m.engine->SetWallAngularVelocity(m.omega);
  m.engine->ResetLedger();
  m.rotating = true;
  m.samples.clear();
}

void DemSimulation::SetFrameSink(FrameSink sink, double interval_s) {
  Impl& m = *impl_;
  if (!(interval_s > 0)) throw UsageError(fmt::format("SetFrameSink: interval {} s must be positive", interval_s));
  m.sink = std::move(sink);
  m.frame_steps = std::max<std::int64_t>(1, std::llround(interval_s / m.dt));
  if (m.resumed) return;
  ContactFrame discard;
  m.engine->TakeFrame(&discard);  // frames start now
}

void DemSimulation::SetRestartPoint(std::function<void()> write, double interval_s) {
  Impl& m = *impl_;
  if (!(interval_s > 0)) throw UsageError(fmt::format("SetRestartPoint: interval {} s must be positive", interval_s));
  m.restart_write = std::move(write);
  m.restart_steps = std::max<std::int64_t>(1, std::llround(interval_s / m.dt));
}

void DemSimulation::SetOutputDirectory(const std::filesystem::path& dir) {
  Impl& m = *impl_;
  m.out_dir = dir;
  m.timeseries.reset();
  m.snapshots.reset();
  if (dir.empty()) return;
  std::filesystem::create_directories(dir);
  // A new table: the rows of an earlier run in this folder would precede this run's, their clock
  // starting again at 0 (LoadRunState continues a table instead).
  const auto ts = dir / "timeseries.csv";
  std::filesystem::remove(ts);
  m.timeseries = std::make_unique<AppendOnlyLog>(ts);
  std::string h = "time_s,drum_angle_deg,kinetic_J,potential_J,elastic_J,input_work_J";
  for (int k = 0; k < kMechanisms; ++k)
    for (int p = 0; p < kPartners; ++p) h += fmt::format(",dissipated_{}_{}_J", kMechanismNames[k], kPartnerNames[p]);
  h += ",balance_relative_error,dynamic_angle_of_repose_deg,centre_of_mass_angle_deg,fraction_in_flight,"
       "surface_curvature_deg,contacts,regime,fraction_free";
  m.timeseries->Append(h);
}

void DemSimulation::SetSnapshotField(std::string name, std::string unit, std::function<std::vector<double>()> provider) {
  impl_->extra_fields.push_back({std::move(name), std::move(unit), std::move(provider)});
}

void DemSimulation::WriteSnapshot() {
  Impl& m = *impl_;
  if (m.out_dir.empty()) throw UsageError("WriteSnapshot: no output directory set");
  const auto t0 = std::chrono::steady_clock::now();
  const auto& s = m.engine->state();
  if (!m.snapshots) m.snapshots = std::make_unique<internal::SnapshotWriter>(m.out_dir / "snapshots.h5", s);
  auto flat = [](const std::vector<Vec3>& v) {
    std::vector<double> out;
    out.reserve(3 * v.size());
    for (const auto& a : v) out.insert(out.end(), {a.x, a.y, a.z});
    return out;
  };
  std::vector<internal::SnapshotWriter::Field> fields;
  fields.push_back({"position", "m", flat(s.x)});
  fields.push_back({"velocity", "m/s", flat(s.v)});
  fields.push_back({"angular_velocity", "rad/s", flat(s.w)});
  fields.push_back({"dissipated_energy", "J", s.dissipated_J});
  for (const auto& f : m.extra_fields) {
    auto values = f.provider();
    if (values.size() != s.x.size()) {
      throw UsageError(fmt::format("snapshot field {} has {} values for {} particles", f.name, values.size(), s.x.size()));
    }
    fields.push_back({f.name, f.unit, std::move(values)});
  }
  m.snapshots->Write(s.step, s.time_s, fields);
  m.output_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void DemSimulation::Advance(double drum_time_s) {
  if (drum_time_s < 0) throw UsageError(fmt::format("Advance: negative time {} s", drum_time_s));
  AdvanceToStep(impl_->engine->state().step + std::llround(drum_time_s / impl_->dt));
}

void DemSimulation::AdvanceToStep(std::int64_t target) {
  Impl& m = *impl_;
  if (!m.rotating) throw UsageError("Advance: call FillAndSettle() or start from a restart first");
  DemEngine& e = *m.engine;
  const std::int64_t start = e.state().step;
  if (target < start) throw UsageError(fmt::format("Advance: step {} is behind the current step {}", target, start));
  const std::int64_t ts_steps = std::max<std::int64_t>(1, std::llround(m.cfg.output.timeseries_interval_s / m.dt));
  const std::int64_t snap_steps = (m.cfg.output.snapshot_interval_s > 0 && !m.out_dir.empty())
                                      ? std::max<std::int64_t>(1, std::llround(m.cfg.output.snapshot_interval_s / m.dt))
                                      : 0;
  const std::int64_t log_steps = std::max<std::int64_t>(1, m.cfg.run.log_every_steps);
  auto next_multiple = [](std::int64_t now, std::int64_t every) { return (now / every + 1) * every; };
  if (!m.log_header_done) {
    m.LogHeader();
    m.last_log_ledger = m.Ledger();
    m.last_log_time = e.state().time_s;
  }
  const auto wall0 = std::chrono::steady_clock::now();
  const EngineTimings before = e.timings();  // the engine's timings add up over its life
  const double output_before_s = m.output_s;
  while (e.state().step < target) {
    const std::int64_t now = e.state().step;
    std::int64_t next = std::min(target, next_multiple(now, ts_steps));
    next = std::min(next, next_multiple(now, log_steps));
    if (m.sink) next = std::min(next, next_multiple(now, m.frame_steps));
    if (snap_steps > 0) next = std::min(next, next_multiple(now, snap_steps));
    if (m.restart_steps > 0) next = std::min(next, next_multiple(now, m.restart_steps));
    const auto t0 = std::chrono::steady_clock::now();
    try {
      e.Step(next - now);
    } catch (const BlowUpError& err) {
      std::string saved = " (no output directory: last good state not written)";
      if (!m.out_dir.empty()) {
        const auto path = m.out_dir / "last_good_state.h5";
        DemSimulation tmp(std::make_unique<Impl>(m.cfg));
        tmp.impl_->engine->SetState(e.last_good_state());
        tmp.impl_->settle_time_s = m.settle_time_s;
        tmp.impl_->rotating = true;
        tmp.SaveRestart(path);
        saved = fmt::format("; last good state (step {}) written to {}", e.last_good_state().step, path.string());
      }
      throw BlowUpError(std::string(err.what()) + saved, err.step(), err.particle(), err.cause());
    }
    m.rotation_wall_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    m.rotation_steps_timed += next - now;
    const auto o0 = std::chrono::steady_clock::now();
    const std::int64_t st = e.state().step;
    if (m.sink && st % m.frame_steps == 0) {
      ContactFrame frame;
      e.TakeFrame(&frame);
      m.sink(frame);
    }
    if (st % ts_steps == 0) {
      FlowObservables obs = m.Observe();
      m.samples.push_back(obs);
      const auto contacts = e.Contacts().size();
      m.contacts_sum += static_cast<double>(contacts);
      ++m.contacts_samples;
      if (m.timeseries) {
        const EnergyLedger l = m.Ledger();
        std::string row = fmt::format("{:.9g},{:.6g},{:.9g},{:.9g},{:.9g},{:.9g}", e.state().time_s,
                                      e.state().wall_angle_rad * 180.0 / std::numbers::pi, l.kinetic_J, l.potential_J,
                                      l.elastic_J, l.input_work_J);
        for (double d : l.dissipated_J) row += fmt::format(",{:.9g}", d);
        row += fmt::format(",{:.4g},{:.4g},{:.4g},{:.4g},{:.4g},{},{}", l.BalanceRelativeError(),
                           obs.dynamic_angle_of_repose_deg, obs.centre_of_mass_angle_deg, obs.fraction_in_flight,
                           obs.surface_curvature_deg, contacts, obs.regime);
        row += fmt::format(",{:.4g}", obs.fraction_free);
        m.timeseries->Append(row);
      }
    }
    if (snap_steps > 0 && st % snap_steps == 0) WriteSnapshot();
    if (st % log_steps == 0 || st == target) {
      const EnergyLedger l = m.Ledger();
      const double span = e.state().time_s - m.last_log_time;
      auto power = [&](Mechanism mech) {
        double now_j = 0.0, before = 0.0;
        for (int p = 0; p < kPartners; ++p) {
          now_j += l.dissipated_J[HeatIndex(mech, static_cast<Partner>(p))];
          before += m.last_log_ledger.dissipated_J[HeatIndex(mech, static_cast<Partner>(p))];
        }
        return span > 0 ? (now_j - before) / span : 0.0;
      };
      const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
      const double done = static_cast<double>(st - start);
      const double eta = done > 0 ? wall * static_cast<double>(target - st) / done : 0.0;
      spdlog::info("{:>10} {:>10.4f} {:>9.1f} {:>11.4e} {:>11.4e} {:>11.4e} {:>11.4e} {:>9.1f} {:>9.1f}", st,
                   e.state().time_s, std::fmod(e.state().wall_angle_rad * 180.0 / std::numbers::pi, 360.0),
                   l.kinetic_J, power(Mechanism::kSliding), power(Mechanism::kRolling), power(Mechanism::kViscous), wall,
                   eta);
      m.last_log_ledger = l;
      m.last_log_time = e.state().time_s;
    }
    if (m.restart_steps > 0 && st % m.restart_steps == 0) m.restart_write();
    m.output_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - o0).count();
  }
  // The parts of this call, which sum to its wall time with the rest (loop and bookkeeping).
  const EngineTimings& t = e.timings();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const double neighbour = t.neighbour_s - before.neighbour_s, pair = t.pair_s - before.pair_s,
               particle = t.particle_s - before.particle_s, integrate = t.integrate_s - before.integrate_s,
               output = m.output_s - output_before_s;
  spdlog::info("advanced {} steps in {:.2f} s wall ({:.3g} particle-steps/s): neighbour {:.2f} s, pair forces {:.2f} s, "
               "wall forces + kick {:.2f} s, kick + drift {:.2f} s, output {:.2f} s, other {:.2f} s",
               target - start, wall,
               wall > 0 ? static_cast<double>(target - start) * static_cast<double>(e.particle_count()) / wall : 0.0,
               neighbour, pair, particle, integrate, output,
               std::max(0.0, wall - neighbour - pair - particle - integrate - output));
}

ThermalGeometry DemSimulation::Geometry() const {
  const Impl& m = *impl_;
  ThermalGeometry g;
  const auto& s = m.engine->state();
  g.radius_m = s.radius;
  g.mass_kg = s.mass;
  g.material = s.material;
  for (std::size_t w = 0; w < m.wall_names.size(); ++w) g.walls.push_back({m.wall_names[w], m.wall_materials[w]});
  for (const auto& name : m.material_names) {
    const Material& mat = m.cfg.materials.at(name);
    g.materials.push_back({name, mat.youngs_modulus_Pa, mat.youngs_modulus_real_Pa, mat.poisson_ratio,
                           mat.conductivity_W_mK, mat.heat_capacity_J_kgK});
  }
  return g;
}

ParticleView DemSimulation::particles() const {
  const auto& s = impl_->engine->state();
  return {s.x, s.v, s.w, s.radius, s.mass, s.material, s.dissipated_J};
}

EnergyLedger DemSimulation::energy() const { return impl_->Ledger(); }
FlowObservables DemSimulation::Observables() const { return impl_->Observe(); }
double DemSimulation::drum_time_s() const { return impl_->engine->state().time_s; }
double DemSimulation::drum_angle_rad() const { return impl_->engine->state().wall_angle_rad; }
std::int64_t DemSimulation::step() const { return impl_->engine->state().step; }
const SimulationConfig& DemSimulation::config() const { return impl_->cfg; }

MechanicsSummary DemSimulation::Summary() const {
  const Impl& m = *impl_;
  const auto& s = m.engine->state();
  MechanicsSummary out;
  out.particles = static_cast<int>(s.x.size());
  out.steps = s.step;
  out.simulated_time_s = s.time_s;
  out.settle_time_s = m.settle_time_s;
  out.wall_time_s = m.rotation_wall_s;
  out.threads = m.cfg.run.threads;
  out.particle_steps_per_s = m.rotation_wall_s > 0 ? static_cast<double>(m.rotation_steps_timed) *
                                                         static_cast<double>(s.x.size()) / m.rotation_wall_s
                                                   : 0.0;
  out.energy = m.Ledger();
  out.energy_balance_relative_error = out.energy.BalanceRelativeError();
  out.froude_number = m.omega * m.omega * m.ring_radius / kGravity;
  out.critical_time_step_s = m.limits.critical_s();
  out.time_step_s = m.dt;
  out.max_overlap_ratio = s.max_overlap_ratio;
  out.max_wall_overlap_ratio = s.max_wall_overlap_ratio;
  out.neighbour_rebuilds = s.rebuilds;
  out.have_settled_packing = m.have_settled_packing;
  out.settled_packing = m.settled_packing;
  out.mean_contacts_per_particle =
      m.contacts_samples > 0 && !s.x.empty()
          ? 2.0 * m.contacts_sum / static_cast<double>(m.contacts_samples) / static_cast<double>(s.x.size())
          : 0.0;
  // Averages over the samples; the first half is dropped when there are enough of them.
  std::size_t first = m.samples.size() >= 10 ? m.samples.size() / 2 : 0;
  RegimeInputs in;
  in.froude_number = out.froude_number;
  if (first < m.samples.size()) {
    double a = 0, a2 = 0, fl = 0, com = 0, cur = 0;
    const double n = static_cast<double>(m.samples.size() - first);
    for (std::size_t k = first; k < m.samples.size(); ++k) {
      const auto& o = m.samples[k];
      a += o.dynamic_angle_of_repose_deg;
      a2 += o.dynamic_angle_of_repose_deg * o.dynamic_angle_of_repose_deg;
      fl += o.fraction_in_flight;
      com += o.centre_of_mass_angle_deg;
      cur += o.surface_curvature_deg;
    }
    out.dynamic_angle_of_repose_deg = a / n;
    out.centre_of_mass_angle_deg = com / n;
    out.surface_curvature_deg = cur / n;
    out.fraction_in_flight = fl / n;
    in.fraction_in_flight = fl / n;
    in.centre_of_mass_angle_deg = com / n;
    in.surface_curvature_deg = cur / n;
    in.angle_of_repose_std_deg = std::sqrt(std::max(0.0, a2 / n - (a / n) * (a / n)));
    out.regime = ClassifyRegime(in);
  } else {
    const FlowObservables o = m.Observe();
    out.dynamic_angle_of_repose_deg = o.dynamic_angle_of_repose_deg;
    out.centre_of_mass_angle_deg = o.centre_of_mass_angle_deg;
    out.surface_curvature_deg = o.surface_curvature_deg;
    out.fraction_in_flight = o.fraction_in_flight;
    out.regime = o.regime;
  }
  const auto& t = m.engine->timings();
  out.timing.neighbour_s = t.neighbour_s;
  out.timing.forces_s = t.pair_s + t.particle_s;
  out.timing.pair_forces_s = t.pair_s;
  out.timing.integrate_s = t.integrate_s;
  out.timing.output_s = m.output_s;
  out.timing.total_s = t.total_s + m.output_s;
  return out;
}

void DemSimulation::Impl::WriteDem(h5::Group& g) const {
  g.SetAttribute("format", "drumlab-dem-restart-1");
  g.SetAttribute("particles", static_cast<std::int64_t>(engine->particle_count()));
  g.SetAttribute("time_step_s", dt);
  g.SetAttribute("rpm", cfg.drum.rpm);
  g.SetAttribute("threads", static_cast<std::int64_t>(cfg.run.threads));
  g.SetAttribute("settle_time_s", settle_time_s);
  g.SetAttribute("rotating", static_cast<std::int64_t>(rotating ? 1 : 0));
  h5::Group st = g.CreateGroup("state");
  internal::WriteEngineState(st, engine->state());
}

EngineState DemSimulation::Impl::ReadDem(const h5::Group& g) const {
  const std::string file = g.file();
  const std::int64_t n = g.IntAttribute("particles");
  const double step = g.DoubleAttribute("time_step_s");
  if (step != cfg.run.time_step_s) {
    throw UsageError(fmt::format("{}: restart was written with time step {} s, the config asks for {} s", file, step,
                                 cfg.run.time_step_s));
  }
  EngineState s = internal::ReadEngineState(g.OpenGroup("state"));
  if (static_cast<std::int64_t>(s.x.size()) != n || n != cfg.particles.count) {
    throw UsageError(fmt::format("{}: restart holds {} particles, the config asks for particles.count = {}", file,
                                 s.x.size(), cfg.particles.count));
  }
  // HDF5 keeps no checksum of its data: a damaged file reads as numbers, which would surface
  // much later as a DEM blow-up (or as an index past an array). Every value the next step reads
  // must be finite, every particle inside the drum with a size, and every contact between two
  // particles of the state.
  const auto damaged = [&](const std::string& what) {
    return InputError(
        fmt::format("{}: the restart file is damaged: {}; delete it and run without --resume", file, what));
  };
  const auto finite = [](const Vec3& a) { return std::isfinite(a.x + a.y + a.z); };
  const double reach = 1.5 * ring_radius;
  for (std::size_t i = 0; i < s.x.size(); ++i) {
    const Vec3& x = s.x[i];
    const char* problem = nullptr;
    if (!finite(x) || !finite(s.v[i]) || !finite(s.w[i]) || !finite(s.f[i]) || !finite(s.t[i]) ||
        !std::isfinite(s.radius[i] + s.mass[i] + s.inertia[i] + s.dissipated_J[i]))
      problem = "not finite";
    else if (std::hypot(x.x, x.y) > reach || x.z < -reach || x.z > cfg.drum.depth_m + reach)
      problem = "outside the drum";
    else if (!(s.radius[i] > 0.0) || !(s.mass[i] > 0.0) || !(s.inertia[i] > 0.0))
      problem = "without size or mass";
    if (problem) {
      throw damaged(fmt::format("particle {} is {} (position {} {} {} m, radius {} m, mass {} kg, inertia {} kg m2)", i,
                                problem, x.x, x.y, x.z, s.radius[i], s.mass[i], s.inertia[i]));
    }
  }
  for (std::size_t k = 0; k < s.pair_i.size(); ++k) {
    const ContactHistory& h = s.pair_history[k];
    if (s.pair_i[k] < 0 || s.pair_j[k] < 0 || s.pair_i[k] >= n || s.pair_j[k] >= n ||
        !finite(h.tangential_force_N) || !std::isfinite(h.overlap_m + h.tangential_energy_J))
      throw damaged(fmt::format("contact {} (particles {} and {}) is not between two of its {} particles or not finite",
                                k, s.pair_i[k], s.pair_j[k], n));
  }
  for (int mat : s.material) {
    if (mat < 0 || mat >= static_cast<int>(material_names.size())) {
      throw InputError(fmt::format("{}: particle material index {} out of range for the config's {} materials", file,
                                   mat, material_names.size()));
    }
  }
  return s;
}

void DemSimulation::SaveRestart(const std::filesystem::path& path) const {
  h5::WriteAtomically(path, [&](h5::File& f) {
    h5::Group g = f.CreateGroup("dem");
    impl_->WriteDem(g);
  });
}

DemSimulation DemSimulation::FromRestart(const SimulationConfig& config, const std::filesystem::path& path) {
  auto impl = std::make_unique<Impl>(config);
  h5::File f = h5::File::OpenReadOnly(path);
  if (!f.Exists("dem/state")) {
    throw InputError(fmt::format("{}: not a drumlab DEM restart file (no /dem/state group)", path.string()));
  }
  h5::Group g = f.OpenGroup("dem");
  EngineState s = impl->ReadDem(g);
  if (g.IntAttribute("threads") != config.run.threads) {
    spdlog::warn("{}: restart written with {} threads, continuing with {}: results equal to round-off, not bit for bit",
                 path.string(), g.IntAttribute("threads"), config.run.threads);
  }
  // The drum speed of the config applies from now on.
  s.wall_omega_rad_s = impl->omega;
  impl->settle_time_s = g.DoubleAttribute("settle_time_s");
  impl->rotating = true;
  impl->engine->SetState(std::move(s));
  return DemSimulation(std::move(impl));
}

namespace {

// FlowObservables as one row of numbers (the regime apart).
constexpr std::size_t kSampleColumns = 10;
std::array<double, kSampleColumns> SampleRow(const FlowObservables& o) {
  return {o.time_s, o.dynamic_angle_of_repose_deg, o.centre_of_mass_m.x, o.centre_of_mass_m.y, o.centre_of_mass_m.z,
          o.centre_of_mass_angle_deg, o.fraction_in_flight, o.fraction_free, o.froude_number,
          o.surface_curvature_deg};
}
FlowObservables SampleFromRow(const double* r) {
  FlowObservables o;
  o.time_s = r[0];
  o.dynamic_angle_of_repose_deg = r[1];
  o.centre_of_mass_m = {r[2], r[3], r[4]};
  o.centre_of_mass_angle_deg = r[5];
  o.fraction_in_flight = r[6];
  o.fraction_free = r[7];
  o.froude_number = r[8];
  o.surface_curvature_deg = r[9];
  return o;
}

}  // namespace

void DemSimulation::SaveRunState(h5::Group& group) const {
  const Impl& m = *impl_;
  h5::Group dem = group.CreateGroup("dem");
  m.WriteDem(dem);
  h5::Group run = group.CreateGroup("run");
  std::vector<double> rows;
  std::vector<std::string> regimes;
  for (const FlowObservables& o : m.samples) {
    const auto r = SampleRow(o);
    rows.insert(rows.end(), r.begin(), r.end());
    regimes.push_back(o.regime);
  }
  run.WriteDoubles("samples", rows, {m.samples.size(), kSampleColumns});
  run.SetAttribute("sample_regimes", JoinLines(regimes));
  run.SetAttribute("contacts_sum", m.contacts_sum);
  run.SetAttribute("contacts_samples", static_cast<std::int64_t>(m.contacts_samples));
  run.SetAttribute("have_settled_packing", static_cast<std::int64_t>(m.have_settled_packing));
  const PackingStatistics& p = m.settled_packing;
  run.SetAttribute("solid_fraction_of_drum", p.solid_fraction_of_drum);
  run.SetAttribute("off_plane_share", p.off_plane_share);
  run.SetAttribute("end_wall_weight_share", p.end_wall_weight_share);
  std::vector<std::string> names;
  std::vector<double> force, share;
  for (const WallLoad& w : p.walls) {
    names.push_back(w.wall);
    force.insert(force.end(), {w.force_N.x, w.force_N.y, w.force_N.z});
    share.push_back(w.weight_share);
  }
  run.SetAttribute("wall_names", JoinLines(names));
  run.WriteDoubles("wall_force_N", force, {p.walls.size(), 3}, "N");
  run.WriteDoubles("wall_weight_share", share, {p.walls.size()});
  // AppendOnlyLog flushes every row, so the file's size is the rows written so far.
  const std::int64_t ts_bytes =
      m.timeseries ? static_cast<std::int64_t>(std::filesystem::file_size(m.timeseries->path())) : 0;
  run.SetAttribute("timeseries_bytes", ts_bytes);
  run.SetAttribute("snapshots", static_cast<std::int64_t>(m.snapshots ? m.snapshots->count() : 0));
}

void DemSimulation::LoadRunState(const h5::Group& group, const std::filesystem::path& out_dir) {
  Impl& m = *impl_;
  if (m.engine->particle_count() > 0) throw UsageError("LoadRunState: the drum is already filled");
  const h5::Group dem = group.OpenGroup("dem");
  EngineState s = m.ReadDem(dem);
  m.settle_time_s = dem.DoubleAttribute("settle_time_s");
  const h5::Group run = group.OpenGroup("run");
  h5::Dims dims;
  const std::vector<double> rows = run.ReadDoubles("samples", &dims);
  if (dims.size() != 2 || dims[1] != kSampleColumns)
    throw InputError(fmt::format("{}: {}/samples: expected {} columns", run.file(), run.path(), kSampleColumns));
  const std::vector<std::string> regimes = SplitLines(run.StringAttribute("sample_regimes"), dims[0]);
  if (regimes.size() != dims[0])
    throw InputError(fmt::format("{}: {}: sample_regimes has {} lines for {} samples", run.file(), run.path(),
                                 regimes.size(), dims[0]));
  m.samples.clear();
  for (std::size_t k = 0; k < dims[0]; ++k) {
    m.samples.push_back(SampleFromRow(&rows[k * kSampleColumns]));
    m.samples.back().regime = regimes[k];
  }
  m.contacts_sum = run.DoubleAttribute("contacts_sum");
  m.contacts_samples = run.IntAttribute("contacts_samples");
  m.have_settled_packing = run.IntAttribute("have_settled_packing") != 0;
  PackingStatistics& p = m.settled_packing;
  p = {};
  p.solid_fraction_of_drum = run.DoubleAttribute("solid_fraction_of_drum");
  p.off_plane_share = run.DoubleAttribute("off_plane_share");
  p.end_wall_weight_share = run.DoubleAttribute("end_wall_weight_share");
  const std::vector<double> share = run.ReadDoubles("wall_weight_share");
  const std::vector<double> force = run.ReadDoubles("wall_force_N");
  if (force.size() != 3 * share.size())
    throw InputError(fmt::format("{}: {}/wall_force_N: {} values for {} walls", run.file(), run.path(), force.size(),
                                 share.size()));
  const std::vector<std::string> names = SplitLines(run.StringAttribute("wall_names"), share.size());
  if (names.size() != share.size())
    throw InputError(fmt::format("{}: {}: wall_names has {} lines for {} walls", run.file(), run.path(), names.size(),
                                 share.size()));
  for (std::size_t w = 0; w < share.size(); ++w)
    p.walls.push_back({names[w], {force[3 * w], force[3 * w + 1], force[3 * w + 2]}, share[w]});
  m.engine->SetState(std::move(s));
  m.rotating = true;
  m.resumed = true;
  if (out_dir.empty()) return;
  m.out_dir = out_dir;
  // Cut the outputs back to the restart point: what the interrupted run wrote after it comes again.
  const std::int64_t ts_bytes = run.IntAttribute("timeseries_bytes");
  const std::filesystem::path ts = m.out_dir / "timeseries.csv";
  m.timeseries.reset();
  if (!std::filesystem::exists(ts) || static_cast<std::int64_t>(std::filesystem::file_size(ts)) < ts_bytes) {
    throw InputError(fmt::format("{}: holds fewer rows than the restart {} counts ({} bytes): not the folder of "
                                 "that run, or damaged",
                                 ts.string(), run.file(), ts_bytes));
  }
  std::filesystem::resize_file(ts, static_cast<std::uintmax_t>(ts_bytes));
  m.timeseries = std::make_unique<AppendOnlyLog>(ts);
  const auto snapshots = static_cast<std::size_t>(run.IntAttribute("snapshots"));
  if (snapshots > 0) m.snapshots = std::make_unique<internal::SnapshotWriter>(m.out_dir / "snapshots.h5", snapshots);
}

}  // namespace drumlab::solver

// The paper's drum on top of the DEM engine: walls from the config, filling, rotation, frames for
// the thermal model, log table, time series, snapshots, restart, summary.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "dem_simulation_impl.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/progress.h"
#include "contact/registry.h"
#include "drumlab/solver/stl.h"

namespace drumlab::solver {

using internal::FillSites;
using internal::kGravity;
using internal::MinDiameter;

namespace {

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
  names.parameters = c.contact.model_parameters;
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

DemSimulation::Impl::Impl(const SimulationConfig& c) : cfg(c) {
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
  o.model_parameters = cfg.contact.model_parameters;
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

int DemSimulation::Impl::AddWall(WallSpec w) {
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

}  // namespace drumlab::solver

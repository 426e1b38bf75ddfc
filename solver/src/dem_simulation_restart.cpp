// Restart I/O of the drum: the engine state with the run's attributes (SaveRestart, FromRestart)
// and a run's whole state, samples and outputs' lengths included (SaveRunState, LoadRunState).
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "dem_simulation_impl.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "thermal_io.h"

namespace drumlab::solver {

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

namespace {

// The engine checks the wall and triangle indices a state holds (DemEngine::SetState); a restart
// names its file.
void SetRestoredState(DemEngine& engine, EngineState s, const std::string& file) {
  try {
    engine.SetState(std::move(s));
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}: the restart file is damaged: {}; delete it and run without --resume", file,
                                 e.what()));
  }
}

}  // namespace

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
  SetRestoredState(*impl->engine, std::move(s), path.string());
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
  SetRestoredState(*m.engine, std::move(s), run.file());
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


// The paper's drum on top of the DEM engine (internal): the state of DemSimulation::Impl, shared
// by the run (dem_simulation.cpp) and the restart I/O (dem_simulation_restart.cpp).
#ifndef DRUMLAB_SOLVER_SRC_DEM_SIMULATION_IMPL_H_
#define DRUMLAB_SOLVER_SRC_DEM_SIMULATION_IMPL_H_

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "dem_fill.h"
#include "dem_output.h"
#include "drumlab/core/files.h"
#include "drumlab/h5/h5.h"
#include "drumlab/solver/dem.h"
#include "drumlab/solver/observables.h"
#include "engine.h"

namespace drumlab::solver {
namespace internal {

inline constexpr double kGravity = 9.81;

}  // namespace internal

struct DemSimulation::Impl {
  using FillSite = internal::FillSite;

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


  explicit Impl(const SimulationConfig& c);
  int AddWall(WallSpec w);

  std::vector<bool> InFlight() const {
    const auto counts = engine->ContactCounts(support_ignored_walls);
    std::vector<bool> f(counts.size());
    for (std::size_t i = 0; i < counts.size(); ++i) f[i] = counts[i] == 0;
    return f;
  }

  FlowObservables Observe() const {
    const auto& s = engine->state();
    FlowObservables o = ComputeFlowObservables(s.x, s.radius, s.mass, InFlight(), omega, ring_radius, internal::kGravity, s.time_s);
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

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_SRC_DEM_SIMULATION_IMPL_H_

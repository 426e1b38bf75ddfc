// The forward model on the real solver: stored mechanics of (θ, condition) — a recorded window of
// developed flow reduced to the solver's lumped model, or replayed — evaluated by the solver's
// thermal code (solver/thermal.h) for any EffectsConfig, with no new DEM run per effect.
#ifndef DRUMLAB_CALIBRATION_SOLVER_MODEL_H_
#define DRUMLAB_CALIBRATION_SOLVER_MODEL_H_

#include <algorithm>
#include <filesystem>
#include <functional>
#include <future>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <tuple>
#include <vector>

#include "drumlab/calibration/forward_model.h"
#include "drumlab/calibration/store.h"
#include "drumlab/solver/config.h"
#include "drumlab/solver/thermal.h"

namespace drumlab::calibration {

// What the thermal side needs from one drum run.
struct StoredMechanics {
  solver::LumpedModel lumped;
  std::shared_ptr<const solver::ThermalWindow> window;  // null when only the lumped model is stored
  std::map<std::string, double> observables;           // "dynamic_angle_deg", "fraction_in_flight", ...
  std::map<std::string, double> observable_std;        // their standard error over the window (batch means)
  // Work the drive does on the bed per second over the window [W]; NaN when the store predates it.
  double drive_power_W = std::numeric_limits<double>::quiet_NaN();
  // Relative variance of the window's mean heat source (ConditionResponse::model_gain_variance of
  // one packing); SolverForwardModel::Mechanics sets it once from the window, 0 without one.
  double window_gain_variance = 0.0;
};

// Where stored mechanics come from. Get is called at most once per (θ, condition) by
// SolverForwardModel, possibly from several threads for different keys; throws on a failed run.
class MechanicsSource {
 public:
  virtual ~MechanicsSource() = default;
  virtual StoredMechanics Get(const solver::SimulationConfig& config, const MechanicalParameters& theta,
                              const Condition& condition) = 0;
  virtual std::string Describe() const = 0;
  // What the source's results depend on beyond the config it is asked with (part of a forward
  // model's identity, which names stored design responses); Describe() unless it says where the
  // results are kept.
  virtual std::string Identity() const { return Describe(); }
  // DEM particle-steps a Get of `config` would still run (0 when its window is stored), for the
  // up-front estimate of a design.
  virtual double PendingParticleSteps(const solver::SimulationConfig& /*config*/) const { return 0.0; }
};

// Mechanics from a function (tests, twin experiments on hand-made lumped models).
class FunctionMechanicsSource : public MechanicsSource {
 public:
  using Function = std::function<StoredMechanics(const solver::SimulationConfig&, const MechanicalParameters&,
                                                 const Condition&)>;
  FunctionMechanicsSource(Function f, std::string description)
      : f_(std::move(f)), description_(std::move(description)) {}
  StoredMechanics Get(const solver::SimulationConfig& config, const MechanicalParameters& theta,
                      const Condition& condition) override {
    return f_(config, theta, condition);
  }
  std::string Describe() const override { return description_; }

 private:
  Function f_;
  std::string description_;
};

// Runs the DEM (fill, settle, thermal.window_start_s of rotation, then records
// thermal.window_length_s as a ThermalWindow) and keeps each window in the store
// (mechanics_<key>.h5 + .json), so a later job with the same mechanics reads it instead; a window
// or packing in one of the store's read-only folders is read from there.
//
// Every θ of a condition starts from the same packing (calibration notes §5.2: common random
// numbers): the bed is filled and settled once with the `packing` config's coefficients (the
// job's drum config) and the asked config's seed, saved as settled_<key>.h5, and each θ
// continues from that restart. Each packing of an ensemble is its own Get (its own seed).
class DemMechanicsSource : public MechanicsSource {
 public:
  DemMechanicsSource(WindowStore store, int threads_per_run);
  DemMechanicsSource(WindowStore store, int threads_per_run, solver::SimulationConfig packing);
  StoredMechanics Get(const solver::SimulationConfig& config, const MechanicalParameters& theta,
                      const Condition& condition) override;
  std::string Describe() const override;
  std::string Identity() const override;
  // Rotation to the window's end × particles, when the window is not stored yet.
  double PendingParticleSteps(const solver::SimulationConfig& config) const override;
  // The inputs a window of `config` is made from (TOML text): stored with the window and
  // compared on every read; its hash names the file StorePath.
  std::string StoreKey(const solver::SimulationConfig& config) const;
  // The file a (config, θ, condition) window is stored in (in a read-only folder when one holds
  // it, else where a new one is written).
  std::filesystem::path StorePath(const solver::SimulationConfig& config) const;

 private:
  // The settled packing of `config`'s particle count (created once, shared by every θ).
  std::filesystem::path SettledPacking(const solver::SimulationConfig& config);

  WindowStore store_;
  int threads_per_run_;
  bool have_packing_ = false;
  solver::SimulationConfig packing_;
  std::mutex packing_mutex_;
};

// What the camera sees of a window's bed (SolverForwardModel, conditions with a CameraView): its
// flow observables (mean over the window's bed frames and its blocked standard error, by name)
// and the share of the bed's rise the curves' ROI sees (ConditionResponse::roi_share).
struct FrameFlow {
  std::map<std::string, double> observables, observable_std;
  double roi_share = 1.0;
};

class SolverForwardModel : public ForwardModel {
 public:
  // `mode`: "lumped" (exact bed-level ODE, microseconds per curve) or "replay" (the particle
  // network cycled over the stored window). `duration_s` <= 0 = the last measured time.
  SolverForwardModel(solver::SimulationConfig base, MechanicsSource* source, std::string mode = "lumped");
  ConditionResponse Evaluate(const MechanicalParameters& theta, const Condition& condition,
                             const solver::EffectsConfig& effects) override;
  std::string Describe() const override;
  std::string Identity() const override;
  int Packings() const override { return std::max(1, base_.particles.packings); }
  bool HasSamplingError() const override { return true; }
  // Packing `packing`'s window (particles.seed + packing), any packing >= 0.
  ConditionResponse EvaluateOnePacking(const MechanicalParameters& theta, const Condition& condition,
                                       const solver::EffectsConfig& effects, int packing) override;

  // The drum config of one evaluation: the base with drum.rpm, particles.count and θ applied.
  // Throws UsageError for a key that is not a contact coefficient.
  static solver::SimulationConfig ConfigFor(const solver::SimulationConfig& base, const MechanicalParameters& theta,
                                            const Condition& condition);
  // The stored mechanics of (θ, condition) on packing `packing` (particles.seed + packing),
  // computed once and cached. Evaluate averages the base config's particles.packings packings.
  std::shared_ptr<const StoredMechanics> Mechanics(const MechanicalParameters& theta, const Condition& condition,
                                                   int packing = 0);
  // Runs the windows Evaluate(θ, c) reads, every condition and packing, `slots` drums side by side
  // (each on the base config's run.threads), so that the evaluations after it find them cached.
  // A window does not depend on which thread runs it; the first failure is rethrown after all ran.
  void Prefetch(const MechanicalParameters& theta, const std::vector<Condition>& conditions, int slots);
  // The drum config of one packing's window (particles.seed + packing, one packing).
  solver::SimulationConfig PackingConfig(const MechanicalParameters& theta, const Condition& condition,
                                         int packing) const;
  // DEM particle-steps an Evaluate of (θ, condition) would still run, over its packings.
  double PendingParticleSteps(const MechanicalParameters& theta, const Condition& condition) const;
  const solver::SimulationConfig& base() const { return base_; }

 private:
  // One packing's λ-free response (no ensemble statistics).
  ConditionResponse EvaluatePacking(const StoredMechanics& mech, const Condition& condition,
                                    const solver::EffectsConfig& effects);

  solver::SimulationConfig base_;
  MechanicsSource* source_;
  std::string mode_;
  std::mutex mutex_;
  // A window is reused for exactly its inputs: the parameters' values, the drum speed and the
  // particle count as they are (a hash or a printed number would let two inputs share one
  // window), and the packing.
  using MechanicsKey = std::tuple<std::map<std::string, double>, double, int, int>;
  std::map<MechanicsKey, std::shared_future<std::shared_ptr<const StoredMechanics>>> cache_;
  std::map<const solver::ThermalWindow*, std::shared_ptr<const solver::ReplayModel>> replay_;
  using FrameFlowKey = std::pair<const solver::ThermalWindow*, std::string>;  // window, CameraView::ToString()
  std::map<FrameFlowKey, std::shared_ptr<const FrameFlow>> frame_flow_;
};

// The forward model of a job: its drum config (with `overrides`), DEM mechanics kept in `store`, thermal evaluation in `mode` ("" = thermal.mode of the drum config when it is
// replay or lumped, else replay).
struct JobModel {
  solver::SimulationConfig base;
  std::unique_ptr<DemMechanicsSource> source;
  std::unique_ptr<SolverForwardModel> model;
};
JobModel MakeJobModel(const std::filesystem::path& drum_config, const std::vector<std::string>& overrides,
                      const WindowStore& store, const std::string& mode, int threads_per_run);

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_SOLVER_MODEL_H_

// Calibration on an emulator of the DEM (issue 25): a space-filling design of DEM windows over the
// search box, computed once per drum and stored; Gaussian-process emulators per condition; NLopt on
// the emulator; the posterior of the mechanical parameters and λ by an affine-invariant ensemble
// sampler on the emulator; a confirmation DEM run at the fit, and a refined design around the fit
// when the confirmation falls outside the emulator's stated error (sequential design).
//
//   EmulatorRun run;
//   CalibrateWithEmulator(options, job, inner_model, effects, &run);   // run.summary as Calibrate's
#ifndef DRUMLAB_CALIBRATION_EMULATOR_CALIBRATION_H_
#define DRUMLAB_CALIBRATION_EMULATOR_CALIBRATION_H_

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "drumlab/calibration/calibrate.h"
#include "drumlab/calibration/emulated_model.h"
#include "drumlab/calibration/store.h"

namespace drumlab::calibration {

struct EmulatorOptions {
  int design_points = 20;       // per condition, the first round (Sobol)
  std::uint64_t seed = 1;       // of the design's digital shift, the emulator fits and the sampler
  int refine_points = 6;        // added around the fit in each refinement round
  double refine_fraction = 0.25;  // half-width of the refinement box / each parameter's range
  // Rounds of refinement around the fit: at least min_refinements (a single confirmation window is
  // one chaotic sample: it can pass where the emulator is off, at an edge of the box most of all),
  // then more while the confirmation fails, max_refinements at most.
  int min_refinements = 0;
  int max_refinements = 2;
  double confirm_z = 3.0;       // every output of the confirmation run within this many σ
  int walkers = 0;              // 0 = max(16, 4 (d + λs)) rounded up to even
  int steps = 1500;
  int burn_in = 500;
  // Packings (beds) of the design's reference point, the design's own bed among them: every design
  // point starts from one settled bed (common random numbers), a recording shows another.
  int beds = 4;
  int threads = 2;              // design windows run side by side, one drum per thread
  BatchRunner* runner = nullptr;  // MPI: design points farmed over ranks
  // Where the design's responses are kept (design/point_<key>.json): computed once per drum, read
  // by every later job with the same drum, box and design; killed runs resume from it.
  WindowStore store;
  // DEM particle-steps still to run for (θ, condition) (0 when stored or analytic); for the
  // up-front estimate. Null = no estimate.
  std::function<double(const MechanicalParameters&, const Condition&)> pending_particle_steps;
  double particle_steps_per_s = 1.0e7;  // per thread, for the estimate
  std::filesystem::path out_dir;        // the NLopt logs of each round (emulator_round<k>.jsonl)

  std::string Validate() const;
};

struct Posterior {
  std::vector<std::string> names;  // mechanical parameters, then λ (or λ_<condition>)
  std::vector<double> mean, std, map;  // map: the NLopt optimum on the emulator
  std::vector<std::vector<double>> covariance;
  std::vector<std::vector<double>> quantiles;  // per name: 2.5, 16, 50, 84, 97.5 %
  std::vector<std::vector<double>> chain;      // thinned samples, for the corner plot
  std::vector<double> log_probability;         // per sample
  double acceptance = 0.0;
  std::vector<double> autocorrelation_steps;   // integrated autocorrelation time per name
  int walkers = 0, steps = 0, burn_in = 0;
  std::string warning;
};

// One emulated output at the confirmation point: the DEM's value against the emulator's.
struct ConfirmationRow {
  std::string condition, output;
  double dem = 0.0, dem_std = 0.0, emulator = 0.0, emulator_std = 0.0, z = 0.0;
};
struct Confirmation {
  std::vector<double> x;
  std::vector<ConfirmationRow> rows;
  double max_abs_z = 0.0;
  bool passed = false;
};

struct EmulatorRun {
  Summary summary;              // of the final round (its best point is the emulator's optimum)
  Posterior posterior;
  std::vector<Confirmation> confirmations;  // one per round
  int rounds = 0;
  int design_points = 0;        // per condition, all rounds
  int dem_windows = 0;          // design + confirmation windows per condition (× packings), + the extra beds
  int beds = 0;                 // packings of the reference point (ConditionDesign::beds), per condition
  double confirm_z = 0.0;       // the bound each confirmation's |z| had to stay within
  double design_wall_s = 0.0, fit_wall_s = 0.0, confirm_wall_s = 0.0;
  nlohmann::json emulator;      // EmulatedModel::Describe of the final round
};

// The whole method. `inner` is the expensive model (the job's SolverForwardModel); the job's
// parameters give the box. Throws UsageError for invalid options.
void CalibrateWithEmulator(const EmulatorOptions& options, const Options& nlopt, const Job& job,
                           ForwardModel* inner, const solver::EffectsConfig& effects, EmulatorRun* run);

// The design's points for `round` (0: the Sobol design over the box; k > 0: a Sobol refinement
// inside the box around `centre`), in job order.
std::vector<std::vector<double>> DesignPoints(const EmulatorOptions& options, const std::vector<FittedParameter>& p,
                                              int round, const std::vector<double>& centre);

// Evaluates `points` on every condition through `inner` (baseline effects) and appends them to
// `designs` (one per condition, in data order); failed points are logged and left out. The
// design file in options.store is rewritten after every point, so a killed run resumes. The
// conditions are evaluated without a camera's curve ROI: the responses are the bed's rise.
void EvaluateDesign(const EmulatorOptions& options, const std::vector<ConditionData>& data,
                    const std::vector<FittedParameter>& parameters, ForwardModel* inner,
                    const solver::EffectsConfig& effects, const std::vector<std::vector<double>>& points,
                    std::vector<ConditionDesign>* designs);

// The design's reference point of every condition on options.beds - 1 more packings
// (ForwardModel::EvaluateOnePacking), kept in options.store beside the design and appended to
// each design's `beds`, after its own response there. Needs the first round's design.
void EvaluateBeds(const EmulatorOptions& options, const std::vector<ConditionData>& data,
                  const std::vector<FittedParameter>& parameters, ForwardModel* inner,
                  const solver::EffectsConfig& effects, std::vector<ConditionDesign>* designs);

// Posterior of (θ, λ) on `model`: flat priors on the box and on λ's clamp, the objective's
// likelihood exp(−χ²/2) with the measured covariance and the model's held error.
Posterior SamplePosterior(const EmulatorOptions& options, const Problem& problem, const std::vector<double>& start_x,
                          const std::vector<double>& start_lambda);

// The job's [emulator] table and [algorithm] seed and threads; the design kept in `store`,
// the rounds' NLopt logs in `out_dir`.
EmulatorOptions EmulatorOptionsFromJob(const Job& job, const WindowStore& store,
                                       const std::filesystem::path& out_dir);

// summary.json-side record of an EmulatorRun (calibration/emulator.json).
nlohmann::json EmulatorRunJson(const EmulatorRun& run);

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_EMULATOR_CALIBRATION_H_

// The forward model the calibration and the gap diagnosis work against: one experimental
// condition (drum speed, particle count) evaluated for a set of mechanical parameters and a set of
// extra heat-transfer effects, returned as the λ-free parts of its mean temperature rise.
//
// With no thermal feedback on the motion and a thermal model linear in temperature, the rise is
// affine in the heat conversion coefficient λ of paper eq. (7):
//
//   rise(t; λ) = offset_K(t) + λ · unit_K(t)
//
// (calibration notes §5.3: offset = the λ = 0 relaxation, e.g. an ambient drift; unit = the
// response to λ = 1). λ is therefore never searched: it is projected out in closed form.
#ifndef DRUMLAB_CALIBRATION_FORWARD_MODEL_H_
#define DRUMLAB_CALIBRATION_FORWARD_MODEL_H_

#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "drumlab/solver/config.h"
#include "drumlab/thermography/roi.h"

namespace drumlab::calibration {

// One experimental condition and the times its curve is wanted at (the measured times).
// The camera's view of a condition recorded as frames: the drum circle in the image and the
// drum's turning sense as the camera sees it. The model draws its own particles through the same
// geometry, so the camera's bias cancels:
// - flow observables measured from the frames: the same bed analysis of the model's rendered bed
//   (thermography/flow.h AnalyseParticleBed);
// - curves that are the mean of `curve_roi`: the ROI also sees the back wall between the discs and
//   above the free surface, which stays at its start temperature as the recordings draw it, so the
//   model's rise is its bed's rise times the share of the ROI its rendered particles cover
//   (ConditionResponse::roi_share).
struct CameraView {
  double drum_cx_px = 0.0, drum_cy_px = 0.0, drum_r_px = 0.0;
  bool clockwise = false;
  bool flow_observables = true;  // the job takes flow observables from the frames
  std::optional<thermography::Roi> curve_roi = std::nullopt;
  // For keys of stored responses: every field, exactly.
  std::string ToString() const;
};

struct Condition {
  std::string name;  // ConditionName(rpm, particles) unless the job names it otherwise
  double rpm = 0.0;
  int particles = 0;
  std::vector<double> time_s;
  std::optional<CameraView> camera = std::nullopt;  // set when the job takes flow observables from frames
};

// Values of the fitted mechanical parameters keyed by their full SimulationConfig key, e.g.
// "contact.particle_particle.dynamic_friction" -> 0.4. A std::map keeps them sorted so equal sets
// hash equally.
struct MechanicalParameters {
  std::map<std::string, double> values;
  // FNV-1a over keys and the exact bit patterns of the values.
  std::uint64_t Hash() const;
  // "key=value, ..." for logs.
  std::string ToString() const;
};

// The λ-free parts of one condition's mean temperature rise at condition.time_s.
struct ConditionResponse {
  std::vector<double> time_s;
  std::vector<double> offset_K;  // rise at λ = 0 (after any camera gain)
  std::vector<double> unit_K;    // additional rise per unit λ
  double dissipated_power_W = std::numeric_limits<double>::quiet_NaN();  // into the bed at λ = 1
  // For the energy bound of the diagnosis: the work the drive does on the bed per second (window
  // mean of wall torque × drum speed) and the bed's heat capacity Σ m c_p; NaN when unknown.
  double drive_power_W = std::numeric_limits<double>::quiet_NaN();
  double heat_capacity_J_K = std::numeric_limits<double>::quiet_NaN();
  std::map<std::string, double> observables;  // flow observables, e.g. "dynamic_angle_deg"
  // The model's own stochastic error of each observable (a finite DEM window's mean fluctuates:
  // batch-means standard error over the window); absent = exact (analytic models).
  std::map<std::string, double> observable_std;
  // The relative variance of the λ-response's scale: a DEM window is one realisation of a chaotic
  // flow, so its mean heat source fluctuates from window to window (and from packing to packing).
  // One packing: the window's own sampling error of its mean absorbed power (blocking over its
  // blocks; an upper estimate). Packing ensemble (particles.packings = K, the responses above are
  // the means over K packings): s²/(K ū²) with s the spread of the final unit rise ū over the
  // packings. 0 for analytic models. It is a scale uncertainty
  // of the whole model curve: calibration and diagnosis carry it in the covariance as a model
  // gain term (ConditionData::model_gain_variance), not as noise to be fitted.
  int packings = 1;
  double model_gain_variance = 0.0;
  // The relative sampling variance of the heat source of one window of this model at θ, one
  // packing (a packing ensemble: its packings' spread, bed to bed included). 0 for analytic
  // models. A recording rendered from one DEM window (targets.recording_source = "dem_window")
  // carries it on top of model_gain_variance: the truth's window is as noisy as the model's.
  double window_gain_variance = 0.0;
  // The share of the bed's rise that the curves' ROI sees (CameraView::curve_roi); offset_K and
  // unit_K include it. 1 without a camera's ROI.
  double roi_share = 1.0;

  std::vector<double> RiseAt(double lambda) const;
  // Empty string or the first inconsistency (sizes, non-finite values).
  std::string Validate(const Condition& condition) const;
};

// The flow observables a job may target (ExperimentSpec::observables), as the solver model gives
// them: means over the recorded DEM window, each with its sampling error (observable_std).
//   dynamic_angle_deg         free-surface slope in the central band [deg]
//   fraction_in_flight        particles touching neither another particle nor the ring
//   centre_of_mass_angle_deg  angle of the bed's centre of mass from the downward vertical [deg]
//   surface_curvature_deg     upper minus lower half of the free surface's slope [deg]
const std::vector<std::string>& FlowObservableNames();
// Every flow observable a job may target: FlowObservableNames(), then those only a camera's frames
// give (thermography's bed analysis, flow.json; a model gives them by the same analysis of its
// particles drawn through the camera, thermography::AnalyseParticleBed):
//   area_in_flight            share of the bed's image area in blobs detached from the main bed
//                             (an area share, not fraction_in_flight's particle count)
const std::vector<std::string>& JobObservableNames();

// Implementations must be safe to call from several threads at once, throw (any std::exception)
// when a simulation fails — the calibration logs and penalises the point, it never stops — and
// cache the mechanics of (θ, condition), so that calls differing only in `effects` are cheap:
// the diagnosis refits dozens of effect models on the same stored mechanics.
class ForwardModel {
 public:
  virtual ~ForwardModel() = default;
  virtual ConditionResponse Evaluate(const MechanicalParameters& theta, const Condition& condition,
                                     const solver::EffectsConfig& effects) = 0;
  virtual std::string Describe() const = 0;
  // Everything that changes an evaluation's result (for the solver model: the effective drum
  // config after every override, the thermal mode and where the mechanics are stored); a resumed
  // evaluation log must have been written with the same identity.
  virtual std::string Identity() const { return Describe(); }
  // Packings averaged per evaluation (ConditionResponse::packings).
  virtual int Packings() const { return 1; }
  // One packing's response, `packing` >= 0 (0 is the first of Evaluate's; a stochastic model's
  // others start from beds of their own). A deterministic model has one: UsageError otherwise.
  virtual ConditionResponse EvaluateOnePacking(const MechanicalParameters& theta, const Condition& condition,
                                               const solver::EffectsConfig& effects, int packing);
  // Whether responses carry a model_gain_variance (a stochastic model): the calibration and the
  // diagnosis then take it into their covariance, evaluated once and held for the job.
  virtual bool HasSamplingError() const { return Packings() > 1; }
};

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_FORWARD_MODEL_H_

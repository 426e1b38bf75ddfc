// A small job directory written by the tests themselves: measured curves of three conditions,
// two simulations (one with everything, one without particles), a calibration with its log and
// a diagnosis. The values are chosen so the expected report numbers follow by hand.
#ifndef DRUMLAB_TESTS_REPORTS_FIXTURE_H_
#define DRUMLAB_TESTS_REPORTS_FIXTURE_H_

#include <array>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "drumlab/calibration/calibrate.h"
#include "drumlab/core/curves.h"
#include "drumlab/core/files.h"
#include "drumlab/core/provenance.h"
#include "drumlab/core/record.h"
#include "drumlab/diagnosis/diagnose.h"
#include "drumlab/h5/h5.h"

namespace drumlab::reports::testing {

inline constexpr double kDrumDiameter_m = 0.2;

inline double MeasuredRise15(double t) { return 4.0 * (1.0 - std::exp(-t / 600.0)); }
inline double MeasuredRise55(double t) { return 6.0 * (1.0 - std::exp(-t / 500.0)); }
// Simulated rpm15 curve: the measured one plus 0.1 K, so RMSE = MAE = max |Δ| = 0.1 K.
inline double SimulatedRise15(double t) { return MeasuredRise15(t) + 0.1; }
// Simulated rpm55 curve: 90 % of the measured one.
inline double SimulatedRise55(double t) { return 0.9 * MeasuredRise55(t); }

inline std::vector<double> Grid(double step, double end) {
  std::vector<double> t;
  for (double v = 0.0; v <= end + 1e-9; v += step) t.push_back(v);
  return t;
}

// Heat per interval [J] of series s (mechanism-major: sliding pp, sliding pw, rolling pp, ...).
// rpm15: constant shares; rpm55: shares drifting with k. Sample 0 carries no heat.
inline constexpr std::array<double, 6> kShares15 = {0.5, 0.1, 0.1, 0.05, 0.2, 0.05};
inline double Heat15(int s, int k) { return k == 0 ? 0.0 : kShares15[static_cast<std::size_t>(s)] * (1.0 + k); }
inline double Heat55(int s, int k) {
  if (k == 0) return 0.0;
  const std::array<double, 6> w = {0.3 + 0.01 * k, 0.05, 0.1, 0.05, 0.3, 0.2 - 0.005 * k};
  return w[static_cast<std::size_t>(s)] * 2.0;
}

// Shaped as `drumlab simulate` writes it (solver RunSummary::ToJson + config, version, run_info).
inline nlohmann::json SimulationSummary(int particles, double wall_s, const char* regime) {
  nlohmann::json heat = {{"sliding", {{"particle_particle", 12.5}, {"particle_wall", 2.5}}},
                         {"rolling", {{"particle_particle", 2.5}, {"particle_wall", 1.25}}},
                         {"viscous", {{"particle_particle", 5.0}, {"particle_wall", 1.25}}},
                         {"total", 25.0}};
  return {{"particles", particles},
          {"steps", 1800000},
          {"simulated_time_s", 1800.0},
          {"wall_time_s", wall_s - 10.0},
          {"total_wall_s", wall_s},
          {"threads", 2},
          {"particle_steps_per_s", 11664000.0},
          {"energy_balance_relative_error", 0.00123},
          {"dissipated_J", heat},
          {"heat_generated_J", heat},
          {"mean_temperature_rise_K", 4.1},
          {"thermal_mode", "replay"},
          {"lambda", 0.25},
          {"thermal", {{"enabled", true}, {"measured_rise_K", 4.305}, {"mechanics_wall_s", wall_s - 10.0}}},
          {"dynamic_angle_of_repose_deg", 31.5},
          {"regime", regime},
          {"config", "[drum]\ninner_diameter_m = 0.2\ndepth_m = 0.01\nrpm = 15.0\n\n[particles]\ncount = 800\n"},
          {"config_file", "config.toml"},
          {"version", "0.1.0"},
          {"run_info", {{"version", "0.1.0"}, {"git", "fixture-git"}, {"created_utc", "2026-12-14T21:42:30Z"}}}};
}

struct FixtureParts {
  bool measured = true;
  // provenance.json beside curves.csv: the camera files of a real experiment, a synthetic
  // experiment, or none (a job written before drumlab recorded it).
  enum class Provenance { kMeasured, kSynthetic, kNone } provenance = Provenance::kMeasured;
  bool simulations = true;
  bool calibration = true;
  bool diagnosis = true;
  bool diagnosis_curves = true;  // the before/after curves (empty: none to draw)
  bool dense_models = true;      // ... with the models on a dense grid (false: a file written before)
  bool tie = false;              // the verdict is the set convection|radiation, with its next measurement
};

inline void WriteFixtureJob(const std::filesystem::path& dir, FixtureParts parts = {}) {
  namespace fs = std::filesystem;
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::vector<double> t_measured = Grid(60.0, 1800.0);
  if (parts.measured) {
    std::vector<ExperimentCurve> curves;
    auto add = [&](const char* name, double rpm, int particles, double (*rise)(double), double sd0) {
      ExperimentCurve c;
      c.condition = name;
      c.rpm = rpm;
      c.particles = particles;
      c.repeats = 5;
      c.time_s = t_measured;
      for (std::size_t k = 0; k < t_measured.size(); ++k) {
        c.temperature_rise_K.push_back(rise(t_measured[k]));
        c.std_K.push_back(sd0 + 0.002 * static_cast<double>(k));
      }
      curves.push_back(c);
    };
    add("rpm15_n800", 15, 800, MeasuredRise15, 0.1);
    add("rpm55_n800", 55, 800, MeasuredRise55, 0.15);
    add("rpm35_n600", 35, 600, [](double t) { return 3.0 * (1.0 - std::exp(-t / 700.0)); }, 0.12);
    WriteCurvesCsv(dir / "curves.csv", curves);
    if (parts.provenance != FixtureParts::Provenance::kNone) {
      DataProvenance p;
      const bool synthetic = parts.provenance == FixtureParts::Provenance::kSynthetic;
      p.origin = synthetic ? DataOrigin::kSynthetic : DataOrigin::kMeasured;
      p.form = DataForm::kCameraFiles;
      p.source = synthetic ? "/data/synthetic-fixture" : "/data/drum-lab-2022";
      p.description = synthetic ? "synthetic experiment made by drumlab synth experiment from truth.toml"
                                : "imported from the FLIR recordings of the 2022 campaign";
      record::WriteJsonFile(dir / kProvenanceFile, p);
    }
  }
  if (parts.simulations) {
    const std::vector<double> t_sim = Grid(30.0, 1800.0);
    for (int which = 0; which < 2; ++which) {
      const std::string name = which == 0 ? "rpm15_n800" : "rpm55_n800";
      const fs::path sim = dir / "simulations" / name;
      fs::create_directories(sim);
      WriteJsonAtomically(sim / "summary.json",
                          SimulationSummary(800, which == 0 ? 123.456 : 234.5, which == 0 ? "rolling" : "cataracting"));
      // The layout `drumlab simulate` writes (solver/src/run.cpp).
      h5::WriteAtomically(sim / "results.h5", [&](h5::File& f) {
        h5::Group curve = f.CreateGroup("thermal/curve");
        std::vector<double> rise, true_rise;
        for (double t : t_sim) {
          rise.push_back(which == 0 ? SimulatedRise15(t) : SimulatedRise55(t));
          true_rise.push_back(rise.back() / 1.05);  // camera gain 1.05: the report must use measured_rise_K
        }
        curve.SetAttribute("camera_gain", 1.05);
        curve.WriteDoubles("time_s", t_sim, {t_sim.size()}, "s");
        curve.WriteDoubles("measured_rise_K", rise, {rise.size()}, "K");
        curve.WriteDoubles("mean_rise_K", true_rise, {true_rise.size()}, "K");
        h5::Group heat = f.CreateGroup("thermal/heat");
        const std::size_t samples = 21;
        std::vector<double> th, series;
        for (std::size_t k = 0; k < samples; ++k) {
          th.push_back(90.0 * static_cast<double>(k));
          for (int s = 0; s < 6; ++s)
            series.push_back(which == 0 ? Heat15(s, static_cast<int>(k)) : Heat55(s, static_cast<int>(k)));
        }
        heat.WriteDoubles("series_time_s", th, {samples}, "s");
        heat.WriteDoubles("series_generated_J", series, {samples, 3, 2}, "J");
        h5::Group fin = f.CreateGroup("thermal/final");
        if (which == 0) {
          // 200 particles on a lattice in the lower half of the drum.
          std::vector<double> pos, radius, temperature;
          for (int i = 0; i < 20; ++i)
            for (int j = 0; j < 10; ++j) {
              const double x = -0.076 + 0.008 * i, y = -0.092 + 0.008 * j;
              pos.insert(pos.end(), {x, y, 0.005});
              radius.push_back(0.0038);
              temperature.push_back(300.0 + 4.0 + 0.01 * j);
            }
          fin.WriteDoubles("position_m", pos, {radius.size(), 3}, "m");
          fin.WriteDoubles("radius_m", radius, {radius.size()}, "m");
          fin.WriteDoubles("temperature_K", temperature, {temperature.size()}, "K");
          fin.SetAttribute("position_time_s", 4.0);  // the DEM ran 4 s; the thermal curve 30 min
        } else {
          // A thermal-only run: radii but no positions.
          const std::vector<double> radius(800, 0.0038);
          fin.WriteDoubles("radius_m", radius, {radius.size()}, "m");
        }
      });
    }
  }
  if (parts.calibration) {
    const fs::path cal = dir / "calibration";
    fs::create_directories(cal);
    calibration::SummaryFile summary;
    summary.status = "converged";
    summary.best = {{"dynamic_friction", 0.3125}, {"rolling_friction", 0.0421}};
    summary.objective = 17.25;
    summary.evaluations = 42;
    summary.new_evaluations = 40;
    summary.cached_evaluations = 2;
    summary.failed_evaluations = 1;
    summary.wall_s = 321.5;
    summary.model = "lumped on stored mechanics";
    summary.lambda = {{"rpm15_n800", 0.25}, {"rpm55_n800", 0.25}};
    summary.lambda_mode = "shared";
    summary.conditions = {{"rpm15_n800", {8.5, 0.0875, 31}}, {"rpm55_n800", {8.75, 0.0925, 31}}};
    summary.chi2_temperature = 17.25;
    summary.observables = {{"rpm15_n800", "dynamic_angle_deg", 41.0, 0.6, 40.0, 0.8, 1.0}};
    summary.uncertainty = {{"dynamic_friction", {0.3125, 0.0125, 0.025, 0.0125, 0.0}},
                           {"lambda", {0.25, 0.01, 0.02, 0.01, 0.0, 0.006, 0.004}},
                           {"rolling_friction", {0.0421, 0.0042, 0.0084, 0.0042, 0.0}}};
    summary.uncertainty_valid = true;
    summary.correlation = {{"dynamic_friction", "rolling_friction", "lambda"},
                           {{1.0, -0.61, 0.2}, {-0.61, 1.0, 0.1}, {0.2, 0.1, 1.0}}};
    summary.warnings = {"fixture warning: screen used 16 points"};
    summary.metadata = {"0.1.0", "fixture-git", "2026-12-14T21:50:00Z", 2, "gcc", "Release"};
    record::WriteJsonFile(cal / "summary.json", summary);
    // As calibrate writes it: the header names x and λ, each evaluation converges on the best point.
    std::string log = R"({"type": "header", "fingerprint": 12345, "parameters": ["dynamic_friction", )"
                      R"("rolling_friction"], "conditions": ["rpm15_n800", "rpm55_n800"]})" "\n";
    for (int k = 0; k < 42; ++k) {
      const double shrink = 1.0 / (1.0 + k);
      const double lambda = 0.25 + 0.05 * shrink;
      nlohmann::json e = {{"sequence", k},
                          {"ok", k != 7},
                          {"objective", k == 7 ? 1e12 : 17.25 + 400.0 * shrink},
                          {"phase", k < 16 ? "screen" : "local0"},
                          {"x", {0.3125 + 0.2 * shrink * std::cos(k), 0.0421 + 0.02 * shrink * std::sin(k)}},
                          {"lambda", {lambda, lambda}}};
      log += e.dump() + "\n";
    }
    log += R"({"sequence": 42, "obj)";  // torn last line, as a killed writer leaves it
    WriteFileAtomically(cal / "evaluations.jsonl", log);
  }
  if (parts.diagnosis) {
    const fs::path diag = dir / "diagnosis";
    fs::create_directories(diag);
    diagnosis::DiagnosisFile file;
    if (parts.diagnosis_curves) {
      for (int which = 0; which < 2; ++which) {
        diagnosis::BeforeAfterCurve& c = file.curves[which == 0 ? "rpm15_n800" : "rpm55_n800"];
        c.time_s = t_measured;
        for (double t : t_measured) {
          const double y = which == 0 ? MeasuredRise15(t) : MeasuredRise55(t);
          c.measured_K.push_back(y);
          c.std_K.push_back(0.1);
          c.baseline_K.push_back(y * 1.1);
          c.best_K.push_back(y * 1.01);
        }
        // The dense models: 241 times up to the last reading.
        for (int k = 0; parts.dense_models && k < diagnosis::kDenseModelPoints; ++k) {
          const double t = 1800.0 * k / (diagnosis::kDenseModelPoints - 1);
          const double y = which == 0 ? MeasuredRise15(t) : MeasuredRise55(t);
          c.model_time_s.push_back(t);
          c.baseline_model_K.push_back(y * 1.1);
          c.best_model_K.push_back(y * 1.01);
        }
        c.best_effect = "convection";
      }
    }
    diagnosis::DiagnosisSummary& d = file.summary;
    d.conditions = {"rpm15_n800", "rpm55_n800"};
    d.points = 62;
    d.noise_rms_K = 0.05;
    d.baseline.effect = "baseline";
    d.baseline.rmse_per_condition = {0.41, 0.45};
    d.baseline.chi2_per_condition = {250.5, 262.0};
    d.baseline.lambda_per_condition = {0.3, 0.19};
    d.baseline.holdout_rmse_per_condition = {0.49, 0.535};
    d.baseline.lambda = 0.27;
    d.baseline.lambda_std = 0.015;
    d.baseline.lambda_cv = 0.2245;
    d.baseline.rmse_K = 0.4321;
    d.baseline.chi2 = 512.5;
    d.baseline.aicc = 100.0;
    d.baseline.holdout_rmse_K = 0.5125;
    d.where = {{"rpm15_n800", "curvature_asymptote", 210.5, 31, 1e-6, 1.5, 6.25, 1200.0, 1800.0, 3.25},
               {"rpm55_n800", "early_slope", 301.75, 31, 2e-9, 7.5, 0.5, 0.0, 300.0, 4.5}};
    diagnosis::CandidateResult convection;
    convection.effect = "convection";
    convection.convection_model = "fixed";
    convection.delta_aicc = -42.5;
    convection.aicc = 57.5;
    convection.holdout_rmse_K = 0.1811;
    convection.rmse_K = 0.1592;
    convection.shrink_percent = 63.2;
    convection.params = {{"convection.h_W_m2K", 7.5, 0.8}};
    convection.params[0].lower_2sigma = 5.9;
    convection.params[0].upper_2sigma = 9.1;
    convection.lambda = 0.41;
    convection.lambda_std = 0.02;
    convection.chi2 = 70.25;
    diagnosis::CandidateResult radiation;
    radiation.effect = "radiation";
    radiation.delta_aicc = -12.25;
    radiation.aicc = 87.75;
    radiation.holdout_rmse_K = 0.2905;
    radiation.rmse_K = 0.2611;
    radiation.shrink_percent = 39.6;
    radiation.params = {{"radiation.emissivity", 0.93, 0.05}};
    radiation.lambda = 0.36;
    radiation.flags = {{diagnosis::FlagKind::kAtSearchBound, "emissivity at its upper bound"}};
    d.ranking = {convection, radiation};
    d.verdict = "convection";
    d.verdict_kind = diagnosis::VerdictKind::kEffect;
    d.verdict_reason = "largest AICc gain and held-out RMSE gain above the thresholds, most of it at rpm55_n800";
    if (parts.tie) {
      d.verdict = "convection|radiation";
      d.verdict_kind = diagnosis::VerdictKind::kIndistinguishable;
      d.members = {{"convection", "fixed", convection.params, -18.5, true, true, "convection: h in range"},
                   {"radiation", "", radiation.params, -12.25, true, true, "radiation: emissivity in range"}};
      d.next_measurements = {{"covered_front", "repeat rpm55_n800 with the mesh front covered", "convection|radiation",
                              131.5, {131.5, 140.0}, true, "", {}, false, 0.0, 0.0},
                             {"speed", "add a condition at 75 rpm", "convection|radiation", 0.1, {0.1, 0.2}, true, "",
                              {}, false, 0.0, 0.0}};
      d.next_measurement_text = "to tell convection/radiation apart: repeat rpm55_n800 with the mesh front covered "
                                "(expected dAICc 131.5, decisive)";
    }
    d.notes = {"camera_gain is absorbed by lambda and never a verdict"};
    d.evaluations = 420;
    d.wall_s = 12.5;
    file.metadata = {"0.1.0", "fixture-git", "2026-12-14T21:55:00Z", 2, "gcc", "Release"};
    record::WriteJsonFile(diag / "diagnosis.json", file);
    WriteJsonAtomically(diag / "summary.json", {{"verdict", "convection"}, {"evaluations", 420}, {"wall_s", 12.5},
                                                {"metadata", {{"version", "0.1.0"}, {"git", "fixture-git"}}}});
  }
}

}  // namespace drumlab::reports::testing

#endif  // DRUMLAB_TESTS_REPORTS_FIXTURE_H_

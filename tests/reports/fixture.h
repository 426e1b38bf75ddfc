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

#include "drumlab/core/curves.h"
#include "drumlab/core/files.h"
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
  bool simulations = true;
  bool calibration = true;
  bool diagnosis = true;
  bool diagnosis_curves = true;  // `drumlab diagnose` does not store them (yet)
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
    // Shaped as calibration::Summary::ToJson + metadata.
    nlohmann::json summary = {
        {"status", "converged"},
        {"best", {{"dynamic_friction", 0.3125}, {"rolling_friction", 0.0421}}},
        {"objective", 17.25},
        {"evaluations", 42},
        {"new_evaluations", 40},
        {"cached_evaluations", 2},
        {"failed_evaluations", 1},
        {"wall_s", 321.5},
        {"model", "lumped on stored mechanics"},
        {"lambda", {{"rpm15_n800", 0.3}, {"rpm55_n800", 0.19}}},
        {"lambda_mode", "per_condition"},
        {"conditions",
         {{"rpm15_n800", {{"chi2", 8.5}, {"rmse_K", 0.0875}, {"points", 31}}},
          {"rpm55_n800", {{"chi2", 8.75}, {"rmse_K", 0.0925}, {"points", 31}}}}},
        {"chi2_temperature", 17.25},
        {"chi2_observables", 0.0},
        {"uncertainty",
         {{"dynamic_friction", {{"value", 0.3125}, {"std", 0.0125}, {"std_scaled", 0.025}}},
          {"lambda", {{"value", 0.25}, {"std", 0.01}, {"std_scaled", 0.02}}},
          {"rolling_friction", {{"value", 0.0421}, {"std", 0.0042}, {"std_scaled", 0.0084}}}}},
        {"uncertainty_valid", true},
        {"correlation",
         {{"names", {"dynamic_friction", "rolling_friction", "lambda"}},
          {"matrix", {{1.0, -0.61, 0.2}, {-0.61, 1.0, 0.1}, {0.2, 0.1, 1.0}}}}},
        {"warnings", {"fixture warning: screen used 16 points"}},
        {"metadata", {{"version", "0.1.0"}, {"git", "fixture-git"}, {"created_utc", "2026-12-14T21:50:00Z"}}}};
    WriteJsonAtomically(cal / "summary.json", summary);
    std::string log = R"({"header": "drumlab calibration log", "fingerprint": 12345})" "\n";
    for (int k = 0; k < 42; ++k) {
      nlohmann::json e = {{"sequence", k}, {"ok", k != 7}, {"objective", k == 7 ? 1e12 : 17.25 + 400.0 / (1.0 + k)},
                          {"phase", k < 16 ? "screen" : "local0"}};
      log += e.dump() + "\n";
    }
    log += R"({"sequence": 42, "obj)";  // torn last line, as a killed writer leaves it
    WriteFileAtomically(cal / "evaluations.jsonl", log);
  }
  if (parts.diagnosis) {
    const fs::path diag = dir / "diagnosis";
    fs::create_directories(diag);
    nlohmann::json curves = nlohmann::json::array();
    for (int which = 0; which < 2; ++which) {
      nlohmann::json c = {{"condition", which == 0 ? "rpm15_n800" : "rpm55_n800"}};
      std::vector<double> m, sd, before, after;
      for (double t : t_measured) {
        const double y = which == 0 ? MeasuredRise15(t) : MeasuredRise55(t);
        m.push_back(y);
        sd.push_back(0.1);
        before.push_back(y * 1.1);
        after.push_back(y * 1.01);
      }
      c["time_s"] = t_measured;
      c["measured_K"] = m;
      c["std_K"] = sd;
      c["baseline_K"] = before;
      c["best_K"] = after;
      curves.push_back(c);
    }
    // Shaped as calibration::DiagnosisSummary::ToJson (+ the before/after "curves" the report
    // reads when present; docs/reports.md).
    nlohmann::json d = {
        {"conditions", {"rpm15_n800", "rpm55_n800"}},
        {"points", 62},
        {"baseline",
         {{"rmse_K", {{"rpm15_n800", 0.41}, {"rpm55_n800", 0.45}}},
          {"chi2", {{"rpm15_n800", 250.5}, {"rpm55_n800", 262.0}}},
          {"lambda", {{"rpm15_n800", 0.3}, {"rpm55_n800", 0.19}}},
          {"lambda_shared", 0.27},
          {"lambda_shared_std", 0.015},
          {"lambda_cv", 0.2245},
          {"rmse_total_K", 0.4321},
          {"chi2_total", 512.5},
          {"aicc", 100.0},
          {"holdout_rmse_K", 0.5125},
          {"noise_rms_K", 0.05},
          {"holdout_rmse_per_condition_K", {{"rpm15_n800", 0.49}, {"rpm55_n800", 0.535}}}}},
        {"where",
         {{"rpm15_n800",
           {{"signature", "curvature_asymptote"}, {"worst_window_s", {1200.0, 1800.0}}, {"worst_window_rms_sigma", 3.25},
            {"chi2", 210.5}, {"points", 31}, {"p_value", 1e-6}, {"z_source", 1.5}, {"z_curvature", 6.25}}},
          {"rpm55_n800",
           {{"signature", "early_slope"}, {"worst_window_s", {0.0, 300.0}}, {"worst_window_rms_sigma", 4.5},
            {"chi2", 301.75}, {"points", 31}, {"p_value", 2e-9}, {"z_source", 7.5}, {"z_curvature", 0.5}}}}},
        {"ranking",
         {{{"effect", "convection"}, {"delta_aicc", -42.5}, {"aicc", 57.5}, {"holdout_rmse_K", 0.1811},
           {"rmse_K", 0.1592}, {"shrink_percent", 63.2}, {"params", {{"convection.h_W_m2K", {{"value", 7.5}, {"std", 0.8}}}}},
           {"lambda", 0.41}, {"flags", nlohmann::json::array()}, {"plausible", true}, {"identifiable", true}},
          {{"effect", "radiation"}, {"delta_aicc", -12.25}, {"aicc", 87.75}, {"holdout_rmse_K", 0.2905},
           {"rmse_K", 0.2611}, {"shrink_percent", 39.6}, {"params", {{"radiation.emissivity", {{"value", 0.93}, {"std", 0.05}}}}},
           {"lambda", 0.36}, {"flags", {"emissivity at its upper bound"}}, {"plausible", true}, {"identifiable", true}}}},
        {"verdict", "convection"},
        {"verdict_reason", "largest AICc gain and held-out RMSE gain above the thresholds"},
        {"curves", parts.diagnosis_curves ? curves : nlohmann::json()},
        {"notes", {"camera_gain is absorbed by lambda and never a verdict"}},
        {"evaluations", 420},
        {"wall_s", 12.5},
        {"metadata", {{"version", "0.1.0"}, {"git", "fixture-git"}}}};
    WriteJsonAtomically(diag / "summary.json", {{"verdict", "convection"}, {"evaluations", 420}, {"wall_s", 12.5},
                                                {"metadata", {{"version", "0.1.0"}, {"git", "fixture-git"}}}});
    WriteJsonAtomically(diag / "diagnosis.json", d);
  }
}

}  // namespace drumlab::reports::testing

#endif  // DRUMLAB_TESTS_REPORTS_FIXTURE_H_

// Thermal benchmarks and validation runs (issue 4). Each mode prints one "key=value" line per
// result, so docs/thermal.md can quote them.
//
//   solver_thermal_bench run CONFIG [--set k=v]... [--out DIR]
//       solver::Run end to end (what `drumlab simulate` does), with wall times.
//   solver_thermal_bench overhead CONFIG --time S [--set k=v]...
//       mechanics only vs mechanics + direct thermal on the same settled bed, S s of drum time.
//   solver_thermal_bench compare CONFIG --time S [--windows 1,2,4] [--out DIR] [--set k=v]...
//       one mechanics run of S s feeds direct mode and records the window (thermal.window_*);
//       replay and lumped of that window over the same S s are compared with direct. Then
//       replay convergence in window length: the first L s of the window for each L in --windows,
//       replayed over run.duration_s.
//   solver_thermal_bench replay WINDOW.h5 [CONFIG] [--set k=v]... [--calls N]
//       replay of a stored window over run.duration_s, and the cost of one lumped curve.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "drumlab/core/config.h"
#include "drumlab/core/progress.h"
#include "drumlab/solver/dem.h"
#include "drumlab/solver/run.h"
#include "drumlab/solver/thermal.h"

namespace {

using namespace drumlab::solver;
using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

struct Args {
  std::string mode, config, window, out;
  std::vector<std::string> sets;
  double time_s = 10.0;
  std::vector<double> windows;
  int calls = 10000;
};

SimulationConfig LoadConfig(const Args& a) {
  drumlab::config::Document doc = a.config.empty() ? drumlab::config::Document::FromString("", "defaults")
                                                   : drumlab::config::Document::FromFile(a.config);
  doc.Override(a.sets);
  return LoadSimulationConfig(doc, {"calibration", "diagnosis"});
}

ThermalWindow FirstSeconds(const ThermalWindow& w, double seconds) {
  ThermalWindow out = w;
  out.blocks.clear();
  double covered = 0.0;
  for (const auto& b : w.blocks) {
    if (covered >= seconds - 1e-9) break;
    out.blocks.push_back(b);
    covered += b.covered_s;
  }
  return out;
}

double FinalRise(const ThermalCurve& c, double lambda) { return c.MeanRise(c.time_s.size() - 1, lambda); }

int RunMode(const Args& a) {
  RunOptions o;
  o.config = LoadConfig(a);
  o.out_dir = a.out;
  RunSummary s;
  Run(o, &s);
  std::printf("%s", s.BriefReport().c_str());
  std::printf("mode=%s particles=%d rpm=%g lambda=%g rise_K=%.6g std_K=%.4g mechanics_wall_s=%.2f thermal_wall_s=%.3f "
              "total_wall_s=%.2f\n",
              s.thermal_mode.c_str(), o.config.particles.count, o.config.drum.rpm, s.lambda, s.mean_temperature_rise_K,
              s.temperature_std_K, s.mechanics_wall_s, s.thermal_wall_s, s.total_wall_s);
  const HeatTally& h = s.window_heat.covered_s > 0 ? s.window_heat : s.heat;
  const auto ms = h.MechanismShares();
  const auto ps = h.PartnerShares();
  std::printf("shares sliding=%.4f rolling=%.4f viscous=%.4f particle_particle=%.4f particle_wall=%.4f power_W=%.5g\n",
              ms[0], ms[1], ms[2], ps[0], ps[1], h.covered_s > 0 ? h.Total_J() / h.covered_s : 0.0);
  if (s.thermal_enabled) {
    std::printf("final_T_min_K=%.4f final_T_max_K=%.4f lumped_G_W_K=%.5g lumped_P_W=%.5g heat_capacity_J_K=%.4g\n",
                s.temperature_min_K, s.temperature_max_K, s.lumped.wall_conductance_W_K, s.lumped.absorbed_power_W,
                s.curve.total_heat_capacity_J_K);
  }
  return 0;
}

int OverheadMode(const Args& a) {
  SimulationConfig c = LoadConfig(a);
  const auto restart = std::filesystem::temp_directory_path() / "drumlab_thermal_bench_settled.h5";
  {
    DemSimulation sim(c);
    sim.FillAndSettle();
    sim.SaveRestart(restart);
  }
  double wall[2] = {0, 0}, thermal_s = 0.0;
  for (int variant = 0; variant < 2; ++variant) {
    DemSimulation sim = DemSimulation::FromRestart(c, restart);
    std::optional<DirectThermal> direct;
    HeatTally tally;
    if (variant == 1) {
      direct.emplace(sim.Geometry(), c.thermal, c.effects);
      sim.SetFrameSink(
          [&](const ContactFrame& f) {
            const auto t0 = Clock::now();
            direct->Consume(f);
            tally.Add(f);
            thermal_s += Since(t0);
          },
          c.thermal.direct_step_s > 0 ? c.thermal.direct_step_s : c.thermal.sample_interval_s);
    }
    const auto t0 = Clock::now();
    sim.Advance(a.time_s);
    wall[variant] = Since(t0);
  }
  std::printf("overhead particles=%d time_s=%g frame_interval_s=%g mechanics_only_s=%.3f with_thermal_s=%.3f "
              "thermal_consume_s=%.3f overhead_pct=%.2f\n",
              c.particles.count, a.time_s, c.thermal.sample_interval_s, wall[0], wall[1], thermal_s,
              100.0 * (wall[1] / wall[0] - 1.0));
  std::filesystem::remove(restart);
  return 0;
}

int CompareMode(const Args& a) {
  SimulationConfig c = LoadConfig(a);
  const ThermalConfig& th = c.thermal;
  DemSimulation sim(c);
  sim.FillAndSettle();
  const ThermalGeometry g = sim.Geometry();
  DirectThermal direct(g, th, c.effects);
  const int per_block = static_cast<int>(std::llround(th.replay_step_s / th.sample_interval_s));
  WindowRecorder recorder(g, per_block, th.sample_interval_s);
  const double from = th.window_start_s, to = th.window_start_s + th.window_length_s;
  HeatTally tally;
  double thermal_s = 0.0;
  sim.SetFrameSink(
      [&](const ContactFrame& f) {
        const auto t0 = Clock::now();
        direct.Consume(f);
        tally.Add(f);
        const double start = f.time_s - f.interval_s;
        if (start >= from - 0.25 * f.interval_s && f.time_s <= to + 0.25 * f.interval_s) recorder.Add(f);
        thermal_s += Since(t0);
      },
      th.sample_interval_s);
  const auto t0 = Clock::now();
  sim.Advance(a.time_s);
  const double mech_s = Since(t0);
  const ThermalWindow window = recorder.Finish();
  if (!a.out.empty()) {
    std::filesystem::create_directories(a.out);
    WriteThermalWindow(std::filesystem::path(a.out) / "window.h5", window);
  }
  const ThermalCurve d = direct.Finish();
  const auto t1 = Clock::now();
  const ThermalCurve r = IntegrateReplay(window, th, c.effects, a.time_s);
  const double replay_s = Since(t1);
  const LumpedModel lm = LumpedModelFromWindow(window, th);
  const ThermalCurve l = LumpedCurve(lm, th, c.effects, r.time_s);
  const double rd = FinalRise(d, 1.0), rr = FinalRise(r, 1.0), rl = FinalRise(l, 1.0);
  const auto ms = tally.MechanismShares();
  std::printf("compare particles=%d rpm=%g time_s=%g window=[%g,%g] mechanics_wall_s=%.1f direct_thermal_s=%.3f "
              "replay_s=%.4f\n",
              c.particles.count, c.drum.rpm, a.time_s, from, to, mech_s, thermal_s, replay_s);
  std::printf("rise_lambda1_K direct=%.6g replay=%.6g lumped=%.6g replay_vs_direct_pct=%.3f lumped_vs_direct_pct=%.3f "
              "lumped_vs_replay_pct=%.3f\n",
              rd, rr, rl, 100.0 * (rr / rd - 1.0), 100.0 * (rl / rd - 1.0), 100.0 * (rl / rr - 1.0));
  std::printf("direct_std_K=%.4g replay_std_K=%.4g power_run_W=%.5g power_window_W=%.5g shares sliding=%.3f "
              "rolling=%.3f viscous=%.3f\n",
              d.StdK(d.time_s.size() - 1, 1.0), r.StdK(r.time_s.size() - 1, 1.0), tally.Total_J() / tally.covered_s,
              window.Tally().Total_J() / window.length_s(), ms[0], ms[1], ms[2]);
  // Convergence in window length over the full duration.
  std::vector<double> lengths = a.windows;
  if (lengths.empty()) lengths = {window.length_s() / 4, window.length_s() / 2, window.length_s()};
  for (double len : lengths) {
    const ThermalWindow sub = FirstSeconds(window, len);
    if (sub.blocks.empty()) continue;
    const ThermalCurve rc = IntegrateReplay(sub, th, c.effects, c.run.duration_s);
    const LumpedModel sl = LumpedModelFromWindow(sub, th);
    const std::vector<double> times = OutputTimes(c.run.duration_s, th.output_interval_s);
    const ThermalCurve lc = LumpedCurve(sl, th, c.effects, times);
    std::printf("window_length_s=%.3f duration_s=%g replay_rise_lambda1_K=%.6g lumped_rise_lambda1_K=%.6g P_W=%.5g "
                "G_W_K=%.5g\n",
                sub.length_s(), c.run.duration_s, FinalRise(rc, 1.0), FinalRise(lc, 1.0), sl.absorbed_power_W,
                sl.wall_conductance_W_K);
  }
  return 0;
}

int ReplayMode(const Args& a) {
  const SimulationConfig c = LoadConfig(a);
  const ThermalWindow w = ReadThermalWindow(a.window);
  const auto t0 = Clock::now();
  const ThermalCurve r = IntegrateReplay(w, c.thermal, c.effects, c.run.duration_s, c.particles.seed);
  const double replay_s = Since(t0);
  const LumpedModel m = LumpedModelFromWindow(w, c.thermal);
  const std::vector<double> times = OutputTimes(c.run.duration_s, 300.0);
  const auto t1 = Clock::now();
  double sink = 0.0;
  for (int k = 0; k < a.calls; ++k) {
    sink += LumpedMeasuredRise(m, c.thermal, c.effects, c.thermal.lambda + 1e-9 * k, times).back();
  }
  const double lumped_s = Since(t1) / a.calls;
  std::printf("replay particles=%zu window_s=%.3f blocks=%zu duration_s=%g thermal_steps=%d replay_wall_s=%.3f "
              "rise_K=%.6g std_K=%.4g lumped_rise_K=%.6g lumped_curve_us=%.2f (checksum %.3g)\n",
              w.particles(), w.length_s(), w.blocks.size(), c.run.duration_s, r.thermal_steps, replay_s,
              FinalRise(r, c.thermal.lambda), r.StdK(r.time_s.size() - 1, c.thermal.lambda), LumpedMeasuredRise(m, c.thermal, c.effects, c.thermal.lambda, times).back(),
              1e6 * lumped_s, sink);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  std::vector<std::string> positional;
  for (int k = 1; k < argc; ++k) {
    const std::string s = argv[k];
    auto next = [&]() -> std::string {
      if (k + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", s.c_str());
        std::exit(2);
      }
      return argv[++k];
    };
    if (s == "--set") a.sets.push_back(next());
    else if (s == "--time") a.time_s = std::stod(next());
    else if (s == "--out") a.out = next();
    else if (s == "--calls") a.calls = std::stoi(next());
    else if (s == "--windows") {
      std::stringstream in(next());
      std::string item;
      while (std::getline(in, item, ',')) a.windows.push_back(std::stod(item));
    } else if (!s.empty() && s[0] == '-') {
      std::fprintf(stderr, "unknown option %s\n", s.c_str());
      return 2;
    } else {
      positional.push_back(s);
    }
  }
  if (positional.empty()) {
    std::fprintf(stderr, "usage: solver_thermal_bench run|overhead|compare|replay ... (see the file header)\n");
    return 2;
  }
  a.mode = positional[0];
  if (a.mode == "replay") {
    if (positional.size() < 2) {
      std::fprintf(stderr, "replay needs WINDOW.h5\n");
      return 2;
    }
    a.window = positional[1];
    if (positional.size() > 2) a.config = positional[2];
  } else if (positional.size() > 1) {
    a.config = positional[1];
  }
  drumlab::Progress::SetQuiet(true);
  spdlog::set_level(spdlog::level::warn);
  try {
    if (a.mode == "run") return RunMode(a);
    if (a.mode == "overhead") return OverheadMode(a);
    if (a.mode == "compare") return CompareMode(a);
    if (a.mode == "replay") return ReplayMode(a);
    std::fprintf(stderr, "unknown mode %s\n", a.mode.c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}

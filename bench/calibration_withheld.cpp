// Withheld-effect benchmark (issue 7 item 4, issue 17 item 4): synthetic experiments of the five
// paper conditions (15/35/55 rpm at 600 particles, 400/600/800 particles at 35 rpm), five repeats
// each with repeat-to-repeat spread, rendered to FLIR CSQ camera files (160×120 px, mesh window,
// NETD noise, 16-bit counts), read back by the thermography import, then diagnosed.
//
// Two tables:
//  - in the list: made with one candidate effect (or two, or none) that the baseline model is not
//    told about; right = that effect as the verdict (`none` for the null and camera-gain cases);
//  - outside the list: made with perturbations no candidate produces (SynthSpec::outside: a
//    rise-dependent camera gain, a jump of the readings, a heat source the same in every
//    condition, λ that depends on the speed); right = `none`, a named candidate is a false
//    attribution.
// Each case also gives its size on the drum: the largest difference between the noise-free truth
// and the baseline model refitted to it (shared λ), in σ of the reading. A case below 2σ counts
// as right only with the verdict `none` of kind no_gap (its reason says the effect is too small
// to see, and the size that would be seen).
//
// Mechanics: by default the DEM windows stored in data/embedded/mechanics (the drum of
// data/embedded/truth.toml, four packings per condition: the path `synth experiment` and
// `reproduce` take), in the lumped thermal mode of those windows (--mode replay integrates the
// particle network instead, about 50× slower); --mechanics standin uses the paper-scale stand-in
// of tests/calibration/paper_mechanics.h (the benchmark before issue 17).
//
//   calibration_withheld_bench [--seeds N] [--interval-s 300] [--lambda 0.45] [--cases in|out|all]
//                              [--mechanics store|standin] [--store DIR] [--truth FILE]
//                              [--mode lumped|replay] [--out table.md] [--json DIR]
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>

#include "drumlab/calibration/calibrate.h"
#include "drumlab/calibration/solver_model.h"
#include "drumlab/calibration/synth.h"
#include "drumlab/core/config.h"
#include "drumlab/core/files.h"
#include "drumlab/diagnosis/diagnose.h"
#include "drumlab/solver/config.h"
#include "drumlab/solver/thermal.h"
#include "drumlab/thermography/experiment_frames.h"
#include "paper_mechanics.h"

namespace {

using namespace drumlab;
using namespace drumlab::calibration;
using namespace drumlab::diagnosis;

struct Case {
  std::string name;      // what the data were made with
  std::string expected;  // the verdict a right diagnosis gives
  std::vector<std::pair<std::string, double>> truth;  // effect parameters set
  OutsidePerturbations outside;
};

struct Args {
  int seeds = 3;
  double interval_s = 300.0;
  double lambda = 0.45;
  std::string cases = "all";
  std::string mechanics = "store";
  std::string store = std::string(DRUMLAB_SOURCE_DIR) + "/data/embedded/mechanics";
  std::string truth = std::string(DRUMLAB_SOURCE_DIR) + "/data/embedded/truth.toml";
  std::string mode = "lumped";
  std::string out;
  std::string json;
};

Args Parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    if (i + 1 >= argc) throw std::runtime_error("option " + k + " needs a value");
    const std::string v = argv[++i];
    if (k == "--seeds") a.seeds = std::stoi(v);
    else if (k == "--interval-s") a.interval_s = std::stod(v);
    else if (k == "--lambda") a.lambda = std::stod(v);
    else if (k == "--cases") a.cases = v;
    else if (k == "--mechanics") a.mechanics = v;
    else if (k == "--store") a.store = v;
    else if (k == "--truth") a.truth = v;
    else if (k == "--mode") a.mode = v;
    else if (k == "--out") a.out = v;
    else if (k == "--json") a.json = v;
    else throw std::runtime_error("unknown option " + k);
  }
  return a;
}

// The largest |truth − baseline| over all readings after t = 0, in σ of the reading, with the
// baseline model's shared λ refitted to the noise-free truth (what the baseline cannot absorb).
double EffectSizeSigma(const DiagnosisProblem& problem, const std::vector<std::vector<double>>& truth_K) {
  std::vector<ConditionData> truth_data = problem.data;
  for (std::size_t c = 0; c < truth_data.size(); ++c) truth_data[c].rise_K = truth_K[c];
  std::vector<ConditionResponse> rs;
  std::vector<const ConditionData*> d;
  std::vector<const ConditionResponse*> r;
  for (const ConditionData& cd : truth_data) rs.push_back(problem.model->Evaluate(problem.theta, cd.condition, {}));
  for (std::size_t c = 0; c < truth_data.size(); ++c) d.push_back(&truth_data[c]), r.push_back(&rs[c]);
  const double lambda = OptimalLambda(d, r, 0.0, 10.0);
  double worst = 0.0;
  for (std::size_t c = 0; c < truth_data.size(); ++c) {
    const std::vector<double> model = rs[c].RiseAt(lambda);
    for (std::size_t k = 0; k < model.size(); ++k) {
      if (truth_data[c].condition.time_s[k] <= 0.0) continue;
      worst = std::max(worst, std::abs(truth_K[c][k] - model[k]) / truth_data[c].sigma_K[k]);
    }
  }
  return worst;
}

// RMS of model − truth over every reading after t = 0 of every condition [K].
double TrueGap(const DiagnosisProblem& problem, const solver::EffectsConfig& fx, double lambda,
               const std::vector<std::vector<double>>& truth_K) {
  double sq = 0.0;
  int n = 0;
  for (std::size_t c = 0; c < problem.data.size(); ++c) {
    const ConditionData& d = problem.data[c];
    const std::vector<double> model = problem.model->Evaluate(problem.theta, d.condition, fx).RiseAt(lambda);
    for (std::size_t k = 0; k < model.size(); ++k) {
      if (d.condition.time_s[k] <= 0.0) continue;
      sq += (model[k] - truth_K[c][k]) * (model[k] - truth_K[c][k]);
      ++n;
    }
  }
  return std::sqrt(sq / std::max(1, n));
}

std::string Median(std::vector<double> v) {
  if (v.empty()) return "-";
  std::sort(v.begin(), v.end());
  const std::size_t h = v.size() / 2;
  std::ostringstream o;
  o << std::setprecision(3) << (v.size() % 2 == 1 ? v[h] : 0.5 * (v[h - 1] + v[h]));
  return o.str();
}

std::vector<Case> InListCases() {
  // Convection in both forms: fixed h (natural convection, 12-14 W/m²K for ΔT = 1-5 K), and
  // Ranz-Marshall on the particles' speed on a share f of the surface (calibration notes §7.1).
  return {
      {"none", "none", {}, {}},
      {"convection h=15", "convection", {{"convection.h_W_m2K", 15.0}}, {}},
      {"convection RM f=0.5", "convection", {{"convection.exposed_fraction", 0.5}}, {}},
      {"convection RM f=0.2", "convection", {{"convection.exposed_fraction", 0.2}}, {}},
      {"wall_heating C=800 G=0.3", "wall_heating",
       {{"wall_heating.heat_capacity_J_K", 800.0}, {"wall_heating.loss_W_K", 0.3}}, {}},
      {"wall_heating C=400 G=0.1", "wall_heating",
       {{"wall_heating.heat_capacity_J_K", 400.0}, {"wall_heating.loss_W_K", 0.1}}, {}},
      {"radiation eps=0.38", "radiation", {{"radiation.emissivity", 0.38}}, {}},
      {"radiation eps=0.9", "radiation", {{"radiation.emissivity", 0.9}}, {}},
      {"ambient_drift 1 K/h", "ambient_drift", {{"ambient_drift.K_per_h", 1.0}}, {}},
      {"camera_gain 1.1", "none", {{"camera_gain.factor", 1.1}}, {}},
      {"convection RM f=0.2 + wall_heating C=800 G=0.3", "convection+wall_heating",
       {{"convection.exposed_fraction", 0.2}, {"wall_heating.heat_capacity_J_K", 800.0}, {"wall_heating.loss_W_K", 0.3}},
       {}},
      {"convection RM f=0.2 + wall_heating C=400 G=0.1", "convection+wall_heating",
       {{"convection.exposed_fraction", 0.2}, {"wall_heating.heat_capacity_J_K", 400.0}, {"wall_heating.loss_W_K", 0.1}},
       {}},
      {"convection RM f=0.2 + ambient_drift 1 K/h", "convection+ambient_drift",
       {{"convection.exposed_fraction", 0.2}, {"ambient_drift.K_per_h", 1.0}}, {}},
  };
}

std::vector<Case> OutOfListCases() {
  std::vector<Case> out;
  auto add = [&out](const std::string& name, auto set) {
    Case c{name, "none", {}, {}};
    set(c.outside);
    out.push_back(c);
  };
  add("camera gain grows with the rise, k = 0.1 /K", [](OutsidePerturbations& o) { o.camera_nonlinearity_per_K = 0.1; });
  add("camera gain falls with the rise, k = -0.1 /K", [](OutsidePerturbations& o) { o.camera_nonlinearity_per_K = -0.1; });
  add("readings jump +0.1 K at 15 min", [](OutsidePerturbations& o) { o.camera_step_K = 0.1; });
  add("heater 0.2 W in every condition", [](OutsidePerturbations& o) { o.heater_W = 0.2; });
  add("lambda ~ rpm^-0.35 (paper: 0.30 at 15, 0.19 at 55 rpm)", [](OutsidePerturbations& o) { o.lambda_rpm_exponent = -0.35; });
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  try {
    a = Parse(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "calibration_withheld_bench: " << e.what() << "\n";
    return 2;
  }
  const double duration_s = 1800.0;  // the paper's 30-minute runs

  // The forward model: stored DEM windows of the drum, or the stand-in.
  std::unique_ptr<MechanicsSource> source;
  solver::SimulationConfig base;
  std::string mechanics_text;
  if (a.mechanics == "store") {
    config::Document doc = config::Document::FromFile(a.truth);
    base = solver::LoadSimulationConfig(doc, {"synth", "calibration", "diagnosis"});
    base.effects = solver::EffectsConfig{};
    source = std::make_unique<DemMechanicsSource>(WindowStore(a.store), base.run.threads, base);
    mechanics_text = "DEM windows stored in " + a.store + " (" + std::to_string(base.particles.packings) +
                     " packings per condition), " + a.mode + " thermal mode";
  } else {
    source = std::make_unique<FunctionMechanicsSource>(testing::PaperMechanics, "paper-scale stand-in mechanics");
    a.mode = "lumped";
    mechanics_text = "paper-scale stand-in mechanics, lumped thermal mode";
  }
  SolverForwardModel model(base, source.get(), a.mode);
  const solver::ThermalConfig thermal;  // the scene's back wall and ring at the solver's defaults
  const std::filesystem::path scratch =
      std::filesystem::temp_directory_path() / ("drumlab_withheld_" + std::to_string(::getpid()));
  if (!a.json.empty()) std::filesystem::create_directories(a.json);

  std::vector<std::pair<std::string, std::vector<Case>>> tables;
  if (a.cases != "out") tables.push_back({"in the candidate list", InListCases()});
  if (a.cases != "in") tables.push_back({"outside the candidate list", OutOfListCases()});

  const auto bench_start = std::chrono::steady_clock::now();
  std::ostringstream report;
  report << std::setprecision(3);
  double max_wall = 0.0, frames_s = 0.0, max_import_error = 0.0;
  double min_rise = 1e300, max_rise = 0.0;
  for (const auto& [title, cases] : tables) {
    const bool outside = title.starts_with("outside");
    std::ostringstream table, summary;
    table << std::setprecision(3);
    summary << std::setprecision(3);
    table << "| case | seed | size σ | verdict | kind | right | parameter (truth) | within 2σ | gap shrunk % | true gap "
             "shrunk % | partial | wall s |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    summary << "| case (truth) | median size σ | right verdict | false attributions | parameters within 2σ | gap "
               "shrunk ≥ 80 % | all | median shrink % |\n|---|---|---|---|---|---|---|---|\n";
    int passed = 0, right_total = 0, false_total = 0, total = 0;
    for (const Case& c : cases) {
      int case_pass = 0, n_right = 0, n_false = 0, n_within = 0, n_shrunk = 0;
      std::vector<double> shrinks, sizes;
      for (int seed = 1; seed <= a.seeds; ++seed) {
        solver::EffectsConfig fx;
        for (const auto& [k, v] : c.truth) SetEffectParameter(fx, k, v);
        SynthSpec spec;
        spec.seed = static_cast<std::uint64_t>(seed);
        spec.times_s = solver::OutputTimes(duration_s, a.interval_s);
        spec.outside = c.outside;
        std::vector<std::vector<double>> truth_K;
        const auto curves = SynthesizeCurves(spec, model, {}, fx, a.lambda, &truth_K);
        if (c.truth.empty() && !c.outside.any()) {
          for (const auto& t : truth_K) min_rise = std::min(min_rise, t.back()), max_rise = std::max(max_rise, t.back());
        }
        // Through the camera: every repeat rendered and imported back.
        const auto frames_start = std::chrono::steady_clock::now();
        DiagnosisProblem problem;
        for (const ExperimentCurve& cv : curves) {
          const std::filesystem::path folder = scratch / cv.condition;
          const thermography::SceneOptions scene = thermography::ConditionScene(
              160, cv.particles, thermal.initial_temperature_K, thermal.wall_temperature_K, spec.seed);
          thermography::WriteConditionRecordings(cv, scene, thermography::SynthFormat("csq"), folder);
          const ExperimentCurve imported =
              thermography::ImportConditionRecordings(folder, cv.condition, cv.rpm, cv.particles, 1);
          for (std::size_t k = 0; k < cv.time_s.size(); ++k)
            max_import_error =
                std::max(max_import_error, std::abs(imported.temperature_rise_K[k] - cv.temperature_rise_K[k]));
          problem.data.push_back(MakeConditionData(imported, TargetsSpec{}));
        }
        std::filesystem::remove_all(scratch);
        frames_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - frames_start).count();
        problem.model = &model;
        const double size = EffectSizeSigma(problem, truth_K);
        sizes.push_back(size);
        DiagnosisSummary s;
        Diagnose(DiagnosisOptions{}, problem, &s);
        if (!a.json.empty()) {
          std::string file = c.name;
          for (char& ch : file) ch = std::isalnum(static_cast<unsigned char>(ch)) ? ch : '_';
          WriteJsonAtomically(std::filesystem::path(a.json) / (file + "_seed" + std::to_string(seed) + ".json"),
                              s.ToJson());
        }
        max_wall = std::max(max_wall, s.wall_s);
        // Below detectability only "none, too small to see" is right.
        const bool detectable = size >= 2.0;
        const bool right = detectable ? s.verdict == c.expected : s.verdict_kind == VerdictKind::kNoGap;
        const bool false_attribution = c.expected == "none" && s.verdict != "none";
        bool within = true, shrunk = true;
        std::ostringstream param;
        param << std::setprecision(3);
        double shrink = 0.0, true_shrink = 0.0;
        if (c.expected != "none" && detectable) {
          const CandidateResult* r = nullptr;
          for (const auto& x : s.ranking)
            if (x.effect == c.expected) r = &x;
          if (r != nullptr) {
            shrink = r->shrink_percent;
            shrunk = shrink >= 80.0;
            solver::EffectsConfig fitted;
            for (const auto& p : r->params) SetEffectParameter(fitted, p.key, p.value);
            const double before_gap = TrueGap(problem, {}, s.baseline.lambda, truth_K);
            true_shrink = 100.0 * (1.0 - TrueGap(problem, fitted, r->lambda, truth_K) / before_gap);
            for (const auto& [k, v] : c.truth) {
              bool found = false;
              for (const auto& p : r->params) {
                if (p.key != k) continue;
                found = true;
                within = within && v >= p.lower_2sigma && v <= p.upper_2sigma;
                param << p.key.substr(p.key.find('.') + 1) << " " << p.value << " [" << p.lower_2sigma << ", "
                      << p.upper_2sigma << "] (" << v << ") ";
              }
              if (!found) {
                within = false;
                param << k.substr(k.find('.') + 1) << " not fitted: " << r->convection_model << " form (" << v << ") ";
              }
            }
          } else {
            within = shrunk = false;
          }
          shrinks.push_back(shrink);
        } else {
          param << "-";
        }
        const bool scored_params = c.expected != "none" && detectable;
        const bool pass = right && (!scored_params || (within && shrunk));
        case_pass += pass;
        n_right += right;
        n_false += false_attribution;
        n_within += scored_params && within;
        n_shrunk += scored_params && shrunk;
        passed += pass;
        right_total += right;
        false_total += false_attribution;
        ++total;
        table << "| " << c.name << " | " << seed << " | " << size << " | " << s.verdict << " | "
              << ToString(s.verdict_kind) << " | " << (right ? "yes" : "NO") << " | " << param.str() << " | "
              << (scored_params ? (within ? "yes" : "NO") : "-") << " | " << (scored_params ? shrink : 0.0) << " | "
              << (scored_params ? true_shrink : 0.0) << " | "
              << (s.partial.empty() ? "-" : s.partial + " (" + std::to_string(static_cast<int>(s.partial_shrink_percent)) + " %)")
              << " | " << s.wall_s << " |\n";
      }
      const bool params_scored = c.expected != "none";
      summary << "| " << c.name << " | " << Median(sizes) << " | " << n_right << "/" << a.seeds << " | " << n_false
              << "/" << a.seeds << " | " << (params_scored ? std::to_string(n_within) : std::string("-")) << " | "
              << (params_scored ? std::to_string(n_shrunk) : std::string("-")) << " | " << case_pass << "/" << a.seeds
              << " | " << Median(shrinks) << " |\n";
      std::cout << std::left << std::setw(60) << c.name << " right " << n_right << "/" << a.seeds << ", passed "
                << case_pass << "/" << a.seeds << std::endl;
    }
    report << "### " << title << ": " << passed << "/" << total << " passed, right verdict " << right_total << "/"
           << total << ", false attributions " << false_total << (outside ? " (every named candidate is one)" : "")
           << "\n\n"
           << summary.str() << "\n"
           << table.str() << "\n";
  }
  const double bench_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - bench_start).count();
  std::ostringstream head;
  head << std::setprecision(3) << "Mechanics: " << mechanics_text << "; lambda " << a.lambda << ", readings every "
       << a.interval_s << " s, " << a.seeds << " seeds; rise of the null case after " << static_cast<int>(duration_s)
       << " s: ";
  if (max_rise > 0.0) head << min_rise << "-" << max_rise << " K";
  else head << "not run";
  head << "; slowest diagnosis " << max_wall
       << " s; frames rendered and imported in " << frames_s << " s (largest |imported - written| mean rise "
       << max_import_error << " K); benchmark " << bench_s << " s\n\n";
  std::cout << "\n" << head.str() << report.str();
  if (!a.out.empty()) std::ofstream(a.out) << head.str() << report.str();
  return 0;
}

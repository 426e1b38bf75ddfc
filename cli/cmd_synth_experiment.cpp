// drumlab synth experiment TRUTH.toml --out DIR [--set k=v]... [--store DIR] [--mode replay|lumped]
// A synthetic experiment with effects the calibrated model is not told about (issue 7 item 4):
// DIR/curves.csv (five repeats per condition), DIR/truth.json, DIR/provenance.json (origin
// synthetic, core/provenance.h), DIR/drum.toml (the truth with every effect off) and DIR/job.toml,
// so that `drumlab diagnose DIR/job.toml --out D` runs as is. With synth.frames, DIR/frames holds
// each condition's camera files rendered from the truth's DEM windows (calibration/synth.h).
#include <algorithm>
#include <iostream>
#include <memory>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "commands.h"
#include "drumlab/calibration/solver_model.h"
#include "drumlab/calibration/synth.h"
#include "drumlab/core/config.h"
#include "drumlab/core/curves.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/folder_lock.h"
#include "drumlab/core/provenance.h"
#include "drumlab/core/record.h"
#include "drumlab/core/run_info.h"
#include "drumlab/solver/config.h"
#include "drumlab/thermography/synth.h"

namespace drumlab::cli {

namespace {

struct SynthExperimentArgs {
  ConfigArgs config;
  std::string store_dir;
  std::string mode;
  int threads = 0;
};

int RunSynthExperiment(const SynthExperimentArgs& args) {
  using namespace calibration;
  if (args.config.out_dir.empty()) throw UsageError("synth experiment: --out DIR is required");
  const std::filesystem::path out = args.config.out_dir;
  config::Document doc = config::Document::FromFile(args.config.config_path);
  doc.Override(args.config.overrides);
  solver::SimulationConfig truth = solver::LoadSimulationConfig(doc, {"synth", "calibration", "diagnosis"});
  if (args.threads > 0) truth.run.threads = args.threads;
  SynthSpec spec;
  config::Loader loader(doc);
  loader.Section("synth", spec);
  for (const char* s : {"drum", "particles", "materials", "contact", "run", "thermal", "effects", "output",
                        "calibration", "diagnosis"}) {
    loader.Ignore(s);
  }
  loader.Finish();
  if (spec.frames) (void)thermography::SynthFormat(spec.frames_format);  // a known format, before any output
  // The calibrated model's drum config and the job's fit tables, checked before any DEM run.
  solver::SimulationConfig baseline;
  {
    config::Document base_doc = doc;
    for (const std::string& a : spec.baseline_set) {
      try {
        base_doc.Override(a);
      } catch (const std::exception& e) {
        throw InputError(fmt::format("{}: synth.baseline_set: `{}`: {}", args.config.config_path, a, e.what()));
      }
    }
    baseline = solver::LoadSimulationConfig(base_doc, {"synth", "calibration", "diagnosis"});
    if (args.threads > 0) baseline.run.threads = args.threads;
    baseline.effects = solver::EffectsConfig{};  // the calibrated model is not told about any effect
  }
  std::string job_fit;
  if (!spec.job_fit.empty()) {
    const std::filesystem::path fit = doc.base_dir() / spec.job_fit;
    job_fit = ReadFile(fit, kMaxReadFileBytes, "synth.job_fit");
    (void)config::Document::FromString(job_fit, fit.string());  // valid TOML, named by its file
  }
  const FolderLock lock(out);
  const FolderLog log(out);

  const std::filesystem::path store = args.store_dir.empty() ? out / "mechanics" : std::filesystem::path(args.store_dir);
  const std::string mode = !args.mode.empty() ? args.mode
                           : (truth.thermal.mode == "lumped" || truth.thermal.mode == "replay") ? truth.thermal.mode
                                                                                                 : "replay";
  solver::SimulationConfig packing = truth;
  packing.effects = solver::EffectsConfig{};
  DemMechanicsSource source(store, truth.run.threads, packing);
  SolverForwardModel model(truth, &source, mode);
  // The truth's windows side by side, as many as the cores hold drums of run.threads each; the
  // curves below read them in condition order.
  const int slots = std::max(1, static_cast<int>(std::thread::hardware_concurrency()) / std::max(1, truth.run.threads));
  const std::vector<Condition> truth_conditions = spec.Conditions();
  spdlog::info("synthetic experiment: {} truth windows, {} side by side", truth_conditions.size() * model.Packings(),
               slots);
  model.Prefetch({}, truth_conditions, slots);
  std::vector<std::vector<double>> truth_K;
  const std::vector<ExperimentCurve> curves =
      SynthesizeCurves(spec, model, {}, truth.effects, truth.thermal.lambda, &truth_K);
  WriteCurvesCsv(out / "curves.csv", curves);
  if (spec.frames) {
    // What the camera would have recorded: the truth's DEM particles in every reading and a flow
    // recording per condition, rendered as frames in a real camera file format (mesh window,
    // reflections, NETD noise, 16-bit quantisation), read back by the job.
    WriteSynthRecordings(spec, curves, model, truth, mode, out / "frames");
  }
  WriteFileAtomically(out / "drum.toml", "# Baseline drum config of the synthetic experiment: every effect off" +
                                             std::string(spec.baseline_set.empty() ? "" : ", synth.baseline_set applied") +
                                             ".\n" + solver::ToToml(baseline));
  WriteFileAtomically(out / "job.toml",
                      SynthJobToml(curves, "curves.csv", "drum.toml", spec.frames ? "frames" : "", job_fit));
  nlohmann::json t;
  t["lambda"] = truth.thermal.lambda;
  solver::EffectsConfig effects = truth.effects;
  t["effects_toml"] = config::ToToml(effects, "effects");
  t["outside_toml"] = config::ToToml(spec.outside, "synth.outside");  // perturbations no candidate produces
  t["thermal_mode"] = mode;
  t["mechanics_store"] = store.string();
  nlohmann::json conditions = nlohmann::json::object();
  for (std::size_t c = 0; c < curves.size(); ++c) {
    conditions[curves[c].condition] = {{"rpm", curves[c].rpm},
                                       {"particles", curves[c].particles},
                                       {"time_s", curves[c].time_s},
                                       {"truth_rise_K", truth_K[c]},
                                       {"mean_rise_K", curves[c].temperature_rise_K},
                                       {"std_K", curves[c].std_K}};
  }
  t["conditions"] = conditions;
  t["spread"] = {{"repeats", spec.repeats},
                 {"repeat_gain_spread", spec.repeat_gain_spread},
                 {"noise_K", spec.noise_K},
                 {"seed", spec.seed}};
  t["frames"] = spec.frames;
  t["frames_format"] = spec.frames ? spec.frames_format : "";
  // How the rendered particles got their temperatures (WriteSynthRecordings).
  t["frames_particle_temperatures"] = !spec.frames ? "" : mode == "replay" ? "replay per particle" : "bed mean";
  WriteJsonAtomically(out / "truth.json", t);
  // The marker the report's synthetic-data warning reads (and `drumlab reproduce` passes on).
  DataProvenance provenance;
  provenance.origin = DataOrigin::kSynthetic;
  provenance.form = spec.frames ? DataForm::kCameraFiles : DataForm::kCurves;
  provenance.source = args.config.config_path;  // as given: data/ holds no machine's absolute paths
  provenance.description = fmt::format(
      "synthetic experiment made by drumlab synth experiment from {} ({} repeats per condition{}); the truth, "
      "withheld effects included, is in truth.json",
      std::filesystem::path(args.config.config_path).filename().string(), spec.repeats,
      spec.frames ? fmt::format(", rendered as {} camera recordings", spec.frames_format) : std::string());
  provenance.metadata = CurrentRunInfo();
  record::WriteJsonFile(out / kProvenanceFile, provenance);
  nlohmann::json s;
  s["curves"] = "curves.csv";
  s["job"] = "job.toml";
  s["truth"] = "truth.json";
  s["conditions"] = curves.size();
  s["metadata"] = RunMetadata();
  WriteJsonAtomically(out / "summary.json", s);
  std::cout << "synthetic experiment of " << curves.size() << " conditions x " << spec.repeats << " repeats in "
            << out.string() << "\nnext: drumlab diagnose " << (out / "job.toml").string() << " --out "
            << (out / "diagnosis").string() << "\n";
  return 0;
}

}  // namespace

void AddSynthExperiment(CLI::App& synth, Action& action) {
  auto* app = synth.add_subcommand("experiment",
                                   "make a synthetic experiment with withheld effects and its calibration job");
  auto args = std::make_shared<SynthExperimentArgs>();
  AddConfigOptions(*app, args->config);
  app->add_option("--store", args->store_dir, "stored mechanics (default: DIR/mechanics)");
  AddThreadsOption(*app, args->threads, "OpenMP threads of each drum run (0 = the truth config's run.threads)");
  app->add_option("--mode", args->mode, "thermal model of the truth: replay or lumped (default: the config's)")
      ->check(CLI::IsMember({"replay", "lumped"}));
  app->callback([&action, args] { action = [args] { return RunSynthExperiment(*args); }; });
}

}  // namespace drumlab::cli

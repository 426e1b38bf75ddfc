#include "drumlab/calibration/job.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <mutex>
#include <sstream>

#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "hash.h"

namespace drumlab::calibration {

namespace {

std::mutex importer_mutex;
FramesImporter& Importer() {
  static FramesImporter importer;
  return importer;
}

// The observables an experiment takes from its frame folder's flow recording: those listed in
// `observables_from_frames`, or every one the recording measures when the key is absent.
std::vector<std::string> ObservablesFromFrames(const config::Document& doc, const std::string& key,
                                               const ExperimentSpec& spec, const FrameFolder& folder,
                                               const std::function<void(const std::string&, std::string)>& add) {
  const std::string list_key = key + ".observables_from_frames";
  if (!doc.Has(list_key)) {
    std::vector<std::string> all;
    if (folder.flow_recording.empty()) return all;
    for (const auto& [name, observable] : folder.observables) all.push_back(name);
    return all;
  }
  if (spec.frames.empty()) {
    add(list_key, "needs `frames`: a frame folder with a flow recording");
    return {};
  }
  if (folder.flow_recording.empty() && !spec.observables_from_frames.empty()) {
    add(list_key, "the frame folder " + spec.frames + " has no flow recording (its manifest names no `flow`)");
    return {};
  }
  return spec.observables_from_frames;
}

}  // namespace

void SetFramesImporter(FramesImporter importer) {
  std::lock_guard<std::mutex> lock(importer_mutex);
  Importer() = std::move(importer);
}

const std::vector<std::string>& MechanicalParameterNames() {
  static const std::vector<std::string> names = {"static_friction", "dynamic_friction", "restitution",
                                                 "rolling_friction"};
  return names;
}

void ObservableSpec::Check(config::Problems& p) const {
  if (!std::isfinite(value)) p.Add("value", "a measured value is required");
}

void ExperimentSpec::Check(config::Problems& p) const {
  if (curves.empty() && frames.empty()) p.Add("curves", "give `curves` (CSV) or `frames` (folder)");
  if (!curves.empty() && !frames.empty()) p.Add("frames", "give either `curves` or `frames`, not both");
}

void ParameterSpec::Check(config::Problems& p) const {
  if (!(upper > lower)) p.Add("upper", "must be greater than `lower`");
  if (std::isfinite(start) && (start < lower || start > upper)) p.Add("start", "must lie within [lower, upper]");
}

void LambdaSpec::Check(config::Problems& p) const {
  if (!(upper > lower)) p.Add("upper", "must be greater than `lower`");
}

void DiagnosisSpec::Check(config::Problems& p) const {
  // Every registered effect with parameters to fit (drumlab/solver/effects/registry.h).
  std::vector<std::string> known;
  for (const std::string& e : solver::EffectNames())
    if (!solver::EffectParameters(e).empty()) known.push_back(e);
  std::string expected;
  for (std::size_t k = 0; k < known.size(); ++k)
    expected += (k == 0 ? "" : k + 1 == known.size() ? " or " : ", ") + known[k];
  for (const std::string& c : candidates) {
    if (std::find(known.begin(), known.end(), c) == known.end())
      p.Add("candidates", "unknown effect `" + c + "`; expected " + expected);
  }
}

MechanicalParameters ThetaOf(const std::vector<FittedParameter>& parameters, const std::vector<double>& x) {
  MechanicalParameters theta;
  for (std::size_t i = 0; i < parameters.size() && i < x.size(); ++i) {
    for (const std::string& key : parameters[i].keys) theta.values[key] = x[i];
  }
  return theta;
}

MechanicalParameters Job::Theta(const std::vector<double>& x) const { return ThetaOf(parameters, x); }

std::vector<double> Job::Start() const {
  std::vector<double> x;
  for (const FittedParameter& p : parameters) x.push_back(p.start);
  return x;
}

ConditionData MakeConditionData(const ExperimentCurve& curve, const TargetsSpec& targets, std::string name) {
  ConditionData data;
  data.condition.name = name.empty() ? curve.condition : std::move(name);
  data.condition.rpm = curve.rpm;
  data.condition.particles = curve.particles;
  data.condition.time_s = curve.time_s;
  data.rise_K = curve.temperature_rise_K;
  const double floor = targets.std_floor_K;
  for (std::size_t k = 0; k < curve.time_s.size(); ++k) {
    double s = k < curve.std_K.size() ? curve.std_K[k] : 0.0;
    if (targets.standard_error) s /= std::sqrt(std::max(1, curve.repeats));
    data.sigma_K.push_back(std::sqrt(s * s + floor * floor));
  }
  // Split the measured variance into a gain part ∝ rise² and a white part (2-parameter
  // non-negative least squares over the readings with a rise).
  double saa = 0, sab = 0, sbb = 0, say = 0, sby = 0;
  int used = 0;
  for (std::size_t k = 0; k < curve.time_s.size() && k < curve.std_K.size(); ++k) {
    if (curve.time_s[k] <= 0.0) continue;
    const double a = curve.temperature_rise_K[k] * curve.temperature_rise_K[k], y = curve.std_K[k] * curve.std_K[k];
    saa += a * a, sab += a, sbb += 1.0, say += a * y, sby += y;
    ++used;
  }
  double gain2 = 0.0, white2 = 0.0;
  if (used >= 3) {
    const double det = saa * sbb - sab * sab;
    if (std::abs(det) > 1e-300) {
      gain2 = (say * sbb - sab * sby) / det;
      white2 = (saa * sby - sab * say) / det;
    }
    if (gain2 < 0.0) gain2 = 0.0, white2 = sby / sbb;
    if (white2 < 0.0) white2 = 0.0, gain2 = saa > 0.0 ? say / saa : 0.0;
  } else {
    white2 = used > 0 ? sby / used : 0.0;
  }
  const double n = targets.standard_error ? std::max(1, curve.repeats) : 1;
  data.gain_variance = gain2 / n;
  // A curve that starts at its reference reading (rise and std zero at t = 0): part of the
  // constant variance is that reading's noise, common to the whole curve (ConditionData).
  const bool referenced = !curve.time_s.empty() && curve.time_s[0] <= 0.0 && !curve.std_K.empty() &&
                          curve.std_K[0] == 0.0 && curve.temperature_rise_K[0] == 0.0;
  if (referenced) {
    data.offset_variance = targets.reference_noise_share * white2 / n;
    white2 *= 1.0 - targets.reference_noise_share;
  }
  for (std::size_t k = 0; k < curve.time_s.size(); ++k) {
    data.white_sigma_K.push_back(std::sqrt(white2 / n + floor * floor));
  }
  data.recording_is_window = targets.recording_source == "dem_window";
  data.curve = curve;
  return data;
}

Job LoadJob(const std::filesystem::path& path, const std::vector<std::string>& overrides) {
  config::Document doc = config::Document::FromFile(path);
  doc.Override(overrides);
  Job job = LoadJob(doc);
  job.path = std::filesystem::absolute(path);
  return job;
}

Job LoadJob(const config::Document& doc) {
  Job job;
  config::Read(doc, job.spec);
  job.path = doc.source();
  job.effective_toml = doc.ToToml();
  const std::filesystem::path base = doc.base_dir();
  std::vector<config::Problem> problems;
  auto add = [&](const std::string& key, std::string message) {
    config::Location where = doc.LocationOf(key);
    if (where.source.empty()) where.source = doc.source();  // a missing key: name the file
    problems.push_back(config::Problem{where, key, std::move(message)});
  };

  // Parameters: the four contact coefficients, each on one or both pairs.
  const auto& names = MechanicalParameterNames();
  for (const auto& [name, spec] : job.spec.parameters) {
    if (std::find(names.begin(), names.end(), name) == names.end()) {
      add("parameters." + name,
          "unknown parameter; expected static_friction, dynamic_friction, restitution or rolling_friction "
          "(lambda is set in [lambda])");
      continue;
    }
    FittedParameter p;
    p.name = name;
    if (spec.pair == "both" || spec.pair == "particle_particle") {
      p.keys.push_back("contact.particle_particle." + name);
    }
    if (spec.pair == "both" || spec.pair == "particle_wall") p.keys.push_back("contact.particle_wall." + name);
    p.lower = spec.lower;
    p.upper = spec.upper;
    p.start = std::isfinite(spec.start) ? spec.start : 0.5 * (spec.lower + spec.upper);
    if (name == "restitution" && (p.lower < 0.0 || p.upper > 1.0)) {
      add("parameters." + name, "restitution bounds must lie within [0, 1]");
    }
    if (p.lower < 0.0) add("parameters." + name + ".lower", "coefficients are non-negative");
    job.parameters.push_back(std::move(p));
  }

  if (!job.spec.drum_config.empty()) {
    job.drum_config = base / job.spec.drum_config;
    if (!std::filesystem::exists(job.drum_config)) {
      add("drum_config", "file not found: " + job.drum_config.string());
    }
  }
  if (job.spec.experiments.empty()) add("experiments", "a job needs at least one [experiments.<name>]");

  std::map<std::string, std::vector<ExperimentCurve>> csv_cache;
  for (const auto& [name, spec] : job.spec.experiments) {
    const std::string key = "experiments." + name;
    const std::string wanted = spec.condition.empty() ? name : spec.condition;
    ExperimentCurve curve;
    FrameFolder folder;
    bool have = false;
    if (!spec.curves.empty()) {
      const std::filesystem::path csv = base / spec.curves;
      if (!std::filesystem::exists(csv)) {
        add(key + ".curves", "file not found: " + csv.string());
        continue;
      }
      auto it = csv_cache.find(csv.string());
      if (it == csv_cache.end()) it = csv_cache.emplace(csv.string(), ReadCurvesCsv(csv)).first;
      std::string available;
      for (const ExperimentCurve& c : it->second) {
        if (c.condition == wanted) {
          curve = c;
          have = true;
        }
        available += (available.empty() ? "" : ", ") + c.condition;
      }
      if (!have) {
        add(key + (spec.condition.empty() ? ".curves" : ".condition"),
            "no condition `" + wanted + "` in " + csv.string() + " (it has: " + available + ")");
        continue;
      }
    } else if (!spec.frames.empty()) {
      FramesImporter importer;
      {
        std::lock_guard<std::mutex> lock(importer_mutex);
        importer = Importer();
      }
      if (!importer) {
        add(key + ".frames",
            "frame folders need the thermography import, which this build has not wired; convert the frames "
            "with `drumlab import` and give `curves`");
        continue;
      }
      folder = importer(base / spec.frames, wanted);
      curve = folder.curve;
      have = true;
    } else {
      continue;  // reported by ExperimentSpec::Check
    }
    if (const std::string why = curve.Validate(); !why.empty()) {
      throw InputError(spec.curves + ": condition " + wanted + ": " + why);
    }
    if (spec.rpm > 0.0) {
      if (curve.rpm > 0.0 && std::abs(curve.rpm - spec.rpm) > 1e-9) {
        add(key + ".rpm", "the curves say " + std::to_string(curve.rpm) + " rpm");
      }
      curve.rpm = spec.rpm;
    }
    if (spec.particles > 0) {
      if (curve.particles > 0 && curve.particles != spec.particles) {
        add(key + ".particles", "the curves say " + std::to_string(curve.particles) + " particles");
      }
      curve.particles = spec.particles;
    }
    if (curve.rpm <= 0.0 || curve.particles <= 0) {
      add(key, "rpm and particles are needed (in the job or in the curves)");
      continue;
    }
    ConditionData data = MakeConditionData(curve, job.spec.targets, name);
    const auto& known = JobObservableNames();
    auto is_known = [&](const std::string& o) { return std::find(known.begin(), known.end(), o) != known.end(); };
    std::string expected;
    for (std::size_t k = 0; k < known.size(); ++k) {
      expected += (k == 0 ? "" : (k + 1 == known.size() ? " or " : ", ")) + known[k];
    }
    const std::vector<std::string> from_frames = ObservablesFromFrames(doc, key, spec, folder, add);
    // A frame folder with a flow recording says how the camera sees the drum: its curves' ROI and,
    // when the job takes them from the frames, its flow observables are the model's too.
    if (!folder.flow_recording.empty()) {
      data.condition.camera = folder.camera;
      data.condition.camera->flow_observables = !from_frames.empty();
    }
    for (const auto& [oname, ospec] : spec.observables) {
      if (!is_known(oname)) {
        add(key + ".observables." + oname, "unknown flow observable; expected " + expected);
        continue;
      }
      if (std::find(from_frames.begin(), from_frames.end(), oname) != from_frames.end()) {
        add(key + ".observables." + oname,
            "ambiguous: also measured from the frames (" + folder.flow_recording.string() +
                "); remove this table, or list the frames' observables in `observables_from_frames` without it");
        continue;
      }
      data.observables.push_back(Observable{oname, ospec.value, ospec.std});
    }
    for (const std::string& oname : from_frames) {
      if (!is_known(oname)) {
        add(key + ".observables_from_frames", "unknown flow observable `" + oname + "`; expected " + expected);
        continue;
      }
      const auto it = folder.observables.find(oname);
      if (it == folder.observables.end()) {
        add(key + ".observables_from_frames",
            "`" + oname + "` is not measured by the flow recording " + folder.flow_recording.string());
        continue;
      }
      const FrameObservable& f = it->second;
      if (!std::isfinite(f.mean) || !std::isfinite(f.standard_error)) {
        add(key + ".observables_from_frames",
            "`" + oname + "`: the flow recording " + folder.flow_recording.string() + " has " +
                std::to_string(f.frames) + " frames with a bed, too few for a blocked error (4 or more)");
        continue;
      }
      // The frames' blocked error ⊕ the camera floor the frames cannot show (TargetsSpec).
      const double floor =
          oname == "area_in_flight" ? job.spec.targets.frame_area_floor : job.spec.targets.frame_angle_floor_deg;
      data.observables.push_back(Observable{oname, f.mean, std::hypot(f.standard_error, floor)});
    }
    job.data.push_back(std::move(data));
  }
  if (job.spec.emulator.min_refinements > job.spec.emulator.max_refinements) {
    add("emulator.min_refinements", std::to_string(job.spec.emulator.min_refinements) +
                                        " is more than emulator.max_refinements = " +
                                        std::to_string(job.spec.emulator.max_refinements));
  }
  if (!job.spec.targets.curves_inform_mechanics) {
    // The cut posterior is sampled on the emulator; the DEM-direct path's Jacobian has no cut.
    if (!job.spec.emulator.enabled) {
      add("targets.curves_inform_mechanics", "false needs `emulator.enabled = true` (the posterior of the mechanics "
                                             "from the observables alone is sampled on the emulator)");
    }
    const bool observed = std::any_of(job.data.begin(), job.data.end(),
                                      [](const ConditionData& d) { return !d.observables.empty(); });
    if (!observed && !job.parameters.empty()) {
      add("targets.curves_inform_mechanics", "false needs flow observables (a flow recording beside the frames, or "
                                             "[experiments.<name>.observables]): without them nothing fits the mechanics");
    }
  }
  if (!problems.empty()) throw config::ConfigError(std::move(problems));

  // Fingerprint of everything the objective values depend on, so a log is never reused for
  // another job (the algorithm and budget may change between runs).
  Fnv1a h;
  for (const ConditionData& d : job.data) {
    h.Add(d.condition.name);
    h.Add(d.condition.rpm);
    h.Add(static_cast<std::int64_t>(d.condition.particles));
    h.Add(d.condition.time_s);
    h.Add(d.condition.camera ? d.condition.camera->ToString() : std::string("no camera"));
    h.Add(d.rise_K);
    h.Add(d.sigma_K);
    for (const Observable& o : d.observables) {
      h.Add(o.name);
      h.Add(o.value);
      h.Add(o.std);
    }
  }
  for (const FittedParameter& p : job.parameters) {
    h.Add(p.name);
    for (const std::string& k : p.keys) h.Add(k);
  }
  h.Add(job.spec.lambda.mode);
  h.Add(job.spec.lambda.value);
  h.Add(job.spec.lambda.lower);
  h.Add(job.spec.lambda.upper);
  h.Add(job.spec.targets.observable_weight);
  if (!job.spec.targets.curves_inform_mechanics) h.Add(std::string("curves do not inform the mechanics"));
  // Hashed only when not the default, so that the logs and results of experiment jobs stay valid.
  if (job.spec.targets.recording_source != "experiment") h.Add("recordings: " + job.spec.targets.recording_source);
  if (!job.drum_config.empty()) h.Add(ReadFile(job.drum_config));
  job.fingerprint = h.value();
  return job;
}

}  // namespace drumlab::calibration

// The next measurement (issue 28 item 3): for the candidates a verdict leaves, every feasible
// additional measurement simulated with each fitted model as the truth — noise-free data on the
// augmented design (an expected, "Asimov", data set), the measurement's noise in its covariance —
// and every other candidate refitted to it. The AICc the wrong candidate then loses is the
// expected ΔAICc of the measurement (for Gaussian data the mean of Δχ² is its noise-free value
// plus the difference in fitted parameters, which AICc's penalty already counts).
#include <algorithm>
#include <cmath>
#include <exception>
#include <functional>
#include <map>
#include <sstream>

#include "drumlab/core/curves.h"
#include "drumlab/core/errors.h"
#include "drumlab/solver/effects.h"
#include "internal.h"

namespace drumlab::diagnosis {
namespace {

// The noise assumed for the measurements that are not camera curves (stated in the table).
constexpr double kThermocoupleSigma_K = 0.1;  // type-T thermocouple read at 0.1 K resolution
constexpr double kTorqueRelativeStd = 0.05;   // the bed's dissipation from the drive torque to 5 %
constexpr double kRoomLoggerStd_K_h = 0.1;    // a room logger at 0.05 K over a 30-minute run

// One way to extend the experiment: the augmented problem (its rise values are filled per truth)
// and its row of the table.
struct Plan {
  NextMeasurement row;
  DiagnosisProblem problem;
};

// A new curve measured like `like` (its repeats, spread and reading noise) at `condition`'s times:
// the white σ follows the reading time (held beyond the last), the per-repeat gain and the
// reference offset keep their variances.
ConditionData CurveLike(const ConditionData& like, const calibration::Condition& condition) {
  ConditionData d = like;
  d.condition = condition;
  const std::vector<double>& t = like.condition.time_s;
  auto at = [&](const std::vector<double>& y, double time) {
    return y.size() == t.size() ? InterpolateLinear(t, y, time, OutsideRange::kClamp) : 0.0;
  };
  d.sigma_K.clear();
  d.white_sigma_K.clear();
  for (double time : condition.time_s) {
    d.sigma_K.push_back(at(like.sigma_K, time));
    if (!like.white_sigma_K.empty()) d.white_sigma_K.push_back(at(like.white_sigma_K, time));
  }
  d.rise_K.assign(condition.time_s.size(), 0.0);
  return d;
}

double ReadingInterval(const ConditionData& d) {
  const auto& t = d.condition.time_s;
  return t.size() > 1 ? t[1] - t[0] : (t.empty() ? 0.0 : t.back());
}

std::vector<double> Times(double every_s, double end_s) {
  std::vector<double> t;
  for (int k = 0; k * every_s <= end_s * (1.0 + 1e-9); ++k) t.push_back(k * every_s);
  return t;
}

// The most common value among the conditions (ties: the first).
template <class T, class F>
T MostCommon(const std::vector<ConditionData>& data, F value) {
  std::map<T, int> count;
  for (const ConditionData& d : data) ++count[value(d)];
  T best = value(data.front());
  for (const ConditionData& d : data)
    if (count[value(d)] > count[best]) best = value(d);
  return best;
}

// The existing condition nearest to (rpm, particles) in relative terms: its noise stands for the new one's.
const ConditionData& Nearest(const std::vector<ConditionData>& data, double rpm, int particles) {
  const ConditionData* best = &data.front();
  double best_d = 1e300;
  for (const ConditionData& d : data) {
    const double dist = std::abs(std::log(std::max(1e-9, d.condition.rpm) / rpm)) +
                        std::abs(std::log(std::max(1, d.condition.particles) / static_cast<double>(particles)));
    if (dist < best_d) best_d = dist, best = &d;
  }
  return *best;
}

// Adds a curve to the plan's problem and its row.
void Add(Plan* plan, ConditionData curve, ConditionReading reading) {
  DiagnosisProblem& p = plan->problem;
  if (p.readings.empty()) p.readings.assign(p.data.size(), ConditionReading::kCamera);
  const auto& t = curve.condition.time_s;
  plan->row.curves.push_back({curve.condition.name, curve.condition.rpm, curve.condition.particles, ToString(reading),
                              t.size() > 1 ? t[1] - t[0] : 0.0, t.empty() ? 0.0 : t.back()});
  p.data.push_back(std::move(curve));
  p.readings.push_back(reading);
}

std::vector<Plan> Plans(const DiagnosisOptions& options, const DiagnosisProblem& problem) {
  const std::vector<ConditionData>& data = problem.data;
  std::vector<Plan> plans;
  std::ostringstream o;
  o.precision(3);
  auto plan = [&](const char* id) {
    Plan p;
    p.row.measurement = id;
    p.row.description = o.str();
    o.str("");
    p.problem = problem;
    return p;
  };
  o << "nothing more: these data as they are";
  plans.push_back(plan("none"));
  const int common_particles = MostCommon<int>(data, [](const ConditionData& d) { return d.condition.particles; });
  const double common_rpm = MostCommon<double>(data, [](const ConditionData& d) { return d.condition.rpm; });
  auto new_condition = [&](const char* id, double rpm, int particles) {
    if (std::any_of(data.begin(), data.end(), [&](const ConditionData& d) {
          return d.condition.rpm == rpm && d.condition.particles == particles;
        }))
      return;
    const ConditionData& like = Nearest(data, rpm, particles);
    const calibration::Condition c{ConditionName(rpm, particles), rpm, particles, like.condition.time_s};
    o << "add a condition at " << rpm << " rpm with " << particles << " particles (" << like.curve.repeats
      << " repeats, recorded like " << like.condition.name << ")";
    Plan p = plan(id);
    if (problem.can_evaluate && !problem.can_evaluate(c)) {
      p.row.feasible = false;
      p.row.note = "not simulated: the model has no stored drum window of " + c.name +
                   " (add the condition to the job and run the DEM for it to simulate this)";
    }
    Add(&p, CurveLike(like, c), ConditionReading::kCamera);
    plans.push_back(std::move(p));
  };
  for (double rpm : options.next_rpm) new_condition("speed", rpm, common_particles);
  for (int particles : options.next_particles) new_condition("fill", common_rpm, particles);
  // The same conditions measured anew, longer or read more often (the recordings replace the curves).
  auto remeasured = [&](const char* id, const std::function<std::vector<double>(const ConditionData&)>& times) {
    Plan p = plan(id);
    p.problem.data.clear();
    p.problem.readings.clear();
    p.row.replaces = true;
    for (const ConditionData& d : data) {
      calibration::Condition c = d.condition;
      c.time_s = times(d);
      Add(&p, CurveLike(d, c), ConditionReading::kCamera);
    }
    plans.push_back(std::move(p));
  };
  o << "record every condition twice as long, read at the same interval";
  remeasured("longer", [](const ConditionData& d) { return Times(ReadingInterval(d), 2.0 * d.condition.time_s.back()); });
  if (std::any_of(data.begin(), data.end(), [](const ConditionData& d) { return ReadingInterval(d) > 60.0; })) {
    o << "read the same recordings every 60 s (the camera records continuously)";
    remeasured("every_60s", [](const ConditionData& d) {
      return Times(std::min(60.0, ReadingInterval(d)), d.condition.time_s.back());
    });
  }
  // The mesh front covered by an IR-transparent film: the camera still reads the bed, no air is
  // exchanged, so the enclosed air (a few J/K against the bed's hundreds) follows the bed and
  // every air-side loss stops. One condition repeated so, the one that tells most.
  for (const ConditionData& d : data) {
    calibration::Condition c = d.condition;
    c.name += "_covered";
    o << "repeat " << d.condition.name
      << " with the mesh front covered by an IR-transparent film (no air exchange; the camera still reads the bed)";
    Plan p = plan("covered_front");
    Add(&p, CurveLike(d, c), ConditionReading::kCovered);
    plans.push_back(std::move(p));
  }
  {
    o << "log a thermocouple in the bed beside the camera in every condition (" << kThermocoupleSigma_K
      << " K per reading): it does not see the camera's gain";
    Plan p = plan("thermocouple");
    for (const ConditionData& d : data) {
      ConditionData tc = d;
      tc.condition.name += "_thermocouple";
      const double floor = kThermocoupleSigma_K / std::sqrt(std::max(1, d.curve.repeats));
      for (double& s : tc.white_sigma_K) s = std::max(s, floor);
      for (double& s : tc.sigma_K) s = std::max(s, floor);
      Add(&p, tc, ConditionReading::kThermocouple);
    }
    plans.push_back(std::move(p));
  }
  {
    o << "log the drive torque: it pins the bed's dissipation, and so lambda, to " << 100.0 * kTorqueRelativeStd
      << " %";
    Plan p = plan("torque");
    p.row.lambda_observed_std_relative = kTorqueRelativeStd;
    plans.push_back(std::move(p));
  }
  {
    o << "log the room temperature during every run (its drift to " << kRoomLoggerStd_K_h << " K/h)";
    Plan p = plan("room_logged");
    p.row.drift_observed_std_K_h = kRoomLoggerStd_K_h;
    plans.push_back(std::move(p));
  }
  return plans;
}

// The specs of a candidate in the form it was fitted in (CandidateResult::convection_model lists
// the forms of its multi-form effects in order); none for the baseline.
std::vector<ParamSpec> SpecsOfCandidate(const DiagnosisProblem& problem, const CandidateResult& r) {
  std::vector<ParamSpec> specs;
  if (r.effect == "baseline") return specs;
  const std::vector<std::string> forms = r.convection_model.empty() ? std::vector<std::string>{} : Split(r.convection_model);
  std::size_t next_form = 0;
  for (const std::string& part : Split(r.effect)) {
    const std::string form = FormsOf(part).size() > 1 && next_form < forms.size() ? forms[next_form++] : "";
    for (const ParamSpec& s : SpecsOf(part, form)) specs.push_back(s);
  }
  ApplyPriors(problem.priors, &specs);
  return specs;
}

// The plan's problem as the truth `a` would make it, noise-free: its curves at its fitted
// parameters and λ, and the direct observations it implies.
DiagnosisProblem AsTruth(const Plan& plan, const CandidateResult& a) {
  DiagnosisProblem p = plan.problem;
  solver::EffectsConfig fx = p.baseline;
  for (const FittedEffectParameter& q : a.params) SetEffectParameter(fx, q.key, q.value);
  for (std::size_t c = 0; c < p.data.size(); ++c)
    p.data[c].rise_K = p.model->Evaluate(p.theta, p.data[c].condition, EffectsOf(p, c, fx)).RiseAt(a.lambda);
  if (plan.row.lambda_observed_std_relative > 0.0) {
    p.lambda_observed = a.lambda;
    p.lambda_observed_std = plan.row.lambda_observed_std_relative * a.lambda;
  }
  if (plan.row.drift_observed_std_K_h > 0.0) {
    p.drift_observed_K_h = solver::AmbientDriftRate_K_s(fx) * 3600.0;
    p.drift_observed_std_K_h = plan.row.drift_observed_std_K_h;
  }
  return p;
}

}  // namespace

std::vector<NextMeasurement> RankNextMeasurements(const DiagnosisOptions& options, const DiagnosisProblem& problem,
                                                  const std::vector<const CandidateResult*>& members) {
  std::vector<Plan> plans = Plans(options, problem);
  std::string names;
  for (const CandidateResult* m : members) names += (names.empty() ? "" : "|") + m->effect;
  std::vector<NextMeasurement> rows(plans.size());
  std::vector<std::string> errors(plans.size());
  const int threads = std::max(1, options.threads);
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads) if (threads > 1)
  for (int i = 0; i < static_cast<int>(plans.size()); ++i) {
    const Plan& plan = plans[i];
    NextMeasurement& row = rows[i];
    row = plan.row;
    row.candidates = names;
    if (!row.feasible) continue;
    try {
      double worst = 1e300;
      for (const CandidateResult* truth : members) {
        const DiagnosisProblem simulated = AsTruth(plan, *truth);
        const Fitter fitter(simulated, options.max_evaluations_per_fit);
        const int n = InformativePoints(simulated.data);
        const std::vector<int> all = AllConditions(simulated.data.size());
        auto aicc = [&](const CandidateResult& r) {
          const std::vector<ParamSpec> specs = SpecsOfCandidate(problem, r);
          return Aicc(fitter.Run(specs, all).chi2, static_cast<int>(specs.size()) + 1, n);
        };
        const double own = aicc(*truth);
        double loss = 1e300;  // the least AICc any other candidate loses against the truth
        for (const CandidateResult* other : members)
          if (other != truth) loss = std::min(loss, aicc(*other) - own);
        row.delta_aicc_if_true.push_back(loss);
        worst = std::min(worst, loss);
      }
      row.expected_delta_aicc = worst;
    } catch (const std::exception& e) {
      errors[i] = plan.row.measurement + ": " + e.what();
    }
  }
  // One row per measurement: of the variants (which speed, which condition to cover) the best.
  std::vector<NextMeasurement> best;
  for (const NextMeasurement& r : rows) {
    auto it = std::find_if(best.begin(), best.end(), [&](const NextMeasurement& b) { return b.measurement == r.measurement; });
    if (it == best.end()) {
      best.push_back(r);
    } else if ((r.feasible && !it->feasible) || (r.feasible == it->feasible && r.expected_delta_aicc > it->expected_delta_aicc)) {
      *it = r;
    }
  }
  std::stable_sort(best.begin(), best.end(), [](const NextMeasurement& a, const NextMeasurement& b) {
    if (a.feasible != b.feasible) return a.feasible;
    return a.expected_delta_aicc > b.expected_delta_aicc;
  });
  return best;
}

}  // namespace drumlab::diagnosis

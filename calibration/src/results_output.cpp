// The calibration's results: OUT/summary.json (SummaryFile) and OUT/calibration.h5.
#include "drumlab/calibration/calibrate.h"

#include <algorithm>
#include <cmath>

#include "drumlab/core/errors.h"
#include "drumlab/core/record.h"
#include "drumlab/core/run_info.h"
#include "drumlab/h5/h5.h"

namespace drumlab::calibration {

SummaryFile Summary::ToFile(const Problem& problem) const {
  SummaryFile f;
  f.status = status;
  for (std::size_t i = 0; i < names.size() && i < best_x.size(); ++i) f.best[names[i]] = best_x[i];
  if (best_x.size() == problem.parameters.size()) f.best_config = problem.Theta(best_x).values;
  f.objective = objective;
  f.evaluations = evaluations;
  f.new_evaluations = new_evaluations;
  f.cached_evaluations = cached_evaluations;
  f.failed_evaluations = failed_evaluations;
  f.wall_s = wall_s;
  f.model = model;
  for (std::size_t c = 0; c < problem.data.size() && c < lambda.size(); ++c) f.lambda[problem.data[c].condition.name] = lambda[c];
  f.lambda_mode = problem.lambda.mode == LambdaMode::kShared         ? "shared"
                  : problem.lambda.mode == LambdaMode::kPerCondition ? "per_condition"
                                                                     : "fixed";
  for (std::size_t c = 0; c < problem.data.size() && c < best_fit.chi2_per_condition.size(); ++c) {
    f.conditions[problem.data[c].condition.name] = {best_fit.chi2_per_condition[c], best_fit.rmse_per_condition[c],
                                                    static_cast<int>(problem.data[c].rise_K.size())};
  }
  f.chi2_temperature = best_fit.chi2_temperature;
  f.chi2_observables = best_fit.chi2_observables;
  f.observables = best_fit.observables;
  const ParameterUncertainty& u = uncertainty;
  const std::size_t p = problem.parameters.size();
  for (std::size_t i = 0; i < u.names.size(); ++i) {
    const std::size_t l = i - std::min(i, p);
    const bool lambda_row = i >= p && l < u.lambda_window_std.size();
    f.uncertainty[u.names[i]] = {u.value[i],      u.std[i], u.std_scaled[i], u.std_jacobian[i], u.std_profile[i],
                                 lambda_row ? u.lambda_window_std[l] : 0.0, lambda_row ? u.lambda_scatter[l] : 0.0};
  }
  f.uncertainty_valid = u.valid;
  f.correlation = {u.names, u.correlation};
  f.profile = {u.profile_points, u.profile_flat, u.profile_correlation};
  f.warnings = warnings;
  f.metadata = CurrentRunInfo();
  return f;
}

std::vector<double> SummaryFile::BestX(const std::vector<FittedParameter>& parameters, const std::string& source) const {
  std::vector<double> x;
  for (const FittedParameter& p : parameters) {
    const auto it = best.find(p.name);
    if (it == best.end()) throw InputError(source + ": best: no " + p.name + " (the job fits it)");
    x.push_back(it->second);
  }
  return x;
}

void WriteResults(const std::filesystem::path& out_dir, const Problem& problem, const Summary& summary) {
  std::filesystem::create_directories(out_dir);
  h5::WriteAtomically(out_dir / "calibration.h5", [&](h5::File& f) {
    f.SetAttribute("status", summary.status);
    f.SetAttribute("model", summary.model);
    std::string names;
    for (const auto& n : summary.names) names += (names.empty() ? "" : ",") + n;
    f.SetAttribute("parameters", names);
    std::string conditions;
    for (const auto& c : problem.ConditionNames()) conditions += (conditions.empty() ? "" : ",") + c;
    f.SetAttribute("conditions", conditions);
    h5::Group best = f.CreateGroup("best");
    best.WriteDoubles("x", summary.best_x, {summary.best_x.size()});
    best.WriteDoubles("lambda", summary.lambda, {summary.lambda.size()});
    best.SetAttribute("objective", summary.objective);
    const std::size_t rows = summary.history.size();
    const std::size_t p = summary.names.size();
    const std::size_t nc = problem.data.size();
    std::vector<double> x(rows * p), obj(rows), lam(rows * nc, std::nan("")), wall(rows);
    std::vector<std::int64_t> ok(rows), seq(rows);
    for (std::size_t r = 0; r < rows; ++r) {
      const auto& h = summary.history[r];
      for (std::size_t i = 0; i < p && i < h.x.size(); ++i) x[r * p + i] = h.x[i];
      for (std::size_t c = 0; c < nc && c < h.lambda.size(); ++c) lam[r * nc + c] = h.lambda[c];
      obj[r] = h.objective;
      wall[r] = h.wall_s;
      ok[r] = h.ok ? 1 : 0;
      seq[r] = h.sequence;
    }
    h5::Group hist = f.CreateGroup("history");
    hist.WriteDoubles("x", x, {rows, p});
    hist.WriteDoubles("objective", obj, {rows});
    hist.WriteDoubles("lambda", lam, {rows, nc});
    hist.WriteDoubles("wall_time", wall, {rows}, "s");
    hist.WriteInts("ok", ok, {rows});
    hist.WriteInts("sequence", seq, {rows});
    if (!summary.uncertainty.names.empty()) {
      const std::size_t q = summary.uncertainty.names.size();
      h5::Group u = f.CreateGroup("uncertainty");
      std::string un;
      for (const auto& n : summary.uncertainty.names) un += (un.empty() ? "" : ",") + n;
      u.SetAttribute("names", un);
      u.WriteDoubles("value", summary.uncertainty.value, {q});
      u.WriteDoubles("std", summary.uncertainty.std, {q});
      u.WriteDoubles("std_scaled", summary.uncertainty.std_scaled, {q});
      u.WriteDoubles("std_jacobian", summary.uncertainty.std_jacobian, {q});
      u.WriteDoubles("std_profile", summary.uncertainty.std_profile, {q});
      std::vector<double> corr;
      for (const auto& row : summary.uncertainty.correlation) corr.insert(corr.end(), row.begin(), row.end());
      u.WriteDoubles("correlation", corr, {q, q});
    }
  });
  record::WriteJsonFile(out_dir / "summary.json", summary.ToFile(problem));
}

}  // namespace drumlab::calibration

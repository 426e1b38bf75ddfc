// The diagnosis run and its verdict rules (calibration notes §6, §8): the baseline and every
// candidate (and pair) evaluated, gaps and shrinks, Akaike weights, then the verdict from typed
// results only (VerdictKind, FlagKind, numbers; never a message's text).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <sstream>

#include "drumlab/core/errors.h"
#include "drumlab/solver/effects.h"
#include "internal.h"

namespace drumlab::diagnosis {
namespace {

// "gap shrunk" alone read as the RMSE's reduction; it is the systematic misfit beyond the noise.
std::string GapShrunk(const CandidateResult& baseline, const CandidateResult& r) {
  std::ostringstream o;
  o << "systematic gap beyond the noise shrunk " << r.shrink_percent << " % (" << baseline.gap_sigma << " σ → "
    << r.gap_sigma << " σ)";
  return o.str();
}

// "convection+wall_heating" and "wall_heating" share an effect: one is not an alternative to the other.
bool SharesAnEffect(const std::string& a, const std::string& b) {
  for (const std::string& x : Split(a))
    for (const std::string& y : Split(b))
      if (x == y) return true;
  return false;
}

// "radiation: emissivity = 0.98 [0.81, 1.1] (plausible 0.02-1, prior 0.38 ± 0.05), dAICc -511".
std::string MemberText(const CandidateResult& r) {
  std::ostringstream o;
  o.precision(3);
  o << r.effect;
  if (!r.convection_model.empty()) o << " (" << r.convection_model << ")";
  o << ":";
  for (std::size_t i = 0; i < r.params.size(); ++i) {
    const FittedEffectParameter& p = r.params[i];
    o << (i ? "," : "") << " " << p.key << " = " << p.value << " [" << p.lower_2sigma << ", " << p.upper_2sigma
      << "] (plausible " << p.plausible_lo << "-" << p.plausible_hi;
    if (p.prior_std > 0.0) o << ", prior " << p.prior_value << " ± " << p.prior_std;
    o << ")";
  }
  o << (r.plausible ? (r.point_plausible ? ", plausible" : ", plausible within its interval only")
                    : ", implausible")
    << ", dAICc " << r.delta_aicc;
  return o.str();
}

VerdictMember Member(const CandidateResult& r) {
  return {r.effect, r.convection_model, r.params, r.delta_aicc, r.plausible, r.point_plausible, MemberText(r)};
}

}  // namespace

std::vector<std::vector<double>> FittedCurves(const DiagnosisProblem& problem, const CandidateResult& candidate) {
  solver::EffectsConfig fx = problem.baseline;
  for (const FittedEffectParameter& p : candidate.params) SetEffectParameter(fx, p.key, p.value);
  std::vector<std::vector<double>> curves;
  for (std::size_t c = 0; c < problem.data.size(); ++c)
    curves.push_back(
        problem.model->Evaluate(problem.theta, problem.data[c].condition, EffectsOf(problem, c, fx)).RiseAt(candidate.lambda));
  return curves;
}

double CurveDistance2(const DiagnosisProblem& problem, const CandidateResult& a, const CandidateResult& b) {
  const auto ca = FittedCurves(problem, a), cb = FittedCurves(problem, b);
  double d2 = 0.0;
  for (std::size_t c = 0; c < problem.data.size(); ++c) {
    std::vector<double> diff(ca[c].size());
    for (std::size_t k = 0; k < diff.size(); ++k) diff[k] = ca[c][k] - cb[c][k];
    for (double z : Whiten(problem.data[c], diff)) d2 += z * z;
  }
  return d2;
}

std::string DiagnosisOptions::Validate() const {
  const std::vector<std::string> known = solver::EffectNames();
  for (const auto& c : candidates) {
    if (std::find(known.begin(), known.end(), c) == known.end() || solver::EffectParameters(c).empty())
      return "unknown candidate effect `" + c + "`";
  }
  if (max_evaluations_per_fit < 10) return "max_evaluations_per_fit must be at least 10";
  if (!(tie_delta_aicc >= 0.0) || !(tie_curve_chi2 >= 0.0)) return "tie_delta_aicc and tie_curve_chi2 must be >= 0";
  return {};
}

DiagnosisOptions DiagnosisOptionsFromJob(const calibration::Job& job) {
  DiagnosisOptions o;
  o.candidates = job.spec.diagnosis.candidates;
  o.pairs = job.spec.diagnosis.pairs;
  o.max_evaluations_per_fit = job.spec.diagnosis.max_evaluations_per_fit;
  o.min_delta_aicc = job.spec.diagnosis.min_delta_aicc;
  o.min_holdout_gain = job.spec.diagnosis.min_holdout_gain;
  o.min_gap_shrink = job.spec.diagnosis.min_gap_shrink;
  o.threads = job.spec.algorithm.threads;
  return o;
}

void Diagnose(const DiagnosisOptions& options, const DiagnosisProblem& calibrated, DiagnosisSummary* summary) {
  if (summary == nullptr) throw UsageError("Diagnose: summary is null");
  if (const std::string why = options.Validate(); !why.empty()) throw UsageError("diagnosis: " + why);
  if (calibrated.model == nullptr || calibrated.data.empty()) throw UsageError("diagnosis: no model or no data");
  if (!calibrated.readings.empty() && calibrated.readings.size() != calibrated.data.size())
    throw UsageError("diagnosis: readings must name one reading per condition");
  const auto start = std::chrono::steady_clock::now();
  // The model's sampling error at the calibrated mechanics, held for every candidate fit (one
  // covariance for all of them, so their χ² and AICc compare).
  DiagnosisProblem problem = calibrated;
  if (problem.model->HasSamplingError()) {
    std::vector<ConditionResponse> at_theta;
    for (const ConditionData& d : problem.data)
      at_theta.push_back(problem.model->Evaluate(problem.theta, d.condition, problem.baseline));
    HoldModelVariance(problem.data, at_theta);
  }
  *summary = DiagnosisSummary{};
  DiagnosisSummary& s = *summary;
  for (const auto& d : problem.data) s.conditions.push_back(d.condition.name);
  const int n_points = InformativePoints(problem.data);
  s.points = n_points;
  Fitter fitter(problem, options.max_evaluations_per_fit);

  // Baseline: the calibrated model, one λ for all conditions.
  s.baseline = Evaluate(problem, fitter, "", n_points);
  const std::vector<ConditionResponse> base_rs = fitter.Responses({}, {}, AllConditions(problem.data.size()));
  {
    const auto& rs = base_rs;
    std::vector<std::vector<double>> model;
    for (std::size_t c = 0; c < problem.data.size(); ++c) {
      model.push_back(rs[c].RiseAt(s.baseline.lambda));
      s.where.push_back(Where(problem.data[c], model.back(), s.baseline.chi2_per_condition[c]));
    }
    s.sparse = SparseRegression(problem.data, model, &s.sparse_verdict);
  }

  // Candidates alone, then pairs (an effect that scales like λ, the camera gain, is excluded from
  // pairs: it only rescales λ).
  std::vector<std::string> effects = options.candidates;
  if (options.pairs) {
    for (std::size_t i = 0; i < options.candidates.size(); ++i) {
      for (std::size_t j = i + 1; j < options.candidates.size(); ++j) {
        if (solver::EffectScalesLikeLambda(options.candidates[i]) ||
            solver::EffectScalesLikeLambda(options.candidates[j]))
          continue;
        effects.push_back(options.candidates[i] + "+" + options.candidates[j]);
      }
    }
  }
  std::vector<CandidateResult> results(effects.size());
  std::vector<std::string> errors(effects.size());
  const int threads = std::max(1, options.threads);
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads) if (threads > 1)
  for (int i = 0; i < static_cast<int>(effects.size()); ++i) {
    try {
      results[i] = Evaluate(problem, fitter, effects[i], n_points);
    } catch (const std::exception& e) {
      errors[i] = effects[i] + ": " + e.what();
    }
  }
  for (const auto& e : errors) {
    if (!e.empty()) throw RuntimeFailure("diagnosis: " + e);
  }
  const double base_rmse = s.baseline.rmse_K, base_hold = s.baseline.holdout_rmse_K;
  double min_aicc = s.baseline.aicc;
  // The RMSE a perfect model leaves (information; the shrink is taken on the whitened χ²).
  double noise2 = 0.0;
  int noise_n = 0;
  for (const auto& d : problem.data) {
    for (std::size_t k = 0; k < d.rise_K.size(); ++k) {
      if (d.condition.time_s[k] > 0.0) noise2 += d.sigma_K[k] * d.sigma_K[k], ++noise_n;
    }
  }
  s.noise_rms_K = std::sqrt(noise2 / std::max(1, noise_n));
  // The gap is the smooth misfit beyond the noise, in units of the measured σ (SmoothChi2): in
  // the m = 3 shapes per condition, noise alone leaves m, and a right model with k fitted numbers
  // (smooth shapes themselves) leaves m − k, so gap² = max(0, smooth χ² − (m − k)) estimates the
  // whitened squared distance of the model from the true curve. Held out, nothing is fitted to
  // the predicted condition and the floor is m.
  int shapes = 0;
  for (const auto& d : problem.data) shapes += GapShapes(d);
  auto gap = [&](double chi2, double floor) { return std::sqrt(std::max(0.0, chi2 - floor)); };
  auto shrink = [](double before, double after) { return before > 0.0 ? 100.0 * (1.0 - after / before) : 0.0; };
  s.baseline.gap_sigma = gap(s.baseline.smooth_chi2, shapes - 1.0);
  s.baseline.holdout_gap_sigma = gap(s.baseline.holdout_smooth_chi2, shapes);
  for (auto& r : results) {
    r.delta_aicc = r.aicc - s.baseline.aicc;
    r.rmse_shrink_percent = base_rmse > 0.0 ? 100.0 * (1.0 - r.rmse_K / base_rmse) : 0.0;
    r.gap_sigma = gap(r.smooth_chi2, shapes - 1.0 - static_cast<double>(r.params.size()));
    r.holdout_gap_sigma = gap(r.holdout_smooth_chi2, shapes);
    r.shrink_percent = shrink(s.baseline.gap_sigma, r.gap_sigma);
    r.holdout_shrink_percent = shrink(s.baseline.holdout_gap_sigma, r.holdout_gap_sigma);
    min_aicc = std::min(min_aicc, r.aicc);
  }
  // Akaike weights over the baseline and every candidate, relative to the best (no overflow).
  double wsum = std::exp(-0.5 * (s.baseline.aicc - min_aicc));
  for (const auto& r : results) wsum += std::exp(-0.5 * (r.aicc - min_aicc));
  for (auto& r : results) r.akaike_weight = std::exp(-0.5 * (r.aicc - min_aicc)) / wsum;
  s.baseline.akaike_weight = std::exp(-0.5 * (s.baseline.aicc - min_aicc)) / wsum;
  std::stable_sort(results.begin(), results.end(),
                   [](const CandidateResult& a, const CandidateResult& b) { return a.aicc < b.aicc; });
  s.ranking = results;

  // Verdict: a gap must exist, and the effect must earn its place by AICc, by held-out error,
  // and by being physically plausible; a second effect must earn its place again.
  const double dof = std::max(1, n_points - 1);
  const double p_base = Chi2PValue(s.baseline.chi2, dof);
  auto eligible = [&](const CandidateResult& r) {
    return r.identifiable && r.plausible && r.delta_aicc <= -options.min_delta_aicc &&
           r.holdout_shrink_percent >= 100.0 * options.min_holdout_gain;
  };
  const CandidateResult* single = nullptr;
  const CandidateResult* pair = nullptr;
  auto is_pair = [](const CandidateResult& r) { return r.effect.find('+') != std::string::npos; };
  for (const auto& r : s.ranking) {
    if (!eligible(r)) continue;
    if (!is_pair(r) && !single) single = &r;
    if (is_pair(r) && !pair) pair = &r;
  }
  // Within 2 in AICc the data do not choose; a candidate whose point estimates are physical is
  // then preferred to one that is physical only within its interval.
  auto prefer_physical = [&](const CandidateResult* best) {
    if (best == nullptr || best->point_plausible) return best;
    for (const auto& r : s.ranking) {
      if (eligible(r) && is_pair(r) == is_pair(*best) && r.point_plausible && r.aicc < best->aicc + 2.0) return &r;
    }
    return best;
  };
  single = prefer_physical(single);
  pair = prefer_physical(pair);
  std::ostringstream reason;
  reason.precision(3);
  s.energy = EnergyBounds(problem.data, base_rs);
  s.signature = Signature(problem.data, base_rs, s.where, s.baseline.chi2, n_points);
  // The smallest smooth gap these data would detect: the smooth χ² beyond its noise floor at p = 0.01.
  s.detectable_gap_sigma = std::sqrt(std::max(0.0, Chi2Quantile(shapes, 2.326) - (shapes - 1.0)));
  s.detectable_gap_K = s.detectable_gap_sigma * s.noise_rms_K;
  std::vector<const EnergyBound*> over;
  for (const EnergyBound& b : s.energy)
    if (b.exceeded) over.push_back(&b);
  auto unexplained = [&](const char* lead) {
    s.verdict = "none";
    s.verdict_kind = VerdictKind::kUnexplained;
    reason << "unexplained: " << lead << "; " << s.signature.text;
  };
  if (!over.empty()) {
    // No thermal effect can add heat the drive did not deliver: a loss only asks for more.
    s.verdict = "none";
    s.verdict_kind = VerdictKind::kEnergy;
    reason << "energy bound: the measured heating needs more heat than the drum delivers in ";
    for (std::size_t i = 0; i < over.size(); ++i) {
      const EnergyBound& b = *over[i];
      reason << (i ? "; " : "") << b.condition << " (lambda " << b.lambda_required << " of the bed's dissipation, "
             << 100.0 * b.drive_fraction << " % of the drive's work stored as heat even with no loss)";
    }
    reason << ": the gap is in the mechanics (too little dissipation: friction, restitution, speed, fill) or in the "
              "measurement (emissivity, reflected temperature, camera gain), not in the thermal model";
  } else if (p_base > 0.01 && !single && !pair) {
    // The overall χ² test of the baseline is weak against a specific alternative: a candidate that
    // clears min_delta_aicc is itself a likelihood-ratio test at the 0.1 % level or below.
    s.verdict = "none";
    s.verdict_kind = VerdictKind::kNoGap;
    reason << "no gap to explain: the baseline is consistent with the measured spread (chi2 = " << s.baseline.chi2
           << " for " << n_points << " points, p = " << p_base << ") and no candidate improves it by "
           << options.min_delta_aicc << " in AICc; an effect smaller than a smooth deviation of "
           << s.detectable_gap_sigma << " sigma of the mean curves (about " << s.detectable_gap_K
           << " K) is too small to see in these data";
  } else if (!single && !pair) {
    std::ostringstream lead;
    lead.precision(3);
    lead << "a gap exists (chi2 = " << s.baseline.chi2 << " for " << n_points << " points, p = " << p_base
         << ") and no candidate explains it: none is plausible, identifiable, better by " << options.min_delta_aicc
         << " in AICc and shrinks the held-out gap by " << 100.0 * options.min_holdout_gain << " %";
    unexplained(lead.str().c_str());
  } else {
    // A second effect is searched for when the first leaves a significant χ² excess of its own
    // (it explains part of the gap only); it must then be better by AICc. Without such an excess
    // a pair has to beat the single by min_delta_aicc, the same bar the single cleared.
    const double p_single =
        single ? Chi2PValue(single->chi2, std::max(1.0, n_points - 1.0 - static_cast<double>(single->params.size())))
               : 0.0;
    const bool excess_left = single && p_single <= 0.01;
    const bool take_pair = pair && (!single || pair->aicc < single->aicc - options.min_delta_aicc ||
                                    (excess_left && pair->aicc < single->aicc - 2.0));
    if (take_pair) {
      s.verdict = pair->effect;
      reason << pair->effect << ": delta AICc " << pair->delta_aicc << ", held-out RMSE " << pair->holdout_rmse_K
             << " K vs " << base_hold << " K, " << GapShrunk(s.baseline, *pair);
      if (single) {
        reason << "; better than " << single->effect << " alone by " << single->aicc - pair->aicc << " in AICc";
        if (excess_left) reason << " (which leaves chi2 = " << single->chi2 << ", p = " << p_single << ")";
      }
    } else {
      s.verdict = single->effect;
      reason << single->effect << ": delta AICc " << single->delta_aicc << ", held-out RMSE " << single->holdout_rmse_K
             << " K vs " << base_hold << " K, " << GapShrunk(s.baseline, *single);
      if (excess_left) {
        reason << "; it leaves a significant excess (chi2 = " << single->chi2 << ", p = " << p_single
               << ") that no plausible pair explains";
      }
    }
    // The chosen model must itself fit: one that the data still reject (p < 0.001) removes part of
    // the gap only, and naming it would attribute the rest of the gap to it.
    const CandidateResult& chosen = take_pair ? *pair : *single;
    const double p_chosen =
        Chi2PValue(chosen.chi2, std::max(1.0, n_points - 1.0 - static_cast<double>(chosen.params.size())));
    std::ostringstream why;
    why.precision(3);
    if (p_chosen < 1e-3) {
      why << "leaves a misfit the data reject (chi2 = " << chosen.chi2 << ", p = " << p_chosen << ")";
    } else if (chosen.shrink_percent < 100.0 * options.min_gap_shrink) {
      why << "removes only " << chosen.shrink_percent << " % of the gap (a cause removes at least "
          << 100.0 * options.min_gap_shrink << " %)";
    } else if (chosen.Has(FlagKind::kAtSearchBound)) {
      why << "needs a parameter at the bound of its search range to do so (it bends to mimic another shape)";
    } else if (chosen.lambda_homogeneity_p < 1e-3) {
      why << "still leaves the conditions disagreeing on lambda (one lambda per condition improves chi2 by "
          << chosen.chi2 - chosen.chi2_lambda_per_condition << " for " << s.conditions.size() - 1
          << " more parameters, p = " << chosen.lambda_homogeneity_p << ")";
    }
    if (!why.str().empty()) {
      // The best of the candidates explains part of the gap at most: it is named as partial, never
      // as the verdict, and the residual's signature says what the rest looks like.
      s.partial = chosen.effect;
      s.partial_shrink_percent = chosen.shrink_percent;
      const std::string lead = "the best candidate, " + chosen.effect + ", " + why.str() +
                               ", so the gap (or its rest) has a cause outside the candidates";
      reason.str("");
      unexplained(lead.c_str());
    } else {
      s.verdict_kind = VerdictKind::kEffect;
    }
  }
  if (s.verdict_kind == VerdictKind::kEffect) {
    const CandidateResult* chosen = nullptr;
    for (const auto& r : s.ranking) {
      if (r.effect == s.verdict) chosen = &r;
    }
    // The candidates the data do not separate from the chosen one (within tie_delta_aicc, or
    // curves within the noise) are alternatives: the verdict is their set. One that would tie
    // but physics rules out is named on the same line with the reason.
    std::vector<const CandidateResult*> members{chosen};
    std::ostringstream tied, ruled_out;
    tied.precision(3);
    ruled_out.precision(3);
    bool second_named = false;
    for (const auto& r : s.ranking) {
      if (&r == chosen) continue;
      const bool nested = SharesAnEffect(r.effect, chosen->effect);
      if (nested) {
        if (!second_named && r.plausible && r.identifiable && r.aicc < chosen->aicc + options.tie_delta_aicc &&
            r.effect.find(chosen->effect) != std::string::npos) {
          second_named = true;
          reason << "; " << r.effect << " fits about as well (dAICc " << r.aicc - chosen->aicc
                 << "): a second effect is neither required nor excluded";
        }
        continue;
      }
      if (std::any_of(members.begin(), members.end(),
                      [&](const CandidateResult* m) { return SharesAnEffect(r.effect, m->effect); }))
        continue;
      const double d_aicc = r.aicc - chosen->aicc;
      const bool by_aicc = std::abs(d_aicc) < options.tie_delta_aicc;
      const double d2 = by_aicc || is_pair(r) ? 0.0 : CurveDistance2(problem, *chosen, r);
      const bool tie = by_aicc || (!is_pair(r) && d2 < options.tie_curve_chi2);
      if (tie && eligible(r)) {
        members.push_back(&r);
        tied << "; " << r.effect << " explains the data alike (" << (by_aicc ? "dAICc " : "curves within the noise, distance^2 ")
             << (by_aicc ? d_aicc : d2) << ")";
        continue;
      }
      const auto magnitude = std::find_if(r.flags.begin(), r.flags.end(), [](const CandidateFlag& f) {
        return f.kind == FlagKind::kOutsidePlausibleRange;
      });
      if (!is_pair(r) && (tie || std::abs(r.chi2 - chosen->chi2) < 1.0) && magnitude != r.flags.end()) {
        // Same curves (fixed-h convection and linearised radiation), told apart by magnitude only.
        ruled_out << "; " << r.effect << " gives the same curves but is ruled out by magnitude (" << magnitude->text
                  << ")";
      } else if (!is_pair(r) && r.prior_chi2 > 4.0) {
        // The prior (the camera's emissivity) is a measurement: a fit that has to leave it by more
        // than 2σ to follow the curves is contradicted by it.
        for (const FittedEffectParameter& p : r.params) {
          if (p.prior_std <= 0.0) continue;
          ruled_out << "; " << r.effect << " is ruled out by its prior: " << p.key << " would have to be " << p.value
                    << " against " << p.prior_value << " ± " << p.prior_std
                    << " (the emissivity the camera conversion used for the bed), and with the prior it fits worse by "
                    << d_aicc << " in AICc";
        }
      }
    }
    if (members.size() > 1) {
      s.verdict_kind = VerdictKind::kIndistinguishable;
      std::string set;
      for (const CandidateResult* m : members) set += (set.empty() ? "" : "|") + m->effect;
      const std::string single_reason = reason.str();
      reason.str("");
      reason << "indistinguishable: " << set << " explain the gap alike and the data do not separate them (|dAICc| < "
             << options.tie_delta_aicc << " or curves within the noise); " << single_reason << tied.str()
             << "; the members:";
      for (const CandidateResult* m : members) reason << " " << MemberText(*m) << ";";
      s.verdict = set;
    }
    reason << ruled_out.str();
    for (const CandidateResult* m : members) s.members.push_back(Member(*m));
  }
  s.verdict_reason = reason.str();
  // The ranking is ordered as the verdict reasons: its members (or the partial candidate) first,
  // then the candidates that qualified, then those ruled out, each group by AICc; so row 1 is never
  // a candidate the verdict ruled out.
  {
    auto group = [&](const CandidateResult& r) {
      for (std::size_t i = 0; i < s.members.size(); ++i)
        if (s.members[i].effect == r.effect) return static_cast<int>(i);
      if (r.effect == s.partial) return static_cast<int>(s.members.size());
      return eligible(r) ? 1000 : 1001;
    };
    std::stable_sort(s.ranking.begin(), s.ranking.end(),
                     [&](const CandidateResult& a, const CandidateResult& b) { return group(a) < group(b); });
  }
  // What to measure next: for the candidates the verdict leaves (a set, or an unexplained gap's
  // partial candidate against its closest alternative, or against the baseline when there is none).
  if (options.next_measurement) {
    std::vector<const CandidateResult*> left;
    for (const VerdictMember& m : s.members)
      for (const auto& r : s.ranking)
        if (r.effect == m.effect) left.push_back(&r);
    if (s.verdict_kind == VerdictKind::kUnexplained && !s.partial.empty()) {
      const CandidateResult* partial = nullptr;
      for (const auto& r : s.ranking)
        if (r.effect == s.partial) partial = &r;
      const CandidateResult* alternative = &s.baseline;
      for (const auto& r : s.ranking) {
        if (&r != partial && r.plausible && r.identifiable && !SharesAnEffect(r.effect, partial->effect) &&
            std::abs(r.aicc - partial->aicc) < options.tie_delta_aicc) {
          alternative = &r;
          break;
        }
      }
      left = {partial, alternative};
    }
    if (left.size() > 1) {
      s.next_measurements = RankNextMeasurements(options, problem, left);
      const auto top = std::find_if(s.next_measurements.begin(), s.next_measurements.end(),
                                    [](const NextMeasurement& m) { return m.feasible && m.measurement != "none"; });
      if (top != s.next_measurements.end()) {
        const NextMeasurement& best = *top;
        std::ostringstream t;
        t.precision(3);
        std::string names = best.candidates;
        std::replace(names.begin(), names.end(), '|', '/');
        t << "to tell " << names << " apart: " << best.description << " (expected dAICc " << best.expected_delta_aicc
          << (best.expected_delta_aicc >= options.min_delta_aicc ? ", decisive" : ", not decisive") << ")";
        s.next_measurement_text = t.str();
      }
    }
  }
  // What each candidate's effect says about reading its fit (the effect header's DiagnosisNote).
  solver::Effects::ForEach([&]<class E>() {
    const bool candidate = std::find(options.candidates.begin(), options.candidates.end(), E::kName) !=
                           options.candidates.end();
    if (const std::string note = E::DiagnosisNote(); candidate && !note.empty()) s.notes.push_back(note);
  });
  {
    std::ostringstream n;
    n.precision(3);
    n << "lambda per condition (baseline) has CV " << 100.0 * s.baseline.lambda_cv
      << " %: a right model fits all conditions with one lambda";
    s.notes.push_back(n.str());
  }
  s.evaluations = fitter.evaluations();
  s.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace drumlab::diagnosis

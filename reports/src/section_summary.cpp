// The summary at the top of the page: the answer first, then what it rests on.
#include <algorithm>
#include <filesystem>
#include <system_error>

#include <fmt/format.h>

#include "conditions.h"
#include "sections.h"

namespace drumlab::reports::internal {

namespace {

// The verdict's model: its first member when the verdict is a set.
const diagnosis::CandidateResult* VerdictCandidate(const diagnosis::DiagnosisSummary& d) {
  const std::string& effect = d.members.empty() ? d.verdict : d.members.front().effect;
  for (const diagnosis::CandidateResult& c : d.ranking)
    if (c.effect == effect) return &c;
  return nullptr;
}

// "convection.h_W_m2K = 7.5 ± 0.8 W/(m² K), 2σ profile interval 5.9 – 9.1"
std::string EffectParameterText(const diagnosis::FittedEffectParameter& p) {
  const std::string unit = ParameterUnit(p.key);
  std::string text = p.key + " = " + PlusMinus(p.value, p.std) + (unit == "-" ? "" : " " + unit);
  if (std::isfinite(p.lower_2sigma) && std::isfinite(p.upper_2sigma) && p.upper_2sigma > p.lower_2sigma)
    text += fmt::format(", 2σ profile interval {} – {}", Num(p.lower_2sigma, 4), Num(p.upper_2sigma, 4));
  return text;
}

std::string LambdaText(const diagnosis::CandidateResult& c) { return "λ = " + PlusMinus(c.lambda, c.lambda_std); }

// The summary's definition list: one term per answer, or why it is not available.
class Items {
 public:
  explicit Items(SectionBuilder* s) : s_(s) {}
  void Item(const char* id, const char* term, const std::string& html) {
    html_ += fmt::format("<dt>{}</dt>\n<dd id=\"summary-{}\">{}</dd>\n", term, id, html);
    s_->SetAvailable();
  }
  // The box stands in the list, not below it.
  void Missing(const char* id, const char* term, const std::string& reason) {
    s_->RecordMissing(fmt::format("{}: {}", term, reason));
    html_ += fmt::format("<dt>{}</dt>\n<dd id=\"summary-{}\">{}</dd>\n", term, id, NotAvailable(reason));
  }
  const std::string& html() const { return html_; }

 private:
  SectionBuilder* s_;
  std::string html_;
};

std::string VerdictHtml(const diagnosis::DiagnosisSummary& d, const diagnosis::CandidateResult* winner) {
  const std::string reason = Escape(WithConditionLabels(d.verdict_reason, d.conditions));
  switch (d.verdict_kind) {
    case diagnosis::VerdictKind::kEffect: {
      std::string params;
      if (winner)
        for (const diagnosis::FittedEffectParameter& p : winner->params)
          params += (params.empty() ? "" : "; ") + Escape(EffectParameterText(p));
      return fmt::format("<strong>{}</strong> explains the gap{} — {}", Escape(d.verdict),
                         params.empty() ? "" : ": " + params, reason);
    }
    case diagnosis::VerdictKind::kIndistinguishable: {
      std::string members;
      for (const diagnosis::VerdictMember& m : d.members) members += (members.empty() ? "" : "; ") + Escape(m.text);
      return fmt::format("<strong>{}</strong>: the data do not tell these apart ({}) — {}", Escape(d.verdict), members,
                         reason);
    }
    case diagnosis::VerdictKind::kNoGap: return "<strong>no gap</strong> to explain — " + reason;
    case diagnosis::VerdictKind::kUnexplained:
      return "<strong>unexplained</strong>: no candidate effect explains the gap — " + reason +
             (d.partial.empty() ? std::string()
                                : fmt::format(" Partly: {} removes {} % of it.", Escape(d.partial),
                                              Num(d.partial_shrink_percent, 3)));
    case diagnosis::VerdictKind::kEnergy:
      return "<strong>energy bound</strong>: the measured heating needs more heat than the drive delivers — " + reason;
  }
  return {};
}

std::string GapText(const diagnosis::DiagnosisSummary& d, const diagnosis::CandidateResult* winner) {
  const diagnosis::CandidateResult& b = d.baseline;
  if (winner)
    return Escape(fmt::format("RMSE {} K → {} K, χ² {} → {} (calibrated baseline → with {}, each at its fitted shared "
                              "λ; RMS measurement noise {} K)",
                              Num(b.rmse_K, 4), Num(winner->rmse_K, 4), Num(b.chi2, 4), Num(winner->chi2, 4),
                              winner->effect, Num(d.noise_rms_K, 3)));
  return Escape(fmt::format("RMSE {} K, χ² {} (the calibrated baseline; no effect was chosen, so there is no "
                            "after; RMS measurement noise {} K)",
                            Num(b.rmse_K, 4), Num(b.chi2, 4), Num(d.noise_rms_K, 3)));
}

// λ: as calibrated, and as the diagnosis refits it with the baseline and with the verdict.
std::string LambdaSummary(const std::optional<calibration::SummaryFile>& cal, const diagnosis::DiagnosisSummary* d,
                          const diagnosis::CandidateResult* winner) {
  std::string lambda;
  if (cal)
    for (const auto& [name, u] : cal->uncertainty)
      if (name == "lambda" || name.rfind("lambda_", 0) == 0)
        lambda += (lambda.empty() ? "calibration: " : "; ") + ParameterLabel(name) + " = " + PlusMinus(u.value, u.std);
  if (cal && cal->lambda_mode == "fixed") lambda += (lambda.empty() ? "" : "; ") + std::string("calibration: λ held fixed");
  if (d)
    lambda += fmt::format("{}diagnosis: {} (baseline){}", lambda.empty() ? "" : "; ", LambdaText(d->baseline),
                          winner ? fmt::format(" → {} (with {})", LambdaText(*winner), winner->effect) : std::string());
  return lambda;
}

// What was fitted, and what was held.
std::string FittedText(const JobResults& job, const calibration::SummaryFile& cal) {
  std::string fitted;
  for (const auto& [name, u] : cal.uncertainty) {
    const std::string unit = ParameterUnit(name);
    fitted += (fitted.empty() ? "" : "; ") + ParameterLabel(name) + " = " + PlusMinus(u.value, u.std) +
              (unit == "-" ? "" : " " + unit);
  }
  for (const auto& [name, value] : cal.best)
    if (!cal.uncertainty.count(name))
      fitted += (fitted.empty() ? "" : "; ") + ParameterLabel(name) + " = " + Num(value, 4) + " (σ not stored)";
  std::error_code ec;
  const bool drum_stored = std::filesystem::exists(job.dir / "calibration" / "drum.toml", ec);
  const std::string drum = drum_stored ? "the drum configuration (calibration/drum.toml)" : "the drum configuration";
  const std::string held = cal.best.empty()
                               ? fmt::format("every mechanical parameter (none was fitted), at its value in {}", drum)
                               : fmt::format("every other parameter, at its value in {}", drum);
  return Escape(fmt::format("{}{} (calibration status: {}, {}). Held fixed: {}.",
                            fitted.empty() ? "nothing with a stored σ" : fitted,
                            cal.lambda_mode.empty() ? "" : ", λ " + cal.lambda_mode, cal.status,
                            Pluralise(static_cast<std::size_t>(std::max(0, cal.evaluations)), "evaluation"), held));
}

// Where the measured curves came from.
std::string DataHtml(const DataProvenance& p) {
  const std::string origin = p.origin == DataOrigin::kSynthetic  ? "synthetic"
                             : p.origin == DataOrigin::kMeasured ? "measured"
                                                                 : "origin not known to the writer";
  const std::string form = p.form == DataForm::kCameraFiles ? "imported camera files" : "curves";
  return fmt::format("<strong>{}</strong>, {}{}{}", Escape(origin), Escape(form),
                     p.description.empty() ? "" : ": " + Escape(p.description),
                     p.source.empty() ? "" : fmt::format(" (source <code>{}</code>)", Escape(p.source)));
}

std::string NoProvenance(const JobResults& job) {
  return job.provenance_error.rfind("no file", 0) == 0
             ? "provenance not recorded: no provenance.json beside curves.csv (written by drumlab synth experiment "
               "and drumlab reproduce since they record it; a curves.csv alone cannot tell measured from "
               "synthetic data)"
             : "provenance not readable: " + job.provenance_error;
}

}  // namespace

Section SummarySection(const JobResults& job) {
  SectionBuilder s("summary", "Summary");
  Items items(&s);
  // Synthetic data first of all: every number below then tests the method, not a drum.
  if (job.provenance && job.provenance->origin == DataOrigin::kSynthetic)
    s.Add("<p class=\"banner\" id=\"synthetic-data-warning\">Synthetic data: the measured curves of this job were "
          "made by drumlab's own forward model, not measured on a drum. The verdict and the fitted values test "
          "the method against a known truth; they say nothing about the real experiment.</p>\n");
  const diagnosis::DiagnosisSummary* d = job.diagnosis.file ? &job.diagnosis.file->summary : nullptr;
  const diagnosis::CandidateResult* winner = d ? VerdictCandidate(*d) : nullptr;
  if (!d) {
    items.Missing("verdict", "Verdict", "diagnosis: " + job.diagnosis.error);
    items.Missing("gap", "Gap before → after", "diagnosis: " + job.diagnosis.error);
  } else {
    items.Item("verdict", "Verdict", VerdictHtml(*d, winner));
    items.Item("gap", "Gap before → after", GapText(*d, winner));
  }
  const std::optional<calibration::SummaryFile>& cal = job.calibration.summary;
  if (const std::string lambda = LambdaSummary(cal, d, winner); lambda.empty())
    items.Missing("lambda", "λ", "neither calibration/summary.json nor diagnosis.json is readable (" +
                                     job.calibration.summary_error + "; " + job.diagnosis.error + ")");
  else
    items.Item("lambda", "λ", Escape(lambda));
  if (!cal) items.Missing("fitted", "Fitted", "calibration: " + job.calibration.summary_error);
  else items.Item("fitted", "Fitted", FittedText(job, *cal));
  if (job.provenance) items.Item("data", "Data", DataHtml(*job.provenance));
  else items.Missing("data", "Data", NoProvenance(job));
  s.Add("<dl class=\"summary\">\n" + items.html() + "</dl>\n");
  return s.Finish();
}

}  // namespace drumlab::reports::internal

// The evaluation log's lines: the header, one record per evaluation with its model responses, and
// the one reader of them (evaluation_log.h).
#include "drumlab/calibration/evaluation_log.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string_view>

#include <fmt/format.h>

#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/run_info.h"
#include "evaluator.h"
#include "internal.h"

namespace drumlab::calibration {

namespace {

// Field `key` as T, `fallback` when absent; one of another type is an error naming the key.
template <class T>
T Field(const nlohmann::json& j, const char* key, T fallback) {
  const auto it = j.find(key);
  if (it == j.end()) return fallback;
  try {
    return it->get<T>();
  } catch (const nlohmann::json::exception& e) {
    throw InputError(fmt::format("`{}`: {}", key, e.what()));
  }
}

// A number; null where the writer had NaN or ±inf (JSON has neither, nlohmann writes null).
double Number(const nlohmann::json& v, const char* key) {
  if (v.is_null()) return std::numeric_limits<double>::quiet_NaN();
  if (!v.is_number()) throw InputError(fmt::format("`{}`: expected a number, found {}", key, v.type_name()));
  return v.get<double>();
}

std::vector<double> Numbers(const nlohmann::json& j, const char* key) {
  const auto it = j.find(key);
  if (it == j.end()) return {};
  if (!it->is_array()) throw InputError(fmt::format("`{}`: expected an array of numbers, found {}", key, it->type_name()));
  std::vector<double> out;
  for (const auto& v : *it) out.push_back(Number(v, key));
  return out;
}


EvaluationLogHeader HeaderFromJson(const nlohmann::json& j) {
  EvaluationLogHeader h;
  h.version = Field(j, "version", std::string());
  h.fingerprint = Field(j, "fingerprint", std::uint64_t{0});
  // A part that is not an unsigned number matches no job's part (it is named as differing).
  if (j.contains("fingerprint_parts") && j["fingerprint_parts"].is_object()) {
    for (const auto& [name, value] : j["fingerprint_parts"].items()) {
      if (value.is_number_unsigned()) h.fingerprint_parts[name] = value.get<std::uint64_t>();
    }
  }
  h.parameters = Field(j, "parameters", std::vector<std::string>());
  h.conditions = Field(j, "conditions", std::vector<std::string>());
  h.created_utc = Field(j, "created_utc", std::string());
  return h;
}

// A parse error at or past the end of the line: the writer stopped inside the object.
bool CutShort(const nlohmann::json::parse_error& e, std::string_view line) { return e.byte > line.size(); }

}  // namespace

nlohmann::json ResponseToJson(const ConditionResponse& r) {
  nlohmann::json j;
  j["offset_K"] = r.offset_K;
  j["unit_K"] = r.unit_K;
  if (std::isfinite(r.dissipated_power_W)) j["power_W"] = r.dissipated_power_W;
  if (std::isfinite(r.drive_power_W)) j["drive_power_W"] = r.drive_power_W;
  if (std::isfinite(r.heat_capacity_J_K)) j["heat_capacity_J_K"] = r.heat_capacity_J_K;
  if (!r.observables.empty()) j["observables"] = r.observables;
  if (!r.observable_std.empty()) j["observable_std"] = r.observable_std;
  if (r.packings > 1) j["packings"] = r.packings;
  // One packing has its window's own error too (solver_model.cpp WindowGainVariance).
  if (r.model_gain_variance != 0.0) j["model_gain_variance"] = r.model_gain_variance;
  if (r.window_gain_variance != r.model_gain_variance * r.packings) j["window_gain_variance"] = r.window_gain_variance;
  if (r.roi_share != 1.0) j["roi_share"] = r.roi_share;
  return j;
}

ConditionResponse ResponseFromJson(const nlohmann::json& j, const Condition& c) {
  ConditionResponse r;
  r.time_s = c.time_s;
  r.offset_K = j.at("offset_K").get<std::vector<double>>();
  r.unit_K = j.at("unit_K").get<std::vector<double>>();
  if (j.contains("power_W")) r.dissipated_power_W = j["power_W"].get<double>();
  if (j.contains("drive_power_W")) r.drive_power_W = j["drive_power_W"].get<double>();
  if (j.contains("heat_capacity_J_K")) r.heat_capacity_J_K = j["heat_capacity_J_K"].get<double>();
  if (j.contains("observables")) r.observables = j["observables"].get<std::map<std::string, double>>();
  if (j.contains("observable_std")) r.observable_std = j["observable_std"].get<std::map<std::string, double>>();
  if (j.contains("packings")) r.packings = j["packings"].get<int>();
  if (j.contains("model_gain_variance")) r.model_gain_variance = j["model_gain_variance"].get<double>();
  // Left out where it is what a DEM window's response implies (one packing: the window's own
  // error; K packings: K times the ensemble mean's), as in logs written before it was kept.
  r.window_gain_variance = j.contains("window_gain_variance") ? j["window_gain_variance"].get<double>()
                                                               : r.model_gain_variance * r.packings;
  if (j.contains("roi_share")) r.roi_share = j["roi_share"].get<double>();
  return r;
}

nlohmann::json EvaluationRecord::ToJson() const {
  nlohmann::json j;
  j["hash"] = hash;
  j["x"] = x;
  j["ok"] = ok;
  if (!ok) j["error"] = error;
  j["objective"] = objective;
  j["lambda"] = lambda;
  j["chi2_per_condition"] = chi2_per_condition;
  j["rmse_per_condition_K"] = rmse_per_condition;
  j["chi2_observables"] = chi2_observables;
  j["wall_s"] = wall_s;
  j["phase"] = phase;
  j["sequence"] = sequence;
  return j;
}

// Only the objective is required: a field that is absent keeps its default (ok: true), so shorter
// hand-made logs read too; one that is present must have the type ToJson writes.
EvaluationRecord EvaluationRecord::FromJson(const nlohmann::json& j) {
  EvaluationRecord r;
  if (!j.contains("objective")) throw InputError("no `objective`");
  r.objective = Number(j["objective"], "objective");
  r.hash = Field(j, "hash", std::uint64_t{0});
  r.x = Numbers(j, "x");
  r.ok = Field(j, "ok", true);
  r.error = Field(j, "error", std::string());
  r.lambda = Numbers(j, "lambda");
  r.chi2_per_condition = Numbers(j, "chi2_per_condition");
  r.rmse_per_condition = Numbers(j, "rmse_per_condition_K");
  r.chi2_observables = j.contains("chi2_observables") ? Number(j["chi2_observables"], "chi2_observables") : 0.0;
  r.wall_s = j.contains("wall_s") ? Number(j["wall_s"], "wall_s") : 0.0;
  r.phase = Field(j, "phase", std::string());
  r.sequence = Field(j, "sequence", std::int64_t{0});
  return r;
}

nlohmann::json HeaderLine(const Problem& problem) {
  nlohmann::json h;
  h["type"] = "header";
  h["version"] = kEvaluationLogVersion;
  h["fingerprint"] = problem.fingerprint;
  h["fingerprint_parts"] = problem.fingerprint_parts;
  std::vector<std::string> names;
  for (const auto& p : problem.parameters) names.push_back(p.name);
  h["parameters"] = names;
  h["conditions"] = problem.ConditionNames();
  h["created_utc"] = UtcTimestamp();
  return h;
}

nlohmann::json EvaluationLine(const Entry& entry) {
  nlohmann::json j = entry.record.ToJson();
  j["type"] = "evaluation";
  if (!entry.responses.empty()) {
    nlohmann::json rs = nlohmann::json::array();
    for (const auto& r : entry.responses) rs.push_back(ResponseToJson(r));
    j["responses"] = rs;
  }
  return j;
}

std::vector<ConditionResponse> ResponsesFromLog(const nlohmann::json& responses, const Problem& problem) {
  std::vector<ConditionResponse> out;
  for (std::size_t c = 0; c < problem.data.size() && c < responses.size(); ++c) {
    out.push_back(ResponseFromJson(responses[c], problem.data[c].condition));
  }
  return out;
}

EvaluationLog ReadEvaluationLog(const std::filesystem::path& path) {
  const std::string text = ReadFile(path, kMaxReadFileBytes, "evaluation log");
  EvaluationLog log;
  log.ends_with_newline = text.empty() || text.back() == '\n';
  int header_line = 0;
  int line_no = 0;
  for (std::size_t begin = 0; begin < text.size();) {
    const std::size_t end = std::min(text.find('\n', begin), text.size());
    const std::string_view line(text.data() + begin, end - begin);
    begin = end + 1;
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string_view::npos) continue;
    const std::string where = fmt::format("{}:{}", path.string(), line_no);
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(line.begin(), line.end(), JsonDepthBound(where));
    } catch (const nlohmann::json::parse_error& e) {
      if (CutShort(e, line)) {
        log.torn_lines.push_back(line_no);
        continue;
      }
      throw InputError(fmt::format("{}: not a line of an evaluation log (one JSON object per line; only a line "
                                   "cut short by a kill is skipped): {}",
                                   where, e.what()));
    }
    if (!j.is_object()) throw InputError(fmt::format("{}: expected a JSON object, found {}", where, j.type_name()));
    const std::string type = j.contains("type") && j["type"].is_string() ? j["type"].get<std::string>() : "evaluation";
    if (type == "header") {
      if (log.header) throw InputError(fmt::format("{}: a second header line (the first is line {})", where, header_line));
      try {
        log.header = HeaderFromJson(j);
      } catch (const std::exception& ex) {
        throw InputError(fmt::format("{}: not a header line ({})", where, ex.what()));
      }
      header_line = line_no;
      continue;
    }
    try {
      if (type != "evaluation" || (j.contains("type") && !j["type"].is_string())) {
        throw InputError(fmt::format("`type`: expected \"header\" or \"evaluation\", found {}", j["type"].dump()));
      }
      LoggedEvaluation e;
      e.line = line_no;
      e.record = EvaluationRecord::FromJson(j);
      // Without a sequence (hand-made logs) an evaluation counts by its place in the file.
      if (!j.contains("sequence")) e.record.sequence = static_cast<std::int64_t>(log.evaluations.size());
      if (j.contains("responses")) e.responses = std::move(j["responses"]);
      log.evaluations.push_back(std::move(e));
    } catch (const std::exception& ex) {
      throw InputError(fmt::format("{}: not an evaluation record ({})", where, ex.what()));
    }
  }
  return log;
}

}  // namespace drumlab::calibration

// The evaluation log OUT/evaluations.jsonl (docs/calibration.md "Durability") and its one reader,
// used by the calibration's resume and by the report.
//
// One JSON object per line: a header line {"type": "header", ...}, then one line per evaluation
// (EvaluationRecord::ToJson, "type": "evaluation", the model responses), each appended and flushed
// (core AppendOnlyLog). A kill while a line is written leaves that line cut short: a prefix of a
// JSON object. Such a torn line is skipped and counted wherever it stands (the last line, or the
// middle where a resumed job ended it with a newline and went on). Any other line that is not a
// header or an evaluation record is damage: an InputError naming the file and the line.
#ifndef DRUMLAB_CALIBRATION_EVALUATION_LOG_H_
#define DRUMLAB_CALIBRATION_EVALUATION_LOG_H_

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "drumlab/calibration/calibrate.h"

namespace drumlab::calibration {

inline constexpr const char* kEvaluationLogVersion = "drumlab-calibration-log-1";

// What the header line names. Every field is optional in the file (empty or 0 when absent).
struct EvaluationLogHeader {
  std::string version;            // kEvaluationLogVersion
  std::uint64_t fingerprint = 0;  // Problem::fingerprint of the job that wrote the log
  std::map<std::string, std::uint64_t> fingerprint_parts;  // Problem::fingerprint_parts
  std::vector<std::string> parameters;  // the columns of EvaluationRecord::x
  std::vector<std::string> conditions;  // the columns of EvaluationRecord::lambda
  std::string created_utc;
};

struct LoggedEvaluation {
  int line = 0;  // 1-based line of the file
  EvaluationRecord record;
  nlohmann::json responses;  // the model responses as logged; null when none were stored
};

struct EvaluationLog {
  std::optional<EvaluationLogHeader> header;
  std::vector<LoggedEvaluation> evaluations;  // file order
  std::vector<int> torn_lines;                // lines cut short by a kill, skipped
  bool ends_with_newline = true;              // false: the last line has no newline yet
};

// Reads the log at `path` (a regular file of at most kMaxReadFileBytes). Throws InputError
// "PATH:LINE: ..." on a line that is neither torn nor a header or an evaluation record (a second
// header included), and InputError "PATH: ..." when the file cannot be read.
EvaluationLog ReadEvaluationLog(const std::filesystem::path& path);

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_EVALUATION_LOG_H_

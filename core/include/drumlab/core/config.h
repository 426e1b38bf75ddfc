// Configuration in TOML, shared by every module.
//
// A module's options are a plain struct with default member initialisers and one member template
//
//   template <class V> void Visit(V& v) {
//     v.Field("rpm", rpm, "drum rotation speed [rev/min]", config::Positive());
//     v.Section("ring", ring);               // nested struct with its own Visit
//     v.Map("materials", materials);         // std::map<std::string, T>: every subtable is a T
//   }
//
// and, for checks that involve several fields, optionally
//
//   void Check(config::Problems& p) const { if (mu_k > mu_s) p.Add("dynamic_friction", "..."); }
//
// One visitor reads a Document into the struct (collecting every problem with file:line:column),
// one writes the effective configuration back as TOML; the reader also records every known key so
// that an unknown one is reported with a suggestion. Unknown keys are errors: a typo must never be silently ignored.
#ifndef DRUMLAB_CORE_CONFIG_H_
#define DRUMLAB_CORE_CONFIG_H_

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace drumlab::config {

// Where a value came from: a file position, or a command-line override.
struct Location {
  std::string source;  // file path or "--set"
  int line = 0;        // 1-based; 0 when unknown
  int column = 0;
  std::string ToString() const;  // "file:line:column"
};

struct Problem {
  Location where;
  std::string key;  // full dotted key, e.g. "drum.rpm"
  std::string message;
  std::string ToString() const;  // "file:line:column: key `drum.rpm`: message"
};

// Thrown when a configuration cannot be used; carries every problem found, not just the first.
class ConfigError : public std::runtime_error {
 public:
  explicit ConfigError(std::vector<Problem> problems);
  const std::vector<Problem>& problems() const { return problems_; }

 private:
  std::vector<Problem> problems_;
};

// A value as stored in a Document (a tagged union over TOML's scalar and array types).
class Value;

// A parsed TOML document plus command-line overrides. Copyable; cheap handle to shared data.
class Document {
 public:
  Document();
  ~Document();
  Document(const Document&);
  Document& operator=(const Document&);

  // Throws ConfigError (file, line, column of the syntax error) on bad TOML.
  static Document FromFile(const std::filesystem::path& path);
  static Document FromString(std::string_view text, std::string source_name);

  // Applies "dotted.key=value" (value in TOML syntax; a bare word is taken as a string).
  // Throws ConfigError on a malformed assignment.
  void Override(std::string_view assignment);
  void Override(const std::vector<std::string>& assignments);

  // Sets a key to a TOML value literal programmatically (used by tests and jobs).
  void Set(std::string_view key, std::string_view toml_value);

  const std::string& source() const;
  // The directory relative paths in this document are resolved against.
  std::filesystem::path base_dir() const;
  // Position of a key in its source; empty source when the key is absent.
  Location LocationOf(std::string_view key) const;
  bool Has(std::string_view key) const;
  // The effective document as TOML text (after overrides).
  std::string ToToml() const;

  struct Impl;
  Impl& impl() const { return *impl_; }

 private:
  std::shared_ptr<Impl> impl_;
};

// Collects problems during reading and checking. Keys passed to Add are relative to the section
// being checked; the full key and its location are filled in.
class Problems {
 public:
  Problems(const Document* doc, std::string prefix);
  void Add(std::string_view relative_key, std::string message);
  // The value of `relative_key` could not be read (its problem is added): the field keeps its
  // default, and a later problem about the key, from a check across fields, would judge that
  // default (40.5 particles reported as "800 particles fill 168 %"), so it is not added.
  void MarkUnread(std::string_view relative_key);
  Problems Nested(std::string_view relative_key) const;
  std::string FullKey(std::string_view relative_key) const;
  bool empty() const { return list_->empty(); }
  const std::vector<Problem>& list() const { return *list_; }

 private:
  const Document* doc_;
  std::string prefix_;
  std::shared_ptr<std::vector<Problem>> list_;
  std::shared_ptr<std::set<std::string>> unread_;
};

// `name` as one part of a dotted key: itself when it is a bare TOML key (letters, digits, `_`,
// `-`), else in double quotes as TOML writes it (`experiments."run.1"`), so a table name from
// data with a dot in it (an experiment named `rpm3.5_n800`) stays one part.
std::string KeyPart(std::string_view name);
// `text` as a TOML string value and `value` as a TOML number that reads back exactly, for TOML
// written as text (a file or folder name with a quote or a newline stays one string; a speed of
// 33.333333333 rpm is not cut to the six digits of a stream's default).
std::string TomlString(std::string_view text);
std::string TomlNumber(double value);

// The most threads a run may use: `run.threads` and every `--threads` option share it.
inline constexpr int kMaxThreads = 1024;

// What Document::FromFile reads at most: far above any drum config or job file.
inline constexpr std::uint64_t kMaxConfigBytes = std::uint64_t{16} << 20;

// Per-field checks; each returns an error message or an empty string.
using Checker = std::function<std::string(double)>;
Checker Positive();
Checker NonNegative();
Checker InRange(double lo, double hi);  // closed interval
using StringChecker = std::function<std::string(const std::string&)>;
StringChecker OneOf(std::vector<std::string> choices);

namespace internal {
// Type-erased access to one field, so the visitors below are not templates over every type.
class Reader;
class Writer;
}  // namespace internal

// Reads `doc` into `options` (which starts with its defaults), with `prefix` the section of the
// document holding it ("" for the root). Every known key under `prefix` is read; every key under
// `prefix` that the struct does not know is reported with a suggestion. Throws ConfigError with
// all problems at once.
template <class T>
void Read(const Document& doc, T& options, std::string_view prefix = "");

// Reads and reports unknown keys for several top-level sections at once: keys present in the
// document but in none of the sections are errors too.
class Loader {
 public:
  explicit Loader(const Document& doc);
  ~Loader();
  template <class T>
  Loader& Section(std::string_view prefix, T& options);
  // Keys that belong to another component (e.g. "calibration") and are read elsewhere.
  Loader& Ignore(std::string_view prefix);
  // Throws ConfigError with every problem from every section and every unknown key.
  void Finish();

 private:
  struct State;
  std::unique_ptr<State> state_;
  State& state() { return *state_; }
  void ReadSection(std::string_view prefix, const std::function<void(internal::Reader&)>& visit);
};

// The effective configuration of `options` as TOML under `prefix`.
template <class T>
std::string ToToml(T& options, std::string_view prefix = "");

// One key of a configuration for its reference page: the full key, its default as TOML, its doc.
struct ReferenceRow {
  std::string key;
  std::string default_value;
  std::string doc;
};
// Every key of `options` under `prefix`, in the order the struct visits them (the defaults are
// `options`' current values).
template <class T>
std::vector<ReferenceRow> Reference(T& options, std::string_view prefix = "");

// Edit distance, used for "did you mean" suggestions.
std::size_t EditDistance(std::string_view a, std::string_view b);

}  // namespace drumlab::config

#include "drumlab/core/config_visitors.h"

#endif  // DRUMLAB_CORE_CONFIG_H_

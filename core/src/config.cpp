#include "drumlab/core/config.h"

#include "drumlab/core/files.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <cctype>
#include <cstdlib>
#include <sstream>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <toml++/toml.h>

#include "drumlab/core/errors.h"

namespace drumlab::config {

struct Document::Impl {
  toml::table root;
  std::string source = "<string>";
  std::filesystem::path base_dir;
  std::map<std::string, Location> overridden;  // keys set from the command line
};

namespace {

// The parts of a dotted key; a part in double quotes (as KeyPart writes it) may hold dots.
std::vector<std::string> SplitKey(std::string_view key) {
  std::vector<std::string> parts(1);
  bool quoted = false;
  for (std::size_t i = 0; i < key.size(); ++i) {
    const char c = key[i];
    if (quoted && c == '\\' && i + 1 < key.size()) {
      parts.back() += key[++i];
    } else if (c == '"' && (quoted || parts.back().empty())) {
      quoted = !quoted;
    } else if (c == '.' && !quoted) {
      parts.emplace_back();
    } else {
      parts.back() += c;
    }
  }
  return parts;
}

const toml::node* Find(const toml::table& root, std::string_view key) {
  const toml::node* node = &root;
  for (const std::string& part : SplitKey(key)) {
    const toml::table* table = node->as_table();
    if (table == nullptr) return nullptr;
    node = table->get(part);
    if (node == nullptr) return nullptr;
  }
  return node;
}

std::string TypeName(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a floating-point number";
    case toml::node_type::boolean: return "a boolean";
    default: return "a date/time";
  }
}

Location ToLocation(const toml::source_region& region, const std::string& fallback) {
  Location loc;
  loc.source = region.path ? std::string(*region.path) : fallback;
  loc.line = static_cast<int>(region.begin.line);
  loc.column = static_cast<int>(region.begin.column);
  return loc;
}

ConfigError ParseFailure(const toml::parse_error& e, const std::string& source) {
  Problem p;
  p.where = ToLocation(e.source(), source);
  p.message = fmt::format("TOML syntax error: {}", e.description());
  return ConfigError({p});
}

void CollectLeaves(const toml::table& table, const std::string& prefix,
                   std::vector<std::string>& out) {
  for (const auto& [k, v] : table) {
    // A quoted key stays quoted: `"drum.rpm" = 3` is the key `"drum.rpm"`, not drum.rpm.
    const std::string full = internal::JoinKey(prefix, KeyPart(k.str()));
    if (const toml::table* sub = v.as_table()) {
      if (sub->empty()) out.push_back(full);
      CollectLeaves(*sub, full, out);
    } else {
      out.push_back(full);
    }
  }
}

bool UnderPrefix(const std::string& key, std::string_view prefix) {
  if (prefix.empty()) return true;
  return key.size() >= prefix.size() && key.compare(0, prefix.size(), prefix) == 0 &&
         (key.size() == prefix.size() || key[prefix.size()] == '.');
}

}  // namespace

std::string Location::ToString() const {
  if (line <= 0) return source;
  return fmt::format("{}:{}:{}", source, line, column);
}

std::string Problem::ToString() const {
  if (key.empty()) return fmt::format("{}: {}", where.ToString(), message);
  return fmt::format("{}: key `{}`: {}", where.ToString(), key, message);
}

namespace {
std::string JoinProblems(const std::vector<Problem>& problems) {
  std::string text = problems.size() == 1
                         ? std::string("invalid configuration:")
                         : fmt::format("invalid configuration ({} problems):", problems.size());
  for (const Problem& p : problems) text += "\n  " + p.ToString();
  return text;
}
}  // namespace

ConfigError::ConfigError(std::vector<Problem> problems)
    : std::runtime_error(JoinProblems(problems)), problems_(std::move(problems)) {}

Document::Document() : impl_(std::make_shared<Impl>()) {}
Document::~Document() = default;
Document::Document(const Document& other) : impl_(std::make_shared<Impl>(*other.impl_)) {}
Document& Document::operator=(const Document& other) {
  if (this != &other) impl_ = std::make_shared<Impl>(*other.impl_);
  return *this;
}

Document Document::FromFile(const std::filesystem::path& path) {
  // Regular files only (a FIFO would block, /dev/zero never end), bounded: far above any config.
  std::string text;
  try {
    text = ReadFile(path, kMaxConfigBytes, "configuration file");
  } catch (const InputError& e) {
    Problem p;
    p.where.source = path.string();
    p.message = fmt::format("cannot read the configuration file: {}", e.what());
    throw ConfigError({p});
  }
  Document doc = FromString(text, path.string());
  doc.impl_->base_dir = std::filesystem::absolute(path).parent_path();
  return doc;
}

Document Document::FromString(std::string_view text, std::string source_name) {
  Document doc;
  doc.impl_->source = source_name;
  doc.impl_->base_dir = std::filesystem::current_path();
  try {
    doc.impl_->root = toml::parse(text, std::string_view(source_name));
  } catch (const toml::parse_error& e) {
    throw ParseFailure(e, source_name);
  }
  return doc;
}

void Document::Set(std::string_view key, std::string_view toml_value) {
  const std::string key_str(key);
  toml::table parsed;
  bool as_string = false;
  try {
    parsed = toml::parse("v = " + std::string(toml_value), std::string_view("--set"));
  } catch (const toml::parse_error&) {
    as_string = true;  // a bare word such as --set thermal.mode=direct
  }
  std::vector<std::string> parts = SplitKey(key);
  if (key.empty() || std::any_of(parts.begin(), parts.end(), [](const std::string& s) { return s.empty(); })) {
    Problem p;
    p.where.source = "--set";
    p.key = key_str;
    p.message = "malformed key (expected dotted.key=value)";
    throw ConfigError({p});
  }
  toml::table* table = &impl_->root;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    toml::node* next = table->get(parts[i]);
    if (next == nullptr) {
      table->insert(parts[i], toml::table{});
      next = table->get(parts[i]);
    }
    if (!next->is_table()) {
      Problem p;
      p.where.source = "--set";
      p.key = key_str;
      p.message = fmt::format("`{}` is not a table", parts[i]);
      throw ConfigError({p});
    }
    table = next->as_table();
  }
  if (as_string) {
    table->insert_or_assign(parts.back(), std::string(toml_value));
  } else {
    toml::node* value = parsed.get("v");
    table->insert_or_assign(parts.back(), std::move(*value));
  }
  // Name the file being overridden too, so a message about an override says where it applies.
  impl_->overridden[key_str] = Location{fmt::format("{} (--set {})", impl_->source, key_str), 0, 0};
}

void Document::Override(std::string_view assignment) {
  const std::size_t eq = assignment.find('=');
  if (eq == std::string_view::npos || eq == 0) {
    Problem p;
    p.where.source = "--set";
    p.message = fmt::format("malformed override `{}` (expected key=value)", assignment);
    throw ConfigError({p});
  }
  auto trim = [](std::string_view s) {
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
    return s;
  };
  Set(trim(assignment.substr(0, eq)), trim(assignment.substr(eq + 1)));
}

void Document::Override(const std::vector<std::string>& assignments) {
  for (const std::string& a : assignments) Override(a);
}

const std::string& Document::source() const { return impl_->source; }
std::filesystem::path Document::base_dir() const { return impl_->base_dir; }

Location Document::LocationOf(std::string_view key) const {
  const std::string key_str(key);
  if (auto it = impl_->overridden.find(key_str); it != impl_->overridden.end()) return it->second;
  const toml::node* node = Find(impl_->root, key);
  if (node == nullptr) return Location{};
  Location loc = ToLocation(node->source(), impl_->source);
  if (loc.line == 0) loc.source = impl_->source;
  return loc;
}

bool Document::Has(std::string_view key) const { return Find(impl_->root, key) != nullptr; }

namespace {
// The shortest text that reads back as `v` (fmt's "{}", Ryu-like), with a point that keeps it a
// TOML float.
std::string FloatText(double v) {
  std::string text = fmt::format("{}", v);
  if (std::isfinite(v) && text.find_first_of(".e") == std::string::npos) text += ".0";
  return text;
}

// toml++ prints every double with 17 significant digits (`0.29999999999999999`); the shortest text
// that reads back as the same double (fmt's "{}", Ryu-like) is what the user wrote. Only number
// tokens in value position are touched: not keys, table headers or strings.
std::string ShortestFloats(const std::string& toml) {
  std::string out;
  out.reserve(toml.size());
  char quote = 0;
  bool value = false, header = false, line_start = true;
  int array_depth = 0;  // a long array is printed one element per line
  for (std::size_t i = 0; i < toml.size();) {
    const char c = toml[i];
    if (quote != 0) {
      out += c;
      if (c == '\\' && quote == '"' && i + 1 < toml.size()) {
        out += toml[i + 1];
        i += 2;
        continue;
      }
      if (c == quote) quote = 0;
      ++i;
      continue;
    }
    if (c == '\n') {
      header = false;
      value = array_depth > 0;
      line_start = true;
      out += c;
      ++i;
      continue;
    }
    if (c == ' ' || c == '\t') {
      out += c;
      ++i;
      continue;
    }
    if (line_start && c == '[' && array_depth == 0) header = true;
    line_start = false;
    if (c == '\'' || c == '"') {
      quote = c;
      value = false;
    } else if (!header && (c == '=' || c == '[' || c == ',')) {
      if (c == '[') ++array_depth;
      value = true;
    } else if (!header && c == ']') {
      array_depth = std::max(0, array_depth - 1);
      value = false;
    } else if (value && (std::isdigit(static_cast<unsigned char>(c)) || c == '-' || c == '+')) {
      std::size_t j = i;
      while (j < toml.size() && (std::isalnum(static_cast<unsigned char>(toml[j])) || toml[j] == '.' ||
                                 toml[j] == '-' || toml[j] == '+' || toml[j] == '_'))
        ++j;
      const std::string token = toml.substr(i, j - i);
      const bool is_float = token.find_first_of(".eE") != std::string::npos && token.find("inf") == std::string::npos &&
                            token.find("nan") == std::string::npos;
      if (is_float) {
        out += FloatText(std::strtod(token.c_str(), nullptr));
      } else {
        out += token;
      }
      i = j;
      value = false;
      continue;
    } else {
      value = false;
    }
    out += c;
    ++i;
  }
  return out;
}
}  // namespace

std::string Document::ToToml() const {
  std::ostringstream out;
  out << toml::toml_formatter(impl_->root);
  out << '\n';
  return ShortestFloats(out.str());
}

Problems::Problems(const Document* doc, std::string prefix)
    : doc_(doc),
      prefix_(std::move(prefix)),
      list_(std::make_shared<std::vector<Problem>>()),
      unread_(std::make_shared<std::set<std::string>>()) {}

void Problems::MarkUnread(std::string_view relative_key) { unread_->insert(FullKey(relative_key)); }

std::string Problems::FullKey(std::string_view relative_key) const {
  return internal::JoinKey(prefix_, relative_key);
}

void Problems::Add(std::string_view relative_key, std::string message) {
  Problem p;
  p.key = FullKey(relative_key);
  if (unread_->count(p.key) != 0) return;
  p.message = std::move(message);
  if (doc_ != nullptr) {
    p.where = doc_->LocationOf(p.key);
    // A default value that fails a check has no position: point at the enclosing table or file.
    std::string parent = p.key;
    while (p.where.source.empty() && !parent.empty()) {
      const std::size_t dot = parent.rfind('.');
      parent = dot == std::string::npos ? std::string() : parent.substr(0, dot);
      if (!parent.empty()) p.where = doc_->LocationOf(parent);
    }
    if (p.where.source.empty()) p.where.source = doc_->source();
  }
  list_->push_back(std::move(p));
}

Problems Problems::Nested(std::string_view relative_key) const {
  Problems nested = *this;
  nested.prefix_ = FullKey(relative_key);
  return nested;
}

Checker Positive() {
  return [](double x) { return x > 0.0 && std::isfinite(x) ? std::string() : fmt::format("must be > 0, got {}", x); };
}
Checker NonNegative() {
  return [](double x) { return x >= 0.0 && std::isfinite(x) ? std::string() : fmt::format("must be >= 0, got {}", x); };
}
Checker InRange(double lo, double hi) {
  return [lo, hi](double x) {
    return x >= lo && x <= hi ? std::string() : fmt::format("must be in [{}, {}], got {}", lo, hi, x);
  };
}
StringChecker OneOf(std::vector<std::string> choices) {
  return [choices = std::move(choices)](const std::string& s) {
    if (std::find(choices.begin(), choices.end(), s) != choices.end()) return std::string();
    std::string list;
    for (const std::string& c : choices) list += (list.empty() ? "" : ", ") + ("\"" + c + "\"");
    return fmt::format("must be one of {}, got \"{}\"", list, s);
  };
}

std::size_t EditDistance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

namespace internal {

std::string Documenter::Format(double v) { return fmt::format("{}", v); }
std::string Documenter::Format(int v) { return std::to_string(v); }
std::string Documenter::Format(std::int64_t v) { return std::to_string(v); }
std::string Documenter::Format(std::uint64_t v) { return std::to_string(v); }
std::string Documenter::Format(bool v) { return v ? "true" : "false"; }
std::string Documenter::Format(const std::string& v) { return "\"" + v + "\""; }
std::string Documenter::Format(const std::vector<double>& v) { return fmt::format("[{}]", fmt::join(v, ", ")); }
std::string Documenter::Format(const std::vector<std::string>& v) {
  std::string out = "[";
  for (std::size_t i = 0; i < v.size(); ++i) out += (i ? ", \"" : "\"") + v[i] + "\"";
  return out + "]";
}

}  // namespace internal

std::string KeyPart(std::string_view name) {
  const bool bare = !name.empty() && std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
  });
  if (bare) return std::string(name);
  std::string out = "\"";
  for (const char c : name) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + '"';
}

std::string TomlString(std::string_view text) {
  std::ostringstream out;
  out << toml::value<std::string>(std::string(text));
  return out.str();
}

std::string TomlNumber(double value) { return FloatText(value); }

namespace internal {

std::string JoinKey(std::string_view prefix, std::string_view key) {
  if (prefix.empty()) return std::string(key);
  if (key.empty()) return std::string(prefix);
  return std::string(prefix) + "." + std::string(key);
}

Reader::Reader(const Document& doc, Problems problems, std::string prefix, std::set<std::string>* known)
    : doc_(&doc), problems_(std::move(problems)), prefix_(std::move(prefix)), known_(known) {}

namespace {
const toml::node* Lookup(const Document& doc, const std::string& key) {
  return Find(doc.impl().root, key);
}
std::string Relative(const std::string& full, const std::string& prefix) {
  return prefix.empty() ? full : full.substr(prefix.size() + 1);
}
}  // namespace

#define DRUMLAB_EXPECT(cond, what)                                                          \
  if (!(cond)) {                                                                            \
    problems_.Add(Relative(key, prefix_), fmt::format("expected {}, got {}", what, TypeName(*node))); \
    return false;                                                                           \
  }

// No option means anything at nan or inf (TOML spells both); a key without a range check would
// otherwise carry them into a run.
bool Reader::Get(const std::string& key, double& out) {
  const toml::node* node = Lookup(*doc_, key);
  if (node == nullptr) return false;
  DRUMLAB_EXPECT(node->is_number(), "a number");
  const double value =
      node->is_integer() ? static_cast<double>(node->as_integer()->get()) : node->as_floating_point()->get();
  if (!std::isfinite(value)) {
    problems_.Add(Relative(key, prefix_), fmt::format("expected a finite number, got {}", value));
    return false;
  }
  out = value;
  return true;
}

bool Reader::Get(const std::string& key, std::int64_t& out) {
  const toml::node* node = Lookup(*doc_, key);
  if (node == nullptr) return false;
  DRUMLAB_EXPECT(node->is_integer(), "an integer");
  out = node->as_integer()->get();
  return true;
}

bool Reader::Get(const std::string& key, int& out) {
  std::int64_t wide = out;
  if (!Get(key, wide)) return false;
  if (wide < std::numeric_limits<int>::min() || wide > std::numeric_limits<int>::max()) {
    problems_.Add(Relative(key, prefix_), fmt::format("expected an integer in [{}, {}], got {}",
                                                      std::numeric_limits<int>::min(), std::numeric_limits<int>::max(),
                                                      wide));
    return false;
  }
  out = static_cast<int>(wide);
  return true;
}

bool Reader::Get(const std::string& key, std::uint64_t& out) {
  std::int64_t wide = 0;
  if (!Get(key, wide)) return false;
  if (wide < 0) {
    problems_.Add(Relative(key, prefix_), fmt::format("must be >= 0, got {}", wide));
    return false;
  }
  out = static_cast<std::uint64_t>(wide);
  return true;
}

bool Reader::Get(const std::string& key, bool& out) {
  const toml::node* node = Lookup(*doc_, key);
  if (node == nullptr) return false;
  DRUMLAB_EXPECT(node->is_boolean(), "a boolean (true or false)");
  out = node->as_boolean()->get();
  return true;
}

namespace {
// Far above any path or name (PATH_MAX is 4096); the bound keeps a runaway value out of every
// message that would echo it.
constexpr std::size_t kMaxStringBytes = 4096;
std::string StringTooLong(const std::string& s) {
  std::size_t cut = 60;
  while (cut > 0 && (static_cast<unsigned char>(s[cut]) & 0xC0) == 0x80) --cut;  // whole UTF-8 characters
  return fmt::format("is {} bytes long, more than the {} a string may have (\"{}...\")", s.size(), kMaxStringBytes,
                     s.substr(0, cut));
}
}  // namespace

bool Reader::Get(const std::string& key, std::string& out) {
  const toml::node* node = Lookup(*doc_, key);
  if (node == nullptr) return false;
  DRUMLAB_EXPECT(node->is_string(), "a string");
  if (node->as_string()->get().size() > kMaxStringBytes) {
    problems_.Add(Relative(key, prefix_), StringTooLong(node->as_string()->get()));
    return false;
  }
  out = node->as_string()->get();
  return true;
}

bool Reader::Get(const std::string& key, std::vector<double>& out) {
  const toml::node* node = Lookup(*doc_, key);
  if (node == nullptr) return false;
  DRUMLAB_EXPECT(node->is_array(), "an array of numbers");
  std::vector<double> values;
  for (const toml::node& item : *node->as_array()) {
    if (!item.is_number()) {
      problems_.Add(Relative(key, prefix_), fmt::format("expected an array of numbers, found {}", TypeName(item)));
      return false;
    }
    values.push_back(item.is_integer() ? static_cast<double>(item.as_integer()->get())
                                       : item.as_floating_point()->get());
    if (!std::isfinite(values.back())) {
      problems_.Add(Relative(key, prefix_), fmt::format("expected finite numbers, found {}", values.back()));
      return false;
    }
  }
  out = std::move(values);
  return true;
}

bool Reader::Get(const std::string& key, std::vector<std::string>& out) {
  const toml::node* node = Lookup(*doc_, key);
  if (node == nullptr) return false;
  DRUMLAB_EXPECT(node->is_array(), "an array of strings");
  std::vector<std::string> values;
  for (const toml::node& item : *node->as_array()) {
    if (!item.is_string()) {
      problems_.Add(Relative(key, prefix_), fmt::format("expected an array of strings, found {}", TypeName(item)));
      return false;
    }
    if (item.as_string()->get().size() > kMaxStringBytes) {
      problems_.Add(Relative(key, prefix_), StringTooLong(item.as_string()->get()));
      return false;
    }
    values.push_back(item.as_string()->get());
  }
  out = std::move(values);
  return true;
}

#undef DRUMLAB_EXPECT

bool Reader::IsTableOrAbsent(const std::string& key) {
  const toml::node* node = Lookup(*doc_, key);
  if (node == nullptr || node->is_table()) return true;
  problems_.Add(Relative(key, prefix_), fmt::format("expected a table, got {}", TypeName(*node)));
  return false;
}

std::vector<std::string> Reader::ChildTables(const std::string& key) {
  std::vector<std::string> names;
  const toml::node* node = Lookup(*doc_, key);
  if (node == nullptr || !IsTableOrAbsent(key)) return names;
  for (const auto& [k, v] : *node->as_table()) {
    if (v.is_table()) {
      names.emplace_back(k.str());
    } else {
      problems_.Add(Relative(key + "." + std::string(k.str()), prefix_),
                    fmt::format("expected a table (one entry of `{}`), got {}", key, TypeName(v)));
    }
  }
  return names;
}

Writer::Writer(std::string prefix) : prefix_(std::move(prefix)), table_(std::make_shared<toml::table>()) {}
Writer::Writer(std::string prefix, std::shared_ptr<void> table) : prefix_(std::move(prefix)), table_(std::move(table)) {}
Writer::~Writer() = default;
Writer::Writer(Writer&&) noexcept = default;

Writer Writer::Child(std::string_view key) const { return Writer(JoinKey(prefix_, key), table_); }

namespace {
template <class T>
void Insert(void* table_ptr, const std::string& key, T&& value) {
  auto* table = static_cast<toml::table*>(table_ptr);
  std::vector<std::string> parts = SplitKey(key);
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    toml::node* next = table->get(parts[i]);
    if (next == nullptr) {
      table->insert(parts[i], toml::table{});
      next = table->get(parts[i]);
    }
    table = next->as_table();
  }
  table->insert_or_assign(parts.back(), std::forward<T>(value));
}
}  // namespace

void Writer::Put(const std::string& key, double value) { Insert(table_.get(), key, value); }
void Writer::Put(const std::string& key, int value) { Insert(table_.get(), key, static_cast<std::int64_t>(value)); }
void Writer::Put(const std::string& key, std::int64_t value) { Insert(table_.get(), key, value); }
void Writer::Put(const std::string& key, std::uint64_t value) {
  Insert(table_.get(), key, static_cast<std::int64_t>(value));
}
void Writer::Put(const std::string& key, bool value) { Insert(table_.get(), key, value); }
void Writer::Put(const std::string& key, const std::string& value) { Insert(table_.get(), key, value); }
void Writer::Put(const std::string& key, const std::vector<double>& value) {
  toml::array array;
  for (double x : value) array.push_back(x);
  Insert(table_.get(), key, std::move(array));
}
void Writer::Put(const std::string& key, const std::vector<std::string>& value) {
  toml::array array;
  for (const std::string& s : value) array.push_back(s);
  Insert(table_.get(), key, std::move(array));
}


std::string Writer::ToToml() const {
  std::ostringstream out;
  out << toml::toml_formatter(*static_cast<toml::table*>(table_.get()));
  out << '\n';
  return ShortestFloats(out.str());
}

}  // namespace internal

struct Loader::State {
  const Document* doc;
  std::set<std::string> known;
  std::vector<std::string> prefixes;
  std::vector<std::string> ignored;
  std::vector<Problem> problems;
};

Loader::Loader(const Document& doc) : state_(std::make_unique<State>()) { state_->doc = &doc; }
Loader::~Loader() = default;

Loader& Loader::Ignore(std::string_view prefix) {
  state().ignored.emplace_back(prefix);
  return *this;
}

void Loader::ReadSection(std::string_view prefix, const std::function<void(internal::Reader&)>& visit) {
  State& s = state();
  s.prefixes.emplace_back(prefix);
  if (!prefix.empty()) s.known.insert(std::string(prefix));
  Problems problems(s.doc, std::string(prefix));
  internal::Reader reader(*s.doc, problems, std::string(prefix), &s.known);
  visit(reader);
  s.problems.insert(s.problems.end(), problems.list().begin(), problems.list().end());
}

void Loader::Finish() {
  State& s = state();
  std::vector<std::string> leaves;
  CollectLeaves(s.doc->impl().root, "", leaves);
  for (const std::string& key : leaves) {
    if (s.known.count(key) != 0) continue;
    if (std::any_of(s.ignored.begin(), s.ignored.end(), [&](const std::string& p) { return UnderPrefix(key, p); }))
      continue;
    // Suggest the closest known key (full keys, so a misspelt section is found too).
    std::string best;
    std::size_t best_distance = std::string::npos;
    for (const std::string& candidate : s.known) {
      const std::size_t d = EditDistance(key, candidate);
      if (d < best_distance) {
        best_distance = d;
        best = candidate;
      }
    }
    Problem p;
    p.key = key;
    p.where = s.doc->LocationOf(key);
    if (p.where.source.empty()) p.where.source = s.doc->source();
    p.message = "unknown key";
    if (!best.empty() && best_distance <= std::max<std::size_t>(3, key.size() / 3)) {
      p.message += fmt::format("; did you mean `{}`?", best);
    }
    s.problems.push_back(std::move(p));
  }
  if (!s.problems.empty()) throw ConfigError(s.problems);
}

}  // namespace drumlab::config

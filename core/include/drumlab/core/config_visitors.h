// The visitors behind config::Read / config::ToToml (included by config.h; not used directly).
#ifndef DRUMLAB_CORE_CONFIG_VISITORS_H_
#define DRUMLAB_CORE_CONFIG_VISITORS_H_

#include <set>
#include <type_traits>

namespace drumlab::config::internal {

template <class T>
concept HasCheck = requires(const T& t, Problems& p) { t.Check(p); };

std::string JoinKey(std::string_view prefix, std::string_view key);

// Reads fields from a Document. The non-template Get overloads do the type-dependent work.
class Reader {
 public:
  Reader(const Document& doc, Problems problems, std::string prefix, std::set<std::string>* known);

  template <class T, class... Checks>
  void Field(std::string_view key, T& value, std::string_view /*doc*/, Checks&&... checks) {
    const std::string full = JoinKey(prefix_, key);
    known_->insert(full);
    const std::size_t before = problems_.list().size();
    if (!Get(full, value)) {
      if (problems_.list().size() != before) problems_.MarkUnread(key);
      return;
    }
    (ApplyCheck(key, value, checks), ...);
  }

  template <class S>
  void Section(std::string_view key, S& section) {
    const std::string full = JoinKey(prefix_, key);
    known_->insert(full);
    if (!IsTableOrAbsent(full)) return;
    Reader sub(*doc_, problems_.Nested(key), full, known_);
    section.Visit(sub);
    if constexpr (HasCheck<S>) {
      Problems nested = problems_.Nested(key);
      section.Check(nested);
    }
  }

  template <class S>
  void Map(std::string_view key, std::map<std::string, S>& entries) {
    const std::string full = JoinKey(prefix_, key);
    known_->insert(full);
    for (const std::string& name : ChildTables(full)) {
      S& item = entries[name];  // an existing default entry is overridden field by field
      Reader sub(*doc_, problems_.Nested(JoinKey(key, KeyPart(name))), JoinKey(full, KeyPart(name)), known_);
      item.Visit(sub);
    }
    for (auto& [name, item] : entries) {
      if constexpr (HasCheck<S>) {
        Problems nested = problems_.Nested(JoinKey(key, KeyPart(name)));
        item.Check(nested);
      }
    }
  }

  Problems& problems() { return problems_; }

 private:
  bool Get(const std::string& key, double& out);
  bool Get(const std::string& key, int& out);
  bool Get(const std::string& key, std::int64_t& out);
  bool Get(const std::string& key, std::uint64_t& out);
  bool Get(const std::string& key, bool& out);
  bool Get(const std::string& key, std::string& out);
  bool Get(const std::string& key, std::vector<double>& out);
  bool Get(const std::string& key, std::vector<std::string>& out);
  bool IsTableOrAbsent(const std::string& key);
  std::vector<std::string> ChildTables(const std::string& key);

  template <class T, class C>
  void ApplyCheck(std::string_view key, const T& value, const C& check) {
    std::string message;
    if constexpr (std::is_arithmetic_v<T>) {
      message = check(static_cast<double>(value));
    } else if constexpr (std::is_same_v<T, std::vector<double>>) {
      for (double x : value) {
        if (message.empty()) message = check(x);
      }
    } else {
      message = check(value);
    }
    if (!message.empty()) problems_.Add(key, std::move(message));
  }

  const Document* doc_;
  Problems problems_;
  std::string prefix_;
  std::set<std::string>* known_;
};

// Writes fields into a TOML table (held behind a pointer so toml++ stays out of this header).
class Writer {
 public:
  explicit Writer(std::string prefix);
  ~Writer();
  Writer(Writer&&) noexcept;

  template <class T, class... Checks>
  void Field(std::string_view key, T& value, std::string_view /*doc*/, Checks&&...) {
    Put(JoinKey(prefix_, key), value);
  }
  template <class S>
  void Section(std::string_view key, S& section) {
    Writer sub = Child(key);
    section.Visit(sub);
  }
  template <class S>
  void Map(std::string_view key, std::map<std::string, S>& entries) {
    for (auto& [name, item] : entries) {
      Writer sub = Child(JoinKey(key, KeyPart(name)));
      item.Visit(sub);
    }
  }
  std::string ToToml() const;

 private:
  Writer(std::string prefix, std::shared_ptr<void> table);
  Writer Child(std::string_view key) const;
  void Put(const std::string& key, double value);
  void Put(const std::string& key, int value);
  void Put(const std::string& key, std::int64_t value);
  void Put(const std::string& key, std::uint64_t value);
  void Put(const std::string& key, bool value);
  void Put(const std::string& key, const std::string& value);
  void Put(const std::string& key, const std::vector<double>& value);
  void Put(const std::string& key, const std::vector<std::string>& value);

  std::string prefix_;
  std::shared_ptr<void> table_;  // toml::table
};

// Lists every field with its default and its doc string (config::Reference). A map's entries are
// listed under `<key>.<name>` for the entries the defaults hold, else under `<key>.<name>` with
// the entry type's defaults.
class Documenter {
 public:
  explicit Documenter(std::string prefix, std::vector<ReferenceRow>* rows) : prefix_(std::move(prefix)), rows_(rows) {}

  template <class T, class... Checks>
  void Field(std::string_view key, T& value, std::string_view doc, Checks&&...) {
    rows_->push_back({JoinKey(prefix_, key), Format(value), std::string(doc)});
  }
  template <class S>
  void Section(std::string_view key, S& section) {
    Documenter sub(JoinKey(prefix_, key), rows_);
    section.Visit(sub);
  }
  template <class S>
  void Map(std::string_view key, std::map<std::string, S>& entries) {
    if (entries.empty()) {
      S item;
      Documenter sub(JoinKey(prefix_, key) + ".<name>", rows_);
      item.Visit(sub);
      return;
    }
    for (auto& [name, item] : entries) {
      Documenter sub(JoinKey(JoinKey(prefix_, key), name), rows_);
      item.Visit(sub);
    }
  }

 private:
  static std::string Format(double v);
  static std::string Format(int v);
  static std::string Format(std::int64_t v);
  static std::string Format(std::uint64_t v);
  static std::string Format(bool v);
  static std::string Format(const std::string& v);
  static std::string Format(const std::vector<double>& v);
  static std::string Format(const std::vector<std::string>& v);

  std::string prefix_;
  std::vector<ReferenceRow>* rows_;
};

}  // namespace drumlab::config::internal

namespace drumlab::config {

template <class T>
std::vector<ReferenceRow> Reference(T& options, std::string_view prefix) {
  std::vector<ReferenceRow> rows;
  internal::Documenter documenter{std::string(prefix), &rows};
  options.Visit(documenter);
  return rows;
}

template <class T>
void Read(const Document& doc, T& options, std::string_view prefix) {
  Loader(doc).Section(prefix, options).Finish();
}

template <class T>
Loader& Loader::Section(std::string_view prefix, T& options) {
  ReadSection(prefix, [&options](internal::Reader& reader) {
    options.Visit(reader);
    if constexpr (internal::HasCheck<T>) options.Check(reader.problems());
  });
  return *this;
}

template <class T>
std::string ToToml(T& options, std::string_view prefix) {
  internal::Writer writer{std::string(prefix)};
  options.Visit(writer);
  return writer.ToToml();
}

}  // namespace drumlab::config

#endif  // DRUMLAB_CORE_CONFIG_VISITORS_H_

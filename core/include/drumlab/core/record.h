// Result files (diagnosis.json, calibration/summary.json, ...) described once per struct, like the
// configuration (config.h): a record is a plain struct with one member template
//
//   template <class V> void Visit(V& v) {
//     v.Field("effect", effect);                     // required: a file without it is an error
//     v.Field("params", params);                     // std::vector<Record>, std::map<std::string, T>, ...
//     v.Optional("convection_model", convection_model);  // absent in older files: keeps its default
//     v.Columns("per_condition", record::Column("rmse_K", rmse_per_condition),
//               record::OptionalColumn("holdout_rmse_K", holdout_rmse_per_condition));
//   }
//
// and the same description is used by the JSON writer and the JSON reader, so a key has one type
// in every file and every reader. Field types: double, int, std::int64_t, std::uint64_t, bool,
// std::string, enums stored by name (an ADL function `EnumNames(E)` returning a
// std::span<const record::EnumName<E>>), nested records, std::vector and std::map<std::string, T>
// of any of these.
//
// Reading checks every type and names the file and the JSON path of what is wrong:
//   "diagnosis.json: ranking[2].params[0].std: expected a number, got a string".
// Keys the record does not know are ignored (a newer writer may add some). A Field that is
// absent is an error; a field added after files were written is declared Optional, and an older
// file without it reads as the struct's default. The writer always writes every field, so a key
// is never sometimes a scalar and sometimes absent or a map.
//
// JSON has no infinity or NaN: a non-finite double is written as null and read back as NaN.
// Columns store parallel vectors (one value per condition, say) as one list of row objects; an
// OptionalColumn may be empty (its key is then absent from every row).
#ifndef DRUMLAB_CORE_RECORD_H_
#define DRUMLAB_CORE_RECORD_H_

#include <cstdint>
#include <algorithm>
#include <filesystem>
#include <limits>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include <nlohmann/json.hpp>

namespace drumlab::record {

// One enumerator and the name it is stored under.
template <class E>
struct EnumName {
  E value;
  const char* name;
};

// One vector of a Columns list: `key` in every row object.
template <class T>
struct ColumnRef {
  std::string_view key;
  std::vector<T>* values;
  bool optional;
};
template <class T>
ColumnRef<T> Column(std::string_view key, std::vector<T>& values) {
  return {key, &values, false};
}
template <class T>
ColumnRef<T> OptionalColumn(std::string_view key, std::vector<T>& values) {
  return {key, &values, true};
}

class JsonWriter;
class JsonReader;

template <class T>
concept Record = requires(T& t, JsonWriter& w, JsonReader& r) {
  t.Visit(w);
  t.Visit(r);
};
template <class E>
concept NamedEnum = std::is_enum_v<E> && requires(E e) { EnumNames(e); };

// The record as JSON.
template <Record T>
nlohmann::json ToJson(const T& record);
// Reads `json` into `record` (which keeps its defaults for absent Optional fields). `source` (the
// file) starts every error message. Throws InputError.
template <Record T>
void FromJson(const nlohmann::json& json, std::string_view source, T* record);
// The record from a JSON file (parse errors named with the file and byte); throws InputError.
template <Record T>
T ReadJsonFile(const std::filesystem::path& path);
// Writes the record atomically (WriteJsonAtomically).
template <Record T>
void WriteJsonFile(const std::filesystem::path& path, const T& record);

namespace internal {

// The JSON path of a value inside the file, for error messages: "ranking[2].params".
std::string JoinKey(const std::string& path, std::string_view key);
std::string JoinIndex(const std::string& path, std::size_t index);
// Throws InputError "SOURCE: PATH: expected EXPECTED, got <what json is>".
[[noreturn]] void Mismatch(std::string_view source, const std::string& path, std::string_view expected,
                           const nlohmann::json& got);
[[noreturn]] void Missing(std::string_view source, const std::string& path);
// An optional column present in some rows only.
[[noreturn]] void Ragged(std::string_view source, const std::string& path);
nlohmann::json ParseFile(const std::filesystem::path& path);
void WriteFile(const std::filesystem::path& path, const nlohmann::json& json);
nlohmann::json Number(double value);  // null when not finite
double ReadDouble(const nlohmann::json& j, std::string_view source, const std::string& path);
std::int64_t ReadInteger(const nlohmann::json& j, std::string_view source, const std::string& path,
                         std::int64_t lo, std::int64_t hi);
std::uint64_t ReadUnsigned(const nlohmann::json& j, std::string_view source, const std::string& path);

}  // namespace internal

// Writes every field of a record into a JSON object.
class JsonWriter {
 public:
  explicit JsonWriter(nlohmann::json* object) : object_(object) { *object_ = nlohmann::json::object(); }

  template <class T>
  void Field(std::string_view key, const T& value) {
    (*object_)[std::string(key)] = Write(value);
  }
  template <class T>
  void Optional(std::string_view key, const T& value) {
    Field(key, value);
  }
  template <class... T>
  void Columns(std::string_view key, const ColumnRef<T>&... columns) {
    std::size_t rows = 0;
    ((rows = std::max(rows, columns.values->size())), ...);
    nlohmann::json list = nlohmann::json::array();
    for (std::size_t r = 0; r < rows; ++r) {
      nlohmann::json row = nlohmann::json::object();
      ((r < columns.values->size() ? void(row[std::string(columns.key)] = Write((*columns.values)[r])) : void()), ...);
      list.push_back(std::move(row));
    }
    (*object_)[std::string(key)] = std::move(list);
  }

  template <class T>
  static nlohmann::json Write(const T& value) {
    if constexpr (std::is_same_v<T, double>) {
      return internal::Number(value);
    } else if constexpr (std::is_same_v<T, bool> || std::is_integral_v<T> || std::is_same_v<T, std::string>) {
      return value;
    } else if constexpr (NamedEnum<T>) {
      for (const EnumName<T>& e : EnumNames(value))
        if (e.value == value) return e.name;
      return nullptr;  // not a named value: the reader will say so
    } else if constexpr (Record<T>) {
      nlohmann::json object;
      JsonWriter writer(&object);
      // Visit is not const because the reader shares it; the writer only reads the fields.
      const_cast<T&>(value).Visit(writer);
      return object;
    } else {
      return WriteContainer(value);
    }
  }

 private:
  template <class T>
  static nlohmann::json WriteContainer(const std::vector<T>& values) {
    nlohmann::json list = nlohmann::json::array();
    for (const T& v : values) list.push_back(Write(v));
    return list;
  }
  template <class T>
  static nlohmann::json WriteContainer(const std::map<std::string, T>& values) {
    nlohmann::json object = nlohmann::json::object();
    for (const auto& [name, v] : values) object[name] = Write(v);
    return object;
  }

  nlohmann::json* object_;
};

// Reads every field of a record from a JSON object, checking its type.
class JsonReader {
 public:
  JsonReader(const nlohmann::json& object, std::string_view source, std::string path)
      : object_(object), source_(source), path_(std::move(path)) {}

  template <class T>
  void Field(std::string_view key, T& value) {
    const auto it = object_.find(key);
    if (it == object_.end()) internal::Missing(source_, internal::JoinKey(path_, key));
    Read(*it, source_, internal::JoinKey(path_, key), value);
  }
  template <class T>
  void Optional(std::string_view key, T& value) {
    const auto it = object_.find(key);
    if (it != object_.end()) Read(*it, source_, internal::JoinKey(path_, key), value);
  }
  template <class... T>
  void Columns(std::string_view key, const ColumnRef<T>&... columns) {
    const auto it = object_.find(key);
    const std::string path = internal::JoinKey(path_, key);
    if (it == object_.end()) internal::Missing(source_, path);
    if (!it->is_array()) internal::Mismatch(source_, path, "a list of objects", *it);
    (columns.values->clear(), ...);
    for (std::size_t r = 0; r < it->size(); ++r) {
      const nlohmann::json& row = (*it)[r];
      const std::string row_path = internal::JoinIndex(path, r);
      if (!row.is_object()) internal::Mismatch(source_, row_path, "an object", row);
      (ReadCell(row, row_path, r, columns), ...);
    }
  }

  template <class T>
  static void Read(const nlohmann::json& j, std::string_view source, const std::string& path, T& value) {
    if constexpr (std::is_same_v<T, double>) {
      value = internal::ReadDouble(j, source, path);
    } else if constexpr (std::is_same_v<T, bool>) {
      if (!j.is_boolean()) internal::Mismatch(source, path, "true or false", j);
      value = j.get<bool>();
    } else if constexpr (std::is_same_v<T, std::uint64_t>) {
      value = internal::ReadUnsigned(j, source, path);
    } else if constexpr (std::is_integral_v<T>) {
      value = static_cast<T>(internal::ReadInteger(j, source, path, std::numeric_limits<T>::min(),
                                                   std::numeric_limits<T>::max()));
    } else if constexpr (std::is_same_v<T, std::string>) {
      if (!j.is_string()) internal::Mismatch(source, path, "a string", j);
      value = j.get<std::string>();
    } else if constexpr (NamedEnum<T>) {
      std::string names;
      for (const EnumName<T>& e : EnumNames(value)) {
        if (j.is_string() && j.get<std::string>() == e.name) {
          value = e.value;
          return;
        }
        names += (names.empty() ? "" : ", ") + std::string(e.name);
      }
      internal::Mismatch(source, path, "one of " + names, j);
    } else if constexpr (Record<T>) {
      if (!j.is_object()) internal::Mismatch(source, path, "an object", j);
      JsonReader reader(j, source, path);
      value.Visit(reader);
    } else {
      ReadContainer(j, source, path, value);
    }
  }

 private:
  template <class T>
  static void ReadContainer(const nlohmann::json& j, std::string_view source, const std::string& path,
                            std::vector<T>& values) {
    if (!j.is_array()) internal::Mismatch(source, path, "a list", j);
    values.assign(j.size(), T{});
    for (std::size_t i = 0; i < j.size(); ++i) Read(j[i], source, internal::JoinIndex(path, i), values[i]);
  }
  template <class T>
  static void ReadContainer(const nlohmann::json& j, std::string_view source, const std::string& path,
                            std::map<std::string, T>& values) {
    if (!j.is_object()) internal::Mismatch(source, path, "an object", j);
    values.clear();
    for (auto it = j.begin(); it != j.end(); ++it) Read(*it, source, internal::JoinKey(path, it.key()), values[it.key()]);
  }
  // A required column is in every row; an optional one in every row or in none (row 0 decides).
  template <class T>
  void ReadCell(const nlohmann::json& row, const std::string& row_path, std::size_t r, const ColumnRef<T>& column) {
    const auto it = row.find(column.key);
    const bool present = it != row.end();
    const std::string path = internal::JoinKey(row_path, column.key);
    if (column.optional && r > 0 && present == column.values->empty()) internal::Ragged(source_, path);
    if (!present) {
      if (column.optional) return;
      internal::Missing(source_, path);
    }
    column.values->emplace_back();
    Read(*it, source_, path, column.values->back());
  }

  const nlohmann::json& object_;
  std::string_view source_;
  std::string path_;
};

template <Record T>
nlohmann::json ToJson(const T& record) {
  return JsonWriter::Write(record);
}

template <Record T>
void FromJson(const nlohmann::json& json, std::string_view source, T* record) {
  JsonReader::Read(json, source, "", *record);
}

template <Record T>
T ReadJsonFile(const std::filesystem::path& path) {
  T record;
  FromJson(internal::ParseFile(path), path.string(), &record);
  return record;
}

template <Record T>
void WriteJsonFile(const std::filesystem::path& path, const T& record) {
  internal::WriteFile(path, ToJson(record));
}

}  // namespace drumlab::record

#endif  // DRUMLAB_CORE_RECORD_H_

#include "drumlab/core/record.h"

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/run_info.h"

namespace drumlab::record {
namespace {

enum class Colour { kRed, kBlue };
std::span<const EnumName<Colour>> EnumNames(Colour) {
  static constexpr EnumName<Colour> kNames[] = {{Colour::kRed, "red"}, {Colour::kBlue, "blue"}};
  return kNames;
}

struct Inner {
  std::string key;
  double value = 0.0;
  template <class V>
  void Visit(V& v) {
    v.Field("key", key);
    v.Field("value", value);
  }
  bool operator==(const Inner&) const = default;
};

struct Outer {
  int count = 0;
  std::int64_t sequence = 0;
  std::uint64_t hash = 0;
  bool ok = false;
  Colour colour = Colour::kRed;
  std::vector<double> series;
  std::map<std::string, double> by_name;
  std::vector<Inner> params;
  std::map<std::string, Inner> named;
  std::vector<std::vector<double>> matrix;
  std::vector<double> a, b;  // columns
  std::string added_later = "default";
  template <class V>
  void Visit(V& v) {
    v.Field("count", count);
    v.Field("sequence", sequence);
    v.Field("hash", hash);
    v.Field("ok", ok);
    v.Field("colour", colour);
    v.Field("series", series);
    v.Field("by_name", by_name);
    v.Field("params", params);
    v.Field("named", named);
    v.Field("matrix", matrix);
    v.Columns("rows", Column("a", a), OptionalColumn("b", b));
    v.Optional("added_later", added_later);
  }
  bool operator==(const Outer&) const = default;
};

Outer Example() {
  Outer o;
  o.count = -3;
  o.sequence = 1LL << 40;
  o.hash = 0xfedcba9876543210ULL;
  o.ok = true;
  o.colour = Colour::kBlue;
  o.series = {1.5, -2.25};
  o.by_name = {{"x", 0.125}, {"y", 3.0}};
  o.params = {{"convection.h_W_m2K", 7.5}, {"radiation.emissivity", 0.9}};
  o.named = {{"rpm15_n600", {"k", 1.0}}};
  o.matrix = {{1.0, 0.5}, {0.5, 1.0}};
  o.a = {1.0, 2.0, 3.0};
  o.b = {4.0, 5.0, 6.0};
  o.added_later = "newer";
  return o;
}

TEST(CoreRecord, WritesAndReadsBackEqual) {
  const Outer o = Example();
  Outer back;
  FromJson(ToJson(o), "test.json", &back);
  EXPECT_EQ(back, o);
  // Through a file too (the text form of the numbers round-trips).
  const auto path = std::filesystem::temp_directory_path() / "drumlab_record_test.json";
  WriteJsonFile(path, o);
  EXPECT_EQ(ReadJsonFile<Outer>(path), o);
  std::filesystem::remove(path);
}

TEST(CoreRecord, ColumnsAreOneListOfRowsAndAnEmptyOptionalColumnIsLeftOut) {
  Outer o = Example();
  o.b.clear();
  const nlohmann::json j = ToJson(o);
  ASSERT_EQ(j["rows"].size(), 3u);
  EXPECT_EQ(j["rows"][1]["a"], 2.0);
  EXPECT_FALSE(j["rows"][1].contains("b"));
  Outer back;
  FromJson(j, "test.json", &back);
  EXPECT_EQ(back, o);
}

TEST(CoreRecord, EnumsAreStoredByName) {
  const nlohmann::json j = ToJson(Example());
  EXPECT_EQ(j["colour"], "blue");
}

std::string ReadError(const nlohmann::json& j) {
  Outer back;
  try {
    FromJson(j, "diagnosis.json", &back);
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(CoreRecord, AReaderErrorNamesTheFileAndTheJsonPath) {
  nlohmann::json j = ToJson(Example());
  j["params"][1]["value"] = "high";
  EXPECT_EQ(ReadError(j), "diagnosis.json: params[1].value: expected a number, got a string (\"high\")");
  j = ToJson(Example());
  j["named"]["rpm15_n600"].erase("key");
  EXPECT_EQ(ReadError(j), "diagnosis.json: named.rpm15_n600.key: missing");
  j = ToJson(Example());
  j["by_name"]["x"] = true;
  EXPECT_EQ(ReadError(j), "diagnosis.json: by_name.x: expected a number, got a boolean (true)");
  j = ToJson(Example());
  j["colour"] = "green";
  EXPECT_EQ(ReadError(j), "diagnosis.json: colour: expected one of red, blue, got a string (\"green\")");
  j = ToJson(Example());
  j["count"] = 1.5;
  EXPECT_EQ(ReadError(j), "diagnosis.json: count: expected an integer, got a number (1.5)");
  j = ToJson(Example());
  j["rows"][2].erase("b");
  EXPECT_EQ(ReadError(j), "diagnosis.json: rows[2].b: present in some rows of the list only");
  j = ToJson(Example());
  j["rows"][0].erase("a");
  EXPECT_EQ(ReadError(j), "diagnosis.json: rows[0].a: missing");
}

TEST(CoreRecord, UnknownKeysAreIgnoredAndAnAbsentOptionalFieldKeepsItsDefault) {
  nlohmann::json j = ToJson(Example());
  j["from_a_newer_writer"] = {1, 2, 3};
  j.erase("added_later");  // an older file
  Outer back;
  FromJson(j, "test.json", &back);
  EXPECT_EQ(back.added_later, "default");
  EXPECT_EQ(back.series, Example().series);
}

TEST(CoreRecord, NonFiniteNumbersAreWrittenAsNullAndReadAsNan) {
  Outer o = Example();
  o.series = {std::numeric_limits<double>::infinity()};
  const nlohmann::json j = ToJson(o);
  EXPECT_TRUE(j["series"][0].is_null());
  Outer back;
  FromJson(j, "test.json", &back);
  EXPECT_TRUE(std::isnan(back.series[0]));
}

TEST(CoreRecord, TheRunMetadataRoundTrips) {
  const RunInfo info = CurrentRunInfo();
  RunInfo back;
  FromJson(RunMetadata(), "summary.json", &back);
  EXPECT_EQ(back.version, info.version);
  EXPECT_EQ(back.git, info.git);
  EXPECT_EQ(back.host_threads, info.host_threads);
}

}  // namespace
}  // namespace drumlab::record

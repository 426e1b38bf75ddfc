#include "drumlab/core/config.h"

#include <gtest/gtest.h>

#include <map>

namespace drumlab::config {
namespace {

struct Wheel {
  double radius_m = 0.1;
  std::string kind = "solid";
  template <class V>
  void Visit(V& v) {
    v.Field("radius_m", radius_m, "radius [m]", Positive());
    v.Field("kind", kind, "kind", OneOf({"solid", "spoked"}));
  }
};

struct Machine {
  double speed_rpm = 10.0;
  int count = 3;
  bool enabled = true;
  std::uint64_t seed = 7;
  std::vector<double> weights{1.0, 2.0};
  std::vector<std::string> names;
  Wheel front;
  std::map<std::string, Wheel> spares{{"default", Wheel{}}};
  double low = 1.0;
  double high = 2.0;

  template <class V>
  void Visit(V& v) {
    v.Field("speed_rpm", speed_rpm, "speed", InRange(0.0, 100.0));
    v.Field("count", count, "count", Positive());
    v.Field("enabled", enabled, "switch");
    v.Field("seed", seed, "seed");
    v.Field("weights", weights, "weights", NonNegative());
    v.Field("names", names, "names");
    v.Section("front", front);
    v.Map("spares", spares);
    v.Field("low", low, "low");
    v.Field("high", high, "high");
  }
  void Check(Problems& p) const {
    if (low > high) p.Add("low", "must not exceed high");
  }
};

TEST(Config, ReadsEveryTypeAndKeepsDefaults) {
  const Document doc = Document::FromString(R"(
speed_rpm = 55
count = 4
seed = 123456789012
weights = [0.5, 1]
names = ["a", "b"]
[front]
radius_m = 0.25
[spares.big]
radius_m = 0.5
kind = "spoked"
)", "machine.toml");
  Machine m;
  Read(doc, m);
  EXPECT_DOUBLE_EQ(m.speed_rpm, 55.0);  // an integer literal is accepted for a double
  EXPECT_EQ(m.count, 4);
  EXPECT_TRUE(m.enabled);  // default kept
  EXPECT_EQ(m.seed, 123456789012u);
  EXPECT_EQ(m.weights, (std::vector<double>{0.5, 1.0}));
  EXPECT_EQ(m.names, (std::vector<std::string>{"a", "b"}));
  EXPECT_DOUBLE_EQ(m.front.radius_m, 0.25);
  ASSERT_EQ(m.spares.size(), 2u);
  EXPECT_DOUBLE_EQ(m.spares.at("big").radius_m, 0.5);
  EXPECT_EQ(m.spares.at("big").kind, "spoked");
  EXPECT_DOUBLE_EQ(m.spares.at("default").radius_m, 0.1);
}

TEST(Config, UnknownKeyNamesFileLineColumnAndSuggests) {
  const Document doc = Document::FromString("speed_rpm = 5\n[front]\nradus_m = 0.2\n", "machine.toml");
  Machine m;
  try {
    Read(doc, m);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    ASSERT_EQ(e.problems().size(), 1u);
    const Problem& p = e.problems()[0];
    EXPECT_EQ(p.key, "front.radus_m");
    EXPECT_EQ(p.where.source, "machine.toml");
    EXPECT_EQ(p.where.line, 3);
    EXPECT_EQ(p.where.column, 11);  // toml++ positions a key at its value
    EXPECT_NE(p.message.find("did you mean `front.radius_m`"), std::string::npos) << p.message;
    EXPECT_NE(std::string(e.what()).find("machine.toml:3:11: key `front.radus_m`: unknown key"), std::string::npos)
        << e.what();
  }
}

TEST(Config, ReportsEveryProblemAtOnce) {
  const Document doc = Document::FromString(R"(
speed_rpm = 500
count = "three"
enabled = 1
low = 5.0
[front]
kind = "square"
)", "bad.toml");
  Machine m;
  try {
    Read(doc, m);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    std::map<std::string, std::string> by_key;
    for (const Problem& p : e.problems()) by_key[p.key] = p.ToString();
    ASSERT_EQ(by_key.size(), 5u) << e.what();
    EXPECT_NE(by_key["speed_rpm"].find("bad.toml:2:13"), std::string::npos) << by_key["speed_rpm"];
    EXPECT_NE(by_key["speed_rpm"].find("must be in [0, 100], got 500"), std::string::npos);
    EXPECT_NE(by_key["count"].find("expected an integer, got a string"), std::string::npos);
    EXPECT_NE(by_key["enabled"].find("expected a boolean"), std::string::npos);
    EXPECT_NE(by_key["low"].find("must not exceed high"), std::string::npos);
    EXPECT_NE(by_key["front.kind"].find("must be one of \"solid\", \"spoked\", got \"square\""), std::string::npos);
  }
}

TEST(Config, SyntaxErrorHasPosition) {
  try {
    Document::FromString("a = 1\nb = [1, 2\n", "broken.toml");
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    ASSERT_EQ(e.problems().size(), 1u);
    EXPECT_EQ(e.problems()[0].where.source, "broken.toml");
    EXPECT_GE(e.problems()[0].where.line, 2);
    EXPECT_NE(e.problems()[0].message.find("TOML syntax error"), std::string::npos);
  }
}

TEST(Config, OverridesReplaceAndCreateKeys) {
  Document doc = Document::FromString("speed_rpm = 5\n[front]\nradius_m = 0.2\n", "m.toml");
  doc.Override(std::vector<std::string>{"speed_rpm=15", "front.kind=spoked", "spares.x.radius_m = 0.3",
                                        "names=[\"p\"]"});
  Machine m;
  Read(doc, m);
  EXPECT_DOUBLE_EQ(m.speed_rpm, 15.0);
  EXPECT_EQ(m.front.kind, "spoked");  // bare word taken as a string
  EXPECT_DOUBLE_EQ(m.spares.at("x").radius_m, 0.3);
  EXPECT_EQ(m.names, (std::vector<std::string>{"p"}));
}

TEST(Config, BadOverrideIsReportedWithItsOrigin) {
  Document doc = Document::FromString("speed_rpm = 5\n", "m.toml");
  EXPECT_THROW(doc.Override("speed_rpm"), ConfigError);
  EXPECT_THROW(doc.Override("speed_rpm.x=1"), ConfigError);  // speed_rpm is not a table
  doc.Override("sped_rpm=3");
  Machine m;
  try {
    Read(doc, m);
    FAIL();
  } catch (const ConfigError& e) {
    ASSERT_EQ(e.problems().size(), 1u);
    const std::string text = e.problems()[0].ToString();
    EXPECT_NE(text.find("m.toml (--set sped_rpm)"), std::string::npos) << text;
    EXPECT_NE(text.find("did you mean `speed_rpm`"), std::string::npos) << text;
  }
}

TEST(Config, ScalarWhereTableExpected) {
  const Document doc = Document::FromString("front = 3\n", "m.toml");
  Machine m;
  EXPECT_THROW(Read(doc, m), ConfigError);
}

TEST(Config, EffectiveConfigRoundTrips) {
  Document doc = Document::FromString("speed_rpm = 42.5\n[spares.big]\nradius_m = 0.5\n", "m.toml");
  Machine m;
  Read(doc, m);
  const std::string text = ToToml(m);
  Machine again;
  Read(Document::FromString(text, "effective.toml"), again);
  EXPECT_DOUBLE_EQ(again.speed_rpm, 42.5);
  EXPECT_EQ(again.seed, m.seed);
  EXPECT_EQ(again.weights, m.weights);
  EXPECT_DOUBLE_EQ(again.spares.at("big").radius_m, 0.5);
  EXPECT_EQ(ToToml(again), text);
}

// The effective config prints each double as the shortest text that reads back as the same
// double (it printed 0.29999999999999999), and reads back bit for bit.
TEST(Config, EffectiveConfigPrintsShortestFloats) {
  Machine m;
  m.speed_rpm = 0.3;
  m.weights = {0.1, 1e-5, 2.0, 1e300, 1.0 / 3.0};
  m.names = {"0.29999999999999999", "a, 0.1"};  // strings are not numbers
  const std::string text = ToToml(m);
  EXPECT_NE(text.find("speed_rpm = 0.3\n"), std::string::npos) << text;
  for (const char* shortest : {"0.1,", "1e-05,", "2.0,", "1e+300,", "0.3333333333333333"})
    EXPECT_NE(text.find(shortest), std::string::npos) << shortest << "\n" << text;
  EXPECT_EQ(text.find("0.10000000000000001"), std::string::npos) << text;
  EXPECT_NE(text.find("'0.29999999999999999'"), std::string::npos) << text;
  Machine again;
  Read(Document::FromString(text, "effective.toml"), again);
  EXPECT_EQ(again.speed_rpm, 0.3);
  EXPECT_EQ(again.weights, m.weights);
  EXPECT_EQ(again.names, m.names);
}

// Values written into TOML text read back as they were: a name with quotes, backslashes, a
// newline or a would-be table header stays one string, a number keeps every bit.
TEST(Config, TomlStringAndNumberReadBackExactly) {
  const std::string hostile = "frames/a\"b\\c\n[algorithm]\nname = \"x\" # ' \x01";
  const double rpm = 100.0 / 3.0;
  const std::string text = "names = [" + TomlString(hostile) + "]\nspeed_rpm = " + TomlNumber(rpm) +
                           "\nlow = " + TomlNumber(2.0) + "\nhigh = " + TomlNumber(1e300) + "\n";
  const Document doc = Document::FromString(text, "written.toml");
  EXPECT_FALSE(doc.Has("algorithm")) << text;
  Machine m;
  Read(doc, m);
  EXPECT_EQ(m.speed_rpm, rpm) << text;
  EXPECT_EQ(m.low, 2.0);
  EXPECT_EQ(m.high, 1e300);
  EXPECT_EQ(m.names, std::vector<std::string>{hostile});
  EXPECT_NE(TomlNumber(2.0).find('.'), std::string::npos) << "2.0 must stay a float";
  EXPECT_EQ(TomlNumber(0.3), "0.3");
  Machine named;
  Read(Document::FromString("names = [" + TomlString(hostile) + ", " + TomlString("") + "]\n", "named.toml"), named);
  EXPECT_EQ(named.names, (std::vector<std::string>{hostile, ""}));
}

TEST(Config, LoaderIgnoresForeignSectionsButNotTypos) {
  const Document doc = Document::FromString("speed_rpm = 1\n[calibration]\nx = 1\n[calibraton]\ny = 2\n", "j.toml");
  Machine m;
  Loader loader(doc);
  loader.Section("", m).Ignore("calibration");
  try {
    loader.Finish();
    FAIL();
  } catch (const ConfigError& e) {
    ASSERT_EQ(e.problems().size(), 1u);
    EXPECT_EQ(e.problems()[0].key, "calibraton.y");
  }
}

TEST(Config, EditDistance) {
  EXPECT_EQ(EditDistance("rpm", "rpmm"), 1u);
  EXPECT_EQ(EditDistance("kitten", "sitting"), 3u);
  EXPECT_EQ(EditDistance("", "abc"), 3u);
}

}  // namespace
}  // namespace drumlab::config

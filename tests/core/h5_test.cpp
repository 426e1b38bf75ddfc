#include "drumlab/h5/h5.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"

namespace drumlab::h5 {
namespace {

std::filesystem::path TempPath(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("drumlab_h5_" + std::to_string(::getpid()) + "_" + name);
}

void WriteSample(const std::filesystem::path& path) {
  WriteAtomically(path, [](File& f) {
    f.SetAttribute("creator", "drumlab");
    f.SetAttribute("version", std::int64_t{3});
    Group g = f.CreateGroup("experiments/rpm55_n800");
    const std::vector<double> t{0, 300, 600};
    const std::vector<double> mean{0.0, 1.25, 2.5};
    g.WriteDoubles("time", t, {3}, "s");
    g.WriteDoubles("temperature_mean", mean, {3}, "K");
    g.SetMemberAttribute("temperature_mean", "ddof", 1.0);
    const std::vector<double> repeats{0, 1, 2, 0, 1.5, 3};
    g.WriteDoubles("repeats/temperature", repeats, {2, 3}, "K");
    const std::vector<std::int64_t> n{5, 5, 5};
    g.WriteInts("temperature_n", n, {3});
    g.SetAttribute("drum_rpm", 55.0);
    const std::vector<double> roi{10, 20, 30, 40};
    g.SetAttribute("roi", roi);
    AppendableDataset series = f.CreateAppendable("observables/energy", {2}, "J", 4);
    for (int i = 0; i < 10; ++i) {
      const double row[2] = {double(i), 2.0 * i};
      series.Append(row);
    }
    EXPECT_EQ(series.rows(), 10u);
    AppendableDataset steps = f.CreateAppendable("observables/step", {}, {}, 4, Element::kInt64);
    const std::int64_t step = 2000;
    steps.Append(std::span<const std::int64_t>(&step, 1));
    const double not_a_step = 1.0;
    EXPECT_THROW(steps.Append(std::span<const double>(&not_a_step, 1)), RuntimeFailure);
  });
}

TEST(H5, WriteAndReadBack) {
  const auto path = TempPath("sample.h5");
  WriteSample(path);
  File f = File::OpenReadOnly(path);
  EXPECT_EQ(f.StringAttribute("creator"), "drumlab");
  EXPECT_EQ(f.IntAttribute("version"), 3);
  ASSERT_TRUE(f.Exists("experiments/rpm55_n800/time"));
  EXPECT_FALSE(f.Exists("experiments/rpm15_n800/time"));
  Group g = f.OpenGroup("experiments/rpm55_n800");
  EXPECT_EQ(g.ReadDoubles("temperature_mean"), (std::vector<double>{0.0, 1.25, 2.5}));
  EXPECT_EQ(g.MemberStringAttribute("temperature_mean", "unit"), "K");
  EXPECT_DOUBLE_EQ(g.MemberDoubleAttribute("temperature_mean", "ddof"), 1.0);
  Dims dims;
  const auto repeats = g.ReadDoubles("repeats/temperature", &dims);
  EXPECT_EQ(dims, (Dims{2, 3}));
  EXPECT_DOUBLE_EQ(repeats[4], 1.5);
  EXPECT_EQ(g.ReadInts("temperature_n"), (std::vector<std::int64_t>{5, 5, 5}));
  EXPECT_THROW(g.ReadInts("temperature_mean"), InputError);  // floats are not read as integers
  EXPECT_DOUBLE_EQ(g.DoubleAttribute("drum_rpm"), 55.0);
  EXPECT_EQ(g.DoublesAttribute("roi"), (std::vector<double>{10, 20, 30, 40}));
  const auto energy = f.ReadDoubles("observables/energy", &dims);
  EXPECT_EQ(dims, (Dims{10, 2}));
  EXPECT_DOUBLE_EQ(energy[19], 18.0);
  EXPECT_EQ(f.ReadInts("observables/step"), (std::vector<std::int64_t>{2000}));
  const auto children = f.Children();
  EXPECT_EQ(children, (std::vector<std::string>{"experiments", "observables"}));
  std::filesystem::remove(path);
}

// Single precision is stored as float32 and read back bit for bit (as floats or doubles).
TEST(H5, FloatsRoundTripAsFloat32) {
  const auto path = TempPath("floats.h5");
  const std::vector<float> v = {0.1f, -2.5e-7f, 3.4028235e38f, 1.17549435e-38f, 0.0f, -0.0f};
  {
    File f = File::Create(path);
    f.WriteFloats("x", v, {2, 3}, "m");
  }
  File f = File::OpenReadOnly(path);
  Dims dims;
  const std::vector<float> back = f.ReadFloats("x", &dims);
  EXPECT_EQ(dims, (Dims{2, 3}));
  ASSERT_EQ(back.size(), v.size());
  for (std::size_t i = 0; i < v.size(); ++i) EXPECT_EQ(std::signbit(back[i]), std::signbit(v[i])) << i;
  EXPECT_EQ(back, v);
  const std::vector<double> wide = f.ReadDoubles("x");
  for (std::size_t i = 0; i < v.size(); ++i) EXPECT_EQ(wide[i], static_cast<double>(v[i])) << i;
  EXPECT_EQ(f.MemberStringAttribute("x", "unit"), "m");
  std::filesystem::remove(path);
}

TEST(H5, IdenticalContentGivesIdenticalBytes) {
  const auto a = TempPath("a.h5");
  const auto b = TempPath("b.h5");
  WriteSample(a);
  WriteSample(b);
  EXPECT_EQ(ReadFile(a), ReadFile(b));  // no object time stamps
  std::filesystem::remove(a);
  std::filesystem::remove(b);
}

TEST(H5, ErrorsNameFileAndObject) {
  const auto path = TempPath("err.h5");
  WriteSample(path);
  File f = File::OpenReadOnly(path);
  try {
    f.ReadDoubles("experiments/missing");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("/experiments/missing"), std::string::npos);
  }
  EXPECT_THROW(f.StringAttribute("nope"), InputError);
  const auto not_h5 = TempPath("plain.txt");
  { std::ofstream(not_h5) << "hello"; }
  EXPECT_THROW(File::OpenReadOnly(not_h5), InputError);
  EXPECT_THROW(File::OpenReadOnly(TempPath("absent.h5")), InputError);
  std::filesystem::remove(path);
  std::filesystem::remove(not_h5);
}

// The layout must be readable by h5py (Debian's system python3 has it; a pyenv python may not).
TEST(H5, ReadableByH5py) {
  if (std::system("/usr/bin/python3 -c 'import h5py' >/dev/null 2>&1") != 0) GTEST_SKIP() << "no h5py";
  const auto path = TempPath("py.h5");
  WriteSample(path);
  const auto out = TempPath("py.txt");
  const std::string cmd = "/usr/bin/python3 -c \"import h5py; f = h5py.File('" + path.string() +
                          "', 'r'); g = f['experiments/rpm55_n800']; "
                          "print(f.attrs['creator'], g['repeats/temperature'].shape, g['temperature_mean'][1], "
                          "g['temperature_mean'].attrs['unit'], f['observables/energy'].shape)\" > " +
                          out.string();
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_EQ(ReadFile(out), "drumlab (2, 3) 1.25 K (10, 2)\n");
  std::filesystem::remove(path);
  std::filesystem::remove(out);
}

}  // namespace
}  // namespace drumlab::h5

#include "drumlab/h5/experiments.h"

namespace drumlab::h5 {
namespace {

TEST(H5Experiments, CurvesWithRepeatsRoundTripAndH5pyReadsThem) {
  ExperimentCurve c;
  c.condition = "rpm15_n600";
  c.rpm = 15;
  c.particles = 600;
  c.time_s = {0, 300, 600};
  c.repeats_K = {{0, 0.5, 0.9}, {0, 0.7, 1.1}};
  c.AggregateRepeats(1);
  const auto path = TempPath("experiments.h5");
  WriteAtomically(path, [&](File& f) { WriteExperiments(f, {c}); });
  const File f = File::OpenReadOnly(path);
  const auto back = ReadExperiments(f);
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].condition, "rpm15_n600");
  EXPECT_EQ(back[0].particles, 600);
  EXPECT_EQ(back[0].repeats, 2);
  EXPECT_EQ(back[0].ddof, 1);
  EXPECT_EQ(back[0].repeats_K, c.repeats_K);
  EXPECT_NEAR(back[0].std_K[1], std::sqrt(0.02), 1e-12);
  if (std::system("/usr/bin/python3 -c 'import h5py' >/dev/null 2>&1") != 0) GTEST_SKIP() << "no h5py";
  const auto out = TempPath("exp.txt");
  const std::string cmd = "/usr/bin/python3 -c \"import h5py; g = h5py.File('" + path.string() +
                          "', 'r')['experiments/rpm15_n600']; print(g['repeats/temperature'].shape, "
                          "g['temperature_std'].attrs['ddof'], g['temperature_n'][0])\" > " + out.string();
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_EQ(ReadFile(out), "(2, 3) 1.0 2\n");
  std::filesystem::remove(path);
  std::filesystem::remove(out);
}

}  // namespace
}  // namespace drumlab::h5

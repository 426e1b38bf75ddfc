// Drum-level mechanics: safety checks, deterministic filling, energy balance over one rotation,
// frames against dissipation, restart bit for bit, STL against analytic drum, output files.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/progress.h"
#include "drumlab/h5/h5.h"
#include "drumlab/solver/dem.h"
#include "engine.h"
#include "drumlab/solver/observables.h"
#include "drumlab/solver/stl.h"

#include <unistd.h>

namespace drumlab::solver {
namespace {

namespace fs = std::filesystem;

// Per process: ctest -j runs the tests of one suite in parallel processes.
fs::path TempDir(const std::string& name) {
  const fs::path p =
      fs::path(DRUMLAB_BINARY_DIR) / "tests" / "dem_drum_test" / (name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

SimulationConfig SmallBed(int particles = 60, double rpm = 60.0) {
  SimulationConfig c;
  c.particles.count = particles;
  c.drum.rpm = rpm;
  c.run.threads = 1;  // small beds: one thread (the restart test checks two)
  c.run.log_every_steps = 1000000000;
  c.output.timeseries_interval_s = 0.01;
  return c;
}

std::string Message(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

class DrumTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    Progress::SetQuiet(true);
    settled_ = new fs::path(TempDir("suite") / "settled.h5");
    DemSimulation sim(SmallBed());
    sim.FillAndSettle();
    sim.SaveRestart(*settled_);
  }
  static void TearDownTestSuite() { delete settled_; }
  static fs::path* settled_;
};
fs::path* DrumTest::settled_ = nullptr;

TEST(DrumSafety, UnstableTimeStepRefusedWithNumbers) {
  SimulationConfig c = SmallBed();
  c.run.time_step_s = 1e-4;  // 42 % of the Rayleigh step 2.39e-4 s, above the 35 % limit
  const std::string msg = Message([&] { DemSimulation sim(c); });
  EXPECT_NE(msg.find("run.time_step_s = 0.0001 s is unstable"), std::string::npos) << msg;
  EXPECT_NE(msg.find("Rayleigh 0.0002388 s"), std::string::npos) << msg;  // pi R sqrt(rho/G)/(0.1631 nu + 0.8766)
  EXPECT_NE(msg.find("largest allowed step is 8.357e-05 s"), std::string::npos) << msg;  // 0.35 x critical
  EXPECT_THROW({ DemSimulation sim(c); }, UsageError);
  c.run.time_step_s = 5e-5;  // 21 %: accepted
  EXPECT_NO_THROW({ DemSimulation sim(c); });
}

TEST(DrumSafety, OverfilledDrumRefused) {
  SimulationConfig c = SmallBed(3000);
  const std::string msg = Message([&] { DemSimulation sim(c); });
  EXPECT_NE(msg.find("particles.count = 3000 overfills the drum"), std::string::npos) << msg;
  EXPECT_NE(msg.find("found no free place for the next one in particles.fill_attempts = 1000 tries"),
            std::string::npos)
      << msg;
  EXPECT_THROW({ DemSimulation sim(c); }, UsageError);
  EXPECT_NO_THROW({ DemSimulation sim(SmallBed(800)); });
  c.particles.fill = "lattice";
  EXPECT_NE(Message([&] { DemSimulation sim(c); }).find("the filling lattice holds at most"), std::string::npos);
}

// The drum is two grains deep: a real bed is a 3-D packing whose particles press on the flat end
// walls, which then lift part of the rotating bed through friction. The lattice fill puts every
// particle on the two planes z = r and z = depth - r; with gravity in the plane nothing ever
// leaves them, so the end walls carry nothing (the flat bed of issue 14). Measured here: 150
// particles at 55 rpm, end walls carry 14 % of the weight (random) and exactly 0 (lattice).
double EndWallShareWhileRotating(DemSimulation& sim) {
  sim.Advance(0.5);
  double share = 0.0;
  for (int k = 0; k < 10; ++k) {
    sim.Advance(0.05);
    share += 0.1 * sim.Packing().end_wall_weight_share;
  }
  return share;
}

TEST(DrumFill, RandomFillMakesAThreeDimensionalBed) {
  SimulationConfig c = SmallBed(150, 55.0);
  c.run.threads = 2;
  // Nearer rest than the default 1e-7 J: the wall loads below are elastic only, and at 1e-7 J the
  // dashpots of a bed still creeping at ~1 mm/s carry 0-1.3 % of its weight, by round-off.
  c.run.settle_kinetic_energy_J = 1e-9;
  DemSimulation random(c);
  random.FillAndSettle();
  const PackingStatistics r = random.Packing();
  EXPECT_GT(r.off_plane_share, 0.5);
  double total = 0.0;
  for (const WallLoad& w : r.walls) total += w.weight_share;
  EXPECT_NEAR(total, 1.0, 0.002);  // a bed at rest: the walls carry all of it
  const MechanicsSummary summary = random.Summary();
  ASSERT_TRUE(summary.have_settled_packing);
  EXPECT_EQ(summary.settled_packing.off_plane_share, r.off_plane_share);
  EXPECT_GT(EndWallShareWhileRotating(random), 0.05);
  EXPECT_GT(random.Packing().off_plane_share, 0.5);

  c.particles.fill = "lattice";
  DemSimulation lattice(c);
  lattice.FillAndSettle();
  EXPECT_EQ(lattice.Packing().off_plane_share, 0.0);
  EXPECT_LT(std::abs(EndWallShareWhileRotating(lattice)), 1e-9);
  EXPECT_EQ(lattice.Packing().off_plane_share, 0.0);
}

TEST_F(DrumTest, SettledBedIsAtRestInsideTheDrum) {
  DemSimulation sim = DemSimulation::FromRestart(SmallBed(), *settled_);
  const auto p = sim.particles();
  for (std::size_t i = 0; i < p.size(); ++i) {
    EXPECT_LT(std::hypot(p.position_m[i].x, p.position_m[i].y), 0.125 - 0.9 * p.radius_m[i]);
    EXPECT_LT(p.position_m[i].y, -0.08);  // a small bed lies at the bottom
  }
  EXPECT_LT(sim.energy().kinetic_J, SmallBed().run.settle_kinetic_energy_J);
}

TEST_F(DrumTest, EnergyBalanceOverOneRotation) {
  DemSimulation sim = DemSimulation::FromRestart(SmallBed(), *settled_);
  sim.Advance(1.0);  // one rotation at 60 rpm
  const EnergyLedger e = sim.energy();
  EXPECT_GT(e.input_work_J, 1e-3);
  EXPECT_GT(e.Dissipated(), 0.5 * e.input_work_J);
  const double change = e.kinetic_J + e.potential_J + e.elastic_J - e.initial_mechanical_J;
  EXPECT_NEAR((change + e.Dissipated()) / e.input_work_J, 1.0, 0.01);
  EXPECT_LT(e.BalanceRelativeError(), 0.01);
  std::printf("energy over one rotation: input %.6e J, change %.6e J, dissipated %.6e J, error %.3e\n",
              e.input_work_J, change, e.Dissipated(), e.BalanceRelativeError());
  for (int k = 0; k < kMechanisms * kPartners; ++k) EXPECT_GE(e.dissipated_J[k], 0.0);
  const MechanicsSummary s = sim.Summary();
  EXPECT_EQ(s.steps, 100000);
  EXPECT_NEAR(s.simulated_time_s, 1.0, 1e-12);
  EXPECT_NEAR(sim.drum_angle_rad(), 2.0 * std::numbers::pi, 1e-9);
  const auto j = ToJson(s);
  for (const char* key : {"particles", "steps", "simulated_time_s", "wall_time_s", "threads", "particle_steps_per_s",
                          "energy_balance_relative_error", "dissipated_J", "dynamic_angle_of_repose_deg", "regime"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_TRUE(j["dissipated_J"]["viscous"].contains("particle_wall"));
}

TEST_F(DrumTest, FrameHeatEqualsDissipatedEnergy) {
  for (const char* partition : {"equal", "conductivity"}) {
    SimulationConfig c = SmallBed();
    c.thermal.partition = partition;
    DemSimulation sim = DemSimulation::FromRestart(c, *settled_);
    double absorbed = 0.0, wall = 0.0, interval = 0.0;
    int frames = 0;
    std::size_t contacts = 0;
    sim.SetFrameSink(
        [&](const ContactFrame& f) {
          ++frames;
          interval += f.interval_s;
          for (const auto& per_particle : f.absorbed_J)
            for (double q : per_particle) absorbed += q;
          for (double q : f.wall_share_J) wall += q;
          contacts += f.contacts.size();
          EXPECT_EQ(f.speed_m_s.size(), 60u);
        },
        0.002);
    sim.Advance(0.2);
    EXPECT_EQ(frames, 100);
    EXPECT_NEAR(interval, 0.2, 1e-9);
    EXPECT_GT(contacts, 100u * 30u);
    const double dissipated = sim.energy().Dissipated();
    EXPECT_NEAR((absorbed + wall) / dissipated, 1.0, 1e-12) << partition;
    // Walls take half of the particle-wall heat with equal partition; with conductivity far
    // less than half (steel 24.9 W/mK against acrylic 0.19, mesh 10, wood 0.2).
    const auto& d = sim.energy().dissipated_J;
    double pw = 0.0;
    for (int m = 0; m < kMechanisms; ++m) pw += d[HeatIndex(static_cast<Mechanism>(m), Partner::kParticleWall)];
    if (std::string(partition) == "equal") {
      EXPECT_NEAR(wall / pw, 0.5, 1e-5);
    } else {
      EXPECT_LT(wall / pw, 0.3);
    }
  }
}

TEST_F(DrumTest, RestartContinuesBitForBit) {
  const fs::path dir = TempDir("restart");
  SimulationConfig c = SmallBed();
  c.run.threads = 2;
  DemSimulation a = DemSimulation::FromRestart(c, *settled_);
  a.Advance(0.02);
  a.SaveRestart(dir / "mid.h5");
  a.Advance(0.02);
  DemSimulation b = DemSimulation::FromRestart(c, dir / "mid.h5");
  EXPECT_EQ(b.step(), 2000);
  b.Advance(0.02);
  const auto pa = a.particles(), pb = b.particles();
  ASSERT_EQ(pa.size(), pb.size());
  const std::size_t n = pa.size();
  EXPECT_EQ(std::memcmp(pa.position_m.data(), pb.position_m.data(), n * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(pa.velocity_m_s.data(), pb.velocity_m_s.data(), n * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(pa.angular_velocity_rad_s.data(), pb.angular_velocity_rad_s.data(), n * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(pa.dissipated_J.data(), pb.dissipated_J.data(), n * sizeof(double)), 0);
  EXPECT_EQ(a.energy().input_work_J, b.energy().input_work_J);
  EXPECT_EQ(a.energy().dissipated_J, b.energy().dissipated_J);
  EXPECT_EQ(a.drum_angle_rad(), b.drum_angle_rad());
  // A different thread count: same physics to round-off.
  c.run.threads = 1;
  DemSimulation one = DemSimulation::FromRestart(c, dir / "mid.h5");
  one.Advance(0.02);
  double worst = 0.0;
  for (std::size_t i = 0; i < n; ++i) worst = std::max(worst, Norm(one.particles().position_m[i] - pa.position_m[i]));
  EXPECT_LT(worst, 1e-6);
}

// A contact model's own parameter goes from the config to the engine: velocity_decay friction
// with two decays (500 s/m, and 0: a constant mu_s) moves the bed differently.
TEST_F(DrumTest, ContactModelParametersReachTheEngine) {
  SimulationConfig c = SmallBed();
  c.contact.friction = "velocity_decay";
  auto positions = [&](double decay_s_m) {
    c.contact.model_parameters["friction_decay_s_m"] = decay_s_m;
    DemSimulation sim = DemSimulation::FromRestart(c, *settled_);
    sim.Advance(0.02);
    const auto p = sim.particles().position_m;
    return std::vector<Vec3>(p.begin(), p.end());
  };
  const std::vector<Vec3> a = positions(500.0), b = positions(0.0);
  ASSERT_EQ(a.size(), b.size());
  double moved = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) moved = std::max(moved, Norm(a[i] - b[i]));
  EXPECT_GT(moved, 1e-9);
}

TEST_F(DrumTest, BlowUpStopsWithStepParticleCauseAndSavesLastGoodState) {
  const fs::path dir = TempDir("blowup");
  SimulationConfig c = SmallBed();
  c.run.max_wall_overlap_ratio = 0.02;  // resting overlaps at the soft ring are about 1-2 % of R
  c.run.max_overlap_ratio = 0.02;
  DemSimulation sim = DemSimulation::FromRestart(c, *settled_);
  sim.SetOutputDirectory(dir);
  std::string msg;
  try {
    sim.Advance(0.5);
  } catch (const BlowUpError& e) {
    msg = e.what();
    EXPECT_EQ(e.cause(), BlowUpCause::kOverlap);
    EXPECT_GE(e.particle(), 0);
    EXPECT_GT(e.step(), 0);
  }
  ASSERT_FALSE(msg.empty()) << "no blow-up detected";
  EXPECT_NE(msg.find("DEM blow-up at step"), std::string::npos) << msg;
  EXPECT_NE(msg.find("overlap"), std::string::npos) << msg;
  EXPECT_NE(msg.find("last_good_state.h5"), std::string::npos) << msg;
  ASSERT_TRUE(fs::exists(dir / "last_good_state.h5"));
  DemSimulation again = DemSimulation::FromRestart(SmallBed(), dir / "last_good_state.h5");
  EXPECT_GE(again.step(), 0);
  EXPECT_EQ(again.particles().size(), 60u);
}

TEST_F(DrumTest, StlDrumAgreesWithAnalyticDrum) {
  const fs::path dir = TempDir("stl");
  const auto meshes = MakeDrumMeshes(0.25, 0.0127, 360);
  WriteStlAscii(dir / "ring.stl", meshes[0]);  // both STL flavours
  WriteStlBinary(dir / "back.stl", meshes[1]);
  WriteStlBinary(dir / "front.stl", meshes[2]);
  SimulationConfig analytic = SmallBed(60, 30.0);
  SimulationConfig stl = analytic;
  stl.drum.geometry = "stl";
  stl.drum.stl_files = {(dir / "ring.stl").string(), (dir / "back.stl").string(), (dir / "front.stl").string()};
  stl.drum.stl_materials = {"wood_sandpaper", "acrylic", "mesh"};
  DemSimulation a = DemSimulation::FromRestart(analytic, *settled_);
  DemSimulation b = DemSimulation::FromRestart(stl, *settled_);
  EXPECT_EQ(b.Geometry().walls.size(), 3u);
  EXPECT_EQ(b.Geometry().walls[0].name, "ring.stl");
  a.Advance(0.8);
  b.Advance(0.8);
  // A 60-particle bed avalanches chaotically: compare averages over the last 0.4 s and energies.
  const MechanicsSummary sa = a.Summary(), sb = b.Summary();
  std::printf("analytic: COM angle %.2f deg, input %.5e J, dissipated %.5e J; stl: %.2f deg, %.5e J, %.5e J\n",
              sa.centre_of_mass_angle_deg, sa.energy.input_work_J, sa.energy.Dissipated(), sb.centre_of_mass_angle_deg,
              sb.energy.input_work_J, sb.energy.Dissipated());
  // For scale: the same analytic run on 2 threads (round-off only) differs by 0.3 deg and 1.2 %
  // in input work; the 360-facet mesh lifts the bed about 2 deg higher (8 % more input work).
  EXPECT_NEAR(sb.centre_of_mass_angle_deg, sa.centre_of_mass_angle_deg, 3.0);
  EXPECT_NEAR(sb.energy.input_work_J / sa.energy.input_work_J, 1.0, 0.1);
  EXPECT_NEAR(sb.energy.Dissipated() / sa.energy.Dissipated(), 1.0, 0.1);
  EXPECT_LT(sb.energy.BalanceRelativeError(), 0.01);
  EXPECT_GT(sa.centre_of_mass_angle_deg, 10.0);  // the bed was lifted by the rotation
}

TEST(Stl, BadFilesGiveClearErrors) {
  const fs::path dir = TempDir("stl_errors");
  WriteFileAtomically(dir / "bad.stl", "solid x\n  facet normal 0 0 1\n    outer loop\n      vertex 0 0\n");
  std::string msg = Message([&] { ReadStl(dir / "bad.stl"); });
  EXPECT_NE(msg.find("bad.stl:4: expected three numbers after `vertex`"), std::string::npos) << msg;
  TriangleMesh m{"t", {{Vec3{0, 0, 0}, Vec3{1, 0, 0}, Vec3{0, 1, 0}}}};
  WriteStlBinary(dir / "ok.stl", m);
  std::string bytes = ReadFile(dir / "ok.stl");
  WriteFileAtomically(dir / "cut.stl", bytes.substr(0, bytes.size() - 10));
  msg = Message([&] { ReadStl(dir / "cut.stl"); });
  EXPECT_NE(msg.find("declares 1 triangles, which needs 134 bytes, but the file has 124"), std::string::npos) << msg;
  const TriangleMesh back = ReadStl(dir / "ok.stl", 2.0);
  ASSERT_EQ(back.triangles.size(), 1u);
  EXPECT_EQ(back.triangles[0][1].x, 2.0);
}

TEST_F(DrumTest, SnapshotsAndTimeSeriesAreWritten) {
  const fs::path dir = TempDir("output");
  SimulationConfig c = SmallBed();
  c.output.snapshot_interval_s = 0.02;
  DemSimulation sim = DemSimulation::FromRestart(c, *settled_);
  sim.SetOutputDirectory(dir);
  sim.SetSnapshotField("temperature", "K", [] { return std::vector<double>(60, 293.15); });
  sim.Advance(0.1);
  h5::File f = h5::File::OpenReadOnly(dir / "snapshots.h5");
  h5::Dims dims;
  const auto pos = f.ReadDoubles("particles/all/position/value", &dims);
  ASSERT_EQ(dims.size(), 3u);
  EXPECT_EQ(dims[0], 5u);
  EXPECT_EQ(dims[1], 60u);
  EXPECT_EQ(dims[2], 3u);
  EXPECT_EQ(pos[(4 * 60 + 7) * 3 + 1], sim.particles().position_m[7].y);
  const auto temp = f.ReadDoubles("particles/all/temperature/value", &dims);
  EXPECT_EQ(temp[0], 293.15);
  const auto times = f.ReadDoubles("particles/all/position/time");
  EXPECT_NEAR(times.back(), 0.1, 1e-12);
  // H5MD: the step of each row is an integer (i8), as docs/data-layout.md says.
  const auto steps = f.ReadInts("particles/all/position/step");
  ASSERT_EQ(steps.size(), 5u);
  EXPECT_EQ(steps[1] - steps[0], std::llround(0.02 / c.run.time_step_s));
  const std::string xdmf = ReadFile(dir / "snapshots.xdmf");
  EXPECT_NE(xdmf.find("CollectionType=\"Temporal\""), std::string::npos);
  EXPECT_NE(xdmf.find("TopologyType=\"Polyvertex\""), std::string::npos);
  // XDMF 3 (ParaView's default reader): row 4 of the [5, 60, 3] dataset selected inline.
  EXPECT_NE(xdmf.find("snapshots.h5:/particles/all/velocity/value|4 0 0:1 1 1:1 60 3:5 60 3"), std::string::npos);
  const std::string xdmf2 = ReadFile(dir / "snapshots_xdmf2.xmf");  // XDMF 2: HyperSlab items
  EXPECT_NE(xdmf2.find("<DataItem Dimensions=\"3 3\" Format=\"XML\">4 0 0 1 1 1 1 60 3</DataItem>"),
            std::string::npos);
  const std::string ts = ReadFile(dir / "timeseries.csv");
  EXPECT_EQ(std::count(ts.begin(), ts.end(), '\n'), 11);  // header + 10 rows
  EXPECT_EQ(ts.rfind("time_s,drum_angle_deg,kinetic_J", 0), 0u);
}

TEST(Observables, InclinedBedGivesItsAngle) {
  // Particles filling the region below the line y = -0.06 + tan(30 deg) x inside the drum.
  std::vector<Vec3> x;
  std::vector<double> r, m;
  const double rad = 0.003175, slope = std::tan(30.0 * std::numbers::pi / 180.0);
  for (double px = -0.12; px <= 0.12; px += 2 * rad)
    for (double py = -0.124; py <= 0.0; py += 2 * rad) {
      if (px * px + py * py > 0.121 * 0.121 || py > -0.06 + slope * px) continue;
      x.push_back({px, py, rad});
      r.push_back(rad);
      m.push_back(1e-3);
    }
  const std::vector<bool> flight(x.size(), false);
  const FlowObservables o = ComputeFlowObservables(x, r, m, flight, 1.0, 0.125, 9.81, 0.0);
  EXPECT_NEAR(o.dynamic_angle_of_repose_deg, 30.0, 2.0);
  EXPECT_GT(o.centre_of_mass_angle_deg, 5.0);
  EXPECT_NEAR(o.froude_number, 0.125 / 9.81, 1e-12);
  EXPECT_EQ(o.fraction_in_flight, 0.0);
  // Rotating the other way mirrors the bed: the angle keeps its sign convention.
  std::vector<Vec3> mirrored = x;
  for (auto& p : mirrored) p.x = -p.x;
  EXPECT_NEAR(ComputeFlowObservables(mirrored, r, m, flight, -1.0, 0.125, 9.81, 0.0).dynamic_angle_of_repose_deg, 30.0,
              2.0);
}

TEST(Observables, RegimeRules) {
  RegimeInputs in;
  in.centre_of_mass_angle_deg = 20.0;
  EXPECT_EQ(ClassifyRegime(in), "rolling");
  in.surface_curvature_deg = 20.0;
  EXPECT_EQ(ClassifyRegime(in), "cascading");
  in.fraction_in_flight = 0.3;
  EXPECT_EQ(ClassifyRegime(in), "cataracting");
  in.froude_number = 1.2;
  EXPECT_EQ(ClassifyRegime(in), "centrifuging");
  RegimeInputs slip;
  slip.centre_of_mass_angle_deg = 1.0;
  EXPECT_EQ(ClassifyRegime(slip), "slipping");
  RegimeInputs slump;
  slump.centre_of_mass_angle_deg = 20.0;
  slump.angle_of_repose_std_deg = 8.0;
  EXPECT_EQ(ClassifyRegime(slump), "slumping");
}

}  // namespace
}  // namespace drumlab::solver

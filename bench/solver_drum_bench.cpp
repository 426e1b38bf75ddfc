// The paper's drum (800 steel spheres, 55 rpm, dt 1e-5 s): fill and settle, then time the
// rotation and print particle-steps per second.
//
//   solver_drum_bench [--particles N] [--rpm R] [--time S] [--threads T] [--settled FILE]
//                     [--geometry analytic|stl] [--summary] [--set key=value]... [--out DIR]
//                     [--dump FILE] [--save FILE]
//   solver_drum_bench --write-stl DIR [--stl-mesh RING,SECTORS,BAND_M] [--set ...]  writes the drum as
//       ring.stl, back.stl, front.stl: RING facets round the ring, each disc in bands BAND_M wide of
//       SECTORS sectors (default: LIGGGHTS's fastest mesh of the same drum, see below)
//   solver_drum_bench --settled FILE --write-liggghts-data DATA [--set ...]  writes the settled bed
//       (filled and settled first when FILE does not exist) as a LIGGGHTS data file (atom_style
//       granular: id type diameter density x y z, and the velocities), so that LIGGGHTS times the
//       same bed without settling it again (bench/liggghts/in.drum -var data_file DATA)
// --settled FILE stores the settled bed on the first run and reuses it afterwards (any restart
// works, e.g. one written by --save: a developed flow for a short profile with --warmup 0).
// --save FILE writes the state at the end as a restart.
// --dump FILE writes the final positions, velocities, angular velocities, absorbed heat and the
// energy ledger as hex floats, one particle a line: two builds are bit-identical when the files are.
#include <cstdio>
#include <cstdlib>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "drumlab/core/progress.h"
#include "drumlab/solver/dem.h"
#include "drumlab/solver/stl.h"

namespace {

// The bed as a LIGGGHTS data file of atom_style granular (type 1: the deck's steel), in a box of
// the deck's size around the drum (bench/liggghts/in.drum: half-width R + 5 mm, z from -1 mm to
// the depth + 1 mm).
bool WriteLiggghtsData(const std::string& path, const drumlab::solver::SimulationConfig& c,
                       const drumlab::solver::DemSimulation& sim) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) {
    std::fprintf(stderr, "error: cannot write %s\n", path.c_str());
    return false;
  }
  const drumlab::solver::ParticleView p = sim.particles();
  const double half = 0.5 * c.drum.inner_diameter_m + 0.005;
  std::fprintf(f, "drumlab settled bed: %zu particles, drum %.17g m x %.17g m\n\n%zu atoms\n4 atom types\n\n", p.size(),
               c.drum.inner_diameter_m, c.drum.depth_m, p.size());
  std::fprintf(f, "%.17g %.17g xlo xhi\n%.17g %.17g ylo yhi\n%.17g %.17g zlo zhi\n\nAtoms\n\n", -half, half, -half, half,
               -0.001, c.drum.depth_m + 0.001);
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double r = p.radius_m[i];
    const double density = p.mass_kg[i] / (4.0 / 3.0 * std::numbers::pi * r * r * r);
    const drumlab::solver::Vec3 x = p.position_m[i];
    std::fprintf(f, "%zu 1 %.17g %.17g %.17g %.17g %.17g\n", i + 1, 2.0 * r, density, x.x, x.y, x.z);
  }
  std::fprintf(f, "\nVelocities\n\n");
  for (std::size_t i = 0; i < p.size(); ++i) {
    const drumlab::solver::Vec3 v = p.velocity_m_s[i], w = p.angular_velocity_rad_s[i];
    std::fprintf(f, "%zu %.17g %.17g %.17g %.17g %.17g %.17g\n", i + 1, v.x, v.y, v.z, w.x, w.y, w.z);
  }
  return std::fclose(f) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace drumlab::solver;
  SimulationConfig c;
  c.drum.rpm = 55.0;
  c.particles.count = 800;
  c.run.threads = 2;
  double time_s = 0.5;
  double warm_s = 0.2;
  std::string settled;
  bool summary = false;
  std::string out_dir;
  std::vector<std::string> sets;
  std::string write_stl;
  int stl_ring = 0, stl_sectors = 0;  // 0: the default mesh below
  double stl_band_m = 0.0;
  std::string dump;
  std::string save;
  std::string liggghts_data;
  double max_overlap = 0.0;  // 0: the config's limits
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    auto next = [&]() -> std::string {
      if (k + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++k];
    };
    if (a == "--particles") c.particles.count = std::stoi(next());
    else if (a == "--rpm") c.drum.rpm = std::stod(next());
    else if (a == "--time") time_s = std::stod(next());
    else if (a == "--warmup") warm_s = std::stod(next());
    else if (a == "--threads") c.run.threads = std::stoi(next());
    else if (a == "--settled") settled = next();
    else if (a == "--geometry") c.drum.geometry = next();
    else if (a == "--summary") summary = true;
    else if (a == "--out") out_dir = next();
    else if (a == "--set") sets.push_back(next());
    else if (a == "--write-stl") write_stl = next();
    else if (a == "--stl-mesh") {
      if (std::sscanf(next().c_str(), "%d,%d,%lf", &stl_ring, &stl_sectors, &stl_band_m) != 3 || stl_ring < 3 ||
          stl_sectors < 3 || !(stl_band_m > 0.0)) {
        std::fprintf(stderr, "--stl-mesh expects RING,SECTORS,BAND_M (e.g. 360,120,0.0125)\n");
        return 2;
      }
    }
    else if (a == "--dump") dump = next();
    else if (a == "--save") save = next();
    else if (a == "--write-liggghts-data") liggghts_data = next();
    else if (a == "--max-overlap") max_overlap = std::stod(next());
    else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 2;
    }
  }
  if (!sets.empty()) {
    // Overrides in the config syntax, applied on top of the options above.
    drumlab::config::Document doc = drumlab::config::Document::FromString(ToToml(c), "bench");
    doc.Override(sets);
    c = LoadSimulationConfig(doc);
  }
  // After the config's validation, which caps the limits at one radius: the settle of a large drum
  // needs more (bench/run_kernel_bench.sh), and the limit only decides when a run stops.
  if (max_overlap > 0.0) c.run.max_overlap_ratio = c.run.max_wall_overlap_ratio = max_overlap;
  if (!write_stl.empty()) {
    // The drum as ASCII STL (ring, back, front), e.g. for the LIGGGHTS deck.
    std::filesystem::create_directories(write_stl);
    // The default mesh is LIGGGHTS's fastest one of the same drum (bench/README.md, issue 26):
    // LIGGGHTS pays for every triangle near a particle, and every particle of a drum two grains
    // deep touches an end disc. The ring keeps the chord error of 360 facets on the paper's drum
    // (R (1 - cos(pi / N)) = 4.7 um, far below the overlaps), so N grows with sqrt(R). A flat disc
    // is exact with any triangles: two bands, and enough sectors that the polygon's inradius
    // covers every particle centre near the ring with half a radius to spare.
    const double radius = 0.5 * c.drum.inner_diameter_m, r_particle = 0.5 * c.particles.diameter_m;
    if (stl_ring == 0) {
      stl_ring = static_cast<int>(std::lround(360.0 * std::sqrt(radius / 0.125)));
      stl_sectors = std::max(18, static_cast<int>(std::ceil(std::numbers::pi / std::acos(1.0 - 0.5 * r_particle / radius))));
      stl_band_m = 0.5 * radius;
    }
    const auto meshes = MakeDrumMeshes(c.drum.inner_diameter_m, c.drum.depth_m, stl_ring, stl_sectors, stl_band_m);
    std::printf("drum mesh: %d ring facets, discs of %d sectors in bands of %g m\n", stl_ring, stl_sectors, stl_band_m);
    const char* names[3] = {"ring.stl", "back.stl", "front.stl"};
    for (int k = 0; k < 3; ++k) WriteStlAscii(std::filesystem::path(write_stl) / names[k], meshes[k]);
    return 0;
  }
  if (c.drum.geometry == "stl") {
    const auto dir = std::filesystem::temp_directory_path() / "drumlab_bench_stl";
    std::filesystem::create_directories(dir);
    const auto meshes = MakeDrumMeshes(c.drum.inner_diameter_m, c.drum.depth_m, 360);
    const char* names[3] = {"ring.stl", "back.stl", "front.stl"};
    for (int k = 0; k < 3; ++k) {
      WriteStlBinary(dir / names[k], meshes[k]);
      c.drum.stl_files.push_back((dir / names[k]).string());
    }
    c.drum.stl_materials = {c.drum.ring.material, c.drum.back_wall.material, c.drum.front_wall.material};
  }
  c.run.log_every_steps = 1000000000;
  drumlab::Progress::SetQuiet(true);
  spdlog::set_level(spdlog::level::info);  // the run header and the engine's thread choice
  try {
    DemSimulation sim = [&]() {
      if (!settled.empty() && std::filesystem::exists(settled)) return DemSimulation::FromRestart(c, settled);
      DemSimulation s(c);
      s.FillAndSettle();
      if (!settled.empty()) s.SaveRestart(settled);
      return s;
    }();
    if (!liggghts_data.empty()) return WriteLiggghtsData(liggghts_data, c, sim) ? 0 : 1;
    if (!out_dir.empty()) sim.SetOutputDirectory(out_dir);
    sim.Advance(warm_s);  // develop the flow before timing
    const MechanicsSummary before = sim.Summary();
    sim.Advance(time_s);
    const MechanicsSummary after = sim.Summary();
    const double steps = static_cast<double>(after.steps - before.steps);
    const double wall = after.wall_time_s - before.wall_time_s;
    const double rate = steps * after.particles / wall;
    std::printf("drumlab particles=%d rpm=%g dt=%g threads=%d geometry=%s steps=%.0f wall_s=%.3f "
                "particle_steps_per_s=%.4g contacts_per_particle=%.2f regime=%s\n",
                after.particles, c.drum.rpm, c.run.time_step_s, c.run.threads, c.drum.geometry.c_str(), steps, wall,
                rate, after.mean_contacts_per_particle, after.regime.c_str());
    std::printf("timing_s neighbour=%.3f forces=%.3f (pairs %.3f, walls+kick %.3f) integrate=%.3f output=%.3f\n",
                after.timing.neighbour_s, after.timing.forces_s, after.timing.pair_forces_s,
                after.timing.forces_s - after.timing.pair_forces_s, after.timing.integrate_s, after.timing.output_s);
    // The same phases over the timed window only (the line above counts from the first step).
    const TimingBreakdown& a = after.timing;
    const TimingBreakdown& b = before.timing;
    std::printf("timing_timed_s neighbour=%.3f pairs=%.3f walls+kick=%.3f kick+drift=%.3f total=%.3f\n",
                a.neighbour_s - b.neighbour_s, a.pair_forces_s - b.pair_forces_s,
                (a.forces_s - a.pair_forces_s) - (b.forces_s - b.pair_forces_s), a.integrate_s - b.integrate_s,
                a.total_s - b.total_s);
    if (!dump.empty()) {
      std::FILE* f = std::fopen(dump.c_str(), "w");
      if (f == nullptr) {
        std::fprintf(stderr, "error: cannot write %s\n", dump.c_str());
        return 1;
      }
      const ParticleView p = sim.particles();
      for (std::size_t i = 0; i < p.size(); ++i) {
        const Vec3 x = p.position_m[i], v = p.velocity_m_s[i], w = p.angular_velocity_rad_s[i];
        std::fprintf(f, "%zu %a %a %a %a %a %a %a %a %a %a\n", i, x.x, x.y, x.z, v.x, v.y, v.z, w.x, w.y, w.z,
                     p.dissipated_J[i]);
      }
      const EnergyLedger e = sim.energy();
      std::fprintf(f, "ledger %a %a %a %a %a", e.input_work_J, e.kinetic_J, e.potential_J, e.elastic_J,
                   e.initial_mechanical_J);
      for (double d : e.dissipated_J) std::fprintf(f, " %a", d);
      std::fprintf(f, "\nsteps %lld rebuilds %lld\n", static_cast<long long>(after.steps),
                   static_cast<long long>(after.neighbour_rebuilds));
      std::fclose(f);
    }
    if (!save.empty()) sim.SaveRestart(save);
    if (summary) std::printf("%s\n", ToJson(after).dump(2).c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}

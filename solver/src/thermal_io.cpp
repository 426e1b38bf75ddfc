// HDF5 form of stored thermal windows, curves and heat tallies (layout in docs/thermal.md).
#include "thermal_io.h"

#include <sstream>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "drumlab/core/errors.h"

namespace drumlab::solver {

std::string JoinLines(const std::vector<std::string>& names) {
  std::string s;
  for (std::size_t k = 0; k < names.size(); ++k) {
    if (k) s += '\n';
    s += names[k];
  }
  return s;
}

std::vector<std::string> SplitLines(const std::string& s, std::size_t expected) {
  std::vector<std::string> out;
  if (expected == 0) return out;
  std::stringstream in(s);
  std::string line;
  while (std::getline(in, line)) out.push_back(line);
  if (s.empty() || s.back() == '\n') out.push_back("");
  return out;
}

namespace {

[[noreturn]] void Bad(const h5::Group& g, const std::string& object, const std::string& what) {
  throw InputError(fmt::format("{}: {}/{}: {}", g.file(), g.path(), object, what));
}

std::vector<double> ReadExact(const h5::Group& g, const std::string& name, const h5::Dims& expected) {
  if (!g.Exists(name)) Bad(g, name, "missing dataset");
  h5::Dims dims;
  std::vector<double> v = g.ReadDoubles(name, &dims);
  if (dims != expected) {
    Bad(g, name, fmt::format("shape {}, expected {}", fmt::join(dims, "x"), fmt::join(expected, "x")));
  }
  return v;
}

std::vector<std::int64_t> ReadExactInts(const h5::Group& g, const std::string& name, const h5::Dims& expected) {
  if (!g.Exists(name)) Bad(g, name, "missing dataset");
  h5::Dims dims;
  std::vector<std::int64_t> v = g.ReadInts(name, &dims);
  if (dims != expected) Bad(g, name, "has an unexpected shape");
  return v;
}

// The optional /bed_frames group of a window (docs/thermal.md): absent in windows recorded
// without bed frames or before drumlab kept them.
void WriteBedFrames(h5::Group& group, const BedFrames& bed, std::size_t n) {
  h5::Group g = group.CreateGroup("bed_frames");
  const std::size_t nf = bed.frames();
  g.SetAttribute("frame_rate_hz", bed.frame_rate_hz);
  g.SetAttribute("frames", static_cast<std::int64_t>(nf));
  g.SetAttribute("axes", "x right, y up in the cross-section seen from the front (+z), drum axis at the origin; "
                         "axial_m: z from the back wall");
  g.WriteDoubles("time_s", bed.time_s, {nf}, "s");
  g.WriteFloats("position_m", bed.position_m, {nf, n, 2}, "m");
  g.WriteFloats("axial_m", bed.axial_m, {nf, n}, "m");
}

BedFrames ReadBedFrames(const h5::Group& group, std::size_t n) {
  BedFrames bed;
  if (!group.Exists("bed_frames")) return bed;
  const h5::Group g = group.OpenGroup("bed_frames");
  bed.frame_rate_hz = g.DoubleAttribute("frame_rate_hz");
  if (!(bed.frame_rate_hz >= 0.0)) Bad(g, "", "attribute frame_rate_hz must be >= 0");
  const std::int64_t nf64 = g.IntAttribute("frames");
  if (nf64 < 0) Bad(g, "", "attribute frames must be >= 0");
  const auto nf = static_cast<std::size_t>(nf64);
  bed.time_s = ReadExact(g, "time_s", {nf});
  h5::Dims dims;
  bed.position_m = g.ReadFloats("position_m", &dims);
  if (dims != h5::Dims{nf, n, 2}) Bad(g, "position_m", fmt::format("shape {}, expected {}x{}x2", fmt::join(dims, "x"), nf, n));
  bed.axial_m = g.ReadFloats("axial_m", &dims);
  if (dims != h5::Dims{nf, n}) Bad(g, "axial_m", fmt::format("shape {}, expected {}x{}", fmt::join(dims, "x"), nf, n));
  return bed;
}

}  // namespace

void WriteThermalWindow(h5::Group& group, const ThermalWindow& w) {
  const std::size_t n = w.particles();
  const std::size_t nb = w.blocks.size();
  group.SetAttribute("format", kThermalWindowFormat);
  group.SetAttribute("format_version", kThermalWindowVersion);
  group.SetAttribute("window_start_s", w.window_start_s);
  group.SetAttribute("block_s", w.block_s);
  group.SetAttribute("sample_interval_s", w.sample_interval_s);
  group.SetAttribute("frames_per_block", static_cast<std::int64_t>(w.frames_per_block));
  group.SetAttribute("particles", static_cast<std::int64_t>(n));
  group.SetAttribute("blocks", static_cast<std::int64_t>(nb));

  const ThermalGeometry& g = w.geometry;
  h5::Group particles = group.CreateGroup("particles");
  particles.WriteDoubles("radius_m", g.radius_m, {n}, "m");
  particles.WriteDoubles("mass_kg", g.mass_kg, {n}, "kg");
  std::vector<std::int64_t> mat(g.material.begin(), g.material.end());
  particles.WriteInts("material", mat, {n});

  h5::Group materials = group.CreateGroup("materials");
  const std::size_t nm = g.materials.size();
  std::vector<double> e(nm), er(nm), nu(nm), k(nm), c(nm);
  std::vector<std::string> names;
  for (std::size_t q = 0; q < nm; ++q) {
    e[q] = g.materials[q].youngs_modulus_Pa;
    er[q] = g.materials[q].youngs_modulus_real_Pa;
    nu[q] = g.materials[q].poisson_ratio;
    k[q] = g.materials[q].conductivity_W_mK;
    c[q] = g.materials[q].heat_capacity_J_kgK;
    names.push_back(g.materials[q].name);
  }
  materials.SetAttribute("names", JoinLines(names));
  materials.WriteDoubles("youngs_modulus_Pa", e, {nm}, "Pa");
  materials.WriteDoubles("youngs_modulus_real_Pa", er, {nm}, "Pa");
  materials.WriteDoubles("poisson_ratio", nu, {nm});
  materials.WriteDoubles("conductivity_W_mK", k, {nm}, "W/(m K)");
  materials.WriteDoubles("heat_capacity_J_kgK", c, {nm}, "J/(kg K)");

  h5::Group walls = group.CreateGroup("walls");
  std::vector<std::string> wall_names;
  std::vector<std::int64_t> wall_mat;
  for (const auto& wall : g.walls) {
    wall_names.push_back(wall.name);
    wall_mat.push_back(wall.material);
  }
  walls.SetAttribute("names", JoinLines(wall_names));
  walls.WriteInts("material", wall_mat, {wall_mat.size()});

  h5::Group blocks = group.CreateGroup("blocks");
  std::vector<double> covered(nb), wall_share(nb * kMechanisms), absorbed(nb * kMechanisms * kPartners * n),
      speed(nb * n), sqrt_speed(nb * n);
  std::vector<std::int64_t> offset(nb + 1, 0);
  std::vector<std::int64_t> ci, cj;
  std::vector<double> rg, rh;
  for (std::size_t b = 0; b < nb; ++b) {
    const ThermalWindow::Block& blk = w.blocks[b];
    covered[b] = blk.covered_s;
    for (int m = 0; m < kMechanisms; ++m) wall_share[b * kMechanisms + m] = blk.wall_share_J[m];
    for (int q = 0; q < kMechanisms * kPartners; ++q) {
      for (std::size_t p = 0; p < n; ++p) {
        absorbed[(b * kMechanisms * kPartners + q) * n + p] = p < blk.absorbed_J[q].size() ? blk.absorbed_J[q][p] : 0.0;
      }
    }
    for (std::size_t p = 0; p < n; ++p) {
      speed[b * n + p] = p < blk.mean_speed_m_s.size() ? blk.mean_speed_m_s[p] : 0.0;
      sqrt_speed[b * n + p] = p < blk.mean_sqrt_speed.size() ? blk.mean_sqrt_speed[p] : 0.0;
    }
    ci.insert(ci.end(), blk.i.begin(), blk.i.end());
    cj.insert(cj.end(), blk.j.begin(), blk.j.end());
    rg.insert(rg.end(), blk.rc_geometric_m.begin(), blk.rc_geometric_m.end());
    rh.insert(rh.end(), blk.rc_hertz_m.begin(), blk.rc_hertz_m.end());
    offset[b + 1] = static_cast<std::int64_t>(ci.size());
  }
  blocks.WriteDoubles("covered_s", covered, {nb}, "s");
  blocks.WriteDoubles("wall_share_J", wall_share, {nb, static_cast<std::size_t>(kMechanisms)}, "J");
  blocks.WriteDoubles("absorbed_J", absorbed, {nb, static_cast<std::size_t>(kMechanisms * kPartners), n}, "J");
  blocks.WriteDoubles("mean_speed_m_s", speed, {nb, n}, "m/s");
  blocks.WriteDoubles("mean_sqrt_speed", sqrt_speed, {nb, n}, "(m/s)^0.5");
  blocks.WriteInts("contact_offset", offset, {nb + 1});
  h5::Group contacts = group.CreateGroup("contacts");
  const std::size_t nc = ci.size();
  contacts.WriteInts("i", ci, {nc});
  contacts.WriteInts("j", cj, {nc});
  contacts.WriteDoubles("rc_geometric_m", rg, {nc}, "m");
  contacts.WriteDoubles("rc_hertz_m", rh, {nc}, "m");
  if (w.bed.frame_rate_hz > 0.0) WriteBedFrames(group, w.bed, n);
}

ThermalWindow ReadThermalWindow(const h5::Group& group) {
  if (!group.HasAttribute("format") || group.StringAttribute("format") != kThermalWindowFormat) {
    Bad(group, "", fmt::format("not a thermal window (attribute format != \"{}\")", kThermalWindowFormat));
  }
  const std::int64_t version = group.IntAttribute("format_version");
  if (version != kThermalWindowVersion) {
    Bad(group, "", fmt::format("format_version {}, expected {}", version, kThermalWindowVersion));
  }
  ThermalWindow w;
  w.window_start_s = group.DoubleAttribute("window_start_s");
  w.block_s = group.DoubleAttribute("block_s");
  w.sample_interval_s = group.DoubleAttribute("sample_interval_s");
  w.frames_per_block = static_cast<int>(group.IntAttribute("frames_per_block"));
  const std::int64_t n64 = group.IntAttribute("particles");
  const std::int64_t nb64 = group.IntAttribute("blocks");
  if (n64 < 1 || nb64 < 1) Bad(group, "", "particles and blocks must be positive");
  const auto n = static_cast<std::size_t>(n64);
  const auto nb = static_cast<std::size_t>(nb64);

  const h5::Group particles = group.OpenGroup("particles");
  w.geometry.radius_m = ReadExact(particles, "radius_m", {n});
  w.geometry.mass_kg = ReadExact(particles, "mass_kg", {n});
  for (std::int64_t m : ReadExactInts(particles, "material", {n})) w.geometry.material.push_back(static_cast<int>(m));

  const h5::Group materials = group.OpenGroup("materials");
  h5::Dims dims;
  const std::vector<double> e = materials.ReadDoubles("youngs_modulus_Pa", &dims);
  if (dims.size() != 1 || dims[0] == 0) Bad(materials, "youngs_modulus_Pa", "expected a non-empty vector");
  const std::size_t nm = dims[0];
  const std::vector<double> er = ReadExact(materials, "youngs_modulus_real_Pa", {nm});
  const std::vector<double> nu = ReadExact(materials, "poisson_ratio", {nm});
  const std::vector<double> k = ReadExact(materials, "conductivity_W_mK", {nm});
  const std::vector<double> c = ReadExact(materials, "heat_capacity_J_kgK", {nm});
  std::vector<std::string> names = SplitLines(materials.StringAttribute("names"), nm);
  if (names.size() != nm) Bad(materials, "", fmt::format("attribute names has {} lines, expected {}", names.size(), nm));
  for (std::size_t q = 0; q < nm; ++q) {
    w.geometry.materials.push_back({names[q], e[q], er[q], nu[q], k[q], c[q]});
  }
  for (int m : w.geometry.material) {
    if (m < 0 || static_cast<std::size_t>(m) >= nm) Bad(particles, "material", fmt::format("index {} out of range", m));
  }
  const h5::Group walls = group.OpenGroup("walls");
  const std::vector<std::int64_t> wall_mat = walls.ReadInts("material", &dims);
  const std::vector<std::string> wall_names = SplitLines(walls.StringAttribute("names"), wall_mat.size());
  if (wall_names.size() != wall_mat.size()) Bad(walls, "", "names and material differ in length");
  for (std::size_t q = 0; q < wall_mat.size(); ++q) {
    if (wall_mat[q] < 0 || static_cast<std::size_t>(wall_mat[q]) >= nm) Bad(walls, "material", "index out of range");
    w.geometry.walls.push_back({wall_names[q], static_cast<int>(wall_mat[q])});
  }

  const h5::Group blocks = group.OpenGroup("blocks");
  const std::vector<double> covered = ReadExact(blocks, "covered_s", {nb});
  const std::vector<double> wall_share = ReadExact(blocks, "wall_share_J", {nb, static_cast<std::size_t>(kMechanisms)});
  const std::vector<double> absorbed =
      ReadExact(blocks, "absorbed_J", {nb, static_cast<std::size_t>(kMechanisms * kPartners), n});
  const std::vector<double> speed = ReadExact(blocks, "mean_speed_m_s", {nb, n});
  const std::vector<double> sqrt_speed = ReadExact(blocks, "mean_sqrt_speed", {nb, n});
  const std::vector<std::int64_t> offset = ReadExactInts(blocks, "contact_offset", {nb + 1});
  const h5::Group contacts = group.OpenGroup("contacts");
  const std::size_t nc = static_cast<std::size_t>(offset.back());
  const std::vector<std::int64_t> ci = ReadExactInts(contacts, "i", {nc});
  const std::vector<std::int64_t> cj = ReadExactInts(contacts, "j", {nc});
  const std::vector<double> rg = ReadExact(contacts, "rc_geometric_m", {nc});
  const std::vector<double> rh = ReadExact(contacts, "rc_hertz_m", {nc});
  const auto nw = static_cast<std::int64_t>(w.geometry.walls.size());
  for (std::size_t b = 0; b < nb; ++b) {
    ThermalWindow::Block blk;
    blk.covered_s = covered[b];
    for (int m = 0; m < kMechanisms; ++m) blk.wall_share_J[m] = wall_share[b * kMechanisms + m];
    for (int q = 0; q < kMechanisms * kPartners; ++q) {
      blk.absorbed_J[q].resize(n);
      for (std::size_t p = 0; p < n; ++p) blk.absorbed_J[q][p] = absorbed[(b * kMechanisms * kPartners + q) * n + p];
    }
    blk.mean_speed_m_s.assign(speed.begin() + b * n, speed.begin() + (b + 1) * n);
    blk.mean_sqrt_speed.assign(sqrt_speed.begin() + b * n, sqrt_speed.begin() + (b + 1) * n);
    if (offset[b] > offset[b + 1] || offset[b] < 0) Bad(blocks, "contact_offset", "offsets must be non-decreasing");
    for (auto q = static_cast<std::size_t>(offset[b]); q < static_cast<std::size_t>(offset[b + 1]); ++q) {
      if (ci[q] < 0 || ci[q] >= n64 || cj[q] >= n64 || cj[q] < -nw) {
        Bad(contacts, "i/j", fmt::format("contact {} has an out-of-range index", q));
      }
      blk.i.push_back(static_cast<std::int32_t>(ci[q]));
      blk.j.push_back(static_cast<std::int32_t>(cj[q]));
      blk.rc_geometric_m.push_back(static_cast<float>(rg[q]));
      blk.rc_hertz_m.push_back(static_cast<float>(rh[q]));
    }
    w.blocks.push_back(std::move(blk));
  }
  w.bed = ReadBedFrames(group, n);
  return w;
}

void WriteThermalWindow(const std::filesystem::path& path, const ThermalWindow& window) {
  h5::WriteAtomically(path, [&](h5::File& file) {
    h5::Group g = file.CreateGroup("thermal_window");
    WriteThermalWindow(g, window);
  });
}

ThermalWindow ReadThermalWindow(const std::filesystem::path& path) {
  const h5::File file = h5::File::OpenReadOnly(path);
  // A window file, or the results.h5 of a replay/lumped run.
  for (const char* where : {"thermal_window", "thermal/window"}) {
    if (file.Exists(where)) return ReadThermalWindow(file.OpenGroup(where));
  }
  throw InputError(fmt::format("{}: no group /thermal_window or /thermal/window (not a stored thermal window)",
                               path.string()));
}

void WriteThermalCurve(h5::Group& g, const ThermalCurve& c, double lambda) {
  const std::size_t n = c.time_s.size();
  g.SetAttribute("mode", c.mode);
  g.SetAttribute("lambda", lambda);
  g.SetAttribute("initial_temperature_K", c.initial_temperature_K);
  g.SetAttribute("camera_gain", c.camera_gain);
  g.SetAttribute("heat_capacity_J_K", c.total_heat_capacity_J_K);
  g.WriteDoubles("time_s", c.time_s, {n}, "s");
  g.WriteDoubles("mean_rise_K", c.MeanRise(lambda), {n}, "K");
  g.WriteDoubles("measured_rise_K", c.MeasuredRise(lambda), {n}, "K");
  std::vector<double> sd(n);
  for (std::size_t k = 0; k < n; ++k) sd[k] = c.StdK(k, lambda);
  g.WriteDoubles("std_K", sd, {n}, "K");
  g.WriteDoubles("wall_rise_K", c.WallRise(lambda), {n}, "K");
  g.WriteDoubles("mean_rise_ambient_K", c.mean_rise_ambient_K, {n}, "K");
  g.WriteDoubles("mean_rise_source_K", c.mean_rise_source_K, {n}, "K");
  g.WriteDoubles("variance_ambient_K2", c.variance_ambient_K2, {n}, "K^2");
  g.WriteDoubles("variance_source_K2", c.variance_source_K2, {n}, "K^2");
  g.WriteDoubles("covariance_K2", c.covariance_K2, {n}, "K^2");
  g.WriteDoubles("wall_rise_ambient_K", c.wall_rise_ambient_K, {n}, "K");
  g.WriteDoubles("wall_rise_source_K", c.wall_rise_source_K, {n}, "K");
  if (!c.final_rise_source_K.empty()) {
    const std::size_t np = c.final_rise_source_K.size();
    g.WriteDoubles("final_temperature_K", c.FinalTemperatures_K(lambda), {np}, "K");
    g.WriteDoubles("final_rise_ambient_K", c.final_rise_ambient_K, {np}, "K");
    g.WriteDoubles("final_rise_source_K", c.final_rise_source_K, {np}, "K");
  }
  const HeatBalance b = c.Balance(lambda);
  h5::Group hb = g.CreateGroup("heat_balance");
  hb.SetAttribute("generated_absorbed_J", b.generated_absorbed_J);
  hb.SetAttribute("generated_wall_J", b.generated_wall_J);
  hb.SetAttribute("particles_to_walls_J", b.particles_to_walls_J);
  const std::vector<std::string> loss_keys = EffectLossKeys();
  for (std::size_t k = 0; k < loss_keys.size(); ++k) hb.SetAttribute(loss_keys[k], b.losses_J[k]);
  hb.SetAttribute("walls_to_room_J", b.walls_to_room_J);
  hb.SetAttribute("particle_energy_change_J", b.particle_energy_change_J);
  hb.SetAttribute("wall_energy_change_J", b.wall_energy_change_J);
  hb.SetAttribute("residual_J", b.Residual_J());
}

void WriteHeatTally(h5::Group& g, const HeatTally& t, double lambda) {
  g.SetAttribute("lambda", lambda);
  g.SetAttribute("covered_s", t.covered_s);
  std::vector<double> total(kMechanisms * kPartners);
  for (int k = 0; k < kMechanisms * kPartners; ++k) total[k] = lambda * t.generated_J[k];
  g.WriteDoubles("generated_J", total, {static_cast<std::size_t>(kMechanisms), static_cast<std::size_t>(kPartners)}, "J");
  g.SetAttribute("mechanisms", fmt::format("{}", fmt::join(kMechanismNames, "\n")));
  g.SetAttribute("partners", fmt::format("{}", fmt::join(kPartnerNames, "\n")));
  const std::size_t rows = t.series_time_s.size();
  if (rows > 0) {
    std::vector<double> series(rows * kMechanisms * kPartners);
    for (std::size_t r = 0; r < rows; ++r) {
      for (int k = 0; k < kMechanisms * kPartners; ++k) series[r * kMechanisms * kPartners + k] = lambda * t.series_generated_J[r][k];
    }
    g.WriteDoubles("series_time_s", t.series_time_s, {rows}, "s");
    g.WriteDoubles("series_generated_J", series,
                   {rows, static_cast<std::size_t>(kMechanisms), static_cast<std::size_t>(kPartners)}, "J");
  }
}

// ---- restart state (lossless: the fields themselves, not the curve at lambda) ---------------------

namespace {

void WriteBalance(h5::Group& g, const HeatBalance& b) {
  g.SetAttribute("generated_absorbed_J", b.generated_absorbed_J);
  g.SetAttribute("generated_wall_J", b.generated_wall_J);
  g.SetAttribute("particles_to_walls_J", b.particles_to_walls_J);
  g.SetAttribute("losses_J", std::span<const double>(b.losses_J));
  g.SetAttribute("walls_to_room_J", b.walls_to_room_J);
  g.SetAttribute("particle_energy_change_J", b.particle_energy_change_J);
  g.SetAttribute("wall_energy_change_J", b.wall_energy_change_J);
  g.SetAttribute("wall_node", static_cast<std::int64_t>(b.wall_node));
}

template <std::size_t N>
void ReadArray(const h5::Group& g, const std::string& name, std::array<double, N>& out) {
  const std::vector<double> v = g.DoublesAttribute(name);
  if (v.size() != N) Bad(g, name, fmt::format("{} values, expected {}", v.size(), N));
  std::copy(v.begin(), v.end(), out.begin());
}

HeatBalance ReadBalance(const h5::Group& g) {
  HeatBalance b;
  b.generated_absorbed_J = g.DoubleAttribute("generated_absorbed_J");
  b.generated_wall_J = g.DoubleAttribute("generated_wall_J");
  b.particles_to_walls_J = g.DoubleAttribute("particles_to_walls_J");
  ReadArray(g, "losses_J", b.losses_J);
  b.walls_to_room_J = g.DoubleAttribute("walls_to_room_J");
  b.particle_energy_change_J = g.DoubleAttribute("particle_energy_change_J");
  b.wall_energy_change_J = g.DoubleAttribute("wall_energy_change_J");
  b.wall_node = g.IntAttribute("wall_node") != 0;
  return b;
}

// The vector members of ThermalCurve that grow by one entry per output row.
constexpr std::array<std::pair<const char*, std::vector<double> ThermalCurve::*>, 10> kCurveSeries{{
    {"time_s", &ThermalCurve::time_s},
    {"mean_rise_ambient_K", &ThermalCurve::mean_rise_ambient_K},
    {"mean_rise_source_K", &ThermalCurve::mean_rise_source_K},
    {"variance_ambient_K2", &ThermalCurve::variance_ambient_K2},
    {"variance_source_K2", &ThermalCurve::variance_source_K2},
    {"covariance_K2", &ThermalCurve::covariance_K2},
    {"wall_rise_ambient_K", &ThermalCurve::wall_rise_ambient_K},
    {"wall_rise_source_K", &ThermalCurve::wall_rise_source_K},
    {"final_rise_ambient_K", &ThermalCurve::final_rise_ambient_K},
    {"final_rise_source_K", &ThermalCurve::final_rise_source_K},
}};

void WriteCurveState(h5::Group& g, const ThermalCurve& c) {
  g.SetAttribute("mode", c.mode);
  g.SetAttribute("initial_temperature_K", c.initial_temperature_K);
  g.SetAttribute("camera_gain", c.camera_gain);
  g.SetAttribute("total_heat_capacity_J_K", c.total_heat_capacity_J_K);
  g.SetAttribute("thermal_steps", static_cast<std::int64_t>(c.thermal_steps));
  for (const auto& [name, member] : kCurveSeries) g.WriteDoubles(name, c.*member, {(c.*member).size()});
  h5::Group a = g.CreateGroup("ambient");
  WriteBalance(a, c.ambient);
  h5::Group s = g.CreateGroup("source");
  WriteBalance(s, c.source);
}

ThermalCurve ReadCurveState(const h5::Group& g) {
  ThermalCurve c;
  c.mode = g.StringAttribute("mode");
  c.initial_temperature_K = g.DoubleAttribute("initial_temperature_K");
  c.camera_gain = g.DoubleAttribute("camera_gain");
  c.total_heat_capacity_J_K = g.DoubleAttribute("total_heat_capacity_J_K");
  c.thermal_steps = static_cast<int>(g.IntAttribute("thermal_steps"));
  for (const auto& [name, member] : kCurveSeries) c.*member = g.ReadDoubles(name);
  for (std::size_t k = 1; k < 8; ++k) {  // the per-row series share their length
    if ((c.*kCurveSeries[k].second).size() != c.time_s.size()) Bad(g, kCurveSeries[k].first, "length differs from time_s");
  }
  c.ambient = ReadBalance(g.OpenGroup("ambient"));
  c.source = ReadBalance(g.OpenGroup("source"));
  return c;
}

}  // namespace

void ThermalNetwork::SaveState(h5::Group& g) const {
  g.SetAttribute("time_s", time_s_);
  g.SetAttribute("steps", static_cast<std::int64_t>(steps_));
  for (const auto& [name, part] : {std::pair{"ambient", &ambient_}, std::pair{"source", &source_}}) {
    h5::Group p = g.CreateGroup(name);
    p.WriteDoubles("rise_K", part->rise, {part->rise.size()}, "K");
    p.WriteDoubles("initial_K", part->initial, {part->initial.size()}, "K");
    p.SetAttribute("wall_rise_K", part->wall_rise);
    p.SetAttribute("wall_initial_K", part->wall_initial);
    h5::Group b = p.CreateGroup("balance");
    WriteBalance(b, part->balance);
  }
}

void ThermalNetwork::LoadState(const h5::Group& g) {
  const std::size_t n = capacity_.size();
  time_s_ = g.DoubleAttribute("time_s");
  steps_ = static_cast<int>(g.IntAttribute("steps"));
  for (const auto& [name, part] : {std::pair{"ambient", &ambient_}, std::pair{"source", &source_}}) {
    const h5::Group p = g.OpenGroup(name);
    part->rise = ReadExact(p, "rise_K", {n});
    part->initial = ReadExact(p, "initial_K", {n});
    part->wall_rise = p.DoubleAttribute("wall_rise_K");
    part->wall_initial = p.DoubleAttribute("wall_initial_K");
    part->balance = ReadBalance(p.OpenGroup("balance"));
  }
}

void DirectThermal::SaveState(h5::Group& g) const {
  g.SetAttribute("next_output_s", next_output_s_);
  h5::Group net = g.CreateGroup("network");
  network_.SaveState(net);
  h5::Group curve = g.CreateGroup("curve");
  WriteCurveState(curve, curve_);
}

void DirectThermal::LoadState(const h5::Group& g) {
  next_output_s_ = g.DoubleAttribute("next_output_s");
  network_.LoadState(g.OpenGroup("network"));
  curve_ = ReadCurveState(g.OpenGroup("curve"));
}

void HeatTally::SaveState(h5::Group& g) const {
  constexpr std::size_t kCells = kMechanisms * kPartners;
  g.SetAttribute("generated_J", std::span<const double>(generated_J));
  g.SetAttribute("absorbed_J", std::span<const double>(absorbed_J));
  g.SetAttribute("wall_share_J", std::span<const double>(wall_share_J));
  g.SetAttribute("covered_s", covered_s);
  g.SetAttribute("interval_s", interval_s);
  g.SetAttribute("pending_J", std::span<const double>(pending_));
  g.SetAttribute("pending_s", pending_s_);
  const std::size_t rows = series_time_s.size();
  std::vector<double> series;
  series.reserve(rows * kCells);
  for (const auto& row : series_generated_J) series.insert(series.end(), row.begin(), row.end());
  g.WriteDoubles("series_time_s", series_time_s, {rows}, "s");
  g.WriteDoubles("series_generated_J", series, {rows, kCells}, "J");
}

void HeatTally::LoadState(const h5::Group& g) {
  constexpr std::size_t kCells = kMechanisms * kPartners;
  ReadArray(g, "generated_J", generated_J);
  ReadArray(g, "absorbed_J", absorbed_J);
  ReadArray(g, "wall_share_J", wall_share_J);
  covered_s = g.DoubleAttribute("covered_s");
  interval_s = g.DoubleAttribute("interval_s");
  ReadArray(g, "pending_J", pending_);
  pending_s_ = g.DoubleAttribute("pending_s");
  series_time_s = g.ReadDoubles("series_time_s");
  const std::size_t rows = series_time_s.size();
  const std::vector<double> series = ReadExact(g, "series_generated_J", {rows, kCells});
  series_generated_J.assign(rows, {});
  for (std::size_t r = 0; r < rows; ++r)
    std::copy(series.begin() + static_cast<std::ptrdiff_t>(r * kCells),
              series.begin() + static_cast<std::ptrdiff_t>((r + 1) * kCells), series_generated_J[r].begin());
}

void WindowRecorder::SaveState(h5::Group& g) const {
  const std::size_t n = speed_sum_.size();
  g.SetAttribute("frames_in_block", static_cast<std::int64_t>(frames_in_block_));
  g.SetAttribute("window_start_s", window_.window_start_s);
  g.SetAttribute("covered_s", covered_s_);
  g.SetAttribute("wall_share_J", std::span<const double>(wall_share_sum_));
  // The window file form holds whole blocks only, and needs one; the bed frames, which may come
  // before the first block closes, go with it or on their own.
  if (!window_.blocks.empty()) {
    h5::Group w = g.CreateGroup("window");
    WriteThermalWindow(w, window_);
  } else if (window_.bed.frame_rate_hz > 0.0) {
    WriteBedFrames(g, window_.bed, n);
  }
  std::vector<std::int64_t> keys;
  std::vector<double> geo, hertz;
  for (const Entry& e : entries_) {
    keys.push_back(static_cast<std::int64_t>(e.key));
    geo.push_back(e.rc_geometric);
    hertz.push_back(e.rc_hertz);
  }
  g.WriteInts("entry_key", keys, {keys.size()});
  g.WriteDoubles("entry_rc_geometric_m", geo, {geo.size()}, "m");
  g.WriteDoubles("entry_rc_hertz_m", hertz, {hertz.size()}, "m");
  std::vector<double> absorbed;
  absorbed.reserve(absorbed_sum_.size() * n);
  for (const auto& a : absorbed_sum_) absorbed.insert(absorbed.end(), a.begin(), a.end());
  g.WriteDoubles("absorbed_J", absorbed, {absorbed_sum_.size(), n}, "J");
  g.WriteDoubles("speed_sum_m_s", speed_sum_, {n}, "m/s");
  g.WriteDoubles("sqrt_speed_sum", sqrt_sum_, {n});
}

void WindowRecorder::LoadState(const h5::Group& g) {
  const std::size_t n = speed_sum_.size();
  const double rate = window_.bed.frame_rate_hz;
  frames_in_block_ = static_cast<int>(g.IntAttribute("frames_in_block"));
  covered_s_ = g.DoubleAttribute("covered_s");
  ReadArray(g, "wall_share_J", wall_share_sum_);
  window_.blocks.clear();
  if (g.Exists("window")) {
    ThermalWindow w = ReadThermalWindow(g.OpenGroup("window"));
    if (w.particles() != n || w.frames_per_block != window_.frames_per_block)
      Bad(g, "window", "recorded with another particle count or block length");
    window_.blocks = std::move(w.blocks);
    window_.bed = std::move(w.bed);
  } else {
    window_.bed = ReadBedFrames(g, n);
  }
  if (window_.bed.frame_rate_hz != rate)
    Bad(g, "bed_frames", fmt::format("bed frames kept at {} Hz, this recorder keeps them at {} Hz", window_.bed.frame_rate_hz, rate));
  window_.window_start_s = g.DoubleAttribute("window_start_s");
  const std::vector<std::int64_t> keys = g.ReadInts("entry_key");
  const std::vector<double> geo = ReadExact(g, "entry_rc_geometric_m", {keys.size()});
  const std::vector<double> hertz = ReadExact(g, "entry_rc_hertz_m", {keys.size()});
  entries_.clear();
  for (std::size_t k = 0; k < keys.size(); ++k)
    entries_.push_back({static_cast<std::uint64_t>(keys[k]), static_cast<float>(geo[k]), static_cast<float>(hertz[k])});
  const std::vector<double> absorbed = ReadExact(g, "absorbed_J", {absorbed_sum_.size(), n});
  for (std::size_t k = 0; k < absorbed_sum_.size(); ++k)
    absorbed_sum_[k].assign(absorbed.begin() + static_cast<std::ptrdiff_t>(k * n),
                            absorbed.begin() + static_cast<std::ptrdiff_t>((k + 1) * n));
  speed_sum_ = ReadExact(g, "speed_sum_m_s", {n});
  sqrt_sum_ = ReadExact(g, "sqrt_speed_sum", {n});
}

}  // namespace drumlab::solver

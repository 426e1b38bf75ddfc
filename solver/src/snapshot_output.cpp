#include <algorithm>

#include <fmt/format.h>

#include "dem_output.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"

namespace drumlab::solver::internal {
namespace {

std::vector<double> Flatten(const std::vector<Vec3>& v) {
  std::vector<double> out;
  out.reserve(3 * v.size());
  for (const auto& a : v) {
    out.push_back(a.x);
    out.push_back(a.y);
    out.push_back(a.z);
  }
  return out;
}

std::vector<Vec3> Unflatten(const std::vector<double>& d) {
  std::vector<Vec3> out(d.size() / 3);
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = {d[3 * i], d[3 * i + 1], d[3 * i + 2]};
  return out;
}

template <class T>
std::vector<std::int64_t> ToInts(const std::vector<T>& v) {
  return std::vector<std::int64_t>(v.begin(), v.end());
}

}  // namespace

SnapshotWriter::SnapshotWriter(const std::filesystem::path& h5_path, const EngineState& state)
    : path_(h5_path), remove_{h5_path}, file_(h5::File::Create(h5_path)), n_(state.x.size()) {
  h5::Group h5md = file_.CreateGroup("h5md");
  h5md.SetAttribute("version", "1.1");
  h5md.SetAttribute("creator", "drumlab");
  h5::Group all = file_.CreateGroup("particles/all");
  all.WriteDoubles("radius", state.radius, {n_}, "m");
  all.WriteInts("material", ToInts(state.material), {n_});
  file_.Flush();
  remove_.armed = false;
}

SnapshotWriter::SnapshotWriter(const std::filesystem::path& h5_path, std::size_t keep)
    : path_(h5_path), remove_{h5_path, false}, file_(h5::File::OpenReadWrite(h5_path)) {
  h5::Group all = file_.OpenGroup("particles/all");
  n_ = all.ReadDoubles("radius").size();
  for (const std::string& name : all.Children()) {
    if (name == "radius" || name == "material") continue;
    h5::Group g = all.OpenGroup(name);
    Series s;
    s.name = name;
    s.value = std::make_unique<h5::AppendableDataset>(g.OpenAppendable("value"));
    s.step = std::make_unique<h5::AppendableDataset>(g.OpenAppendable("step", h5::Element::kInt64));
    s.time = std::make_unique<h5::AppendableDataset>(g.OpenAppendable("time"));
    if (s.value->rows() < keep || s.step->rows() < keep || s.time->rows() < keep) {
      throw InputError(fmt::format("{}: {} holds {} snapshots, the restart counts {}", h5_path.string(), name,
                                   s.value->rows(), keep));
    }
    for (auto* d : {s.value.get(), s.step.get(), s.time.get()}) d->Truncate(keep);
    s.components = s.value->row_dims().size() == 2 ? 3 : 1;
    if (times_.empty()) {
      const std::vector<double> t = g.ReadDoubles("time");
      times_.assign(t.begin(), t.end());
    }
    resumed_.push_back(std::move(s));
  }
  file_.Flush();
}

SnapshotWriter::RemoveUnlessDone::~RemoveUnlessDone() {
  if (!armed) return;
  std::error_code ec;
  std::filesystem::remove(h5_path, ec);
  for (XdmfDialect d : {XdmfDialect::kXdmf3, XdmfDialect::kXdmf2}) std::filesystem::remove(XdmfPath(h5_path, d), ec);
}

std::filesystem::path SnapshotWriter::XdmfPath(const std::filesystem::path& h5_path, XdmfDialect dialect) {
  std::filesystem::path p = h5_path;
  if (dialect == XdmfDialect::kXdmf3) return p.replace_extension(".xdmf");
  return p.replace_filename(p.stem().string() + "_xdmf2.xmf");
}

void SnapshotWriter::Write(std::int64_t step, double time_s, const std::vector<Field>& fields) {
  remove_.armed = true;  // until this snapshot is on disk
  if (series_.empty() && !resumed_.empty()) {
    for (const auto& f : fields) {
      auto it = std::find_if(resumed_.begin(), resumed_.end(), [&](const Series& s) { return s.name == f.name; });
      if (it == resumed_.end())
        throw RuntimeFailure(fmt::format("{}: the continued file has no snapshot field {}", path_.string(), f.name));
      series_.push_back(std::move(*it));
      resumed_.erase(it);
    }
    if (!resumed_.empty())
      throw RuntimeFailure(fmt::format("{}: the continued file has a snapshot field {} this run does not write",
                                       path_.string(), resumed_.front().name));
  }
  if (series_.empty()) {
    h5::Group all = file_.OpenGroup("particles/all");
    for (const auto& f : fields) {
      const int comps = f.values.size() == 3 * n_ ? 3 : 1;
      h5::Group g = all.CreateGroup(f.name);
      h5::Dims row = comps == 3 ? h5::Dims{n_, 3} : h5::Dims{n_};
      Series s;
      s.name = f.name;
      s.components = comps;
      s.value = std::make_unique<h5::AppendableDataset>(g.CreateAppendable("value", row, f.unit, 1));
      s.step = std::make_unique<h5::AppendableDataset>(g.CreateAppendable("step", {}, {}, 256, h5::Element::kInt64));
      s.time = std::make_unique<h5::AppendableDataset>(g.CreateAppendable("time", {}, "s", 256));
      series_.push_back(std::move(s));
    }
  }
  if (fields.size() != series_.size()) {
    throw RuntimeFailure(fmt::format("{}: snapshot has {} fields, the file was started with {}", path_.string(),
                                     fields.size(), series_.size()));
  }
  for (std::size_t k = 0; k < fields.size(); ++k) {
    Series& s = series_[k];
    if (fields[k].values.size() != n_ * static_cast<std::size_t>(s.components)) {
      throw RuntimeFailure(fmt::format("{}: snapshot field {} has {} values, expected {}", path_.string(),
                                       fields[k].name, fields[k].values.size(), n_ * s.components));
    }
    s.value->Append(fields[k].values);
    s.step->Append(std::span<const std::int64_t>(&step, 1));
    s.time->Append(std::span<const double>(&time_s, 1));
  }
  file_.Flush();
  times_.push_back(time_s);
  WriteXdmf(XdmfDialect::kXdmf3);
  WriteXdmf(XdmfDialect::kXdmf2);
  remove_.armed = false;
}

void SnapshotWriter::WriteXdmf(XdmfDialect dialect) const {
  const std::string h5name = path_.filename().string();
  const std::size_t t = times_.size();
  std::string x = fmt::format(
      "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"{}\">\n<Domain>\n"
      "<Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n",
      dialect == XdmfDialect::kXdmf3 ? "3.0" : "2.0");
  // Row k of a [T, N] or [T, N, 3] dataset: start, stride and count per dimension.
  auto row = [&](std::size_t k, const Series& s) {
    const std::string dims = s.components == 3 ? fmt::format("{} 3", n_) : fmt::format("{}", n_);
    const std::string full = s.components == 3 ? fmt::format("{} {} 3", t, n_) : fmt::format("{} {}", t, n_);
    const std::string start = s.components == 3 ? fmt::format("{} 0 0", k) : fmt::format("{} 0", k);
    const std::string stride = s.components == 3 ? "1 1 1" : "1 1";
    const std::string count = s.components == 3 ? fmt::format("1 {} 3", n_) : fmt::format("1 {}", n_);
    const std::string dataset = fmt::format("{}:/particles/all/{}/value", h5name, s.name);
    if (dialect == XdmfDialect::kXdmf3) {
      return fmt::format("<DataItem Dimensions=\"{}\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">"
                         "{}|{}:{}:{}:{}</DataItem>\n",
                         dims, dataset, start, stride, count, full);
    }
    return fmt::format(
        "<DataItem ItemType=\"HyperSlab\" Dimensions=\"{}\" Type=\"HyperSlab\">\n"
        "<DataItem Dimensions=\"3 {}\" Format=\"XML\">{} {} {}</DataItem>\n"
        "<DataItem Dimensions=\"{}\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">{}</DataItem>\n"
        "</DataItem>\n",
        dims, s.components == 3 ? 3 : 2, start, stride, count, full, dataset);
  };
  for (std::size_t k = 0; k < t; ++k) {
    x += fmt::format("<Grid Name=\"step{}\" GridType=\"Uniform\">\n<Time Value=\"{:.9g}\"/>\n", k, times_[k]);
    x += fmt::format("<Topology TopologyType=\"Polyvertex\" NumberOfElements=\"{}\" NodesPerElement=\"1\"/>\n", n_);
    for (const auto& s : series_) {
      if (s.name != "position") continue;
      x += "<Geometry GeometryType=\"XYZ\">\n" + row(k, s) + "</Geometry>\n";
    }
    for (const auto& s : series_) {
      if (s.name == "position") continue;
      x += fmt::format("<Attribute Name=\"{}\" AttributeType=\"{}\" Center=\"Node\">\n", s.name,
                       s.components == 3 ? "Vector" : "Scalar");
      x += row(k, s) + "</Attribute>\n";
    }
    x += fmt::format(
        "<Attribute Name=\"radius\" AttributeType=\"Scalar\" Center=\"Node\">\n<DataItem Dimensions=\"{}\" "
        "NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">{}:/particles/all/radius</DataItem>\n</Attribute>\n",
        n_, h5name);
    x += "</Grid>\n";
  }
  x += "</Grid>\n</Domain>\n</Xdmf>\n";
  WriteFileAtomically(XdmfPath(path_, dialect), x);
}

// ---- restart -------------------------------------------------------------------------------------

void WriteEngineState(h5::Group& g, const EngineState& s) {
  const std::size_t n = s.x.size();
  const std::size_t np = s.pair_i.size();
  g.SetAttribute("step", static_cast<std::int64_t>(s.step));
  g.SetAttribute("time_s", s.time_s);
  g.SetAttribute("wall_angle_rad", s.wall_angle_rad);
  g.SetAttribute("wall_omega_rad_s", s.wall_omega_rad_s);
  g.SetAttribute("rebuilds", static_cast<std::int64_t>(s.rebuilds));
  g.SetAttribute("input_work_J", s.input_work_J);
  g.SetAttribute("initial_mechanical_J", s.initial_mechanical_J);
  g.SetAttribute("dissipated_total_J", std::span<const double>(s.dissipated_total_J));
  g.SetAttribute("wall_share_J", std::span<const double>(s.wall_share_J));
  g.SetAttribute("frame_start_time_s", s.frame_start_time_s);
  g.SetAttribute("max_overlap_ratio", s.max_overlap_ratio);
  g.SetAttribute("max_wall_overlap_ratio", s.max_wall_overlap_ratio);
  g.WriteDoubles("position", Flatten(s.x), {n, 3}, "m");
  g.WriteDoubles("velocity", Flatten(s.v), {n, 3}, "m/s");
  g.WriteDoubles("angular_velocity", Flatten(s.w), {n, 3}, "rad/s");
  g.WriteDoubles("force", Flatten(s.f), {n, 3}, "N");
  g.WriteDoubles("torque", Flatten(s.t), {n, 3}, "N m");
  g.WriteDoubles("radius", s.radius, {n}, "m");
  g.WriteDoubles("mass", s.mass, {n}, "kg");
  g.WriteDoubles("inertia", s.inertia, {n}, "kg m2");
  g.WriteInts("material", ToInts(s.material), {n});
  g.WriteDoubles("dissipated", s.dissipated_J, {n}, "J");
  g.WriteInts("pair_i", ToInts(s.pair_i), {np});
  g.WriteInts("pair_j", ToInts(s.pair_j), {np});
  auto write_history = [&](const std::string& prefix, const std::vector<ContactHistory>& h) {
    std::vector<Vec3> ft(h.size());
    std::vector<double> ov(h.size());
    std::vector<double> en(h.size());
    std::vector<std::int64_t> sl(h.size());
    for (std::size_t k = 0; k < h.size(); ++k) {
      ft[k] = h[k].tangential_force_N;
      ov[k] = h[k].overlap_m;
      en[k] = h[k].tangential_energy_J;
      sl[k] = h[k].sliding;
    }
    g.WriteDoubles(prefix + "_tangential_energy", en, {h.size()}, "J");
    g.WriteDoubles(prefix + "_tangential_force", Flatten(ft), {h.size(), 3}, "N");
    g.WriteDoubles(prefix + "_overlap", ov, {h.size()}, "m");
    g.WriteInts(prefix + "_sliding", sl, {h.size()});
  };
  write_history("pair", s.pair_history);
  g.WriteDoubles("x_ref", Flatten(s.x_ref), {s.x_ref.size(), 3}, "m");
  g.WriteDoubles("x_ref_wall", Flatten(s.x_ref_wall), {s.x_ref_wall.size(), 3}, "m");
  g.WriteInts("wall_key", s.wall_key, {s.wall_key.size()});
  write_history("wall", s.wall_history);
  g.WriteInts("mesh_candidates_offset", ToInts(s.mesh_candidates_offset), {s.mesh_candidates_offset.size()});
  g.WriteInts("mesh_candidates", ToInts(s.mesh_candidates), {s.mesh_candidates.size()});
  g.WriteInts("order", ToInts(s.order), {s.order.size()});
  std::vector<double> heat;
  for (const auto& h : s.heat_J) heat.insert(heat.end(), h.begin(), h.end());
  g.WriteDoubles("frame_heat", heat, {s.heat_J.size(), n}, "J");
}

EngineState ReadEngineState(const h5::Group& g) {
  EngineState s;
  s.step = g.IntAttribute("step");
  s.time_s = g.DoubleAttribute("time_s");
  s.wall_angle_rad = g.DoubleAttribute("wall_angle_rad");
  s.wall_omega_rad_s = g.DoubleAttribute("wall_omega_rad_s");
  s.rebuilds = g.IntAttribute("rebuilds");
  s.input_work_J = g.DoubleAttribute("input_work_J");
  s.initial_mechanical_J = g.DoubleAttribute("initial_mechanical_J");
  const auto dis = g.DoublesAttribute("dissipated_total_J");
  const auto ws = g.DoublesAttribute("wall_share_J");
  if (dis.size() != s.dissipated_total_J.size() || ws.size() != s.wall_share_J.size())
    throw InputError(fmt::format("{}: {}: dissipated_total_J/wall_share_J attributes have the wrong length", g.file(),
                                 g.path()));
  std::copy(dis.begin(), dis.end(), s.dissipated_total_J.begin());
  std::copy(ws.begin(), ws.end(), s.wall_share_J.begin());
  s.frame_start_time_s = g.DoubleAttribute("frame_start_time_s");
  s.max_overlap_ratio = g.DoubleAttribute("max_overlap_ratio");
  s.max_wall_overlap_ratio = g.DoubleAttribute("max_wall_overlap_ratio");
  s.x = Unflatten(g.ReadDoubles("position"));
  const std::size_t n = s.x.size();
  auto check = [&](const std::string& name, std::size_t got, std::size_t want) {
    if (got != want)
      throw InputError(fmt::format("{}: {}/{} has {} entries, expected {} (restart file from another run?)", g.file(),
                                   g.path(), name, got, want));
  };
  s.v = Unflatten(g.ReadDoubles("velocity"));
  s.w = Unflatten(g.ReadDoubles("angular_velocity"));
  s.f = Unflatten(g.ReadDoubles("force"));
  s.t = Unflatten(g.ReadDoubles("torque"));
  s.radius = g.ReadDoubles("radius");
  s.mass = g.ReadDoubles("mass");
  s.inertia = g.ReadDoubles("inertia");
  for (auto v : g.ReadInts("material")) s.material.push_back(static_cast<int>(v));
  s.dissipated_J = g.ReadDoubles("dissipated");
  check("velocity", s.v.size(), n);
  check("angular_velocity", s.w.size(), n);
  check("force", s.f.size(), n);
  check("torque", s.t.size(), n);
  check("radius", s.radius.size(), n);
  check("mass", s.mass.size(), n);
  check("inertia", s.inertia.size(), n);
  check("material", s.material.size(), n);
  check("dissipated", s.dissipated_J.size(), n);
  for (auto v : g.ReadInts("pair_i")) s.pair_i.push_back(static_cast<std::int32_t>(v));
  for (auto v : g.ReadInts("pair_j")) s.pair_j.push_back(static_cast<std::int32_t>(v));
  check("pair_j", s.pair_j.size(), s.pair_i.size());
  auto read_history = [&](const std::string& prefix, std::size_t want) {
    const auto ft = Unflatten(g.ReadDoubles(prefix + "_tangential_force"));
    const auto ov = g.ReadDoubles(prefix + "_overlap");
    const auto sl = g.ReadInts(prefix + "_sliding");
    const auto en = g.ReadDoubles(prefix + "_tangential_energy");
    check(prefix + "_tangential_energy", en.size(), want);
    check(prefix + "_tangential_force", ft.size(), want);
    check(prefix + "_overlap", ov.size(), want);
    check(prefix + "_sliding", sl.size(), want);
    std::vector<ContactHistory> h(want);
    for (std::size_t k = 0; k < want; ++k) h[k] = {ft[k], ov[k], en[k], static_cast<std::uint8_t>(sl[k])};
    return h;
  };
  s.pair_history = read_history("pair", s.pair_i.size());
  s.x_ref = Unflatten(g.ReadDoubles("x_ref"));
  check("x_ref", s.x_ref.size(), n);
  s.x_ref_wall = Unflatten(g.ReadDoubles("x_ref_wall"));
  s.wall_key = g.ReadInts("wall_key");
  check("wall_key", s.wall_key.size(), n * kWallSlots);
  s.wall_history = read_history("wall", s.wall_key.size());
  for (auto v : g.ReadInts("mesh_candidates_offset")) s.mesh_candidates_offset.push_back(static_cast<std::int32_t>(v));
  for (auto v : g.ReadInts("mesh_candidates")) s.mesh_candidates.push_back(static_cast<std::int32_t>(v));
  // Restarts written before the step sorted its particles (2026-12-25) have none: index order.
  // (DemEngine::SetState checks that it is a permutation of the particles.)
  if (g.Exists("order"))
    for (auto v : g.ReadInts("order")) s.order.push_back(static_cast<std::int32_t>(v));
  const auto heat = g.ReadDoubles("frame_heat");
  check("frame_heat", heat.size(), s.heat_J.size() * n);
  for (std::size_t k = 0; k < s.heat_J.size(); ++k)
    s.heat_J[k].assign(heat.begin() + static_cast<std::ptrdiff_t>(k * n),
                       heat.begin() + static_cast<std::ptrdiff_t>((k + 1) * n));
  return s;
}

}  // namespace drumlab::solver::internal

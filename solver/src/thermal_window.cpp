// Replay mode: a window of developed flow stored per thermal step (contacts merged, energies
// accumulated exactly) and cycled over the whole run (recurrence, Lichtenegger & Pirker 2016).
#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <tuple>

#include <fmt/format.h>

#include "drumlab/core/errors.h"
#include "drumlab/solver/thermal.h"

namespace drumlab::solver {

namespace {

std::uint64_t PairKey(std::int32_t i, std::int32_t j) {
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(i)) << 32) |
         static_cast<std::uint64_t>(static_cast<std::uint32_t>(j));
}

}  // namespace

std::span<const float> BedFrames::Positions(std::size_t k) const {
  if (k >= frames()) throw UsageError(fmt::format("bed frame {} of {}", k, frames()));
  const std::size_t n = position_m.size() / frames() / 2;
  return std::span<const float>(position_m).subspan(k * 2 * n, 2 * n);
}

std::span<const float> BedFrames::Axial(std::size_t k) const {
  if (k >= frames()) throw UsageError(fmt::format("bed frame {} of {}", k, frames()));
  const std::size_t n = axial_m.size() / frames();
  return std::span<const float>(axial_m).subspan(k * n, n);
}

double ThermalWindow::length_s() const {
  double s = 0.0;
  for (const Block& b : blocks) s += b.covered_s;
  return s;
}

HeatTally ThermalWindow::Tally() const {
  HeatTally tally;
  for (const Block& b : blocks) {
    for (int k = 0; k < kMechanisms * kPartners; ++k) {
      double s = 0.0;
      for (double x : b.absorbed_J[k]) s += x;
      tally.absorbed_J[k] += s;
      tally.generated_J[k] += s;
    }
    for (int m = 0; m < kMechanisms; ++m) {
      tally.wall_share_J[m] += b.wall_share_J[m];
      tally.generated_J[HeatIndex(static_cast<Mechanism>(m), Partner::kParticleWall)] += b.wall_share_J[m];
    }
    tally.covered_s += b.covered_s;
  }
  return tally;
}

double ThermalWindow::MeanContacts() const {
  if (blocks.empty()) return 0.0;
  double s = 0.0;
  for (const Block& b : blocks) s += static_cast<double>(b.i.size());
  return s / static_cast<double>(blocks.size());
}

// ---------------------------------------------------------------------------------------------

WindowRecorder::WindowRecorder(const ThermalGeometry& geometry, int frames_per_block,
                               double sample_interval_s, double camera_frame_rate_hz) {
  if (frames_per_block < 1) throw UsageError("WindowRecorder: frames_per_block must be at least 1");
  if (!(camera_frame_rate_hz >= 0.0) || camera_frame_rate_hz * sample_interval_s > 1.0)
    throw UsageError(fmt::format("WindowRecorder: camera frame rate {} Hz must be >= 0 and at most one frame per "
                                 "sample of {} s",
                                 camera_frame_rate_hz, sample_interval_s));
  window_.bed.frame_rate_hz = camera_frame_rate_hz;
  window_.geometry = geometry;
  window_.frames_per_block = frames_per_block;
  window_.sample_interval_s = sample_interval_s;
  window_.block_s = frames_per_block * sample_interval_s;
  const std::size_t n = geometry.radius_m.size();
  speed_sum_.assign(n, 0.0);
  sqrt_sum_.assign(n, 0.0);
  for (auto& a : absorbed_sum_) a.assign(n, 0.0);
}

void WindowRecorder::Add(const ContactFrame& frame, std::span<const Vec3> position_m) {
  const auto& g = window_.geometry;
  const std::size_t n = g.radius_m.size();
  if (frames_in_block_ == 0 && window_.blocks.empty()) window_.window_start_s = frame.time_s - frame.interval_s;
  BedFrames& bed = window_.bed;
  if (bed.frame_rate_hz > 0.0) {
    // This sample ends `samples` intervals into the window; camera frame k is due at the sample
    // nearest (k + 1) / rate (strictly increasing in k: at most one camera frame per sample).
    const auto samples = static_cast<std::int64_t>(window_.blocks.size()) * window_.frames_per_block + frames_in_block_ + 1;
    const double per_frame = 1.0 / (bed.frame_rate_hz * window_.sample_interval_s);
    const auto due = std::max<std::int64_t>(1, std::llround(static_cast<double>(bed.frames() + 1) * per_frame));
    if (samples == due) {
      if (position_m.size() != n)
        throw RuntimeFailure(fmt::format("thermal window: a bed frame is due at t = {} s but {} positions were given "
                                         "for {} particles", frame.time_s, position_m.size(), n));
      if (static_cast<double>((bed.frames() + 1) * n) > ThermalConfig::kMaxBedFrameValues)
        throw RuntimeFailure(fmt::format("thermal window: more than {:g} particle positions in bed frames (the bound "
                                         "is ThermalConfig::kMaxBedFrameValues)",
                                         ThermalConfig::kMaxBedFrameValues));
      bed.time_s.push_back(frame.time_s);
      for (const Vec3& x : position_m) {
        bed.position_m.push_back(static_cast<float>(x.x));
        bed.position_m.push_back(static_cast<float>(x.y));
        bed.axial_m.push_back(static_cast<float>(x.z));
      }
    }
  }
  for (const ContactSample& c : frame.contacts) {
    std::int32_t i = c.i, j = c.j;
    if (i < 0 || static_cast<std::size_t>(i) >= n || j >= static_cast<std::int32_t>(n)) {
      throw RuntimeFailure("thermal frame at t = " + std::to_string(frame.time_s) +
                           " s has a contact with an out-of-range particle index");
    }
    if (j >= 0 && j < i) std::swap(i, j);
    const double ri = g.radius_m[i];
    float geo, hertz;
    if (j < 0) {
      geo = static_cast<float>(GeometricWallContactRadius(ri, c.overlap_m));
      hertz = static_cast<float>(HertzContactRadius(ri, c.overlap_m));
    } else {
      const double rj = g.radius_m[j];
      geo = static_cast<float>(GeometricContactRadius(ri, rj, c.overlap_m));
      hertz = static_cast<float>(HertzContactRadius(ri * rj / (ri + rj), c.overlap_m));
    }
    if (geo <= 0.0f && hertz <= 0.0f) continue;
    entries_.push_back({PairKey(i, j), geo, hertz});
  }
  for (int k = 0; k < kMechanisms * kPartners; ++k) {
    const auto& a = frame.absorbed_J[k];
    if (a.empty()) continue;
    if (a.size() != n) throw RuntimeFailure("thermal frame: absorbed heat array has the wrong size");
    for (std::size_t p = 0; p < n; ++p) absorbed_sum_[k][p] += a[p];
  }
  for (int m = 0; m < kMechanisms; ++m) wall_share_sum_[m] += frame.wall_share_J[m];
  if (frame.speed_m_s.size() == n) {
    for (std::size_t p = 0; p < n; ++p) {
      const double v = std::max(0.0f, frame.speed_m_s[p]);
      speed_sum_[p] += v;
      sqrt_sum_[p] += std::sqrt(v);
    }
  }
  covered_s_ += frame.interval_s;
  if (++frames_in_block_ == window_.frames_per_block) CloseBlock();
}

void WindowRecorder::CloseBlock() {
  ThermalWindow::Block b;
  std::sort(entries_.begin(), entries_.end(), [](const Entry& a, const Entry& c) { return a.key < c.key; });
  const double inv = 1.0 / frames_in_block_;
  for (std::size_t k = 0; k < entries_.size();) {
    double geo = 0.0, hertz = 0.0;
    const std::uint64_t key = entries_[k].key;
    for (; k < entries_.size() && entries_[k].key == key; ++k) {
      geo += entries_[k].rc_geometric;
      hertz += entries_[k].rc_hertz;
    }
    b.i.push_back(static_cast<std::int32_t>(key >> 32));
    b.j.push_back(static_cast<std::int32_t>(static_cast<std::uint32_t>(key & 0xffffffffu)));
    b.rc_geometric_m.push_back(static_cast<float>(geo * inv));
    b.rc_hertz_m.push_back(static_cast<float>(hertz * inv));
  }
  entries_.clear();
  const std::size_t n = speed_sum_.size();
  for (int k = 0; k < kMechanisms * kPartners; ++k) {
    b.absorbed_J[k].resize(n);
    for (std::size_t p = 0; p < n; ++p) b.absorbed_J[k][p] = absorbed_sum_[k][p];
    std::fill(absorbed_sum_[k].begin(), absorbed_sum_[k].end(), 0.0);
  }
  b.wall_share_J = wall_share_sum_;
  wall_share_sum_ = {};
  b.mean_speed_m_s.resize(n);
  b.mean_sqrt_speed.resize(n);
  for (std::size_t p = 0; p < n; ++p) {
    b.mean_speed_m_s[p] = static_cast<float>(speed_sum_[p] * inv);
    b.mean_sqrt_speed[p] = static_cast<float>(sqrt_sum_[p] * inv);
  }
  std::fill(speed_sum_.begin(), speed_sum_.end(), 0.0);
  std::fill(sqrt_sum_.begin(), sqrt_sum_.end(), 0.0);
  b.covered_s = covered_s_;
  covered_s_ = 0.0;
  frames_in_block_ = 0;
  window_.blocks.push_back(std::move(b));
}

ThermalWindow WindowRecorder::Finish() {
  // An incomplete last block would bias the cycle; it is dropped, and the bed frames in it.
  if (frames_in_block_ > 0 && window_.bed.frames() > 0) {
    const double per_frame = 1.0 / (window_.bed.frame_rate_hz * window_.sample_interval_s);
    const auto samples = static_cast<std::int64_t>(window_.blocks.size()) * window_.frames_per_block;
    BedFrames& bed = window_.bed;
    std::size_t keep = bed.frames();
    while (keep > 0 && std::max<std::int64_t>(1, std::llround(static_cast<double>(keep) * per_frame)) > samples) --keep;
    const std::size_t n = window_.particles();
    bed.time_s.resize(keep);
    bed.position_m.resize(keep * 2 * n);
    bed.axial_m.resize(keep * n);
  }
  entries_.clear();
  frames_in_block_ = 0;
  if (window_.blocks.empty()) throw RuntimeFailure("thermal window: no complete block was recorded");
  return std::move(window_);
}

// ---------------------------------------------------------------------------------------------

ReplayModel BuildReplayModel(const ThermalWindow& window, const ThermalConfig& thermal) {
  if (window.blocks.empty()) throw UsageError("replay: the thermal window has no blocks");
  const ContactRadiusModel radius = ParseContactRadiusModel(thermal.contact_radius);
  ConductanceTable table(window.geometry, radius, ParseRadiusCorrection(thermal.radius_correction),
                         thermal.adiabatic_walls);
  const std::size_t n = window.particles();
  ReplayModel model;
  model.block_s = window.block_s;
  for (const ThermalWindow::Block& b : window.blocks) {
    ThermalLinks links;
    links.i.reserve(b.i.size());
    for (std::size_t k = 0; k < b.i.size(); ++k) {
      const double rc = radius == ContactRadiusModel::kGeometric ? b.rc_geometric_m[k] : b.rc_hertz_m[k];
      const double g = table.Factor(b.i[k], b.j[k]) * rc;
      if (g <= 0.0) continue;
      links.i.push_back(b.i[k]);
      links.j.push_back(b.j[k]);
      links.conductance_W_K.push_back(g);
    }
    model.links.push_back(std::move(links));
    std::vector<double> absorbed(n, 0.0);
    for (const auto& a : b.absorbed_J) {
      for (std::size_t p = 0; p < a.size() && p < n; ++p) absorbed[p] += a[p];
    }
    model.absorbed_J.push_back(std::move(absorbed));
    double w = 0.0;
    for (double x : b.wall_share_J) w += x;
    model.wall_share_J.push_back(w);
    model.sqrt_speed.emplace_back(b.mean_sqrt_speed.begin(), b.mean_sqrt_speed.end());
  }
  return model;
}

ThermalCurve IntegrateReplay(const ThermalWindow& window, const ThermalConfig& thermal,
                             const EffectsConfig& effects, double duration_s, std::uint64_t seed) {
  return IntegrateReplay(window, BuildReplayModel(window, thermal), thermal, effects, duration_s, seed);
}

namespace {

// Groups of interchangeable particles (same radius, mass and material).
std::vector<std::vector<std::int32_t>> IdenticalGroups(const ThermalGeometry& g) {
  std::map<std::tuple<double, double, int>, std::vector<std::int32_t>> groups;
  for (std::size_t i = 0; i < g.radius_m.size(); ++i) {
    groups[{g.radius_m[i], g.mass_kg[i], g.material[i]}].push_back(static_cast<std::int32_t>(i));
  }
  std::vector<std::vector<std::int32_t>> out;
  for (auto& [key, members] : groups) {
    if (members.size() > 1) out.push_back(std::move(members));
  }
  return out;
}

}  // namespace

ThermalCurve IntegrateReplay(const ThermalWindow& window, const ReplayModel& model,
                             const ThermalConfig& thermal, const EffectsConfig& effects,
                             double duration_s, std::uint64_t seed, const ReplayRowObserver& at_row) {
  if (model.links.empty()) throw UsageError("replay: empty replay model");
  ThermalNetwork network(window.geometry, thermal, effects);
  ThermalCurve curve;
  curve.mode = "replay";
  network.Record(curve);
  const double eps = 1e-9 * std::max(1.0, duration_s);
  double next_output = thermal.output_interval_s;
  std::vector<double> absorbed(window.particles());
  const std::size_t nb = model.links.size();
  const auto groups = thermal.replay_shuffle ? IdenticalGroups(window.geometry) : std::vector<std::vector<std::int32_t>>{};
  std::mt19937_64 rng(seed);
  std::vector<std::int32_t> from(window.particles());
  if (at_row) at_row(network);
  std::size_t b = 0;
  bool first_cycle = true;
  while (network.time_s() < duration_s - eps) {
    if (b == 0 && !first_cycle && !groups.empty()) {
      for (std::size_t i = 0; i < from.size(); ++i) from[i] = static_cast<std::int32_t>(i);
      for (const auto& members : groups) {
        std::vector<std::int32_t> shuffled = members;
        std::shuffle(shuffled.begin(), shuffled.end(), rng);
        for (std::size_t k = 0; k < members.size(); ++k) from[members[k]] = shuffled[k];
      }
      network.Permute(from);
    }
    const ThermalWindow::Block& block = window.blocks[b];
    const double covered = block.covered_s > 0.0 ? block.covered_s : model.block_s;
    const double remaining = duration_s - network.time_s();
    // The last step absorbs the round-off of the accumulated time, so the curve ends at duration_s.
    const double dt = remaining < covered + eps ? remaining : covered;
    // Power is conserved exactly: the block's energy over its covered time, times this step.
    const double scale = dt / covered;
    for (std::size_t p = 0; p < absorbed.size(); ++p) absorbed[p] = model.absorbed_J[b][p] * scale;
    network.Step(model.links[b], absorbed, model.wall_share_J[b] * scale, model.sqrt_speed[b], dt);
    if (network.time_s() >= next_output - eps) {
      network.Record(curve);
      if (at_row) at_row(network);
      while (next_output <= network.time_s() + eps) next_output += thermal.output_interval_s;
    }
    b = (b + 1) % nb;
    if (b == 0) first_cycle = false;
  }
  if (curve.time_s.back() < network.time_s() - eps) {
    network.Record(curve);
    if (at_row) at_row(network);
  }
  network.Finish(curve);
  curve.mode = "replay";
  return curve;
}

}  // namespace drumlab::solver

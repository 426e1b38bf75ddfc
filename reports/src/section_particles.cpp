// Fig. 4: particles coloured by their temperature rise.
#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "conditions.h"
#include "section_common.h"
#include "sections.h"

namespace drumlab::reports::internal {

namespace {

// A condition's final particle temperatures: their rise above the initial temperature where the
// summary stores the mean rise, their spread.
struct BedTemperatures {
  double mean = 0.0, sd = 0.0;
  bool rise_known = false;
  double stored_rise = 0.0, initial = 0.0;
  double lo = 0.0, hi = 0.0;  // of the rise (of the temperature when the rise is not known)
};

BedTemperatures Temperatures(const SimulationResult& sim) {
  BedTemperatures b;
  const std::size_t n = sim.x_m.size();
  double sum = 0.0;
  for (double v : sim.temperature_K) sum += v;
  b.mean = sum / static_cast<double>(n);
  // The initial temperature is the bed mean less the stored mean rise (solver: mean_temperature_rise_K
  // is the true bed-mean rise at the end of the curve, where the particle temperatures are taken).
  b.stored_rise = GetNumber(sim.summary, "mean_temperature_rise_K");
  b.rise_known = std::isfinite(b.stored_rise);
  b.initial = b.rise_known ? b.mean - b.stored_rise : 0.0;
  b.lo = b.hi = sim.temperature_K[0] - b.initial;
  double sq = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double rise = sim.temperature_K[i] - b.initial;
    b.lo = std::min(b.lo, rise);
    b.hi = std::max(b.hi, rise);
    sq += (sim.temperature_K[i] - b.mean) * (sim.temperature_K[i] - b.mean);
  }
  b.sd = n > 1 ? std::sqrt(sq / static_cast<double>(n - 1)) : 0.0;
  return b;
}

// The gnuplot commands of the picture: the bed in the drum, coloured by viridis.
std::string ParticlesPlot(const SimulationResult& sim, const BedTemperatures& b) {
  const std::string colour_label =
      b.rise_known ? "temperature rise above the initial temperature [K]" : "particle temperature [K]";
  // gnuplot 5.4's SVG terminal drops the cblabel of a 2D plot: the colour box and its label are
  // placed by hand.
  std::string body = "set size ratio -1\nset xlabel 'x [mm]'\nset ylabel 'y [mm]'\n"
                     "set lmargin at screen 0.10\nset rmargin at screen 0.78\n"
                     "set colorbox user origin screen 0.82, screen 0.15 size screen 0.03, screen 0.70\n" +
                     fmt::format("set label 1 {} at screen 0.96, screen 0.5 center rotate by 90\n",
                                 GnuplotQuote(colour_label)) +
                     "set palette defined (0 '#440154', 1 '#3b528b', 2 '#21918c', 3 '#5ec962', 4 '#fde725')\n";
  // A uniform bed still needs a colour range gnuplot accepts.
  if (b.hi - b.lo < 1e-9) body += fmt::format("set cbrange [{}:{}]\n", Dat(b.lo - 0.5), Dat(b.hi + 0.5));
  if (sim.drum_radius_m > 0.0) {
    const double r_mm = sim.drum_radius_m * 1e3;
    body += fmt::format("set xrange [{}:{}]\nset yrange [{}:{}]\n", Dat(-1.05 * r_mm), Dat(1.05 * r_mm),
                        Dat(-1.05 * r_mm), Dat(1.05 * r_mm));
    body += fmt::format("set object 1 circle at 0,0 size {} fs empty border lc rgb 'black' lw 2 front\n", Dat(r_mm));
  }
  return body + fmt::format("plot datafile using ($1*1e3):($2*1e3):($3*1e3):{} with circles lc palette fs solid 1.0 "
                            "noborder notitle\n",
                            b.rise_known ? 5 : 4);
}

// Positions come from the end of the DEM run, temperatures from the end of the thermal curve
// (the thermal model runs on, replaying the stored mechanics, long after the DEM stopped).
std::string TemperaturesAt(const SimulationResult& sim) {
  return sim.has_curve() ? fmt::format("t = {} min", Num(sim.time_s.back() / 60.0, 4)) : "the end of the thermal run";
}

FigureSpec ParticlesFigure(const SimulationResult& sim, const BedTemperatures& b) {
  const std::string name = ConditionLabel(sim.condition);
  FigureSpec f;
  f.id = "fig4_particles_" + SafeName(sim.condition);
  f.columns = "Columns: x_m y_m radius_m temperature_K rise_K (drum frame, rotation axis along z, projected on "
              "the rotation plane; rise = temperature - initial temperature).";
  for (std::size_t i = 0; i < sim.x_m.size(); ++i)
    f.data += fmt::format("{} {} {} {} {}\n", Dat(sim.x_m[i]), Dat(sim.y_m[i]), Dat(sim.radius_m[i]),
                          Dat(sim.temperature_K[i]), Dat(sim.temperature_K[i] - b.initial));
  const std::string temperatures_at = TemperaturesAt(sim);
  const std::string positions_at = fmt::format("t = {} s", Num(sim.snapshot_time_s, 4));
  f.title = fmt::format("{}: particle temperature rise at {}, positions at {}", name, temperatures_at, positions_at);
  f.width_px = 800;
  f.height_px = 640;
  f.body = ParticlesPlot(sim, b);
  f.caption = Escape(fmt::format(
      "{}: {} particles projected on the rotation plane, circles at the particle radius. Positions: the last "
      "stored state of the DEM run, at {}. Colour (viridis): each particle's {} at {}, the end of the thermal "
      "curve.{}{}",
      name, sim.x_m.size(), positions_at,
      b.rise_known ? fmt::format("temperature rise above the initial temperature ({} K)", Num(b.initial))
                   : "absolute temperature (no stored mean rise, so the initial temperature is unknown)",
      temperatures_at, sim.drum_radius_m > 0.0 ? " Black circle: drum wall." : " Drum diameter not stored.",
      b.hi - b.lo < 1e-9 ? " The bed is uniform: the colour range is widened by ± 0.5 K." : ""));
  return f;
}

std::vector<std::string> ParticlesRow(const SimulationResult& sim, const BedTemperatures& b) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  return {Escape(ConditionLabel(sim.condition)), std::to_string(sim.x_m.size()), Num(sim.snapshot_time_s, 4),
          sim.has_curve() ? Num(sim.time_s.back() / 60.0, 4) : "—", b.rise_known ? Num(b.initial) : "—",
          Num(b.rise_known ? b.stored_rise : nan), Num(b.rise_known ? b.lo : nan), Num(b.rise_known ? b.hi : nan),
          Num(b.sd, 4)};
}

}  // namespace

Section ParticlesSection(const JobResults& job) {
  SectionBuilder s("particles", "Particles in the drum coloured by their temperature rise (paper Fig. 4)");
  if (job.simulations.empty()) return s.Unavailable("simulations: " + job.simulations_error);
  Table t;
  t.id = "particles-table";
  t.header = {"condition", "particles", "positions at t [s]", "temperatures at t [min]", "initial T [K]",
              "mean rise [K]", "min rise [K]", "max rise [K]", "SD of T [K]"};
  MissingParts missing;
  for (const auto& sim : job.simulations) {
    if (!sim.has_particles()) {
      missing.Add(sim.condition, MissingReason(sim, sim.particles_error, true));
      continue;
    }
    const BedTemperatures b = Temperatures(sim);
    s.AddFigure(ParticlesFigure(sim, b));
    t.rows.push_back(ParticlesRow(sim, b));
  }
  s.SetAvailable(s.has_figures());
  if (!t.rows.empty()) s.AddTable(t);
  s.Missing(missing);
  return s.Finish();
}

}  // namespace drumlab::reports::internal

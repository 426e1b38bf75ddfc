// Fig. 2: the measured curves ± 1 SD over the repeats.
#include <algorithm>
#include <map>

#include <fmt/format.h>

#include "conditions.h"
#include "section_common.h"
#include "sections.h"

namespace drumlab::reports::internal {

namespace {

// The paper's Fig. 2 has two panels: (a) speeds at the common particle count, (b) particle counts
// at the common speed. Returns the two groups (indices into `curves`) when the data have that
// shape (each group >= 2 curves, together covering all), else empty groups.
struct Fig2Panels {
  std::vector<std::size_t> by_rpm, by_particles;
  int particles = 0;
  double rpm = 0.0;
};

template <class Map>
typename Map::key_type MostCommon(const Map& counts) {
  auto best = counts.begin();
  for (auto it = counts.begin(); it != counts.end(); ++it)
    if (it->second > best->second) best = it;
  return best->first;
}

Fig2Panels PaperPanels(const std::vector<ExperimentCurve>& curves) {
  Fig2Panels p;
  std::map<int, int> per_count;
  std::map<double, int> per_rpm;
  for (const auto& c : curves) {
    ++per_count[c.particles];
    ++per_rpm[c.rpm];
  }
  p.particles = MostCommon(per_count);
  p.rpm = MostCommon(per_rpm);
  std::size_t covered = 0;
  for (std::size_t k = 0; k < curves.size(); ++k) {
    const bool a = curves[k].particles == p.particles, b = curves[k].rpm == p.rpm;
    if (a) p.by_rpm.push_back(k);
    if (b) p.by_particles.push_back(k);
    if (a || b) ++covered;
  }
  if (p.by_rpm.size() < 2 || p.by_particles.size() < 2 || covered != curves.size()) {
    p.by_rpm.clear();
    p.by_particles.clear();
  }
  return p;
}

std::string MeasuredPlot(const std::vector<ExperimentCurve>& curves, const std::vector<std::size_t>& which) {
  std::string plot;
  for (std::size_t k : which) {
    const ExperimentCurve& c = curves[k];
    const std::string title = GnuplotQuote(ConditionLabel(c.condition));
    plot += fmt::format("{}datafile index {} using ($1/60):($2-$3):($2+$3) with filledcurves fc rgb '{}' "
                        "fs transparent solid 0.18 noborder notitle, \\\n",
                        plot.empty() ? "plot " : "     ", k, Colour(k));
    if (c.time_s.size() <= 40)
      plot += fmt::format("     datafile index {} using ($1/60):2:3 with yerrorlines lc rgb '{}' pt 7 ps 0.6 lw 1.5 "
                          "title {}, \\\n", k, Colour(k), title);
    else
      plot += fmt::format("     datafile index {} using ($1/60):2 with lines lc rgb '{}' lw 2 title {}, \\\n", k,
                          Colour(k), title);
  }
  plot.resize(plot.size() - 4);  // drop the last ", \\\n"
  return plot + "\n";
}

// The table of the conditions and the figure's data, one block per condition.
Table MeasuredTable(const std::vector<ExperimentCurve>& measured, FigureSpec* f) {
  Table t;
  t.id = "measured-table";
  t.header = {"condition", "rpm", "particles", "repeats (n)", "points", "duration [min]", "final rise [K]",
              "SD at end [K]", "largest SD [K]"};
  for (std::size_t k = 0; k < measured.size(); ++k) {
    const ExperimentCurve& c = measured[k];
    f->data += GnuplotComment(fmt::format("block {}: {}", k, c.condition));
    for (std::size_t i = 0; i < c.time_s.size(); ++i)
      f->data += fmt::format("{} {} {}\n", Dat(c.time_s[i]), Dat(c.temperature_rise_K[i]), Dat(c.std_K[i]));
    f->data += "\n\n";
    const double largest = c.std_K.empty() ? 0.0 : *std::max_element(c.std_K.begin(), c.std_K.end());
    t.rows.push_back({Escape(ConditionLabel(c.condition)), Num(c.rpm), std::to_string(c.particles),
                      std::to_string(c.repeats), std::to_string(c.time_s.size()), Num(c.time_s.back() / 60.0, 4),
                      Num(c.temperature_rise_K.back()), Num(c.std_K.back()), Num(largest)});
  }
  return t;
}

// The figure's grid: the paper's two panels where the data have its shape, else one; returns the
// caption's sentence on the layout.
std::string MeasuredGrid(const std::vector<ExperimentCurve>& measured, FigureSpec* f) {
  double last_s = 0.0;
  std::vector<std::size_t> all;
  for (std::size_t k = 0; k < measured.size(); ++k) {
    all.push_back(k);
    last_s = std::max(last_s, measured[k].time_s.back());
  }
  PanelGrid grid;
  grid.x_label = "time [min]";
  grid.row_labels = {"temperature rise [K]"};
  grid.row_heights = {1.0};
  grid.settings = "set grid\n" + TimeRangeMinutes(last_s);
  grid.key_width_px = 200;
  const Fig2Panels panels = PaperPanels(measured);
  std::string layout;
  if (!panels.by_rpm.empty()) {
    grid.columns = 2;
    grid.cells = {{{fmt::format("(a) {} particles, different speeds", panels.particles), "",
                    MeasuredPlot(measured, panels.by_rpm), {}}},
                  {{fmt::format("(b) {} rpm, different particle counts", Num(panels.rpm)), "",
                    MeasuredPlot(measured, panels.by_particles), {}}}};
    f->width_px = 1200;
    f->height_px = 500;
    layout = fmt::format(" As in the paper: (a) the speeds at {} particles, (b) the particle counts at {} rpm.",
                         panels.particles, Num(panels.rpm));
  } else {
    grid.cells = {{{"all measured conditions", "", MeasuredPlot(measured, all), {}}}};
    f->width_px = 900;
    f->height_px = 520;
  }
  f->body = MultiPanelPlot(grid, f->width_px, f->height_px);
  return layout;
}

}  // namespace

Section MeasuredSection(const JobResults& job) {
  SectionBuilder s("measured", "Measured temperature rise (paper Fig. 2)");
  if (job.measured.empty()) return s.Unavailable(job.measured_error);
  s.SetAvailable();
  FigureSpec f;
  f.id = "fig2_measured";
  f.title = "Measured temperature rise, mean ± 1 SD over the repeats";
  f.columns = "Columns: time_s temperature_rise_K std_K; one block (gnuplot index) per condition, in the order "
              "of the table.";
  const Table t = MeasuredTable(job.measured, &f);
  const std::string layout = MeasuredGrid(job.measured, &f);
  const int ddof = job.measured.front().ddof;
  f.caption = Escape(fmt::format(
      "Measured temperature rise of each condition: mean over the repeats (line) and ± 1 sample standard "
      "deviation (ddof = {}) as band{}; the number of repeats is in the table.{}",
      ddof, job.measured.front().time_s.size() <= 40 ? " and error bars" : "", layout));
  s.AddFigure(std::move(f));
  s.AddTable(t);
  return s.Finish();
}

}  // namespace drumlab::reports::internal

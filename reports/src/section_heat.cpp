// Fig. 5: heat generated per mechanism and contact pair.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>

#include <fmt/format.h>

#include "drumlab/reports/metrics.h"
#include "conditions.h"
#include "section_common.h"
#include "sections.h"

namespace drumlab::reports::internal {

namespace {

// One hue per mechanism, dark for particle-particle, light for particle-wall.
constexpr const char* kMechanismColours[kHeatSeries] = {"#08519c", "#6baed6", "#006d2c",
                                                        "#74c476", "#a63603", "#fd8d3c"};
std::string SeriesLabel(int series) {
  return fmt::format("{}, {}", kHeatMechanisms[series / 2], series % 2 == 0 ? "particle-particle" : "particle-wall");
}

// heat_generated_J from a summary: {"sliding": {"particle_particle": x, ...}} or flat keys
// "sliding_particle_particle". NaN where absent.
std::array<double, kHeatSeries> StoredHeat(const nlohmann::json& summary, const char* key) {
  std::array<double, kHeatSeries> out;
  out.fill(std::numeric_limits<double>::quiet_NaN());
  const auto* h = Get(summary, key);
  if (!h || !h->is_object()) return out;
  for (int s = 0; s < kHeatSeries; ++s) {
    const char* m = kHeatMechanisms[s / 2];
    const char* p = kHeatPartners[s % 2];
    if (const auto* mech = Get(*h, m); mech && mech->is_object()) out[static_cast<std::size_t>(s)] = GetNumber(*mech, p);
    else out[static_cast<std::size_t>(s)] = GetNumber(*h, HeatSeriesName(s));
  }
  return out;
}

// Mean rate of heat generation of each series over the time it was stored for [W]. A replayed
// condition stores the heat of its mechanics window (summary "thermal.window"), a DEM run that too
// and the heat over the whole run; the window is preferred, so every condition is measured alike.
struct MeanHeatPower {
  std::array<double, kHeatSeries> power_W{};
  double duration_s = 0.0;
  std::string source;
};

std::optional<MeanHeatPower> MeanPowerOf(const nlohmann::json* holder, double duration_s, std::string source) {
  if (!holder || !(duration_s > 0.0)) return std::nullopt;
  const auto heat = StoredHeat(*holder, "heat_generated_J");
  if (!std::all_of(heat.begin(), heat.end(), [](double v) { return std::isfinite(v); })) return std::nullopt;
  MeanHeatPower p;
  for (std::size_t k = 0; k < heat.size(); ++k) p.power_W[k] = heat[k] / duration_s;
  p.duration_s = duration_s;
  p.source = std::move(source);
  return p;
}

std::optional<MeanHeatPower> StoredMeanPower(const nlohmann::json& summary) {
  const nlohmann::json* thermal = Get(summary, "thermal");
  const nlohmann::json* window = thermal ? Get(*thermal, "window") : nullptr;
  if (auto p = MeanPowerOf(window, window ? GetNumber(*window, "length_s") : 0.0,
                           "summary.json thermal.window (the stored mechanics window)"))
    return p;
  return MeanPowerOf(&summary, GetNumber(summary, "simulated_time_s"), "summary.json heat_generated_J over the DEM run");
}

// Mechanisms by their mean power, largest first: "sliding > viscous > rolling".
std::string MechanismOrder(const std::array<double, kHeatSeries>& power_W) {
  std::vector<int> order = {0, 1, 2};
  auto total = [&](int m) {
    return power_W[static_cast<std::size_t>(2 * m)] + power_W[static_cast<std::size_t>(2 * m + 1)];
  };
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return total(a) > total(b); });
  std::string s;
  for (int m : order) s += (s.empty() ? "" : " > ") + std::string(kHeatMechanisms[m]);
  return s;
}

// The next block of the shares' data file and the condition's panel.
Panel SharesPanel(const std::string& condition, const HeatShares& shares, const PanelGrid& grid, std::string* data) {
  const std::size_t block = grid.cells.size();
  *data += GnuplotComment(fmt::format("block {}: {}", block, condition));
  for (std::size_t i = 0; i < shares.time_s.size(); ++i) {
    *data += Dat(shares.time_s[i]);
    for (int k = 0; k < kHeatSeries; ++k) *data += fmt::format(" {}", Dat(shares.share[static_cast<std::size_t>(k)][i]));
    *data += "\n";
  }
  *data += "\n\n";
  std::string plot;
  for (int k = 0; k < kHeatSeries; ++k)
    plot += fmt::format("{}datafile index {} using 1:(100*${}) {} notitle{}", k == 0 ? "plot " : "     ", block, k + 2,
                        grid.legend[static_cast<std::size_t>(k)].style, k + 1 < kHeatSeries ? ", \\\n" : "\n");
  return {ConditionLabel(condition), "set yrange [0:*]\n", plot, {}};
}

// The shares over time: one panel per condition that stores the heat of each interval. Null when
// none does.
std::optional<FigureSpec> SharesFigure(const JobResults& job, MissingParts* missing) {
  FigureSpec f;
  f.id = "fig5_heat";
  f.title = "Relative contribution of each mechanism and contact pair to the heat generated";
  std::string names;
  for (int k = 0; k < kHeatSeries; ++k) names += " share_" + HeatSeriesName(k);
  f.columns = "Columns: time_s" + names +
              " (share = heat of the series in the interval ending at time_s / heat of all series in it); "
              "one block (gnuplot index) per condition, in the order of the panels.";
  PanelGrid grid;
  grid.x_label = "time [s]";
  grid.row_labels = {"share of the heat generated [%]"};
  grid.row_heights = {1.0};
  double last_s = 0.0;
  int dropped = 0;
  for (int k = 0; k < kHeatSeries; ++k)
    grid.legend.push_back({fmt::format("with lines lc rgb '{}' lw 2 dt {}", kMechanismColours[k], k % 2 == 0 ? 1 : 2),
                           SeriesLabel(k)});
  for (const auto& sim : job.simulations) {
    if (!sim.has_heat()) {
      missing->Add(sim.condition, MissingReason(sim, sim.heat_error, true));
      continue;
    }
    const HeatShares shares = ComputeHeatShares(sim.heat_time_s, sim.heat_J);
    if (shares.time_s.empty()) {
      missing->Add(sim.condition, "the stored heat series are all zero");
      continue;
    }
    dropped += shares.dropped;
    last_s = std::max(last_s, shares.time_s.back());
    grid.cells.push_back({SharesPanel(sim.condition, shares, grid, &f.data)});
  }
  if (grid.cells.empty()) return std::nullopt;
  grid.columns = GridColumns(grid.cells.size());
  grid.settings = fmt::format("set grid\nset xrange [0:{}]\n", Dat(last_s));
  f.width_px = 1200;
  f.height_px = static_cast<int>(70 + 360 * GridRows(grid));
  f.body = MultiPanelPlot(grid, f.width_px, f.height_px);
  f.caption = Escape(fmt::format(
      "One panel per condition whose run stores the heat of each interval: the share of each mechanism and "
      "contact pair in the heat generated during the interval ending at the time shown (paper: \"the ratio of "
      "heat generated by a particular mechanism to the sum of all mechanisms\"). Colour: mechanism; solid: "
      "particle-particle, dashed: particle-wall.{}",
      dropped > 0 ? fmt::format(" {} without any heat left out.", Pluralise(static_cast<std::size_t>(dropped), "interval"))
                  : std::string()));
  return f;
}

// The totals: the mean power of every series of every condition that stores them, as a table
// and the figure's data (one row per condition); `xtics` names the figure's conditions.
Table PowerTable(const JobResults& job, FigureSpec* f, std::string* xtics, MissingParts* missing) {
  f->id = "fig5_heat_power";
  f->title = "Mean rate of heat generation per mechanism and contact pair";
  std::string power_names;
  for (int k = 0; k < kHeatSeries; ++k) power_names += fmt::format(" {}_W", HeatSeriesName(k));
  f->columns = "Columns: condition_index" + power_names + "; one row per condition, in the order of the table.";
  Table table;
  table.id = "heat-table";
  table.header = {"condition", "source", "over [s]"};
  for (int k = 0; k < kHeatSeries; ++k) table.header.push_back(Escape(SeriesLabel(k)) + " [W]");
  table.header.insert(table.header.end(), {"particle-particle share", "particle-wall share", "mechanisms by power"});
  for (const auto& sim : job.simulations) {
    const auto power = StoredMeanPower(sim.summary);
    if (!power) {
      missing->Add(sim.condition, "summary.json holds no heat per mechanism (heat_generated_J) with its duration");
      continue;
    }
    const std::size_t row = table.rows.size();
    std::vector<std::string> cells = {Escape(ConditionLabel(sim.condition)), Escape(power->source),
                                      Num(power->duration_s, 4)};
    double pp = 0.0, pw = 0.0;
    f->data += std::to_string(row);
    for (int k = 0; k < kHeatSeries; ++k) {
      const double v = power->power_W[static_cast<std::size_t>(k)];
      cells.push_back(Num(v, 4));
      (k % 2 == 0 ? pp : pw) += v;
      f->data += fmt::format(" {}", Dat(v));
    }
    f->data += "\n";
    cells.push_back(pp + pw > 0.0 ? Num(pp / (pp + pw), 4) : "—");
    cells.push_back(pp + pw > 0.0 ? Num(pw / (pp + pw), 4) : "—");
    cells.push_back(MechanismOrder(power->power_W));
    table.rows.push_back(std::move(cells));
    *xtics += fmt::format("{}{} {}", xtics->empty() ? "" : ", ", GnuplotQuote(ConditionLabel(sim.condition)), row);
  }
  return table;
}

void DrawPower(std::size_t conditions, const std::string& xtics, FigureSpec* f) {
  f->width_px = 1000;
  f->height_px = 480;
  std::string plot;
  for (int k = 0; k < kHeatSeries; ++k)
    plot += fmt::format("{}datafile using ($1{:+.3f}):{} with boxes fc rgb '{}' fs solid 0.9 border lc rgb '#333333' "
                        "title {}{}",
                        k == 0 ? "plot " : "     ", 0.13 * (k - 2.5), k + 2, kMechanismColours[k],
                        GnuplotQuote(SeriesLabel(k)), k + 1 < kHeatSeries ? ", \\\n" : "\n");
  f->body = fmt::format(
      "set xlabel 'condition'\nset ylabel 'mean rate of heat generation [W]'\nset grid ytics\n"
      "set key outside right top vertical Left reverse\nset boxwidth 0.12 absolute\nset yrange [0:*]\n"
      "set xrange [-0.6:{}]\nset xtics ({}) scale 0\n{}",
      Dat(static_cast<double>(conditions) - 0.4), xtics, plot);
  f->caption = Escape(
      "Mean power of each heat-generation mechanism and contact pair (heat generated at the run's λ over the "
      "stored time, source in the table): the bars give the ordering of the mechanisms and of particle-particle "
      "against particle-wall contacts for every condition, the panels above how the shares evolve.");
}

}  // namespace

Section HeatSection(const JobResults& job) {
  SectionBuilder s("heat", "Heat generation per mechanism and contact pair (paper Fig. 5)");
  if (job.simulations.empty()) return s.Unavailable("simulations: " + job.simulations_error);
  MissingParts missing;
  std::optional<FigureSpec> shares = SharesFigure(job, &missing);
  FigureSpec power;
  std::string xtics;
  const Table table = PowerTable(job, &power, &xtics, &missing);
  if (shares) s.AddFigure(std::move(*shares));
  if (!table.rows.empty()) {
    DrawPower(table.rows.size(), xtics, &power);
    s.AddFigure(std::move(power));
    s.AddTable(table);
  }
  s.SetAvailable(s.has_figures());
  s.Missing(missing);
  return s.Finish();
}

}  // namespace drumlab::reports::internal

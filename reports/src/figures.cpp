#include "figures.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <string_view>
#include <sstream>
#include <system_error>
#include <thread>

#include <fmt/format.h>

#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/text.h"

namespace fs = std::filesystem;

namespace drumlab::reports::internal {

namespace {

std::string GnuplotText(const std::string& text) {
  std::string out = ValidUtf8(text);
  for (char& c : out)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = ' ';
  return out;
}

}  // namespace

std::string GnuplotQuote(const std::string& text) {
  std::string out = "'";
  for (char c : GnuplotText(text)) {
    if (c == '\'') out += "''";
    else out += c;
  }
  return out + "'";
}

std::string GnuplotComment(const std::string& text) {
  std::string line = "# " + GnuplotText(text);
  // gnuplot continues a line ending in a backslash, comments included.
  if (line.back() == '\\') line += ' ';
  return line + "\n";
}

namespace {

// Space of a multi-panel figure, in pixels of its SVG size: the outer bands hold the shared axis
// labels and legend, the per-cell pads the tick labels and the title of each panel.
constexpr double kYLabelBandPx = 30, kXLabelBandPx = 30, kLegendRowPx = 22, kRightBandPx = 12;
constexpr std::size_t kLegendColumns = 3;
constexpr double kTickPadLeftPx = 64, kTickPadBottomPx = 30, kTitlePadPx = 38, kStackGapPx = 8, kCellGapPx = 14;

}  // namespace

std::string MultiPanelPlot(const PanelGrid& grid, int width_px, int height_px) {
  const double w = width_px, h = height_px;
  const std::size_t columns = static_cast<std::size_t>(std::max(1, grid.columns));
  const std::size_t cell_rows = (grid.cells.size() + columns - 1) / columns;
  const bool shared_key = !grid.legend.empty();
  const double top_band =
      shared_key ? 16.0 + kLegendRowPx * static_cast<double>((grid.legend.size() + kLegendColumns - 1) / kLegendColumns)
                 : 14.0;
  const double cell_w = (w - kYLabelBandPx - kRightBandPx) / static_cast<double>(columns);
  const double cell_h = (h - top_band - kXLabelBandPx) / static_cast<double>(std::max<std::size_t>(1, cell_rows));
  const std::size_t stacked = grid.row_heights.size();
  double total_height = 0.0;
  for (double r : grid.row_heights) total_height += r;
  // The box of the r-th stacked panel of cell c, in pixels from the bottom left corner.
  struct Box {
    double left, right, top, bottom;
  };
  auto box = [&](std::size_t c, std::size_t r) {
    Box b;
    b.left = kYLabelBandPx + static_cast<double>(c % columns) * cell_w + kTickPadLeftPx;
    b.right = b.left - kTickPadLeftPx + cell_w - kCellGapPx - (shared_key ? 0.0 : grid.key_width_px);
    const double cell_top = h - top_band - static_cast<double>(c / columns) * cell_h;
    const double stack = cell_h - kTitlePadPx - kTickPadBottomPx - kStackGapPx * static_cast<double>(stacked - 1);
    b.top = cell_top - kTitlePadPx;
    for (std::size_t k = 0; k < r; ++k) b.top -= stack * grid.row_heights[k] / total_height + kStackGapPx;
    b.bottom = b.top - stack * grid.row_heights[r] / total_height;
    return b;
  };
  auto sx = [&](double px) { return fmt::format("screen {:.4f}", px / w); };
  auto sy = [&](double px) { return fmt::format("screen {:.4f}", px / h); };
  const double centre_x = kYLabelBandPx + 0.5 * (w - kYLabelBandPx - kRightBandPx);

  // The axis labels, written once for the grid: x below it, y beside each row of panels. Labels
  // persist across the panels of a multiplot, so they are set for the first panel only.
  std::string labels;
  int last_label = 1000;
  if (grid.column_labels.empty()) {
    labels += fmt::format("set label {} {} at {}, {} center\n", ++last_label, GnuplotQuote(grid.x_label),
                          sx(centre_x), sy(0.45 * kXLabelBandPx));
  } else {
    for (std::size_t c = 0; c < grid.column_labels.size() && c < columns; ++c) {
      const Box b = box(c, 0);
      labels += fmt::format("set label {} {} at {}, {} center\n", ++last_label, GnuplotQuote(grid.column_labels[c]),
                            sx(0.5 * (b.left + b.right)), sy(0.45 * kXLabelBandPx));
    }
  }
  for (std::size_t c = 0; c < grid.cells.size(); c += columns)
    for (std::size_t r = 0; r < stacked; ++r) {
      const std::string& own = r < grid.cells[c].size() ? grid.cells[c][r].y_label : std::string();
      const std::string& text = !own.empty() ? own : r < grid.row_labels.size() ? grid.row_labels[r] : own;
      if (text.empty()) continue;
      const Box b = box(c, r);
      labels += fmt::format("set label {} {} at {}, {} center rotate by 90\n", ++last_label, GnuplotQuote(text),
                            sx(0.4 * kYLabelBandPx), sy(0.5 * (b.top + b.bottom)));
    }

  std::string s = "set multiplot\n";
  if (shared_key) {
    // The shared legend is a panel of its own across the top band: only key entries, no axes.
    s += fmt::format("set lmargin at screen 0\nset rmargin at screen 1\nset tmargin at screen 1\nset bmargin at {}\n"
                     "unset border\nunset tics\nset xrange [0:1]\nset yrange [0:1]\n"
                     "set key center center horizontal maxcols {} Left reverse samplen 2\n",
                     sy(h - top_band), kLegendColumns);
    // (gnuplot 5.4 fails an assertion on a plot of key entries alone, hence the NaN.)
    s += "plot NaN notitle";
    for (const auto& entry : grid.legend)
      s += fmt::format(", \\\n     keyentry {} title {}", entry.style, GnuplotQuote(entry.title));
    s += "\nset border\nset tics\nunset key\nset autoscale xy\n";
  }
  s += grid.settings;
  // The labels are drawn with the first panel that has a plot.
  bool labels_drawn = false;
  for (std::size_t c = 0; c < grid.cells.size(); ++c)
    for (std::size_t r = 0; r < stacked && r < grid.cells[c].size(); ++r) {
      const Panel& p = grid.cells[c][r];
      if (p.plot.empty()) continue;
      const Box b = box(c, r);
      s += fmt::format("set lmargin at {}\nset rmargin at {}\nset tmargin at {}\nset bmargin at {}\n", sx(b.left),
                       sx(b.right), sy(b.top), sy(b.bottom));
      s += r == 0 ? fmt::format("set title {}\n", GnuplotQuote(p.title)) : std::string("unset title\n");
      // The stacked panels of a cell share the time axis: tick labels under the lowest only.
      s += r + 1 == stacked ? "set format x '% h'\n" : "set format x ''\n";
      if (!shared_key)
        s += r == 0 ? fmt::format("set key at {}, {} left top vertical Left reverse samplen 2\n", sx(b.right + 8.0),
                                  sy(b.top))
                    : std::string("unset key\n");
      s += "unset arrow\nunset object\nset autoscale y\nset ytics autofreq\n" + p.settings;
      if (!labels_drawn) s += labels;
      s += p.plot;
      if (p.plot.back() != '\n') s += "\n";
      if (!labels_drawn)
        for (int id = 1001; id <= last_label; ++id) s += fmt::format("unset label {}\n", id);
      labels_drawn = true;
    }
  return s + "unset multiplot\n";
}

std::string GnuplotScript(const FigureSpec& spec, bool png) {
  std::string s;
  s += GnuplotComment("drumlab report figure: " + spec.title);
  s += GnuplotComment(fmt::format("Data: {}.dat. {}", spec.id, spec.columns));
  s += GnuplotComment(fmt::format("Re-render from this folder: gnuplot {}.gp (writes {}.svg{})", spec.id, spec.id,
                                  png ? fmt::format(" and {}.png", spec.id) : std::string()));
  s += "set encoding utf8\n";
  s += fmt::format("datafile = '{}.dat'\n", spec.id);
  s += fmt::format("do for [format in \"{}\"] {{\n", png ? "svg png" : "svg");
  s += "  reset\n";
  s += "  if (format eq \"svg\") {\n";
  s += fmt::format(
      "    set terminal svg size {},{} dynamic noenhanced font 'sans,13' background rgb 'white'\n",
      spec.width_px, spec.height_px);
  s += fmt::format("    set output '{}.svg'\n", spec.id);
  s += "  } else {\n";
  s += fmt::format(
      "    set terminal pngcairo size {},{} noenhanced font 'sans,11' background rgb 'white'\n",
      spec.width_px * 4 / 3, spec.height_px * 4 / 3);
  s += fmt::format("    set output '{}.png'\n", spec.id);
  s += "  }\n";
  std::istringstream body(spec.body);
  std::string line;
  while (std::getline(body, line)) s += "  " + line + "\n";
  s += "  unset output\n";
  s += "}\n";
  return s;
}

FigureRecord WriteFigureFiles(const fs::path& dir, const FigureSpec& spec, bool png) {
  FigureRecord r;
  r.id = spec.id;
  r.section = spec.section;
  r.title = spec.title;
  r.data = spec.id + ".dat";
  r.script = spec.id + ".gp";
  r.svg = spec.id + ".svg";
  if (png) r.png = spec.id + ".png";
  const std::string header = GnuplotComment("drumlab report figure: " + spec.title) + GnuplotComment(spec.columns);
  WriteFileAtomically(dir / r.data, header + spec.data);
  WriteFileAtomically(dir / r.script, GnuplotScript(spec, png));
  return r;
}

std::string FindProgram(const std::string& program) {
  if (program.empty()) return {};
  auto executable = [](const fs::path& p) {
    std::error_code ec;
    return fs::is_regular_file(p, ec) && ::access(p.c_str(), X_OK) == 0;
  };
  if (program.find('/') != std::string::npos) return executable(program) ? program : std::string();
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "/usr/bin:/bin");
  std::string d;
  while (std::getline(dirs, d, ':')) {
    if (d.empty()) continue;
    const fs::path candidate = fs::path(d) / program;
    if (executable(candidate)) return candidate.string();
  }
  return {};
}

namespace {

struct Running {
  std::size_t index = 0;
  pid_t pid = -1;
  fs::path log;
  std::chrono::steady_clock::time_point start;
};

pid_t Spawn(const fs::path& dir, const std::string& gnuplot, const std::string& script, const fs::path& log) {
  // Opened here, as every output is (never through a link); the child only redirects to it.
  const int fd = OpenOutputFile(log.is_absolute() ? log : dir / log, OutputMode::kReplace);
  const pid_t pid = ::fork();
  if (pid != 0) {  // parent (or -1)
    ::close(fd);
    return pid;
  }
  // Child: run in the figures folder so the script's relative paths resolve as for a user.
  if (::chdir(dir.c_str()) != 0) ::_exit(126);
  ::dup2(fd, 1);  // dup2 clears O_CLOEXEC on the copies, so gnuplot keeps them
  ::dup2(fd, 2);
  const int null_in = ::open("/dev/null", O_RDONLY);
  if (null_in >= 0) ::dup2(null_in, 0);
  ::execl(gnuplot.c_str(), gnuplot.c_str(), script.c_str(), static_cast<char*>(nullptr));
  ::_exit(127);
}

std::string Tail(const fs::path& log) {
  std::string text;
  try {
    text = ReadFile(log);
  } catch (const std::exception&) {
    return {};
  }
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  if (text.size() > 400) text = "..." + text.substr(text.size() - 400);
  return text;
}

void Finish(const fs::path& dir, const Running& run, int status, bool timed_out, FigureRecord* fig) {
  std::error_code ec;
  const std::string tail = Tail(run.log);
  fs::remove(run.log, ec);
  if (timed_out) {
    fig->reason = "gnuplot did not finish in time";
    return;
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    fig->reason = fmt::format("gnuplot failed (exit {}){}", WIFEXITED(status) ? WEXITSTATUS(status) : -1,
                              tail.empty() ? std::string() : ": " + tail);
    return;
  }
  for (const std::string& out : {fig->svg, fig->png}) {
    if (out.empty()) continue;
    if (!fs::is_regular_file(dir / out, ec) || fs::file_size(dir / out, ec) == 0) {
      fig->reason = fmt::format("gnuplot wrote no {}{}", out, tail.empty() ? std::string() : ": " + tail);
      return;
    }
  }
  fig->rendered = true;
}

}  // namespace

void RenderFigures(const fs::path& dir, const std::string& gnuplot, double timeout_s,
                   std::vector<FigureRecord>* figures) {
  const std::string program = FindProgram(gnuplot);
  if (program.empty()) {
    for (auto& f : *figures)
      f.reason = fmt::format("gnuplot not found ('{}'); the data file and the script are beside the figure", gnuplot);
    return;
  }
  // gnuplot is single-threaded; a few at a time keep a small machine responsive.
  const std::size_t max_parallel = std::max(2u, std::thread::hardware_concurrency());
  std::vector<Running> running;
  std::size_t next = 0;
  while (next < figures->size() || !running.empty()) {
    while (next < figures->size() && running.size() < max_parallel) {
      FigureRecord& f = (*figures)[next];
      Running run;
      run.index = next;
      run.log = dir / fmt::format(".{}.gnuplot.log", f.id);
      run.start = std::chrono::steady_clock::now();
      run.pid = Spawn(dir, program, f.script, run.log);
      if (run.pid < 0) {
        f.reason = "could not start gnuplot (fork failed)";
      } else {
        running.push_back(run);
      }
      ++next;
    }
    bool progressed = false;
    for (std::size_t k = 0; k < running.size();) {
      Running& run = running[k];
      int status = 0;
      const pid_t done = ::waitpid(run.pid, &status, WNOHANG);
      const double elapsed =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - run.start).count();
      if (done == run.pid || done < 0) {
        Finish(dir, run, done < 0 ? 1 << 8 : status, false, &(*figures)[run.index]);
      } else if (elapsed > timeout_s) {
        ::kill(run.pid, SIGKILL);
        ::waitpid(run.pid, &status, 0);
        Finish(dir, run, status, true, &(*figures)[run.index]);
      } else {
        ++k;
        continue;
      }
      running.erase(running.begin() + static_cast<std::ptrdiff_t>(k));
      progressed = true;
    }
    if (!progressed && !running.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

std::string InlineSvg(const std::string& svg, const std::string& prefix) {
  const std::size_t start = svg.find("<svg");
  if (start == std::string::npos) throw RuntimeFailure("gnuplot SVG output has no <svg> element");
  const std::string body = svg.substr(start);
  if (body.find("<script") != std::string::npos) throw RuntimeFailure("gnuplot SVG output holds a <script>");
  // One linear pass (std::regex is slow on the megabyte SVGs of large particle plots): prefix
  // id="x" / id='x', href="#x" / xlink:href='#x' and url(#x).
  std::string out;
  out.reserve(body.size() + body.size() / 8);
  auto at = [&](std::size_t i, std::string_view token) { return body.compare(i, token.size(), token) == 0; };
  for (std::size_t i = 0; i < body.size();) {
    const bool boundary = i > 0 && (body[i - 1] == ' ' || body[i - 1] == '\t' || body[i - 1] == '\n');
    if (boundary && (at(i, "id=\"") || at(i, "id='"))) {
      out.append(body, i, 4);
      out += prefix;
      i += 4;
    } else if (at(i, "href=\"#") || at(i, "href='#")) {
      out.append(body, i, 7);
      out += prefix;
      i += 7;
    } else if (at(i, "url(#")) {
      out += "url(#";
      out += prefix;
      i += 5;
    } else if (at(i, "<title>Gnuplot</title>")) {
      // gnuplot's own title becomes a tooltip saying "Gnuplot"; the caption says more.
      i += std::string_view("<title>Gnuplot</title>").size();
    } else {
      out += body[i++];
    }
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  return out;
}

}  // namespace drumlab::reports::internal

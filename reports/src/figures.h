// Figure files (data + gnuplot script), the gnuplot runner and SVG inlining. Internal.
#ifndef DRUMLAB_REPORTS_SRC_FIGURES_H_
#define DRUMLAB_REPORTS_SRC_FIGURES_H_

#include <filesystem>
#include <string>
#include <vector>

#include "drumlab/reports/report.h"

namespace drumlab::reports::internal {

struct FigureSpec {
  std::string id;       // file stem
  std::string section;
  std::string title;
  std::string caption;  // XHTML-escaped already
  std::string columns;  // description of the data file's columns (goes into both files)
  std::string data;     // text of <id>.dat (blocks separated by two blank lines)
  std::string body;     // gnuplot commands that draw the figure; `datafile` names the data file
  int width_px = 900;
  int height_px = 560;
};

// The two ways a string from data or a file name (a condition is a folder name) may enter a
// gnuplot script or data file; nothing else from data goes in. Both make the text valid UTF-8
// and turn every control character into a space, so a newline in a name never starts a new
// command line.
// A single-quoted gnuplot string literal (no backquote or macro expansion happens inside one).
std::string GnuplotQuote(const std::string& text);
// A whole comment line "# text\n".
std::string GnuplotComment(const std::string& text);

// A figure of several panels in a grid, as the paper's figures (a), (b), ...: one cell per
// condition, each cell a stack of panels sharing the time axis (a curve above its residual), the
// axis labels written once for the whole grid, and the legend outside the data.
struct Panel {
  std::string title;     // cell title (top panel only); text from data allowed, quoted here
  std::string settings;  // gnuplot commands for this panel only (ranges, arrows)
  std::string plot;      // the plot command; its titles make the legend entries; empty = no panel
  // Replaces row_labels[r] beside the grid row of a cell in the first column (panels of one row
  // whose quantities differ: a corner plot, one parameter per row).
  std::string y_label;
};
struct PanelGrid {
  int columns = 1;
  std::string x_label;                     // shared by every column, with its unit
  std::vector<std::string> column_labels;  // or one x label per column (replaces x_label)
  std::vector<std::string> row_labels;     // y label of each stacked panel of a cell, with its unit
  std::vector<double> row_heights;      // relative heights of the stacked panels
  std::string settings;                 // gnuplot commands for every panel (grid, x range)
  std::vector<std::vector<Panel>> cells;  // cells[c][r]: the r-th stacked panel of cell c
  // The legend: entries that mean the same in every cell make one legend above the grid (the
  // panels' plots then say notitle); without them each cell's top panel has its own legend, made
  // from its plot's titles, on its right, key_width_px wide.
  struct LegendEntry {
    std::string style;  // gnuplot "with ..." clause of the entry's sample
    std::string title;  // text from data allowed, quoted here
  };
  std::vector<LegendEntry> legend;
  int key_width_px = 220;
};
// The gnuplot commands of the whole grid (a FigureSpec body) for a figure of the given size.
std::string MultiPanelPlot(const PanelGrid& grid, int width_px, int height_px);

// The .gp script of a figure: it renders <id>.svg (and <id>.png) when run from its folder.
std::string GnuplotScript(const FigureSpec& spec, bool png);

// Writes <id>.dat and <id>.gp into `dir`; the record is not rendered yet.
FigureRecord WriteFigureFiles(const std::filesystem::path& dir, const FigureSpec& spec, bool png);

// Path of the gnuplot program, or "" when it cannot be found.
std::string FindProgram(const std::string& program);

// Runs gnuplot on every figure's script (a few at a time) in `dir`; fills rendered/reason.
void RenderFigures(const std::filesystem::path& dir, const std::string& gnuplot, double timeout_s,
                   std::vector<FigureRecord>* figures);

// Prepares gnuplot SVG text for inlining in XHTML: drops the XML declaration and DOCTYPE and
// prefixes every id (and the references to it) with `prefix`, so several figures on one page do
// not share clip paths or markers. Throws RuntimeFailure if the text holds no <svg> element or
// holds a <script>.
std::string InlineSvg(const std::string& svg, const std::string& prefix);

}  // namespace drumlab::reports::internal

#endif  // DRUMLAB_REPORTS_SRC_FIGURES_H_

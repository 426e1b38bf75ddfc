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

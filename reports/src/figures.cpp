#include "figures.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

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
  const pid_t pid = ::fork();
  if (pid != 0) return pid;  // parent (or -1)
  // Child: run in the figures folder so the script's relative paths resolve as for a user.
  if (::chdir(dir.c_str()) != 0) ::_exit(126);
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd >= 0) {
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    ::close(fd);
  }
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

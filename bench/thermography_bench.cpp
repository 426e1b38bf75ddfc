// Import + conversion + ROI statistics of 640x480 frames per format on one core (the issue's
// floor: 500 frames/s; 30 min of A700 recording at 30 Hz is 54 000 frames).
//   thermography_bench [--frames N] [--csv-frames N] [--dir DIR] [--bed] [--format NAME]...
// Files are written first (not timed), then read from the page cache; times are wall clock of
// ImportRecording including Recording::Open (indexing, time stamps).
#include <chrono>
#include <ctime>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>

#include "drumlab/thermography/import.h"
#include "drumlab/thermography/synth.h"

int main(int argc, char** argv) {
  using namespace drumlab::thermography;
  int frames = 200, csv_frames = 20;
  std::filesystem::path dir = std::filesystem::temp_directory_path() / "drumlab-thermography-bench";
  bool bed = false;
  std::vector<SynthFormat> formats;  // all when none is named
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--frames" && i + 1 < argc) frames = std::stoi(argv[++i]);
    else if (a == "--csv-frames" && i + 1 < argc) csv_frames = std::stoi(argv[++i]);
    else if (a == "--dir" && i + 1 < argc) dir = argv[++i];
    else if (a == "--bed") bed = true;
    else if (a == "--format" && i + 1 < argc) formats.push_back(ParseSynthFormat(argv[++i]));
    else {
      std::fprintf(stderr, "usage: thermography_bench [--frames N] [--csv-frames N] [--dir DIR] [--bed] [--format NAME]...\n");
      return 2;
    }
  }
  SceneOptions s;  // 640x480, drum r = 200 px, NETD 30 mK
  s.scene.window_transmission = 0.8;
  s.scene.window_K = 300.0;
  ImportOptions o;
  o.rois = {SuggestedBedRoi(s, 80)};
  if (bed) o.drum = s.drum;
  // frames_per_s: wall clock; cpu_frames_per_s: process CPU time (less sensitive to other jobs
  // on a shared machine; the import is single-threaded).
  std::printf("format,frames,frames_per_s,cpu_frames_per_s,all_threads_frames_per_s,mean_K_first,bytes_per_frame\n");
  if (formats.empty()) formats = AllSynthFormats();
  for (SynthFormat fmt : formats) {
    const int n = fmt == SynthFormat("csv") ? csv_frames : frames;
    std::vector<double> times(static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k) times[static_cast<std::size_t>(k)] = k / 30.0;
    const auto d = dir / ToString(fmt);
    std::filesystem::remove_all(d);
    const RecordingFiles files = RenderRecording(s, times, [](double t) { return 300.0 + 0.01 * t; }, fmt, d);
    std::uintmax_t bytes = 0;
    for (const auto& f : files.files) bytes += std::filesystem::file_size(f);
    // Warm-up pass (page cache, allocations), then the timed pass.
    (void)ImportFiles(files.files, o);
    const auto t0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    const auto res = ImportFiles(files.files, o);
    const double cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ImportOptions all = o;
    all.threads = 0;
    const auto t1 = std::chrono::steady_clock::now();
    (void)ImportFiles(files.files, all);
    const double el_all = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    std::printf("%s,%d,%.1f,%.1f,%.1f,%.4f,%ju\n", ToString(fmt), n, n / el, n / cpu, n / el_all,
                res.front().rois[0].mean_K, bytes / n);
    std::fflush(stdout);
    std::filesystem::remove_all(d);
  }
  std::filesystem::remove_all(dir);
  return 0;
}

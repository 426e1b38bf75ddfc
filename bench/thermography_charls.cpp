// Where a CSQ frame's time goes: CharLS 2.4 JPEG-LS decode on its own (the raw payloads, one
// decoder per frame as the C API requires, into one preallocated buffer) against the whole
// MultiFrameFile::Read, on the real SampleCSQ.csq and on a synthetic 640x480 recording; with the
// compressed bits per pixel, NEAR, and the sensor noise of each (std of the difference of
// horizontal neighbours / sqrt 2, in counts) to judge whether the synthetic noise is realistic.
//   thermography_charls [--csq FILE] [--frames N] [--repeat R] [--dir DIR]
#include <charls/charls.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "drumlab/thermography/readers.h"
#include "drumlab/thermography/synth.h"

namespace {

using namespace drumlab::thermography;

double CpuSeconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

struct Payload {
  const std::uint8_t* data;
  std::size_t size;
};

// The JPEG-LS streams (FF D8 FF F7 = SOI + SOF55) of each frame, up to the next frame.
std::vector<Payload> JpegLsPayloads(const std::vector<std::uint8_t>& file, const std::vector<std::uint64_t>& offsets) {
  std::vector<Payload> out;
  for (std::size_t i = 0; i < offsets.size(); ++i) {
    const std::size_t end = i + 1 < offsets.size() ? offsets[i + 1] : file.size();
    for (std::size_t p = offsets[i]; p + 4 <= end; ++p)
      if (file[p] == 0xff && file[p + 1] == 0xd8 && file[p + 2] == 0xff && file[p + 3] == 0xf7) {
        out.push_back({file.data() + p, end - p});
        break;
      }
  }
  return out;
}

bool Check(charls_jpegls_errc rc, const char* what) {
  if (static_cast<int>(rc) == 0) return true;
  std::fprintf(stderr, "%s: %s\n", what, charls_get_error_message(rc));
  return false;
}

void Measure(const std::string& label, const std::filesystem::path& csq, int repeat) {
  std::ifstream in(csq, std::ios::binary);
  const std::vector<std::uint8_t> file((std::istreambuf_iterator<char>(in)), {});
  const MultiFrameFile m = MultiFrameFile::Open(csq);
  const std::vector<Payload> payloads = JpegLsPayloads(file, m.offsets());
  std::vector<std::uint16_t> pixels;
  double bytes = 0, near = 0, noise = 0;
  int width = 0, height = 0;
  const double c0 = CpuSeconds();
  for (int r = 0; r < repeat; ++r) {
    for (const Payload& p : payloads) {
      charls_jpegls_decoder* d = charls_jpegls_decoder_create();
      charls_frame_info fi{};
      std::int32_t n = 0;
      bool ok = Check(charls_jpegls_decoder_set_source_buffer(d, p.data, p.size), "source") &&
                Check(charls_jpegls_decoder_read_header(d), "header") &&
                Check(charls_jpegls_decoder_get_frame_info(d, &fi), "frame info") &&
                Check(charls_jpegls_decoder_get_near_lossless(d, 0, &n), "near");
      pixels.resize(static_cast<std::size_t>(fi.width) * fi.height);
      ok = ok && Check(charls_jpegls_decoder_decode_to_buffer(d, pixels.data(), pixels.size() * 2, 0), "decode");
      if (ok && r == 0) {
        width = static_cast<int>(fi.width);
        height = static_cast<int>(fi.height);
        near += n;
        // End of the scan: the EOI marker after the entropy-coded data.
        std::size_t used = p.size;
        for (std::size_t k = 2; k + 1 < p.size; ++k)
          if (p.data[k] == 0xff && p.data[k + 1] == 0xd9) used = k + 2;
        bytes += static_cast<double>(used);
        double s = 0, s2 = 0;
        std::size_t cnt = 0;
        for (std::size_t y = 0; y < fi.height; ++y)
          for (std::size_t x = 1; x < fi.width; ++x) {
            const double dlt = double(pixels[y * fi.width + x]) - pixels[y * fi.width + x - 1];
            s += dlt;
            s2 += dlt * dlt;
            ++cnt;
          }
        noise += std::sqrt((s2 / cnt - (s / cnt) * (s / cnt)) / 2.0);
      }
      charls_jpegls_decoder_destroy(d);
    }
  }
  const double charls_s = (CpuSeconds() - c0) / (repeat * payloads.size());
  // Decoder reuse: CharLS 2.4 accepts a source buffer only once per decoder.
  charls_jpegls_decoder* d = charls_jpegls_decoder_create();
  (void)charls_jpegls_decoder_set_source_buffer(d, payloads[0].data, payloads[0].size);
  const bool reusable =
      charls_jpegls_decoder_set_source_buffer(d, payloads[0].data, payloads[0].size) == charls_jpegls_errc{};
  charls_jpegls_decoder_destroy(d);
  Frame f;
  const double c1 = CpuSeconds();
  for (int r = 0; r < repeat; ++r)
    for (std::size_t i = 0; i < m.size(); ++i) m.Read(i, &f);
  const double read_s = (CpuSeconds() - c1) / (repeat * m.size());
  const double k = static_cast<double>(payloads.size());
  std::printf("%s,%zu,%dx%d,%.2f,%.1f,%.2f,%.3f,%.3f,%.0f,%.0f,%s\n", label.c_str(), payloads.size(), width, height,
              bytes * 8 / k / (double(width) * height), near / k, noise / k, charls_s * 1e3, read_s * 1e3,
              1.0 / charls_s * (double(width) * height) / (640.0 * 480.0), 1.0 / read_s, reusable ? "yes" : "no");
}

}  // namespace

int main(int argc, char** argv) {
  std::filesystem::path real = std::filesystem::path(DRUMLAB_SOURCE_DIR) / ".." / "shared" / "data" / "flir" / "SampleCSQ.csq";
  std::filesystem::path dir = std::filesystem::temp_directory_path() / "drumlab-thermography-charls";
  int frames = 60, repeat = 5;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--csq" && i + 1 < argc) real = argv[++i];
    else if (a == "--frames" && i + 1 < argc) frames = std::stoi(argv[++i]);
    else if (a == "--repeat" && i + 1 < argc) repeat = std::stoi(argv[++i]);
    else if (a == "--dir" && i + 1 < argc) dir = argv[++i];
    else {
      std::fprintf(stderr, "usage: thermography_charls [--csq FILE] [--frames N] [--repeat R] [--dir DIR]\n");
      return 2;
    }
  }
  std::printf("recording,frames,size,bits_per_pixel,near,noise_counts,charls_ms_per_frame,read_ms_per_frame,"
              "charls_frames_per_s_at_640x480,read_frames_per_s,decoder_reusable\n");
  if (std::filesystem::exists(real)) Measure("SampleCSQ.csq", real, repeat);
  else std::fprintf(stderr, "%s not found: real recording skipped\n", real.c_str());
  SceneOptions s;  // as thermography_bench: 640x480, NETD 30 mK, mesh window
  s.scene.window_transmission = 0.8;
  s.scene.window_K = 300.0;
  std::vector<double> times(static_cast<std::size_t>(frames));
  for (int k = 0; k < frames; ++k) times[static_cast<std::size_t>(k)] = k / 30.0;
  std::filesystem::remove_all(dir);
  const RecordingFiles files = RenderRecording(s, times, [](double t) { return 300.0 + 0.01 * t; }, SynthFormat("csq"), dir);
  Measure("synthetic 640x480", files.files.at(0), repeat);
  std::filesystem::remove_all(dir);
  return 0;
}

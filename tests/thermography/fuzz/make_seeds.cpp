// Writes small seed files for the fuzz targets: make_seeds DIR -> DIR/<target>/seed_*.
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include "drumlab/thermography/synth.h"
#include "drumlab/thermography/writers.h"
#include "formats/format_table.h"

int main(int argc, char** argv) {
  using namespace drumlab::thermography;
  if (argc != 2) {
    std::cerr << "usage: make_seeds DIR\n";
    return 2;
  }
  const std::filesystem::path dir = argv[1];
  for (const auto& format : detail::FormatTable()) std::filesystem::create_directories(dir / format.fuzz_target);
  SceneOptions s;
  s.width = 24;
  s.height = 16;
  s.drum = {12, 8, 7};
  s.ring_width_px = 1;
  Frame f0 = RenderFrame(s, 0.0, 305.0, 0).frame;
  f0.tools.push_back({MeasurementTool::kArea, {1, 2, 8, 6}, "1"});
  const Frame f1 = RenderFrame(s, 1.0, 306.0, 1).frame;
  const std::vector<Frame> two = {f0, f1};
  WriteFlirJpeg(dir / "flir_jpeg" / "seed_le.jpg", f0, RawEncoding::kLittleEndian);
  WriteFlirJpeg(dir / "flir_jpeg" / "seed_png.jpg", f0, RawEncoding::kPng);
  WriteSeq(dir / "seq" / "seed.seq", two);
  WriteCsq(dir / "csq" / "seed.csq", two);
  WriteTLinearTiff(dir / "tlinear_tiff" / "seed.tiff", ToTemperatureLinear(f0, 0.01));
  WriteTLinearPng(dir / "tlinear_png" / "seed.png", ToTemperatureLinear(f0, 0.1));
  std::vector<float> k(f0.pixels(), 300.5f);
  WriteCsvMatrix(dir / "csv" / "seed_comma.csv", f0.width, f0.height, k);
  CsvWriteOptions semi;
  semi.separator = ';';
  semi.decimal_comma = true;
  WriteCsvMatrix(dir / "csv" / "seed_semicolon.csv", f0.width, f0.height, k, semi);
  // Thermimage raw: the fuzz input is the file name on the first line, then the payload.
  std::string raw = "seed_W4_H3_F2_I0.5.raw\n";
  for (int i = 0; i < 4 * 3 * 2; ++i) {
    const float celsius = 20.0f + 0.25f * static_cast<float>(i);
    char b[4];
    std::memcpy(b, &celsius, 4);  // little-endian hosts, as the format
    raw.append(b, 4);
  }
  std::ofstream(dir / "thermimage_raw" / "seed.bin", std::ios::binary) << raw;
  return 0;
}

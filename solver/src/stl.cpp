#include "drumlab/solver/stl.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <numbers>
#include <sstream>

#include <fmt/format.h>

#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"

namespace drumlab::solver {
namespace {

float ReadFloat(const std::string& bytes, std::size_t offset) {
  std::uint32_t u = 0;
  for (int k = 3; k >= 0; --k) u = (u << 8) | static_cast<unsigned char>(bytes[offset + k]);
  return std::bit_cast<float>(u);
}

void PutFloat(std::string& out, float value) {
  const std::uint32_t u = std::bit_cast<std::uint32_t>(value);
  for (int k = 0; k < 4; ++k) out.push_back(static_cast<char>((u >> (8 * k)) & 0xff));
}

void PutU32(std::string& out, std::uint32_t u) {
  for (int k = 0; k < 4; ++k) out.push_back(static_cast<char>((u >> (8 * k)) & 0xff));
}

TriangleMesh ParseBinary(const std::string& bytes, const std::filesystem::path& path, double scale) {
  TriangleMesh mesh;
  std::uint32_t count = 0;
  for (int k = 3; k >= 0; --k) count = (count << 8) | static_cast<unsigned char>(bytes[80 + k]);
  mesh.triangles.reserve(count);
  for (std::uint32_t t = 0; t < count; ++t) {
    const std::size_t base = 84 + 50 * static_cast<std::size_t>(t) + 12;  // skip the normal
    std::array<Vec3, 3> tri;
    for (int v = 0; v < 3; ++v) {
      const std::size_t o = base + 12 * v;
      tri[v] = {scale * ReadFloat(bytes, o), scale * ReadFloat(bytes, o + 4), scale * ReadFloat(bytes, o + 8)};
      if (!std::isfinite(tri[v].x) || !std::isfinite(tri[v].y) || !std::isfinite(tri[v].z)) {
        throw InputError(fmt::format("{}: byte offset {}: triangle {} has a non-finite vertex coordinate",
                                     path.string(), o, t));
      }
    }
    mesh.triangles.push_back(tri);
  }
  return mesh;
}

TriangleMesh ParseAscii(const std::string& text, const std::filesystem::path& path, double scale) {
  TriangleMesh mesh;
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  std::array<Vec3, 3> tri;
  int vertices = 0;
  bool in_facet = false;
  bool seen_solid = false;
  while (std::getline(in, line)) {
    ++line_no;
    std::istringstream ls(line);
    std::string word;
    if (!(ls >> word)) continue;
    auto fail = [&](const std::string& what) {
      throw InputError(fmt::format("{}:{}: {} (line `{}`)", path.string(), line_no, what, line));
    };
    if (word == "solid") {
      seen_solid = true;
    } else if (word == "facet") {
      if (!seen_solid) fail("expected `solid` before the first facet");
      if (in_facet) fail("`facet` inside a facet: expected `endfacet`");
      in_facet = true;
      vertices = 0;
    } else if (word == "outer" || word == "endloop") {
      if (!in_facet) fail("`" + word + "` outside a facet");
    } else if (word == "vertex") {
      if (!in_facet) fail("`vertex` outside a facet");
      if (vertices == 3) fail("a facet has more than 3 vertices");
      double x = 0, y = 0, z = 0;
      if (!(ls >> x >> y >> z)) fail("expected three numbers after `vertex`");
      if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) fail("non-finite vertex coordinate");
      tri[vertices++] = {scale * x, scale * y, scale * z};
    } else if (word == "endfacet") {
      if (!in_facet) fail("`endfacet` without `facet`");
      if (vertices != 3) fail(fmt::format("a facet has {} vertices, expected 3", vertices));
      mesh.triangles.push_back(tri);
      in_facet = false;
    } else if (word == "endsolid") {
      if (in_facet) fail("`endsolid` inside a facet");
    } else {
      fail("unknown keyword `" + word + "`, expected solid/facet/outer loop/vertex/endloop/endfacet/endsolid");
    }
  }
  if (in_facet) {
    throw InputError(fmt::format("{}:{}: file ends inside a facet (expected `endfacet`)", path.string(), line_no));
  }
  return mesh;
}

}  // namespace

TriangleMesh ReadStl(const std::filesystem::path& path, double scale) {
  const std::string bytes = ReadFile(path);
  TriangleMesh mesh;
  bool binary = false;
  if (bytes.size() >= 84) {
    std::uint32_t count = 0;
    for (int k = 3; k >= 0; --k) count = (count << 8) | static_cast<unsigned char>(bytes[80 + k]);
    binary = bytes.size() == 84 + 50 * static_cast<std::size_t>(count);
  }
  const bool looks_ascii = bytes.compare(0, 5, "solid") == 0 && bytes.find("facet") != std::string::npos;
  if (binary) {
    mesh = ParseBinary(bytes, path, scale);
  } else if (looks_ascii) {
    mesh = ParseAscii(bytes, path, scale);
  } else if (bytes.size() >= 84) {
    std::uint32_t count = 0;
    for (int k = 3; k >= 0; --k) count = (count << 8) | static_cast<unsigned char>(bytes[80 + k]);
    throw InputError(fmt::format(
        "{}: not an STL file: not ASCII (no `solid ... facet`) and, read as binary, byte offset 80 "
        "declares {} triangles, which needs {} bytes, but the file has {}",
        path.string(), count, 84 + 50 * static_cast<std::size_t>(count), bytes.size()));
  } else {
    throw InputError(fmt::format("{}: not an STL file: {} bytes, too short for binary STL (84-byte header) "
                                 "and not ASCII STL",
                                 path.string(), bytes.size()));
  }
  if (mesh.triangles.empty()) throw InputError(fmt::format("{}: STL file holds no triangles", path.string()));
  mesh.name = path.filename().string();
  return mesh;
}

void WriteStlAscii(const std::filesystem::path& path, const TriangleMesh& mesh) {
  std::string out = "solid " + mesh.name + "\n";
  for (const auto& t : mesh.triangles) {
    Vec3 n = Cross(t[1] - t[0], t[2] - t[0]);
    const double len = Norm(n);
    if (len > 0) n *= 1.0 / len;
    out += fmt::format("  facet normal {:.9g} {:.9g} {:.9g}\n    outer loop\n", n.x, n.y, n.z);
    for (const auto& v : t) out += fmt::format("      vertex {:.17g} {:.17g} {:.17g}\n", v.x, v.y, v.z);
    out += "    endloop\n  endfacet\n";
  }
  out += "endsolid " + mesh.name + "\n";
  WriteFileAtomically(path, out);
}

void WriteStlBinary(const std::filesystem::path& path, const TriangleMesh& mesh) {
  std::string out(80, ' ');
  std::memcpy(out.data(), "drumlab binary STL", 18);
  PutU32(out, static_cast<std::uint32_t>(mesh.triangles.size()));
  for (const auto& t : mesh.triangles) {
    Vec3 n = Cross(t[1] - t[0], t[2] - t[0]);
    const double len = Norm(n);
    if (len > 0) n *= 1.0 / len;
    PutFloat(out, static_cast<float>(n.x));
    PutFloat(out, static_cast<float>(n.y));
    PutFloat(out, static_cast<float>(n.z));
    for (const auto& v : t) {
      PutFloat(out, static_cast<float>(v.x));
      PutFloat(out, static_cast<float>(v.y));
      PutFloat(out, static_cast<float>(v.z));
    }
    out.push_back(0);
    out.push_back(0);
  }
  WriteFileAtomically(path, out);
}

std::vector<TriangleMesh> MakeDrumMeshes(double inner_diameter_m, double depth_m, int segments, int disc_segments,
                                         double disc_band_m) {
  const double r = 0.5 * inner_diameter_m;
  TriangleMesh ring{"ring", {}}, back{"back_wall", {}}, front{"front_wall", {}};
  auto at_n = [](double radius, int k, int n, double z) {
    const double a = 2.0 * std::numbers::pi * k / n;
    return Vec3{radius * std::cos(a), radius * std::sin(a), z};
  };
  auto at = [&](double radius, int k, double z) { return at_n(radius, k, segments, z); };
  for (int k = 0; k < segments; ++k) {
    const Vec3 p0 = at(r, k, 0.0), p1 = at(r, k + 1, 0.0);
    const Vec3 q0 = at(r, k, depth_m), q1 = at(r, k + 1, depth_m);
    ring.triangles.push_back({p0, p1, q1});
    ring.triangles.push_back({p0, q1, q0});
  }
  // Discs as concentric bands about as wide as the ring facets are long (no long slivers, whose
  // bounding boxes would cover half the drum in a mesh neighbour search).
  const int ds = disc_segments > 0 ? disc_segments : segments;
  const double facet = disc_band_m > 0 ? disc_band_m : 2.0 * std::numbers::pi * r / segments;
  const int bands = std::max(1, static_cast<int>(std::ceil(r / std::max(facet, r / 64.0))));
  for (int b = 0; b < bands; ++b) {
    const double r0 = r * b / bands, r1 = r * (b + 1) / bands;
    for (int k = 0; k < ds; ++k) {
      for (double z : {0.0, depth_m}) {
        TriangleMesh& disc = z == 0.0 ? back : front;
        const Vec3 a0 = at_n(r0, k, ds, z), a1 = at_n(r0, k + 1, ds, z), b0 = at_n(r1, k, ds, z),
                   b1 = at_n(r1, k + 1, ds, z);
        // Normals towards the inside of the drum: +z at the back, -z at the front.
        if (z == 0.0) {
          if (b > 0) disc.triangles.push_back({a0, b1, a1});
          disc.triangles.push_back({a0, b0, b1});
        } else {
          if (b > 0) disc.triangles.push_back({a0, a1, b1});
          disc.triangles.push_back({a0, b1, b0});
        }
      }
    }
  }
  return {ring, back, front};
}

}  // namespace drumlab::solver

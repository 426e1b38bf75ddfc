// Triangle-mesh walls from STL files (ASCII and binary) and a generator of the paper's drum as a
// mesh (ring, back and front discs), so mesh and analytic drums can be compared.
#ifndef DRUMLAB_SOLVER_STL_H_
#define DRUMLAB_SOLVER_STL_H_

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "drumlab/solver/vec3.h"

namespace drumlab::solver {

struct TriangleMesh {
  std::string name;
  std::vector<std::array<Vec3, 3>> triangles;
};

// Reads ASCII or binary STL (detected from the content: a binary file's size is 84 + 50 n).
// Coordinates are multiplied by `scale`. Throws InputError naming the file and the line (ASCII) or
// byte offset (binary) and what was expected; an empty mesh is an error too.
TriangleMesh ReadStl(const std::filesystem::path& path, double scale = 1.0);
void WriteStlAscii(const std::filesystem::path& path, const TriangleMesh& mesh);
void WriteStlBinary(const std::filesystem::path& path, const TriangleMesh& mesh);

// The drum as three meshes in the drum frame (axis z, back disc at z = 0, front at z = depth):
// the ring as `segments` flat facets (vertices on the circle of radius D/2) and each disc as
// concentric bands `disc_band_m` wide (0: as wide as a ring facet) of `disc_segments` sectors
// (0: `segments`).
std::vector<TriangleMesh> MakeDrumMeshes(double inner_diameter_m, double depth_m, int segments,
                                         int disc_segments = 0, double disc_band_m = 0.0);

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_STL_H_

// Internals shared by the DEM sources (not a public header).
#ifndef DRUMLAB_SOLVER_SRC_DEM_INTERNAL_H_
#define DRUMLAB_SOLVER_SRC_DEM_INTERNAL_H_

#include "drumlab/solver/vec3.h"

namespace drumlab::solver::internal {

enum class TriangleRegion { kFace, kEdge, kVertex };

// Closest point of triangle abc to p (Ericson, Real-Time Collision Detection, 5.1.5), with the
// feature it lies on.
inline Vec3 ClosestOnTriangle(Vec3 p, Vec3 a, Vec3 b, Vec3 c, TriangleRegion* region) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = Dot(ab, ap), d2 = Dot(ac, ap);
  if (d1 <= 0.0 && d2 <= 0.0) {
    *region = TriangleRegion::kVertex;
    return a;
  }
  const Vec3 bp = p - b;
  const double d3 = Dot(ab, bp), d4 = Dot(ac, bp);
  if (d3 >= 0.0 && d4 <= d3) {
    *region = TriangleRegion::kVertex;
    return b;
  }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    *region = TriangleRegion::kEdge;
    return a + (d1 / (d1 - d3)) * ab;
  }
  const Vec3 cp = p - c;
  const double d5 = Dot(ab, cp), d6 = Dot(ac, cp);
  if (d6 >= 0.0 && d5 <= d6) {
    *region = TriangleRegion::kVertex;
    return c;
  }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    *region = TriangleRegion::kEdge;
    return a + (d2 / (d2 - d6)) * ac;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    *region = TriangleRegion::kEdge;
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  }
  const double denom = 1.0 / (va + vb + vc);
  *region = TriangleRegion::kFace;
  return a + (vb * denom) * ab + (vc * denom) * ac;
}

}  // namespace drumlab::solver::internal

#endif  // DRUMLAB_SOLVER_SRC_DEM_INTERNAL_H_

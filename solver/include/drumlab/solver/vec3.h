// A plain 3-vector with the few inline operations the DEM kernels need.
#ifndef DRUMLAB_SOLVER_VEC3_H_
#define DRUMLAB_SOLVER_VEC3_H_

#include <cmath>

namespace drumlab::solver {

struct Vec3 {
  double x = 0.0, y = 0.0, z = 0.0;
};

inline Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3 operator-(Vec3 a) { return {-a.x, -a.y, -a.z}; }
inline Vec3 operator*(double s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
inline Vec3 operator*(Vec3 a, double s) { return {s * a.x, s * a.y, s * a.z}; }
inline Vec3& operator+=(Vec3& a, Vec3 b) {
  a.x += b.x;
  a.y += b.y;
  a.z += b.z;
  return a;
}
inline Vec3& operator-=(Vec3& a, Vec3 b) {
  a.x -= b.x;
  a.y -= b.y;
  a.z -= b.z;
  return a;
}
inline Vec3& operator*=(Vec3& a, double s) {
  a.x *= s;
  a.y *= s;
  a.z *= s;
  return a;
}
inline double Dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 Cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double Norm2(Vec3 a) { return Dot(a, a); }
inline double Norm(Vec3 a) { return std::sqrt(Dot(a, a)); }

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_VEC3_H_

// Space-filling designs over a box of named parameters, for fitting emulators (emulator.h): the
// Sobol' sequence (GSL's gsl_qrng_sobol, up to 40 dimensions) with a seeded random digital shift,
// extendable point by point and refinable inside a sub-box (sequential design).
//
// The design keeps the sequence's first point, the origin (index 0): only points 0 … 2^k − 1 of a
// Sobol' sequence form a (t, k, s)-net; GSL starts at index 1, and dropping the origin spoils the
// balance (Owen 2020, "On dropping the first Sobol' point"). The digital shift moves the origin off
// the corner: every coordinate, as a 32-bit fixed-point number, is XORed with a mask drawn from
// the seed (one per dimension). XOR with a constant permutes the 2^m intervals of every digit level,
// so the shifted points keep the net property (Dick & Pillichshammer 2010,
// "Digital Nets and Sequences", digitally shifted nets).
#ifndef DRUMLAB_CALIBRATION_DESIGN_H_
#define DRUMLAB_CALIBRATION_DESIGN_H_

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace drumlab::calibration {

// A box of named parameters, in their own units.
struct ParameterBox {
  std::vector<std::string> names;
  std::vector<double> lower;
  std::vector<double> upper;

  int dims() const { return static_cast<int>(names.size()); }
  // What is wrong, naming the field ("upper[2] (rolling_friction) = 0.1 must exceed lower[2] = 0.3"),
  // or empty: there must be 1 … 40 distinct non-empty names, as many finite bounds, lower < upper.
  std::string Check() const;
  // Throws UsageError("parameter box: " + Check()) if Check() finds something.
  void Validate() const;
};

inline constexpr int kMaxDesignDims = 40;         // GSL's Sobol' tables
inline constexpr int kMaxDesignPoints = 100000;   // sequence index of any design point

struct Design {
  ParameterBox box;                      // the (sub-)box the points fill
  std::optional<std::uint64_t> shift_seed;  // nullopt: the plain sequence
  int first_index = 0;                   // sequence index of points[0]
  std::vector<std::vector<double>> points;  // n × dims, box units
};

// Points first … first + n − 1 of the Sobol' sequence (shifted with `shift_seed` unless nullopt),
// scaled to the box. Throws UsageError for a bad box, n < 1 or first + n > kMaxDesignPoints.
Design SobolDesign(const ParameterBox& box, int n, std::optional<std::uint64_t> shift_seed, int first = 0);

// The next m points of the same sequence, box and shift: ExtendDesign(SobolDesign(b, n, s), m)
// equals the last m points of SobolDesign(b, n + m, s).
Design ExtendDesign(const Design& design, int m);

// A design of n points in the sub-box around `centre` whose sides are `fraction` of the box's
// (0 < fraction ≤ 1), moved inward where it would stick out so it keeps its size; its own shift
// seed keeps its points off those of the design it refines.
Design RefinementDesign(const ParameterBox& box, std::span<const double> centre, double fraction, int n,
                        std::uint64_t shift_seed);

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_DESIGN_H_

#include "drumlab/h5/experiments.h"

#include <fmt/format.h>

#include "drumlab/core/errors.h"

namespace drumlab::h5 {

void WriteExperiments(File& file, const std::vector<ExperimentCurve>& curves) {
  Group root = file.RequireGroup("experiments");
  for (const ExperimentCurve& c : curves) {
    if (const std::string why = c.Validate(); !why.empty())
      throw RuntimeFailure(fmt::format("HDF5 {}: cannot store curves: {}", file.file(), why));
    Group g = root.CreateGroup(c.condition);
    g.SetAttribute("drum_rpm", c.rpm);
    g.SetAttribute("particles", static_cast<std::int64_t>(c.particles));
    const std::size_t n = c.time_s.size();
    g.WriteDoubles("time", c.time_s, {n}, "s");
    g.WriteDoubles("temperature_mean", c.temperature_rise_K, {n}, "K");
    g.SetMemberAttribute("temperature_mean", "cell_methods", "repeat: mean");
    g.SetMemberAttribute("temperature_mean", "long_name", "temperature rise over the first reading");
    g.WriteDoubles("temperature_std", c.std_K, {n}, "K");
    g.SetMemberAttribute("temperature_std", "statistic", "standard_deviation");
    g.SetMemberAttribute("temperature_std", "ddof", static_cast<double>(c.ddof));
    const std::vector<std::int64_t> counts(n, c.repeats);
    g.WriteInts("temperature_n", counts, {n});
    g.SetMemberAttribute("temperature_n", "long_name", "number_of_observations");
    if (!c.repeats_K.empty()) {
      std::vector<double> flat;
      for (const auto& r : c.repeats_K) flat.insert(flat.end(), r.begin(), r.end());
      g.WriteDoubles("repeats/temperature", flat, {c.repeats_K.size(), n}, "K");
    }
  }
}

std::vector<ExperimentCurve> ReadExperiments(const File& file) {
  std::vector<ExperimentCurve> curves;
  if (!file.Exists("experiments")) return curves;
  const Group root = file.OpenGroup("experiments");
  for (const std::string& name : root.Children()) {
    const Group g = root.OpenGroup(name);
    ExperimentCurve c;
    c.condition = name;
    c.rpm = g.DoubleAttribute("drum_rpm");
    c.particles = static_cast<int>(g.IntAttribute("particles"));
    c.time_s = g.ReadDoubles("time");
    c.temperature_rise_K = g.ReadDoubles("temperature_mean");
    c.std_K = g.ReadDoubles("temperature_std");
    c.ddof = static_cast<int>(g.MemberDoubleAttribute("temperature_std", "ddof"));
    const std::vector<std::int64_t> counts = g.ReadInts("temperature_n");
    c.repeats = counts.empty() ? 1 : static_cast<int>(counts.front());
    if (g.Exists("repeats/temperature")) {
      Dims dims;
      const std::vector<double> flat = g.ReadDoubles("repeats/temperature", &dims);
      if (dims.size() != 2 || dims[1] != c.time_s.size())
        throw InputError(fmt::format("{}: {}/repeats/temperature has shape that does not match {} readings",
                                     file.file(), g.path(), c.time_s.size()));
      for (std::size_t r = 0; r < dims[0]; ++r)
        c.repeats_K.emplace_back(flat.begin() + r * dims[1], flat.begin() + (r + 1) * dims[1]);
    }
    if (const std::string why = c.Validate(); !why.empty())
      throw InputError(fmt::format("{}: {}: {}", file.file(), g.path(), why));
    curves.push_back(std::move(c));
  }
  return curves;
}

}  // namespace drumlab::h5

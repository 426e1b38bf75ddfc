// Measured curves in HDF5 (docs/data-layout.md): one group per condition under /experiments with
// the shared time scale, mean, std (its ddof as an attribute), n and the raw repeats.
#ifndef DRUMLAB_H5_EXPERIMENTS_H_
#define DRUMLAB_H5_EXPERIMENTS_H_

#include <filesystem>
#include <vector>

#include "drumlab/core/curves.h"
#include "drumlab/h5/h5.h"

namespace drumlab::h5 {

// Writes /experiments/<condition>/{time, temperature_mean, temperature_std, temperature_n,
// repeats/temperature} into `file` (repeats only when the curve has them).
void WriteExperiments(File& file, const std::vector<ExperimentCurve>& curves);
// Reads every group under /experiments; InputError naming the file and object when malformed.
std::vector<ExperimentCurve> ReadExperiments(const File& file);

}  // namespace drumlab::h5

#endif  // DRUMLAB_H5_EXPERIMENTS_H_

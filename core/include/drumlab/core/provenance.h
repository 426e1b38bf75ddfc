// Where a job's measured curves came from: DIR/provenance.json beside DIR/curves.csv, a record
// (record.h). `drumlab synth experiment` writes it (synthetic: the curves come from the forward
// model with withheld effects) and `drumlab reproduce` writes it for the curves it imports (the
// dataset's own provenance.json says whether its camera files are synthetic). The report shows it
// and warns when the data are synthetic; a job without the file says "provenance not recorded",
// because a curves.csv alone cannot tell measured from synthetic data.
#ifndef DRUMLAB_CORE_PROVENANCE_H_
#define DRUMLAB_CORE_PROVENANCE_H_

#include <span>
#include <string>

#include "drumlab/core/record.h"
#include "drumlab/core/run_info.h"

namespace drumlab {

inline constexpr const char* kProvenanceFile = "provenance.json";

// Whether the temperatures were measured on a drum or made by drumlab.
enum class DataOrigin {
  kSynthetic,  // drumlab's forward model (drumlab synth experiment); the truth is known
  kMeasured,   // a real experiment
  kUnknown,    // the writer could not tell (a dataset without provenance.json)
};
inline constexpr record::EnumName<DataOrigin> kDataOriginNames[] = {
    {DataOrigin::kSynthetic, "synthetic"}, {DataOrigin::kMeasured, "measured"}, {DataOrigin::kUnknown, "unknown"}};
inline std::span<const record::EnumName<DataOrigin>> EnumNames(DataOrigin) { return kDataOriginNames; }

// In which form the curves reached the job.
enum class DataForm {
  kCameraFiles,  // imported from thermal-camera recordings (thermography pipeline)
  kCurves,       // given as mean ± SD curves
};
inline constexpr record::EnumName<DataForm> kDataFormNames[] = {{DataForm::kCameraFiles, "camera_files"},
                                                                {DataForm::kCurves, "curves"}};
inline std::span<const record::EnumName<DataForm>> EnumNames(DataForm) { return kDataFormNames; }

struct DataProvenance {
  DataOrigin origin = DataOrigin::kUnknown;
  DataForm form = DataForm::kCurves;
  std::string source;       // what the curves were made from: a dataset folder, a truth config
  std::string description;  // one sentence for people
  RunInfo metadata;

  // A dataset's file may be written by hand: only the origin and the form are required.
  template <class V>
  void Visit(V& v) {
    v.Field("origin", origin);
    v.Field("form", form);
    v.Optional("source", source);
    v.Optional("description", description);
    v.Optional("metadata", metadata);
  }
  bool operator==(const DataProvenance&) const = default;
};

}  // namespace drumlab

#endif  // DRUMLAB_CORE_PROVENANCE_H_

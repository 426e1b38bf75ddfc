// Snapshot writer (H5MD-like HDF5 + XDMF sidecar) and restart I/O of the engine state.
#ifndef DRUMLAB_SOLVER_SRC_DEM_OUTPUT_H_
#define DRUMLAB_SOLVER_SRC_DEM_OUTPUT_H_

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "drumlab/h5/h5.h"
#include "engine.h"

namespace drumlab::solver::internal {

// /particles/all/<field>/{value [T, N(, 3)], step [T], time [T]} plus /particles/all/radius and
// /particles/all/material (time independent), and two XDMF sidecars beside it, each a Temporal
// collection of Polyvertex grids that select row k of the [T, ...] datasets: <file>.xdmf in XDMF 3
// (the row selection inline in the HDF reference, which ParaView's default Xdmf3 readers read; they
// skip HyperSlab items inside an Attribute) and <file>_xdmf2.xmf in XDMF 2 (HyperSlab items, for
// VisIt and ParaView's legacy "XDMF Reader", which do not know the inline form).
class SnapshotWriter {
 public:
  SnapshotWriter(const std::filesystem::path& h5_path, const EngineState& state);
  // Continues a file written by this class (a resumed run): keeps its first `keep` snapshots and
  // drops the later ones; the next Write appends after them.
  SnapshotWriter(const std::filesystem::path& h5_path, std::size_t keep);
  struct Field {
    std::string name;
    std::string unit;
    std::vector<double> values;  // N (scalar) or 3N (vector)
  };
  void Write(std::int64_t step, double time_s, const std::vector<Field>& fields);
  std::size_t count() const { return times_.size(); }

 private:
  enum class XdmfDialect { kXdmf3, kXdmf2 };
  static std::filesystem::path XdmfPath(const std::filesystem::path& h5_path, XdmfDialect dialect);
  void WriteXdmf(XdmfDialect dialect) const;
  // Removes the .h5 and the XDMF files unless disarmed, so a write that failed (disk full) leaves no partial
  // file. Declared before file_, so it runs after the file is closed.
  struct RemoveUnlessDone {
    std::filesystem::path h5_path;
    bool armed = true;
    ~RemoveUnlessDone();
  };
  std::filesystem::path path_;
  RemoveUnlessDone remove_;
  h5::File file_;
  std::size_t n_;
  struct Series {
    std::string name;
    int components;
    std::unique_ptr<h5::AppendableDataset> value, step, time;
  };
  std::vector<Series> series_;
  std::vector<Series> resumed_;  // a continued file's series, put in the fields' order by the first Write
  std::vector<double> times_;
};

void WriteEngineState(h5::Group& group, const EngineState& s);
EngineState ReadEngineState(const h5::Group& group);

}  // namespace drumlab::solver::internal

#endif  // DRUMLAB_SOLVER_SRC_DEM_OUTPUT_H_

// Where stored DEM windows, settled packings and design responses are kept: one folder that new
// files are written to, and folders that are only read (a dataset's shipped store, so that running
// the main job never writes into the dataset). A file is reused only when its own stored inputs
// confirm it (the callers check), whichever folder holds it.
#ifndef DRUMLAB_CALIBRATION_STORE_H_
#define DRUMLAB_CALIBRATION_STORE_H_

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace drumlab::calibration {

struct WindowStore {
  std::filesystem::path dir;                     // written to (and read first)
  std::vector<std::filesystem::path> read_only;  // read in this order, never written

  WindowStore() = default;
  WindowStore(std::filesystem::path write_dir) : dir(std::move(write_dir)) {}  // NOLINT: a plain folder is a store
  WindowStore(std::filesystem::path write_dir, std::vector<std::filesystem::path> read)
      : dir(std::move(write_dir)), read_only(std::move(read)) {}

  // The first folder (dir, then read_only) that holds every one of `names` (paths relative to a
  // store folder); dir when none does, where a new file then goes.
  std::filesystem::path FolderHolding(const std::vector<std::filesystem::path>& names) const;
  // "DIR" or "DIR (reading also A, B)".
  std::string Describe() const;
};

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_STORE_H_

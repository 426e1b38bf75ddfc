// A small RAII wrapper over HDF5's C API (the C++ API is being retired upstream). Handles are
// closed by destructors; every failure throws RuntimeFailure or InputError naming the file and the
// object. Object timestamps are off so identical content gives identical files (restart tests).
// hid_t is int64_t in HDF5 1.10; it is kept as std::int64_t here so hdf5.h stays out of headers.
#ifndef DRUMLAB_H5_H5_H_
#define DRUMLAB_H5_H5_H_

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace drumlab::h5 {

using Dims = std::vector<std::size_t>;

// Owns one HDF5 identifier; closes it with the matching H5?close.
class Handle {
 public:
  Handle() = default;
  explicit Handle(std::int64_t id);
  ~Handle();
  Handle(Handle&& other) noexcept;
  Handle& operator=(Handle&& other) noexcept;
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  std::int64_t id() const { return id_; }
  bool valid() const { return id_ >= 0; }

 private:
  std::int64_t id_ = -1;
};

// A dataset whose first dimension grows by one row per Append (time series, snapshots).
// The element type of a dataset created for appending (H5MD stores steps as integers).
enum class Element { kDouble, kInt64 };

class AppendableDataset {
 public:
  AppendableDataset(Handle dataset, Dims row_dims, std::string description, Element element = Element::kDouble);
  // row.size() must equal the product of row_dims, and its type the dataset's element type.
  void Append(std::span<const double> row);
  void Append(std::span<const std::int64_t> row);
  std::size_t rows() const { return rows_; }
  const Dims& row_dims() const { return row_dims_; }
  // Drops the rows from `rows` on (a resumed run continues a series from its restart point).
  void Truncate(std::size_t rows);

 private:
  friend class Group;  // OpenAppendable counts the rows already there
  void AppendRow(const void* row, std::size_t size, Element element);

  Handle dataset_;
  Element element_;
  Dims row_dims_;
  std::size_t row_size_ = 1;
  std::size_t rows_ = 0;
  std::string description_;
};

class Group {
 public:
  Group(Handle handle, std::string file, std::string path);

  Group CreateGroup(const std::string& name);  // also creates missing intermediate groups
  Group OpenGroup(const std::string& name) const;
  Group RequireGroup(const std::string& name);  // open or create
  bool Exists(const std::string& name) const;   // a relative path, "a/b/c"
  std::vector<std::string> Children() const;    // names of direct members

  // Datasets in C order (h5py sees `dims` as written). `unit` becomes a "unit" attribute.
  void WriteDoubles(const std::string& name, std::span<const double> data, const Dims& dims,
                    std::string_view unit = {});
  void WriteInts(const std::string& name, std::span<const std::int64_t> data, const Dims& dims,
                 std::string_view unit = {});
  // Single precision (float32), for large arrays whose values are floats already.
  void WriteFloats(const std::string& name, std::span<const float> data, const Dims& dims,
                   std::string_view unit = {});
  std::vector<double> ReadDoubles(const std::string& name, Dims* dims = nullptr) const;
  std::vector<std::int64_t> ReadInts(const std::string& name, Dims* dims = nullptr) const;
  std::vector<float> ReadFloats(const std::string& name, Dims* dims = nullptr) const;
  // A chunked, deflated dataset of shape [unlimited, row_dims...].
  AppendableDataset CreateAppendable(const std::string& name, const Dims& row_dims,
                                     std::string_view unit = {}, std::size_t chunk_rows = 64,
                                     Element element = Element::kDouble);
  // An appendable dataset written earlier (file opened read-write), its rows counted.
  AppendableDataset OpenAppendable(const std::string& name, Element element = Element::kDouble);

  // Attributes: strings are variable-length UTF-8 (h5py reads them as str).
  void SetAttribute(const std::string& name, std::string_view value);
  void SetAttribute(const std::string& name, const char* value) { SetAttribute(name, std::string_view(value)); }
  void SetAttribute(const std::string& name, double value);
  void SetAttribute(const std::string& name, std::int64_t value);
  void SetAttribute(const std::string& name, std::span<const double> values);
  // Attribute on a member dataset or group (e.g. a dataset's "ddof").
  void SetMemberAttribute(const std::string& member, const std::string& name, std::string_view value);
  void SetMemberAttribute(const std::string& member, const std::string& name, double value);
  bool HasAttribute(const std::string& name) const;
  std::string StringAttribute(const std::string& name) const;
  double DoubleAttribute(const std::string& name) const;
  std::int64_t IntAttribute(const std::string& name) const;
  std::vector<double> DoublesAttribute(const std::string& name) const;
  std::string MemberStringAttribute(const std::string& member, const std::string& name) const;
  double MemberDoubleAttribute(const std::string& member, const std::string& name) const;

  const std::string& path() const { return path_; }
  const std::string& file() const { return file_; }
  std::int64_t id() const { return handle_.id(); }

 protected:
  Handle handle_;
  std::string file_;
  std::string path_;
};

class File : public Group {
 public:
  static File Create(const std::filesystem::path& path);  // truncates
  // A file held in memory only (`name` names it in messages); Image() returns its bytes.
  static File CreateInMemory(const std::filesystem::path& name);
  std::string Image();
  static File OpenReadOnly(const std::filesystem::path& path);
  static File OpenReadWrite(const std::filesystem::path& path);
  void Flush();

 private:
  File(Handle handle, std::string file);
};

// Writes a complete file through a temporary name and a rename, so a reader (or a crash) never
// sees a half-written result; on failure (disk full) the temporary is removed and the error names
// the file.
void WriteAtomically(const std::filesystem::path& path, const std::function<void(File&)>& write);

}  // namespace drumlab::h5

#endif  // DRUMLAB_H5_H5_H_

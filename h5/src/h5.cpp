#include "drumlab/h5/h5.h"

#include <hdf5.h>
#include <hdf5_hl.h>

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <numeric>

#include <fmt/format.h>

#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"

namespace drumlab::h5 {

namespace {

// A bound on the HDF5 files drumlab opens, only so InputFile can check they are regular files:
// snapshot files of long runs grow large, and HDF5 reads what it needs, never the whole file.
constexpr std::uint64_t kMaxFileBytes = std::uint64_t{1} << 44;

static_assert(sizeof(hid_t) == sizeof(std::int64_t), "hid_t must be 64-bit (HDF5 >= 1.10)");

// HDF5 prints an error stack to stderr by default; we report errors ourselves.
// No exit handler: when a close fails (disk full), HDF5 1.10.8 frees the file but keeps its id, and
// the handler's second close of that id crashes the process (SIGSEGV in H5F__close_cb). Every
// handle here is closed by its owner, so the handler would have nothing to do.
struct SilenceHdf5 {
  SilenceHdf5() {
    H5dont_atexit();
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
};
const SilenceHdf5 g_silence;

[[noreturn]] void Fail(const std::string& file, const std::string& what) {
  throw RuntimeFailure(fmt::format("HDF5 {}: {}", file, what));
}

std::string JoinPath(const std::string& group, const std::string& name) {
  // fmt, not operator+: GCC 12 raises a false -Wrestrict on "/" + std::string.
  if (group.empty() || group == "/") return fmt::format("/{}", name);
  return fmt::format("{}/{}", group, name);
}

// Property lists that switch off object time stamps, so identical content gives identical bytes.
Handle GroupCreateProps() {
  Handle props(H5Pcreate(H5P_GROUP_CREATE));
  H5Pset_obj_track_times(props.id(), 0);
  return props;
}

Handle LinkCreateProps() {
  Handle props(H5Pcreate(H5P_LINK_CREATE));
  H5Pset_create_intermediate_group(props.id(), 1);
  return props;
}

hsize_t Product(const Dims& dims) {
  return std::accumulate(dims.begin(), dims.end(), hsize_t{1}, [](hsize_t a, std::size_t b) { return a * b; });
}

void CloseId(hid_t id) {
  if (id < 0) return;
  switch (H5Iget_type(id)) {
    case H5I_FILE: H5Fclose(id); break;
    case H5I_GROUP: H5Gclose(id); break;
    case H5I_DATASET: H5Dclose(id); break;
    case H5I_DATASPACE: H5Sclose(id); break;
    case H5I_DATATYPE: H5Tclose(id); break;
    case H5I_ATTR: H5Aclose(id); break;
    case H5I_GENPROP_LST: H5Pclose(id); break;
    default: break;
  }
}

Handle VlenStringType() {
  Handle type(H5Tcopy(H5T_C_S1));
  H5Tset_size(type.id(), H5T_VARIABLE);
  H5Tset_cset(type.id(), H5T_CSET_UTF8);
  return type;
}

}  // namespace

Handle::Handle(std::int64_t id) : id_(id) {}
Handle::~Handle() { CloseId(id_); }
Handle::Handle(Handle&& other) noexcept : id_(other.id_) { other.id_ = -1; }
Handle& Handle::operator=(Handle&& other) noexcept {
  if (this != &other) {
    CloseId(id_);
    id_ = other.id_;
    other.id_ = -1;
  }
  return *this;
}

Group::Group(Handle handle, std::string file, std::string path)
    : handle_(std::move(handle)), file_(std::move(file)), path_(std::move(path)) {}

Group Group::CreateGroup(const std::string& name) {
  Handle lcpl = LinkCreateProps();
  Handle gcpl = GroupCreateProps();
  Handle g(H5Gcreate2(id(), name.c_str(), lcpl.id(), gcpl.id(), H5P_DEFAULT));
  if (!g.valid()) Fail(file_, fmt::format("cannot create group {}", JoinPath(path_, name)));
  return Group(std::move(g), file_, JoinPath(path_, name));
}

Group Group::OpenGroup(const std::string& name) const {
  if (!Exists(name)) throw InputError(fmt::format("{}: missing group {}", file_, JoinPath(path_, name)));
  Handle g(H5Gopen2(id(), name.c_str(), H5P_DEFAULT));
  if (!g.valid()) throw InputError(fmt::format("{}: {} is not a group", file_, JoinPath(path_, name)));
  return Group(std::move(g), file_, JoinPath(path_, name));
}

Group Group::RequireGroup(const std::string& name) { return Exists(name) ? OpenGroup(name) : CreateGroup(name); }

bool Group::Exists(const std::string& name) const {
  // H5Lexists needs every intermediate link to exist, so walk the path.
  std::string partial;
  std::size_t start = 0;
  while (start < name.size()) {
    const std::size_t slash = name.find('/', start);
    const std::size_t end = slash == std::string::npos ? name.size() : slash;
    if (!partial.empty()) partial.push_back('/');
    partial.append(name, start, end - start);
    if (H5Lexists(id(), partial.c_str(), H5P_DEFAULT) <= 0) return false;
    start = end + 1;
  }
  return !name.empty();
}

std::vector<std::string> Group::Children() const {
  std::vector<std::string> names;
  H5G_info_t info;
  if (H5Gget_info(id(), &info) < 0) Fail(file_, fmt::format("cannot list {}", path_));
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    const ssize_t size = H5Lget_name_by_idx(id(), ".", H5_INDEX_NAME, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
    std::string name(static_cast<std::size_t>(size), '\0');
    H5Lget_name_by_idx(id(), ".", H5_INDEX_NAME, H5_ITER_INC, i, name.data(), name.size() + 1, H5P_DEFAULT);
    names.push_back(name);
  }
  return names;
}

namespace {

template <class T>
hid_t NativeType();
template <>
hid_t NativeType<double>() { return H5T_NATIVE_DOUBLE; }
template <>
hid_t NativeType<float>() { return H5T_NATIVE_FLOAT; }
template <>
hid_t NativeType<std::int64_t>() { return H5T_NATIVE_INT64; }

template <class T>
void WriteDataset(Group& g, const std::string& name, std::span<const T> data, const Dims& dims,
                  std::string_view unit) {
  if (Product(dims) != data.size())
    Fail(g.file(), fmt::format("dataset {}: {} values for dims of {} elements", JoinPath(g.path(), name), data.size(),
                               Product(dims)));
  std::vector<hsize_t> h5dims(dims.begin(), dims.end());
  Handle space(H5Screate_simple(static_cast<int>(h5dims.size()), h5dims.data(), nullptr));
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE));
  H5Pset_obj_track_times(dcpl.id(), 0);
  Handle lcpl = LinkCreateProps();
  Handle ds(H5Dcreate2(g.id(), name.c_str(), NativeType<T>(), space.id(), lcpl.id(), dcpl.id(), H5P_DEFAULT));
  if (!ds.valid()) Fail(g.file(), fmt::format("cannot create dataset {}", JoinPath(g.path(), name)));
  if (!data.empty() && H5Dwrite(ds.id(), NativeType<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()) < 0)
    Fail(g.file(), fmt::format("cannot write dataset {}", JoinPath(g.path(), name)));
  if (!unit.empty()) g.SetMemberAttribute(name, "unit", unit);
}

template <class T>
std::vector<T> ReadDataset(const Group& g, const std::string& name, Dims* dims) {
  if (!g.Exists(name)) throw InputError(fmt::format("{}: missing dataset {}", g.file(), JoinPath(g.path(), name)));
  Handle ds(H5Dopen2(g.id(), name.c_str(), H5P_DEFAULT));
  if (!ds.valid()) throw InputError(fmt::format("{}: {} is not a dataset", g.file(), JoinPath(g.path(), name)));
  if constexpr (std::is_same_v<T, std::int64_t>) {
    // HDF5 would convert floats to integers silently, truncating; an integer field is stored as one.
    Handle type(H5Dget_type(ds.id()));
    if (H5Tget_class(type.id()) != H5T_INTEGER)
      throw InputError(fmt::format("{}: dataset {}: expected integers, got another type", g.file(),
                                   JoinPath(g.path(), name)));
  }
  Handle space(H5Dget_space(ds.id()));
  const int rank = H5Sget_simple_extent_ndims(space.id());
  std::vector<hsize_t> h5dims(static_cast<std::size_t>(std::max(rank, 0)));
  H5Sget_simple_extent_dims(space.id(), h5dims.data(), nullptr);
  const hsize_t count = std::accumulate(h5dims.begin(), h5dims.end(), hsize_t{1}, std::multiplies<>());
  std::vector<T> values(count);
  if (count > 0 && H5Dread(ds.id(), NativeType<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) < 0)
    throw InputError(fmt::format("{}: cannot read dataset {} as {}", g.file(), JoinPath(g.path(), name),
                                 std::is_same_v<T, double>  ? "float64"
                                 : std::is_same_v<T, float> ? "float32"
                                                            : "int64"));
  if (dims != nullptr) dims->assign(h5dims.begin(), h5dims.end());
  return values;
}

Handle OpenObject(const Group& g, const std::string& member) {
  if (member.empty() || member == ".") {
    return Handle(H5Oopen(g.id(), ".", H5P_DEFAULT));
  }
  if (!g.Exists(member)) throw InputError(fmt::format("{}: missing object {}", g.file(), JoinPath(g.path(), member)));
  return Handle(H5Oopen(g.id(), member.c_str(), H5P_DEFAULT));
}

void WriteAttribute(const Group& g, const std::string& member, const std::string& name, hid_t type,
                    const Dims& dims, const void* data) {
  Handle object = OpenObject(g, member);
  if (H5Aexists(object.id(), name.c_str()) > 0) H5Adelete(object.id(), name.c_str());
  Handle space;
  if (dims.empty()) {
    space = Handle(H5Screate(H5S_SCALAR));
  } else {
    std::vector<hsize_t> h5dims(dims.begin(), dims.end());
    space = Handle(H5Screate_simple(static_cast<int>(h5dims.size()), h5dims.data(), nullptr));
  }
  Handle attr(H5Acreate2(object.id(), name.c_str(), type, space.id(), H5P_DEFAULT, H5P_DEFAULT));
  if (!attr.valid() || H5Awrite(attr.id(), type, data) < 0)
    Fail(g.file(), fmt::format("cannot write attribute {} of {}", name, JoinPath(g.path(), member)));
}

Handle OpenAttribute(const Group& g, const std::string& member, const std::string& name) {
  Handle object = OpenObject(g, member);
  if (H5Aexists(object.id(), name.c_str()) <= 0)
    throw InputError(fmt::format("{}: {} has no attribute `{}`", g.file(), JoinPath(g.path(), member), name));
  return Handle(H5Aopen(object.id(), name.c_str(), H5P_DEFAULT));
}

std::string ReadStringAttribute(const Group& g, const std::string& member, const std::string& name) {
  Handle attr = OpenAttribute(g, member, name);
  Handle type(H5Aget_type(attr.id()));
  if (H5Tget_class(type.id()) != H5T_STRING)
    throw InputError(fmt::format("{}: attribute `{}` of {} is not a string", g.file(), name, JoinPath(g.path(), member)));
  if (H5Tis_variable_str(type.id()) > 0) {
    Handle mem = VlenStringType();
    char* text = nullptr;
    if (H5Aread(attr.id(), mem.id(), &text) < 0)
      throw InputError(fmt::format("{}: cannot read attribute `{}`", g.file(), name));
    std::string value = text != nullptr ? text : "";
    Handle space(H5Aget_space(attr.id()));
    H5Dvlen_reclaim(mem.id(), space.id(), H5P_DEFAULT, &text);
    return value;
  }
  const std::size_t size = H5Tget_size(type.id());
  std::string value(size, '\0');
  if (H5Aread(attr.id(), type.id(), value.data()) < 0)
    throw InputError(fmt::format("{}: cannot read attribute `{}`", g.file(), name));
  value.resize(std::strlen(value.c_str()));
  return value;
}

std::vector<double> ReadDoublesAttribute(const Group& g, const std::string& member, const std::string& name) {
  Handle attr = OpenAttribute(g, member, name);
  Handle space(H5Aget_space(attr.id()));
  const hssize_t count = H5Sget_simple_extent_npoints(space.id());
  std::vector<double> values(static_cast<std::size_t>(std::max<hssize_t>(count, 0)));
  if (H5Aread(attr.id(), H5T_NATIVE_DOUBLE, values.data()) < 0)
    throw InputError(fmt::format("{}: attribute `{}` of {} is not numeric", g.file(), name, JoinPath(g.path(), member)));
  return values;
}

}  // namespace

void Group::WriteDoubles(const std::string& name, std::span<const double> data, const Dims& dims,
                         std::string_view unit) {
  WriteDataset<double>(*this, name, data, dims, unit);
}
void Group::WriteInts(const std::string& name, std::span<const std::int64_t> data, const Dims& dims,
                      std::string_view unit) {
  WriteDataset<std::int64_t>(*this, name, data, dims, unit);
}
void Group::WriteFloats(const std::string& name, std::span<const float> data, const Dims& dims,
                        std::string_view unit) {
  WriteDataset<float>(*this, name, data, dims, unit);
}
std::vector<double> Group::ReadDoubles(const std::string& name, Dims* dims) const {
  return ReadDataset<double>(*this, name, dims);
}
std::vector<std::int64_t> Group::ReadInts(const std::string& name, Dims* dims) const {
  return ReadDataset<std::int64_t>(*this, name, dims);
}
std::vector<float> Group::ReadFloats(const std::string& name, Dims* dims) const {
  return ReadDataset<float>(*this, name, dims);
}

namespace {
hid_t NativeType(Element element) { return element == Element::kInt64 ? H5T_NATIVE_INT64 : H5T_NATIVE_DOUBLE; }
}  // namespace

AppendableDataset Group::CreateAppendable(const std::string& name, const Dims& row_dims, std::string_view unit,
                                          std::size_t chunk_rows, Element element) {
  std::vector<hsize_t> dims{0};
  std::vector<hsize_t> maxdims{H5S_UNLIMITED};
  std::vector<hsize_t> chunk{std::max<std::size_t>(chunk_rows, 1)};
  for (std::size_t d : row_dims) {
    dims.push_back(d);
    maxdims.push_back(d);
    chunk.push_back(d);
  }
  Handle space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), maxdims.data()));
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE));
  H5Pset_obj_track_times(dcpl.id(), 0);
  H5Pset_chunk(dcpl.id(), static_cast<int>(chunk.size()), chunk.data());
  H5Pset_shuffle(dcpl.id());
  H5Pset_deflate(dcpl.id(), 4);
  Handle lcpl = LinkCreateProps();
  Handle ds(H5Dcreate2(id(), name.c_str(), NativeType(element), space.id(), lcpl.id(), dcpl.id(), H5P_DEFAULT));
  if (!ds.valid()) Fail(file_, fmt::format("cannot create dataset {}", JoinPath(path_, name)));
  if (!unit.empty()) SetMemberAttribute(name, "unit", unit);
  return AppendableDataset(std::move(ds), row_dims, file_ + ":" + JoinPath(path_, name), element);
}

AppendableDataset Group::OpenAppendable(const std::string& name, Element element) {
  Handle ds(H5Dopen2(id(), name.c_str(), H5P_DEFAULT));
  if (!ds.valid()) Fail(file_, fmt::format("no dataset {}", JoinPath(path_, name)));
  Handle space(H5Dget_space(ds.id()));
  const int rank = H5Sget_simple_extent_ndims(space.id());
  if (rank < 1) Fail(file_, fmt::format("dataset {} is not a table of rows", JoinPath(path_, name)));
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  H5Sget_simple_extent_dims(space.id(), dims.data(), nullptr);
  const Dims row_dims(dims.begin() + 1, dims.end());
  AppendableDataset a(std::move(ds), row_dims, file_ + ":" + JoinPath(path_, name), element);
  a.rows_ = static_cast<std::size_t>(dims[0]);
  return a;
}

AppendableDataset::AppendableDataset(Handle dataset, Dims row_dims, std::string description, Element element)
    : dataset_(std::move(dataset)),
      element_(element),
      row_dims_(std::move(row_dims)),
      row_size_(Product(row_dims_)),
      description_(std::move(description)) {}

void AppendableDataset::Append(std::span<const double> row) { AppendRow(row.data(), row.size(), Element::kDouble); }
void AppendableDataset::Append(std::span<const std::int64_t> row) {
  AppendRow(row.data(), row.size(), Element::kInt64);
}

void AppendableDataset::Truncate(std::size_t rows) {
  if (rows > rows_)
    throw RuntimeFailure(fmt::format("HDF5 {}: cannot keep {} rows of {}", description_, rows, rows_));
  std::vector<hsize_t> dims{rows};
  for (std::size_t d : row_dims_) dims.push_back(d);
  if (H5Dset_extent(dataset_.id(), dims.data()) < 0)
    throw RuntimeFailure(fmt::format("HDF5 {}: cannot shrink to {} rows", description_, rows));
  rows_ = rows;
}

void AppendableDataset::AppendRow(const void* row, std::size_t size, Element element) {
  if (element != element_)
    throw RuntimeFailure(fmt::format("HDF5 {}: appended a row of {} to a dataset of {}", description_,
                                     element == Element::kInt64 ? "integers" : "doubles",
                                     element_ == Element::kInt64 ? "integers" : "doubles"));
  if (size != row_size_)
    throw RuntimeFailure(fmt::format("HDF5 {}: appended row has {} values, expected {}", description_, size,
                                     row_size_));
  std::vector<hsize_t> dims{rows_ + 1};
  std::vector<hsize_t> start{rows_};
  std::vector<hsize_t> count{1};
  for (std::size_t d : row_dims_) {
    dims.push_back(d);
    start.push_back(0);
    count.push_back(d);
  }
  if (H5Dset_extent(dataset_.id(), dims.data()) < 0)
    throw RuntimeFailure(fmt::format("HDF5 {}: cannot extend", description_));
  Handle file_space(H5Dget_space(dataset_.id()));
  H5Sselect_hyperslab(file_space.id(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
  Handle mem_space(H5Screate_simple(static_cast<int>(count.size()), count.data(), nullptr));
  if (H5Dwrite(dataset_.id(), NativeType(element), mem_space.id(), file_space.id(), H5P_DEFAULT, row) < 0)
    throw RuntimeFailure(fmt::format("HDF5 {}: cannot write row {}", description_, rows_));
  ++rows_;
}

void Group::SetAttribute(const std::string& name, std::string_view value) { SetMemberAttribute(".", name, value); }
void Group::SetAttribute(const std::string& name, double value) { SetMemberAttribute(".", name, value); }
void Group::SetAttribute(const std::string& name, std::int64_t value) {
  WriteAttribute(*this, ".", name, H5T_NATIVE_INT64, {}, &value);
}
void Group::SetAttribute(const std::string& name, std::span<const double> values) {
  WriteAttribute(*this, ".", name, H5T_NATIVE_DOUBLE, {values.size()}, values.data());
}
void Group::SetMemberAttribute(const std::string& member, const std::string& name, std::string_view value) {
  Handle type = VlenStringType();
  const std::string text(value);
  const char* ptr = text.c_str();
  WriteAttribute(*this, member, name, type.id(), {}, &ptr);
}
void Group::SetMemberAttribute(const std::string& member, const std::string& name, double value) {
  WriteAttribute(*this, member, name, H5T_NATIVE_DOUBLE, {}, &value);
}

bool Group::HasAttribute(const std::string& name) const { return H5Aexists(id(), name.c_str()) > 0; }
std::string Group::StringAttribute(const std::string& name) const { return ReadStringAttribute(*this, ".", name); }
std::string Group::MemberStringAttribute(const std::string& member, const std::string& name) const {
  return ReadStringAttribute(*this, member, name);
}
double Group::DoubleAttribute(const std::string& name) const { return MemberDoubleAttribute(".", name); }
double Group::MemberDoubleAttribute(const std::string& member, const std::string& name) const {
  const std::vector<double> v = ReadDoublesAttribute(*this, member, name);
  if (v.size() != 1)
    throw InputError(fmt::format("{}: attribute `{}` of {} has {} values, expected 1", file_, name,
                                 JoinPath(path_, member), v.size()));
  return v[0];
}
std::int64_t Group::IntAttribute(const std::string& name) const {
  Handle attr = OpenAttribute(*this, ".", name);
  std::int64_t value = 0;
  if (H5Aread(attr.id(), H5T_NATIVE_INT64, &value) < 0)
    throw InputError(fmt::format("{}: attribute `{}` of {} is not an integer", file_, name, path_));
  return value;
}
std::vector<double> Group::DoublesAttribute(const std::string& name) const {
  return ReadDoublesAttribute(*this, ".", name);
}

File::File(Handle handle, std::string file) : Group(std::move(handle), std::move(file), "/") {}

File File::Create(const std::filesystem::path& path) {
  Handle fcpl(H5Pcreate(H5P_FILE_CREATE));
  H5Pset_obj_track_times(fcpl.id(), 0);
  // As OpenOutputFile does: the old name goes first (a link planted there goes, not its target),
  // and H5F_ACC_EXCL (O_CREAT | O_EXCL) creates a new file or fails, never following a link.
  if (::unlink(path.c_str()) != 0 && errno != ENOENT)
    throw RuntimeFailure(fmt::format("cannot replace {}: {}", path.string(), std::strerror(errno)));
  Handle f(H5Fcreate(path.c_str(), H5F_ACC_EXCL, fcpl.id(), H5P_DEFAULT));
  if (!f.valid()) Fail(path.string(), "cannot create file");
  return File(std::move(f), path.string());
}

File File::CreateInMemory(const std::filesystem::path& name) {
  Handle fcpl(H5Pcreate(H5P_FILE_CREATE));
  H5Pset_obj_track_times(fcpl.id(), 0);
  Handle fapl(H5Pcreate(H5P_FILE_ACCESS));
  H5Pset_fapl_core(fapl.id(), std::size_t{1} << 20, 0);
  Handle f(H5Fcreate(name.c_str(), H5F_ACC_TRUNC, fcpl.id(), fapl.id()));
  if (!f.valid()) Fail(name.string(), "cannot create file in memory");
  return File(std::move(f), name.string());
}

std::string File::Image() {
  Flush();
  const ssize_t size = H5Fget_file_image(id(), nullptr, 0);
  std::string image(static_cast<std::size_t>(std::max<ssize_t>(size, 0)), '\0');
  if (size < 0 || H5Fget_file_image(id(), image.data(), image.size()) != size) Fail(file_, "cannot take the file image");
  return image;
}

File File::OpenReadOnly(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) throw InputError(fmt::format("{}: no such file", path.string()));
  { const InputFile regular(path, kMaxFileBytes, "HDF5 file"); }  // a FIFO would block H5Fis_hdf5
  if (H5Fis_hdf5(path.c_str()) <= 0) throw InputError(fmt::format("{}: not an HDF5 file", path.string()));
  Handle f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  if (!f.valid()) throw InputError(fmt::format("{}: cannot open HDF5 file (truncated or corrupt?)", path.string()));
  return File(std::move(f), path.string());
}

File File::OpenReadWrite(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) throw InputError(fmt::format("{}: no such file", path.string()));
  { const InputFile regular(path, kMaxFileBytes, "HDF5 file"); }
  Handle f(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT));
  if (!f.valid()) throw InputError(fmt::format("{}: cannot open HDF5 file for writing", path.string()));
  return File(std::move(f), path.string());
}

void File::Flush() {
  if (H5Fflush(id(), H5F_SCOPE_GLOBAL) < 0) Fail(file_, "cannot flush");
}

void WriteAtomically(const std::filesystem::path& path, const std::function<void(File&)>& write) {
  // Built in memory, so HDF5 itself never writes to disk: a full disk or an I/O error surfaces in
  // WriteFileAtomically (temporary removed, errno named) and never as a failed H5Fclose.
  std::string image;
  {
    File file = File::CreateInMemory(path);
    write(file);
    image = file.Image();
  }
  WriteFileAtomically(path, image);
}

}  // namespace drumlab::h5

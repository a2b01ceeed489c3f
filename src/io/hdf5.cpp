#include "cardiobo/io/hdf5.hpp"

#include <hdf5.h>

#include <algorithm>
#include <chrono>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "cardiobo/support/error.hpp"
#include "cardiobo/support/version.hpp"

namespace cardiobo::h5 {

namespace {

static_assert(sizeof(hid_t) == sizeof(std::int64_t), "HDF5 ≥ 1.10 uses 64-bit identifiers");

/// HDF5 prints its own error stack by default; cardiobo reports errors itself, once, in one line.
void silence_hdf5_errors() {
  static const bool silenced = [] {
    // A file whose close failed (a full disk) stays half-closed in the library, and its clean-up
    // at exit then crashes in H5F__close_cb; every file cardiobo keeps is closed and checked
    // before it is committed, and an abandoned temporary is removed, so the exit has nothing to do.
    H5dont_atexit();
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    return true;
  }();
  (void)silenced;
}

template <class T>
hid_t native_type();
template <>
hid_t native_type<float>() { return H5T_NATIVE_FLOAT; }
template <>
hid_t native_type<double>() { return H5T_NATIVE_DOUBLE; }
template <>
hid_t native_type<std::int32_t>() { return H5T_NATIVE_INT32; }
template <>
hid_t native_type<std::int64_t>() { return H5T_NATIVE_INT64; }
template <>
hid_t native_type<std::uint8_t>() { return H5T_NATIVE_UINT8; }
template <>
hid_t native_type<std::uint64_t>() { return H5T_NATIVE_UINT64; }

std::string type_name(hid_t type) {
  switch (H5Tget_class(type)) {
    case H5T_FLOAT:
      return H5Tget_size(type) == 4 ? "float32" : "float64";
    case H5T_INTEGER: {
      std::string base = H5Tget_sign(type) == H5T_SGN_NONE ? "uint" : "int";
      return base + std::to_string(8 * H5Tget_size(type));
    }
    case H5T_STRING:
      return "string";
    default:
      return "other";
  }
}

std::string parent_of(const std::string& path) {
  auto slash = path.find_last_of('/');
  if (slash == std::string::npos || slash == 0) return "/";
  return path.substr(0, slash);
}

/// A variable-length string in @p cset: a reader asks for the file's own character set, as HDF5
/// does not convert ASCII to UTF-8 (h5py and C writers store either).
Handle variable_string_type(H5T_cset_t cset = H5T_CSET_UTF8) {
  Handle type(H5Tcopy(H5T_C_S1));
  H5Tset_size(type.get(), H5T_VARIABLE);
  H5Tset_cset(type.get(), cset);
  return type;
}

/// cardiobo writes its strings fixed-length, NUL-terminated. A variable-length string is read
/// through HDF5's global heap, and libhdf5 1.10 crashes in its own code on a damaged heap
/// (H5HG_read, H5T__conv_vlen: docs/reliability.md, fuzzing); fixed-length strings are plain bytes
/// in an object header or a checksummed chunk. Files with variable-length strings (earlier
/// versions of cardiobo, other tools) are still read.
Handle fixed_string_type(std::size_t bytes) {
  Handle type(H5Tcopy(H5T_C_S1));
  H5Tset_size(type.get(), std::max<std::size_t>(1, bytes));
  H5Tset_strpad(type.get(), H5T_STR_NULLTERM);
  H5Tset_cset(type.get(), H5T_CSET_UTF8);
  return type;
}

// An attribute lives in its object's header, which holds at most 64 KiB; a longer text (a very
// large configuration) goes to the global heap as a variable-length string.
constexpr std::size_t kLongestFixedAttribute = 32 * 1024;

/// The text of one fixed-length string element of @p bytes bytes with the padding @p pad.
std::string fixed_string_text(const char* element, std::size_t bytes, H5T_str_t pad) {
  std::string text(element, strnlen(element, bytes));
  if (pad == H5T_STR_SPACEPAD) text.erase(text.find_last_not_of(' ') + 1);
  return text;
}

H5T_conv_ret_t abort_on_lossy_conversion(H5T_conv_except_t kind, hid_t, hid_t, void*, void*, void*) {
  const bool lossy = kind == H5T_CONV_EXCEPT_RANGE_HI || kind == H5T_CONV_EXCEPT_RANGE_LOW ||
                     kind == H5T_CONV_EXCEPT_TRUNCATE || kind == H5T_CONV_EXCEPT_PRECISION ||
                     kind == H5T_CONV_EXCEPT_NAN || kind == H5T_CONV_EXCEPT_PINF || kind == H5T_CONV_EXCEPT_NINF;
  return lossy ? H5T_CONV_ABORT : H5T_CONV_UNHANDLED;
}

std::string utc_now_iso8601() {
  std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buffer;
}

/// False when a file of its size cannot hold a dataset of shape @p dims: deflate, the only
/// expanding filter cardiobo writes, decodes to at most 1032 times its input, so a larger claim
/// is a damaged file, and allocating for it would exhaust memory before HDF5 found out.
bool file_can_hold(hid_t file, const std::vector<std::uint64_t>& dims, std::size_t element_bytes) {
  constexpr std::uint64_t max_expansion = 1032;
  hsize_t file_bytes = 0;
  if (H5Fget_filesize(file, &file_bytes) < 0) return false;
  const std::uint64_t limit = file_bytes * max_expansion / element_bytes;
  std::uint64_t count = 1;
  for (auto d : dims) {
    if (d != 0 && count > limit / d) return false;
    count *= d;
  }
  return true;
}

}  // namespace

Handle::~Handle() {
  if (id_ < 0) return;
  switch (H5Iget_type(id_)) {
    case H5I_FILE: H5Fclose(id_); break;
    case H5I_GROUP: H5Gclose(id_); break;
    case H5I_DATASET: H5Dclose(id_); break;
    case H5I_DATASPACE: H5Sclose(id_); break;
    case H5I_DATATYPE: H5Tclose(id_); break;
    case H5I_ATTR: H5Aclose(id_); break;
    case H5I_GENPROP_LST: H5Pclose(id_); break;
    default: break;
  }
}

Handle& Handle::operator=(Handle&& other) noexcept {
  if (this != &other) {
    Handle dying(id_);
    id_ = other.id_;
    other.id_ = -1;
  }
  return *this;
}

File File::create(const std::string& path) {
  silence_hdf5_errors();
  Handle fapl(H5Pcreate(H5P_FILE_ACCESS));
  // Files must stay readable by HDF5 1.10 (the cluster's and ParaView's libraries).
  H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_EARLIEST, H5F_LIBVER_V110);
  errno = 0;
  hid_t id = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get());
  if (id < 0) {
    throw FileError(path + ": cannot create HDF5 file" + (errno != 0 ? std::string(": ") + std::strerror(errno) : std::string()));
  }
  return File(Handle(id), path, true);
}

File File::open_read(const std::string& path) {
  silence_hdf5_errors();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw FileError(path + ": no such file");
  if (!std::filesystem::is_regular_file(path, ec)) throw FileError(path + ": not a regular file");
  {
    std::ifstream probe(path);
    if (!probe) throw FileError(path + ": cannot open for reading");
  }
  if (H5Fis_hdf5(path.c_str()) <= 0) throw FileError(path + ": not an HDF5 file");
  hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (id < 0) throw FileError(path + ": cannot open HDF5 file (corrupt?)");
  return File(Handle(id), path, false);
}

File File::open_write(const std::string& path) {
  silence_hdf5_errors();
  if (H5Fis_hdf5(path.c_str()) <= 0) throw FileError(path + ": not an HDF5 file or cannot be read");
  hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  if (id < 0) throw FileError(path + ": cannot open HDF5 file for writing");
  return File(Handle(id), path, true);
}

void File::fail(const std::string& path, const std::string& problem) const {
  throw FileError(name_ + ": " + path + ": " + problem);
}

void File::close() {
  if (!id_.valid()) return;
  if (!writable_) {
    id_ = Handle();
    return;
  }
  errno = 0;
  const bool flushed = H5Fflush(id_.get(), H5F_SCOPE_LOCAL) >= 0;
  const int flush_errno = errno;
  const bool closed = H5Fclose(id_.release()) >= 0;
  if (!flushed || !closed) {
    const int cause = flush_errno != 0 ? flush_errno : errno;
    throw FileError(name_ + ": cannot be written in full" + (cause != 0 ? std::string(": ") + std::strerror(cause) : std::string()));
  }
}

bool File::exists(const std::string& path) const {
  if (path == "/") return true;
  std::string prefix;
  std::stringstream parts(path);
  std::string part;
  while (std::getline(parts, part, '/')) {
    if (part.empty()) continue;
    prefix += "/" + part;
    if (H5Lexists(id_.get(), prefix.c_str(), H5P_DEFAULT) <= 0) return false;
  }
  return true;
}

void File::create_group(const std::string& path) {
  if (exists(path)) return;
  Handle lcpl(H5Pcreate(H5P_LINK_CREATE));
  H5Pset_create_intermediate_group(lcpl.get(), 1);
  Handle group(H5Gcreate2(id_.get(), path.c_str(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT));
  if (!group.valid()) fail(path, "cannot create group");
}

void File::remove(const std::string& path) {
  if (exists(path) && H5Ldelete(id_.get(), path.c_str(), H5P_DEFAULT) < 0) fail(path, "cannot delete");
}

Handle File::open_object(const std::string& path) const {
  if (!exists(path)) fail(path, "missing");
  Handle object(H5Oopen(id_.get(), path.c_str(), H5P_DEFAULT));
  if (!object.valid()) fail(path, "cannot open");
  return object;
}

template <class T>
void File::write(const std::string& path, const T* data, const std::vector<std::uint64_t>& dims,
                 const StorageOptions& options) {
  create_group(parent_of(path));
  remove(path);
  std::vector<hsize_t> shape(dims.begin(), dims.end());
  Handle space(H5Screate_simple(static_cast<int>(shape.size()), shape.data(), nullptr));
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE));
  std::uint64_t count = 1;
  for (auto d : dims) count *= d;
  // Every non-empty numeric dataset is chunked so that it carries a Fletcher-32 checksum per
  // chunk, which HDF5 verifies on every read: a flipped byte in a file that feeds an estimate is
  // an error naming the dataset, not a silently different number. Large ones are compressed too.
  if (count > 0 && !dims.empty()) {
    std::vector<hsize_t> chunk = shape;
    std::uint64_t row = count / std::max<std::uint64_t>(1, dims[0]);
    std::uint64_t rows = options.chunk_rows;
    if (rows == 0) rows = std::max<std::uint64_t>(1, (1u << 20) / (sizeof(T) * std::max<std::uint64_t>(1, row)));
    chunk[0] = std::min<hsize_t>(std::max<hsize_t>(1, shape[0]), rows);
    H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data());
    if (options.compress && count >= 4096 && H5Zfilter_avail(H5Z_FILTER_DEFLATE) > 0) {
      H5Pset_shuffle(dcpl.get());
      H5Pset_deflate(dcpl.get(), 4);
    }
    H5Pset_fletcher32(dcpl.get());
  }
  Handle dataset(H5Dcreate2(id_.get(), path.c_str(), native_type<T>(), space.get(), H5P_DEFAULT, dcpl.get(),
                            H5P_DEFAULT));
  if (!dataset.valid()) fail(path, "cannot create dataset");
  if (count > 0 && H5Dwrite(dataset.get(), native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0) {
    fail(path, "write failed");
  }
}

void File::write_strings(const std::string& path, const std::vector<std::string>& values) {
  create_group(parent_of(path));
  remove(path);
  hsize_t n = values.size();
  std::size_t bytes = 1;
  for (const auto& v : values) bytes = std::max(bytes, v.size() + 1);
  std::vector<char> buffer(static_cast<std::size_t>(n) * bytes, '\0');
  for (std::size_t i = 0; i < values.size(); ++i) std::copy(values[i].begin(), values[i].end(), buffer.begin() + i * bytes);
  Handle space(H5Screate_simple(1, &n, nullptr));
  Handle type = fixed_string_type(bytes);
  // Chunked for the same Fletcher-32 checksum as the numeric datasets (File::write).
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE));
  if (n > 0) {
    H5Pset_chunk(dcpl.get(), 1, &n);
    H5Pset_fletcher32(dcpl.get());
  }
  Handle dataset(H5Dcreate2(id_.get(), path.c_str(), type.get(), space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT));
  if (!dataset.valid()) fail(path, "cannot create dataset");
  if (n > 0 && H5Dwrite(dataset.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buffer.data()) < 0) {
    fail(path, "write failed");
  }
}

std::vector<std::uint64_t> File::shape(const std::string& path) const {
  if (!exists(path)) fail(path, "missing");
  Handle dataset(H5Dopen2(id_.get(), path.c_str(), H5P_DEFAULT));
  if (!dataset.valid()) fail(path, "is not a dataset");
  Handle space(H5Dget_space(dataset.get()));
  int rank = H5Sget_simple_extent_ndims(space.get());
  std::vector<hsize_t> dims(static_cast<size_t>(std::max(rank, 0)));
  if (rank > 0) H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  return std::vector<std::uint64_t>(dims.begin(), dims.end());
}

template <class T>
std::vector<T> File::read(const std::string& path, std::vector<std::uint64_t>* dims) const {
  std::vector<std::uint64_t> shape_found = shape(path);
  Handle dataset(H5Dopen2(id_.get(), path.c_str(), H5P_DEFAULT));
  Handle type(H5Dget_type(dataset.get()));
  H5T_class_t type_class = H5Tget_class(type.get());
  if (type_class != H5T_FLOAT && type_class != H5T_INTEGER) {
    fail(path, "holds " + type_name(type.get()) + " values, expected numbers");
  }
  std::uint64_t count = 1;
  for (auto d : shape_found) count *= d;
  if (!file_can_hold(id_.get(), shape_found, sizeof(T))) {
    fail(path, "claims more elements than a file of its size can hold (damaged file?)");
  }
  std::vector<T> values(count);
  // HDF5 clips out-of-range values and truncates fractions silently; a reader asking for int32
  // must not get 2147483647 for 5e9, nor 1 for 1.7.
  Handle transfer(H5Pcreate(H5P_DATASET_XFER));
  H5Pset_type_conv_cb(transfer.get(), &abort_on_lossy_conversion, nullptr);
  if (count > 0 && H5Dread(dataset.get(), native_type<T>(), H5S_ALL, H5S_ALL, transfer.get(), values.data()) < 0) {
    fail(path, "read failed (a data checksum mismatch: the file is damaged; or values out of range of " +
                   type_name(native_type<T>()) + ")");
  }
  if (dims) *dims = shape_found;
  return values;
}

namespace {
std::string shape_text(const std::vector<std::uint64_t>& dims) {
  std::string text;
  for (size_t i = 0; i < dims.size(); ++i) text += (i ? "×" : "") + std::to_string(dims[i]);
  return dims.empty() ? "scalar" : text;
}
}  // namespace

template <class T>
Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> File::read_matrix(const std::string& path,
                                                                                    long rows, long cols) const {
  std::vector<std::uint64_t> dims;
  std::vector<T> values = read<T>(path, &dims);
  bool ok = dims.size() == 2 && (rows < 0 || dims[0] == static_cast<std::uint64_t>(rows)) &&
            dims[1] == static_cast<std::uint64_t>(cols);
  if (!ok) {
    fail(path, "shape " + shape_text(dims) + ", expected " + (rows < 0 ? std::string("N") : std::to_string(rows)) +
                   "×" + std::to_string(cols));
  }
  Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> matrix(static_cast<long>(dims[0]), cols);
  std::copy(values.begin(), values.end(), matrix.data());
  return matrix;
}

template <class T>
std::vector<T> File::read_vector(const std::string& path, long length) const {
  std::vector<std::uint64_t> dims;
  std::vector<T> values = read<T>(path, &dims);
  if (dims.size() != 1 || (length >= 0 && dims[0] != static_cast<std::uint64_t>(length))) {
    fail(path, "shape " + shape_text(dims) + ", expected " + (length < 0 ? std::string("N") : std::to_string(length)));
  }
  return values;
}

std::vector<std::string> File::read_strings(const std::string& path) const {
  std::vector<std::uint64_t> dims = shape(path);
  Handle dataset(H5Dopen2(id_.get(), path.c_str(), H5P_DEFAULT));
  Handle file_type(H5Dget_type(dataset.get()));
  if (H5Tget_class(file_type.get()) != H5T_STRING || dims.size() != 1) fail(path, "expected a 1-D dataset of strings");
  if (H5Tis_variable_str(file_type.get()) <= 0) {
    const std::size_t bytes = H5Tget_size(file_type.get());
    if (bytes == 0 || !file_can_hold(id_.get(), dims, bytes)) {
      fail(path, "claims more text than a file of its size can hold (damaged file?)");
    }
    Handle type(H5Tcopy(file_type.get()));
    std::vector<char> buffer(static_cast<std::size_t>(dims[0]) * bytes);
    if (!buffer.empty() && H5Dread(dataset.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buffer.data()) < 0) {
      fail(path, "read failed (a data checksum mismatch: the file is damaged)");
    }
    const H5T_str_t pad = H5Tget_strpad(file_type.get());
    std::vector<std::string> values;
    for (std::size_t i = 0; i < dims[0]; ++i) values.push_back(fixed_string_text(buffer.data() + i * bytes, bytes, pad));
    return values;
  }
  if (!file_can_hold(id_.get(), dims, sizeof(char*))) {
    fail(path, "claims more strings than a file of its size can hold (damaged file?)");
  }
  std::vector<char*> pointers(dims[0], nullptr);
  Handle type = variable_string_type(H5Tget_cset(file_type.get()));
  if (!pointers.empty() && H5Dread(dataset.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, pointers.data()) < 0) {
    fail(path, "read failed");
  }
  std::vector<std::string> values;
  for (char* p : pointers) values.emplace_back(p ? p : "");
  Handle space(H5Dget_space(dataset.get()));
  if (!pointers.empty()) H5Dvlen_reclaim(type.get(), space.get(), H5P_DEFAULT, pointers.data());
  return values;
}

namespace {

Handle replace_attribute(hid_t object, const std::string& name, hid_t type, hid_t space) {
  if (H5Aexists(object, name.c_str()) > 0) H5Adelete(object, name.c_str());
  return Handle(H5Acreate2(object, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT));
}

}  // namespace

void File::set_attribute(const std::string& path, const std::string& name, const std::string& value) {
  Handle object = open_object(path);
  Handle space(H5Screate(H5S_SCALAR));
  const bool fixed = value.size() + 1 <= kLongestFixedAttribute;
  Handle type = fixed ? fixed_string_type(value.size() + 1) : variable_string_type();
  Handle attribute = replace_attribute(object.get(), name, type.get(), space.get());
  const char* text = value.c_str();
  const void* data = fixed ? static_cast<const void*>(text) : static_cast<const void*>(&text);
  if (!attribute.valid() || H5Awrite(attribute.get(), type.get(), data) < 0) fail(path, "attribute " + name + ": write failed");
}

void File::set_attribute(const std::string& path, const std::string& name, double value) {
  Handle object = open_object(path);
  Handle space(H5Screate(H5S_SCALAR));
  Handle attribute = replace_attribute(object.get(), name, H5T_NATIVE_DOUBLE, space.get());
  if (!attribute.valid() || H5Awrite(attribute.get(), H5T_NATIVE_DOUBLE, &value) < 0) fail(path, "attribute " + name + ": write failed");
}

void File::set_attribute(const std::string& path, const std::string& name, std::int64_t value) {
  Handle object = open_object(path);
  Handle space(H5Screate(H5S_SCALAR));
  Handle attribute = replace_attribute(object.get(), name, H5T_NATIVE_INT64, space.get());
  if (!attribute.valid() || H5Awrite(attribute.get(), H5T_NATIVE_INT64, &value) < 0) fail(path, "attribute " + name + ": write failed");
}

void File::set_attribute(const std::string& path, const std::string& name, const std::vector<double>& values) {
  Handle object = open_object(path);
  hsize_t n = values.size();
  Handle space(H5Screate_simple(1, &n, nullptr));
  Handle attribute = replace_attribute(object.get(), name, H5T_NATIVE_DOUBLE, space.get());
  if (!attribute.valid() || H5Awrite(attribute.get(), H5T_NATIVE_DOUBLE, values.data()) < 0) fail(path, "attribute " + name + ": write failed");
}

bool File::has_attribute(const std::string& path, const std::string& name) const {
  if (!exists(path)) return false;
  Handle object = open_object(path);
  return H5Aexists(object.get(), name.c_str()) > 0;
}

Handle File::open_attribute(const std::string& path, const std::string& name) const {
  if (!has_attribute(path, name)) fail(path, "attribute '" + name + "' missing");
  Handle object = open_object(path);
  return Handle(H5Aopen(object.get(), name.c_str(), H5P_DEFAULT));
}

std::string File::attribute_string(const std::string& path, const std::string& name) const {
  Handle attribute = open_attribute(path, name);
  Handle file_type(H5Aget_type(attribute.get()));
  if (H5Tget_class(file_type.get()) != H5T_STRING) fail(path, "attribute '" + name + "' is not a string");
  // H5Aread fills one element per point of the attribute's dataspace; the buffers below hold one.
  Handle space(H5Aget_space(attribute.get()));
  if (H5Sget_simple_extent_npoints(space.get()) != 1) fail(path, "attribute '" + name + "' is not a single string");
  if (H5Tis_variable_str(file_type.get()) > 0) {
    Handle type = variable_string_type(H5Tget_cset(file_type.get()));
    char* text = nullptr;
    if (H5Aread(attribute.get(), type.get(), &text) < 0) fail(path, "attribute '" + name + "': read failed");
    std::string value = text ? text : "";
    H5free_memory(text);
    return value;
  }
  size_t size = H5Tget_size(file_type.get());
  if (size == 0 || !file_can_hold(id_.get(), {size}, 1)) fail(path, "attribute '" + name + "' is longer than the file");
  std::vector<char> buffer(size);
  Handle type(H5Tcopy(file_type.get()));
  if (H5Aread(attribute.get(), type.get(), buffer.data()) < 0) fail(path, "attribute '" + name + "': read failed");
  return fixed_string_text(buffer.data(), size, H5Tget_strpad(file_type.get()));
}

std::vector<double> File::attribute_doubles(const std::string& path, const std::string& name) const {
  Handle attribute = open_attribute(path, name);
  Handle file_type(H5Aget_type(attribute.get()));
  H5T_class_t type_class = H5Tget_class(file_type.get());
  if (type_class != H5T_FLOAT && type_class != H5T_INTEGER) fail(path, "attribute '" + name + "' is not numeric");
  Handle space(H5Aget_space(attribute.get()));
  hssize_t n = H5Sget_simple_extent_npoints(space.get());
  if (n > 0 && !file_can_hold(id_.get(), {static_cast<std::uint64_t>(n)}, sizeof(double))) {
    fail(path, "attribute '" + name + "' claims more numbers than the file can hold");
  }
  std::vector<double> values(static_cast<size_t>(std::max<hssize_t>(n, 0)));
  if (n > 0 && H5Aread(attribute.get(), H5T_NATIVE_DOUBLE, values.data()) < 0) fail(path, "attribute '" + name + "': read failed");
  return values;
}

double File::attribute_double(const std::string& path, const std::string& name) const {
  auto values = attribute_doubles(path, name);
  if (values.size() != 1) fail(path, "attribute '" + name + "' is not a single number");
  return values[0];
}

std::int64_t File::attribute_int(const std::string& path, const std::string& name) const {
  Handle attribute = open_attribute(path, name);
  Handle file_type(H5Aget_type(attribute.get()));
  if (H5Tget_class(file_type.get()) != H5T_INTEGER) fail(path, "attribute '" + name + "' is not an integer");
  Handle space(H5Aget_space(attribute.get()));
  if (H5Sget_simple_extent_npoints(space.get()) != 1) fail(path, "attribute '" + name + "' is not a single integer");
  std::int64_t value = 0;
  if (H5Aread(attribute.get(), H5T_NATIVE_INT64, &value) < 0) fail(path, "attribute '" + name + "': read failed");
  return value;
}

std::vector<std::string> File::attribute_names(const std::string& path) const {
  Handle object = open_object(path);
  H5O_info_t info;
  H5Oget_info(object.get(), &info);
  std::vector<std::string> names;
  for (hsize_t i = 0; i < info.num_attrs; ++i) {
    ssize_t length = H5Aget_name_by_idx(object.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
    std::string name(static_cast<size_t>(std::max<ssize_t>(length, 0)), '\0');
    H5Aget_name_by_idx(object.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i, name.data(), name.size() + 1, H5P_DEFAULT);
    names.push_back(name);
  }
  return names;
}

std::vector<Entry> File::list(const std::string& path) const {
  std::vector<Entry> entries;
  Handle group(H5Gopen2(id_.get(), path.c_str(), H5P_DEFAULT));
  if (!group.valid()) fail(path, "is not a group");
  H5G_info_t info;
  H5Gget_info(group.get(), &info);
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    ssize_t length = H5Lget_name_by_idx(group.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
    std::string name(static_cast<size_t>(std::max<ssize_t>(length, 0)), '\0');
    H5Lget_name_by_idx(group.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i, name.data(), name.size() + 1, H5P_DEFAULT);
    std::string child = (path == "/" ? "" : path) + "/" + name;
    Handle object(H5Oopen(id_.get(), child.c_str(), H5P_DEFAULT));
    if (!object.valid()) continue;
    Entry entry;
    entry.path = child;
    if (H5Iget_type(object.get()) == H5I_GROUP) {
      entry.is_group = true;
      entries.push_back(entry);
      auto below = list(child);
      entries.insert(entries.end(), below.begin(), below.end());
    } else if (H5Iget_type(object.get()) == H5I_DATASET) {
      Handle type(H5Dget_type(object.get()));
      entry.type = type_name(type.get());
      entry.shape = shape(child);
      entries.push_back(entry);
    }
  }
  return entries;
}

void write_meta(File& file, const std::string& schema, std::int64_t schema_version, const std::string& config_yaml,
                std::uint64_t seed) {
  file.create_group("/meta");
  file.set_attribute("/meta", "schema", schema);
  file.set_attribute("/meta", "schema_version", schema_version);
  file.set_attribute("/meta", "cardiobo_version", std::string(version_string()));
  file.set_attribute("/meta", "cardiobo_commit", std::string(source_commit()));
  file.set_attribute("/meta", "created_utc", utc_now_iso8601());
  file.set_attribute("/meta", "config", config_yaml);
  file.set_attribute("/meta", "seed", static_cast<std::int64_t>(seed));
}

Meta read_meta(const File& file) {
  if (!file.exists("/meta") || !file.has_attribute("/meta", "schema")) {
    throw FileError(file.name() + ": not a cardiobo file (no /meta schema attribute)");
  }
  Meta meta;
  meta.schema = file.attribute_string("/meta", "schema");
  meta.schema_version = file.attribute_int("/meta", "schema_version");
  meta.cardiobo_version = file.attribute_string("/meta", "cardiobo_version");
  meta.created_utc = file.attribute_string("/meta", "created_utc");
  meta.config_yaml = file.attribute_string("/meta", "config");
  meta.seed = static_cast<std::uint64_t>(file.attribute_int("/meta", "seed"));
  return meta;
}

Meta require_schema(const File& file, const std::string& schema, std::int64_t max_version) {
  Meta meta = read_meta(file);
  if (meta.schema != schema) {
    throw FileError(file.name() + ": /meta/schema: is '" + meta.schema + "', expected '" + schema + "'");
  }
  if (meta.schema_version > max_version || meta.schema_version < 1) {
    throw FileError(file.name() + ": /meta/schema_version: " + std::to_string(meta.schema_version) +
                    " is not supported by this cardiobo (reads " + schema + " versions 1.." + std::to_string(max_version) + ")");
  }
  return meta;
}

#define CARDIOBO_H5_INSTANTIATE(T)                                                                               \
  template void File::write<T>(const std::string&, const T*, const std::vector<std::uint64_t>&,                  \
                               const StorageOptions&);                                                           \
  template std::vector<T> File::read<T>(const std::string&, std::vector<std::uint64_t>*) const;                  \
  template Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> File::read_matrix<T>(               \
      const std::string&, long, long) const;                                                                     \
  template std::vector<T> File::read_vector<T>(const std::string&, long) const;

CARDIOBO_H5_INSTANTIATE(float)
CARDIOBO_H5_INSTANTIATE(double)
CARDIOBO_H5_INSTANTIATE(std::int32_t)
CARDIOBO_H5_INSTANTIATE(std::int64_t)
CARDIOBO_H5_INSTANTIATE(std::uint8_t)
CARDIOBO_H5_INSTANTIATE(std::uint64_t)
#undef CARDIOBO_H5_INSTANTIATE

}  // namespace cardiobo::h5

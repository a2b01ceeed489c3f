#pragma once
/// @file io/hdf5.hpp
/// @brief A thin RAII layer over the HDF5 C API: files, groups, typed datasets (float, double,
///        int32, int64, uint8, uint64), attributes, string lists, chunking + gzip, and the /meta
///        group every cardiobo file carries. Errors are FileError "<file>: <dataset>: problem".

#include <cstdint>
#include <string>
#include <vector>

#include "cardiobo/support/types.hpp"

namespace cardiobo::h5 {

/// @brief An owned HDF5 identifier, closed with the matching H5?close on destruction.
class Handle {
 public:
  Handle() = default;
  explicit Handle(std::int64_t id) : id_(id) {}
  ~Handle();
  Handle(Handle&& other) noexcept : id_(other.id_) { other.id_ = -1; }
  Handle& operator=(Handle&& other) noexcept;
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  std::int64_t get() const { return id_; }
  /// @brief Gives the identifier up without closing it.
  std::int64_t release() {
    const std::int64_t id = id_;
    id_ = -1;
    return id;
  }
  bool valid() const { return id_ >= 0; }

 private:
  std::int64_t id_ = -1;
};

/// @brief How a dataset is stored.
struct StorageOptions {
  bool compress = true;             ///< gzip (level 4) when the dataset has ≥ 4096 elements
  std::uint64_t chunk_rows = 0;     ///< rows per chunk; 0 picks ≈ 1 MiB chunks
};

/// @brief One row of File::list(): a dataset or group below a path.
struct Entry {
  std::string path;                  ///< absolute, e.g. "/heart/nodes"
  bool is_group = false;
  std::vector<std::uint64_t> shape;  ///< datasets only
  std::string type;                  ///< "float64", "int32", "uint8", "string", ...
};

/// @brief An open HDF5 file.
class File {
 public:
  /// @brief Creates (truncates) @p path for writing.
  static File create(const std::string& path);
  /// @brief Opens an existing file; FileError when it is missing or not HDF5.
  static File open_read(const std::string& path);
  /// @brief Opens an existing file for reading and writing.
  static File open_write(const std::string& path);

  /// @brief The file name used in messages.
  const std::string& name() const { return name_; }
  /// @brief Overrides the name used in messages (an AtomicOutput writes "x.h5.tmp" but reports "x.h5").
  void set_display_name(std::string name) { name_ = std::move(name); }

  /// @brief True when the link @p path exists (every intermediate group too).
  bool exists(const std::string& path) const;
  /// @brief Creates the group @p path and any missing parents.
  void create_group(const std::string& path);
  /// @brief Deletes the link @p path when it exists (used when a stage rewrites its group).
  void remove(const std::string& path);

  /// @brief Writes a dataset of shape @p dims (row-major) from @p data; parents are created.
  template <class T>
  void write(const std::string& path, const T* data, const std::vector<std::uint64_t>& dims,
             const StorageOptions& options = {});
  template <class T>
  void write(const std::string& path, const std::vector<T>& values, const StorageOptions& options = {}) {
    write(path, values.data(), {static_cast<std::uint64_t>(values.size())}, options);
  }
  /// @brief Writes a row-major matrix (e.g. Points) as a rows×cols dataset.
  template <class Derived>
  void write_matrix(const std::string& path, const Derived& matrix, const StorageOptions& options = {}) {
    using Scalar = typename Derived::Scalar;
    Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> row_major = matrix;
    write(path, row_major.data(),
          {static_cast<std::uint64_t>(row_major.rows()), static_cast<std::uint64_t>(row_major.cols())}, options);
  }
  /// @brief A 1-D dataset of strings (variable length UTF-8).
  void write_strings(const std::string& path, const std::vector<std::string>& values);

  /// @brief The shape of dataset @p path (FileError when missing).
  std::vector<std::uint64_t> shape(const std::string& path) const;
  /// @brief Reads dataset @p path, converted to T by HDF5; FileError when missing or non-numeric.
  template <class T>
  std::vector<T> read(const std::string& path, std::vector<std::uint64_t>* dims = nullptr) const;
  /// @brief Reads a 2-D dataset that must be rows×cols (rows < 0: any number of rows).
  template <class T>
  Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> read_matrix(const std::string& path, long rows,
                                                                                long cols) const;
  /// @brief Reads a 1-D dataset that must have @p length elements (length < 0: any).
  template <class T>
  std::vector<T> read_vector(const std::string& path, long length) const;
  /// @brief Reads a 1-D string dataset.
  std::vector<std::string> read_strings(const std::string& path) const;

  /// @brief Attributes on the object at @p path (a group or dataset, "/" for the root).
  void set_attribute(const std::string& path, const std::string& name, const std::string& value);
  void set_attribute(const std::string& path, const std::string& name, double value);
  void set_attribute(const std::string& path, const std::string& name, std::int64_t value);
  void set_attribute(const std::string& path, const std::string& name, const std::vector<double>& values);
  bool has_attribute(const std::string& path, const std::string& name) const;
  std::string attribute_string(const std::string& path, const std::string& name) const;
  double attribute_double(const std::string& path, const std::string& name) const;
  std::int64_t attribute_int(const std::string& path, const std::string& name) const;
  std::vector<double> attribute_doubles(const std::string& path, const std::string& name) const;
  /// @brief Names of all attributes on @p path.
  std::vector<std::string> attribute_names(const std::string& path) const;

  /// @brief Every group and dataset below @p path, depth first, in name order.
  std::vector<Entry> list(const std::string& path = "/") const;

  /// @brief Flushes and closes the file; FileError when a file opened for writing could not be
  ///        written in full (a full disk, a quota, an I/O error), so that it is never committed.
  ///        Destruction closes too, without the check (an error is already on its way).
  void close();

 private:
  File(Handle id, std::string name, bool writable) : id_(std::move(id)), name_(std::move(name)), writable_(writable) {}
  [[noreturn]] void fail(const std::string& path, const std::string& problem) const;
  Handle open_object(const std::string& path) const;
  /// The attribute @p name of @p path, which must exist; fails naming both otherwise.
  Handle open_attribute(const std::string& path, const std::string& name) const;
  Handle id_;
  std::string name_;
  bool writable_ = false;
};

/// @brief What /meta records.
struct Meta {
  std::string schema;          ///< e.g. "cardiobo.heart"
  std::int64_t schema_version = 1;
  std::string cardiobo_version;
  std::string created_utc;     ///< ISO 8601
  std::string config_yaml;     ///< the config actually used
  std::uint64_t seed = 0;
};

/// @brief Writes /meta (the cardiobo version and creation time are filled in here).
void write_meta(File& file, const std::string& schema, std::int64_t schema_version, const std::string& config_yaml,
                std::uint64_t seed);
/// @brief Reads /meta; FileError "<file>: not a cardiobo file (no /meta)" when absent.
Meta read_meta(const File& file);
/// @brief Checks that the file's schema is @p schema with a version ≤ @p max_version; FileError
///        naming what was found otherwise.
Meta require_schema(const File& file, const std::string& schema, std::int64_t max_version);

}  // namespace cardiobo::h5

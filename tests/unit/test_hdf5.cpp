// HDF5 layer and atomic outputs. References: the values written (exact equality, since HDF5
// stores native types bit for bit and no conversion happens when the read type is the written
// type); the HDF5 C API, called directly here, for storage layout, filters and element order;
// the bytes of a file as they were before a failed write.

#include <gtest/gtest.h>
#include <hdf5.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <ctime>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "cardiobo/support/error.hpp"
#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/support/types.hpp"
#include "cardiobo/support/version.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

namespace fs = std::filesystem;

std::mt19937_64 seeded_rng(std::uint64_t seed) {
  std::cout << "[ seed     ] " << seed << '\n';
  return std::mt19937_64(seed);
}

/// Random values over the whole range of T (integers) or spanning many binades (reals), so a
/// truncation, a byte-order or a type mix-up changes some of them.
template <class T>
std::vector<T> random_values(std::size_t n, std::mt19937_64& rng) {
  std::vector<T> values(n);
  if constexpr (std::is_floating_point_v<T>) {
    std::uniform_real_distribution<double> mantissa(-1.0, 1.0);
    std::uniform_int_distribution<int> exponent(-30, 30);
    for (auto& v : values) v = static_cast<T>(std::ldexp(mantissa(rng), exponent(rng)));
  } else if constexpr (sizeof(T) == 1) {
    std::uniform_int_distribution<int> dist(std::numeric_limits<T>::min(), std::numeric_limits<T>::max());
    for (auto& v : values) v = static_cast<T>(dist(rng));
  } else {
    std::uniform_int_distribution<T> dist(std::numeric_limits<T>::min(), std::numeric_limits<T>::max());
    for (auto& v : values) v = dist(rng);
  }
  return values;
}

template <class T>
const char* expected_type_name() {
  if constexpr (std::is_same_v<T, float>) return "float32";
  if constexpr (std::is_same_v<T, double>) return "float64";
  if constexpr (std::is_same_v<T, std::int32_t>) return "int32";
  if constexpr (std::is_same_v<T, std::int64_t>) return "int64";
  if constexpr (std::is_same_v<T, std::uint8_t>) return "uint8";
  if constexpr (std::is_same_v<T, std::uint64_t>) return "uint64";
  return "?";
}

template <class T>
hid_t c_api_type() {
  if constexpr (std::is_same_v<T, float>) return H5T_NATIVE_FLOAT;
  if constexpr (std::is_same_v<T, double>) return H5T_NATIVE_DOUBLE;
  if constexpr (std::is_same_v<T, std::int32_t>) return H5T_NATIVE_INT32;
  if constexpr (std::is_same_v<T, std::int64_t>) return H5T_NATIVE_INT64;
  if constexpr (std::is_same_v<T, std::uint8_t>) return H5T_NATIVE_UINT8;
  return H5T_NATIVE_UINT64;
}

/// What the HDF5 C API itself says about how a dataset is stored.
struct Storage {
  H5D_layout_t layout = H5D_LAYOUT_ERROR;
  int filters = -1;
  bool deflate = false;
  bool fletcher32 = false;
  std::vector<hsize_t> chunk;
};

Storage storage_of(const std::string& file, const std::string& dataset) {
  Storage storage;
  hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_GE(f, 0) << file;
  if (f < 0) return storage;
  hid_t d = H5Dopen2(f, dataset.c_str(), H5P_DEFAULT);
  EXPECT_GE(d, 0) << dataset;
  if (d >= 0) {
    hid_t plist = H5Dget_create_plist(d);
    storage.layout = H5Pget_layout(plist);
    storage.filters = H5Pget_nfilters(plist);
    for (int i = 0; i < storage.filters; ++i) {
      unsigned flags = 0;
      size_t n_values = 0;
      unsigned filter_config = 0;
      H5Z_filter_t id = H5Pget_filter2(plist, static_cast<unsigned>(i), &flags, &n_values, nullptr, 0, nullptr,
                                       &filter_config);
      storage.deflate = storage.deflate || id == H5Z_FILTER_DEFLATE;
      storage.fletcher32 = storage.fletcher32 || id == H5Z_FILTER_FLETCHER32;
    }
    if (storage.layout == H5D_CHUNKED) {
      storage.chunk.resize(static_cast<size_t>(H5Pget_chunk(plist, 0, nullptr)));
      H5Pget_chunk(plist, static_cast<int>(storage.chunk.size()), storage.chunk.data());
    }
    H5Pclose(plist);
    H5Dclose(d);
  }
  H5Fclose(f);
  return storage;
}

/// Reads a whole dataset through the C API, in file (row-major) order.
template <class T>
std::vector<T> c_api_read(const std::string& file, const std::string& dataset) {
  std::vector<T> values;
  hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_GE(f, 0) << file;
  if (f < 0) return values;
  hid_t d = H5Dopen2(f, dataset.c_str(), H5P_DEFAULT);
  hid_t space = H5Dget_space(d);
  values.resize(static_cast<size_t>(H5Sget_simple_extent_npoints(space)));
  EXPECT_GE(H5Dread(d, c_api_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), 0) << dataset;
  H5Sclose(space);
  H5Dclose(d);
  H5Fclose(f);
  return values;
}

bool has_tmp_file(const std::string& folder) {
  for (const auto& entry : fs::directory_iterator(folder)) {
    if (entry.path().extension() == ".tmp") return true;
  }
  return false;
}

// ---- typed round trips -------------------------------------------------------------------------

template <class T>
class Hdf5TypedRoundTrip : public ::testing::Test {};
using Hdf5Types = ::testing::Types<float, double, std::int32_t, std::int64_t, std::uint8_t, std::uint64_t>;
TYPED_TEST_SUITE(Hdf5TypedRoundTrip, Hdf5Types);

// Reference: the random values themselves; the read must be bit-exact. Shapes 37 and 13×7 are
// small (contiguous) and 5000 and 700×9 are above the 4096-element chunking threshold, so both
// storage paths are read back. The 2-D element order is checked against the C API's row-major read.
TYPED_TEST(Hdf5TypedRoundTrip, OneAndTwoDimensionalDatasetsAreExact) {
  using T = TypeParam;
  auto rng = seeded_rng(0x5eed0000u + sizeof(T) * 10 + std::is_floating_point_v<T> + 2 * std::is_signed_v<T>);
  const std::string path = test::scratch_dir() + "/typed.h5";

  const auto small = random_values<T>(37, rng);
  const auto large = random_values<T>(5000, rng);
  using Matrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Matrix small_matrix(13, 7);
  Matrix large_matrix(700, 9);
  for (Matrix* m : {&small_matrix, &large_matrix}) {
    const auto values = random_values<T>(static_cast<size_t>(m->size()), rng);
    std::copy(values.begin(), values.end(), m->data());
  }
  {
    auto file = h5::File::create(path);
    file.write("/v/small", small);
    file.write("/v/large", large);
    file.write_matrix("/m/small", small_matrix);
    file.write_matrix("/m/large", large_matrix);
  }
  auto file = h5::File::open_read(path);
  EXPECT_EQ(file.read_vector<T>("/v/small", 37), small);
  EXPECT_EQ(file.read_vector<T>("/v/large", -1), large);
  std::vector<std::uint64_t> dims;
  EXPECT_EQ(file.read<T>("/v/large", &dims), large);
  EXPECT_EQ(dims, (std::vector<std::uint64_t>{5000}));
  for (const auto& [name, expected] : {std::pair<std::string, const Matrix*>{"/m/small", &small_matrix},
                                       std::pair<std::string, const Matrix*>{"/m/large", &large_matrix}}) {
    const Matrix got = file.read_matrix<T>(name, expected->rows(), expected->cols());
    ASSERT_EQ(got.rows(), expected->rows()) << name;
    ASSERT_EQ(got.cols(), expected->cols()) << name;
    EXPECT_TRUE(got == *expected) << name;
    EXPECT_TRUE(file.read_matrix<T>(name, -1, expected->cols()) == *expected) << name << " with any row count";
    EXPECT_EQ(file.shape(name), (std::vector<std::uint64_t>{static_cast<std::uint64_t>(expected->rows()),
                                                             static_cast<std::uint64_t>(expected->cols())}));
    const auto raw = c_api_read<T>(path, name);
    ASSERT_EQ(raw.size(), static_cast<size_t>(expected->size()));
    for (Eigen::Index i = 0; i < expected->rows(); ++i) {
      for (Eigen::Index j = 0; j < expected->cols(); ++j) {
        ASSERT_EQ(raw[static_cast<size_t>(i * expected->cols() + j)], (*expected)(i, j)) << name << " (" << i << "," << j << ")";
      }
    }
  }
  for (const auto& entry : file.list()) {
    if (!entry.is_group) EXPECT_EQ(entry.type, expected_type_name<T>()) << entry.path;
  }
}

// Reference: the C API read in file order. A column-major Eigen matrix and Points must be
// stored row by row (the file holds rows×cols with entry (i,j) at i·cols + j), not transposed.
TEST(Hdf5Matrix, ColumnMajorMatricesAndPointsAreStoredRowMajor) {
  auto rng = seeded_rng(4711);
  const std::string path = test::scratch_dir() + "/matrix.h5";
  Eigen::MatrixXd column_major(11, 5);
  Points points(29, 3);
  std::uniform_real_distribution<double> dist(-200.0, 200.0);
  for (Eigen::Index k = 0; k < column_major.size(); ++k) column_major.data()[k] = dist(rng);
  for (Eigen::Index k = 0; k < points.size(); ++k) points.data()[k] = dist(rng);
  {
    auto file = h5::File::create(path);
    file.write_matrix("/column_major", column_major);
    file.write_matrix("/points", points);
  }
  const auto raw = c_api_read<double>(path, "/column_major");
  ASSERT_EQ(raw.size(), 55u);
  for (Eigen::Index i = 0; i < 11; ++i) {
    for (Eigen::Index j = 0; j < 5; ++j) EXPECT_EQ(raw[static_cast<size_t>(i * 5 + j)], column_major(i, j));
  }
  auto file = h5::File::open_read(path);
  EXPECT_TRUE(file.read_matrix<double>("/column_major", 11, 5) == column_major);
  const Points back = file.read_matrix<double>("/points", 29, 3);
  EXPECT_TRUE(back == points);
  EXPECT_EQ(c_api_read<double>(path, "/points")[3 * 17 + 2], points(17, 2));
}

// Reference: H5Pget_layout / H5Pget_nfilters / H5Pget_filter2. The documented threshold is 4096
// elements, so 4095 must stay contiguous and 4096 must be chunked with deflate.
TEST(Hdf5Storage, LargeDatasetsAreDeflatedAndEveryOneCarriesAChecksum) {
  auto rng = seeded_rng(8128);
  const std::string path = test::scratch_dir() + "/storage.h5";
  const auto below = random_values<double>(4095, rng);
  const auto at = random_values<double>(4096, rng);
  const auto bytes = random_values<std::uint8_t>(100000, rng);
  Points points(1500, 3);  // 4500 elements
  const auto p = random_values<double>(4500, rng);
  std::copy(p.begin(), p.end(), points.data());
  const auto uncompressed = random_values<std::int64_t>(10000, rng);
  {
    auto file = h5::File::create(path);
    file.write("/below", below);
    file.write("/at", at);
    file.write("/bytes", bytes);
    file.write_matrix("/points", points);
    h5::StorageOptions plain;
    plain.compress = false;
    file.write("/plain", uncompressed, plain);
    h5::StorageOptions rows;
    rows.chunk_rows = 100;
    file.write_matrix("/chunk_rows", points, rows);
  }
  for (const char* name : {"/below", "/plain"}) {
    const Storage s = storage_of(path, name);
    EXPECT_EQ(s.layout, H5D_CHUNKED) << name;
    EXPECT_FALSE(s.deflate) << name << " is small or asked plain, and is not compressed";
    EXPECT_TRUE(s.fletcher32) << name << " has no checksum";
  }
  for (const char* name : {"/at", "/bytes", "/points", "/chunk_rows"}) {
    const Storage s = storage_of(path, name);
    EXPECT_EQ(s.layout, H5D_CHUNKED) << name;
    EXPECT_TRUE(s.deflate) << name << " has no deflate filter";
    EXPECT_TRUE(s.fletcher32) << name << " has no checksum";
  }
  EXPECT_EQ(storage_of(path, "/chunk_rows").chunk, (std::vector<hsize_t>{100, 3}));
  EXPECT_EQ(storage_of(path, "/points").chunk.size(), 2u);
  auto file = h5::File::open_read(path);
  EXPECT_EQ(file.read<double>("/at"), at);
  EXPECT_EQ(file.read<std::uint8_t>("/bytes"), bytes);
  EXPECT_EQ(file.read<std::int64_t>("/plain"), uncompressed);
  EXPECT_TRUE(file.read_matrix<double>("/chunk_rows", 1500, 3) == points);
}

TEST(Hdf5Storage, AFlippedByteInTheDataIsAnErrorNamingTheDataset) {
  // 512 doubles of a pattern found once in the file's bytes; one bit of one of them flipped.
  const std::string path = test::scratch_dir() + "/flipped.h5";
  std::vector<double> values(512);
  for (size_t i = 0; i < values.size(); ++i) values[i] = 1234.5678 + static_cast<double>(i);
  {
    auto file = h5::File::create(path);
    file.set_display_name(path);
    file.write("/values", values);
  }
  std::string bytes = test::file_bytes(path);
  const std::string pattern(reinterpret_cast<const char*>(&values[100]), sizeof(double));
  const size_t at = bytes.find(pattern);
  ASSERT_NE(at, std::string::npos) << "the raw values are not in the file";
  ASSERT_EQ(bytes.find(pattern, at + 1), std::string::npos);
  bytes[at + 3] = static_cast<char>(bytes[at + 3] ^ 0x10);
  test::write_file(path, bytes);
  const auto file = h5::File::open_read(path);
  test::expect_error<FileError>([&] { file.read<double>("/values"); }, {path, "/values", "checksum"});
}

// Reference: the strings written, byte for byte (UTF-8 kept, empty strings kept, order kept).
TEST(Hdf5Strings, ListsRoundTripWithEmptyAndUtf8Entries) {
  const std::string path = test::scratch_dir() + "/strings.h5";
  const std::vector<std::string> values{"lv", "", "µm", "rv free wall", "", "a/b: c", "ünïcødé ✓"};
  {
    auto file = h5::File::create(path);
    file.write_strings("/names", values);
    file.write_strings("/group/none", {});
    file.write_strings("/group/only_empty", {""});
  }
  auto file = h5::File::open_read(path);
  EXPECT_EQ(file.read_strings("/names"), values);
  EXPECT_EQ(file.read_strings("/group/none"), std::vector<std::string>{});
  EXPECT_EQ(file.read_strings("/group/only_empty"), std::vector<std::string>{""});
  EXPECT_EQ(file.shape("/names"), (std::vector<std::uint64_t>{values.size()}));
}

TEST(Hdf5Strings, ReadingStringsAsNumbersOrNumbersAsStringsThrows) {
  const std::string path = test::scratch_dir() + "/mixed.h5";
  {
    auto file = h5::File::create(path);
    file.write_strings("/labels", {"1", "2", "3"});
    file.write("/numbers", std::vector<double>{1.5, 2.5});
  }
  auto file = h5::File::open_read(path);
  test::expect_error<FileError>([&] { file.read<double>("/labels"); }, {path, "/labels", "string"});
  test::expect_error<FileError>([&] { file.read_vector<std::int32_t>("/labels", 3); }, {path, "/labels"});
  test::expect_error<FileError>([&] { file.read_matrix<double>("/labels", -1, 1); }, {path, "/labels"});
  test::expect_error<FileError>([&] { file.read_strings("/numbers"); }, {path, "/numbers"});
  test::expect_error<FileError>([&] { file.read<double>("/missing"); }, {path, "/missing"});
}

/// Whether @p object's @p name (an attribute when @p attribute, else a dataset) is a
/// variable-length string, through the C API.
bool variable_length_string(const std::string& file, const std::string& object, const char* attribute) {
  hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  hid_t o = attribute ? H5Aopen_by_name(f, object.c_str(), attribute, H5P_DEFAULT, H5P_DEFAULT)
                      : H5Dopen2(f, object.c_str(), H5P_DEFAULT);
  hid_t type = attribute ? H5Aget_type(o) : H5Dget_type(o);
  const bool variable = H5Tget_class(type) == H5T_STRING && H5Tis_variable_str(type) > 0;
  H5Tclose(type);
  if (attribute) H5Aclose(o); else H5Dclose(o);
  H5Fclose(f);
  return variable;
}

// Fixed-length strings keep libhdf5 off its global heap, whose decoding of a damaged file crashes
// it (fuzzing, docs/reliability.md), and in a chunk they carry a checksum like the numbers.
TEST(Hdf5Strings, AreStoredFixedLengthWithAChecksumSoAFlippedByteIsAnError) {
  const std::string path = test::scratch_dir() + "/fixed.h5";
  const std::vector<std::string> names{"V1", "a-rather-long-electrode-name-found-once", ""};
  {
    auto file = h5::File::create(path);
    file.set_display_name(path);
    file.write_strings("/names", names);
    file.set_attribute("/names", "units", std::string("mV"));
  }
  EXPECT_FALSE(variable_length_string(path, "/names", nullptr));
  EXPECT_FALSE(variable_length_string(path, "/names", "units"));
  EXPECT_TRUE(storage_of(path, "/names").fletcher32);
  std::string bytes = test::file_bytes(path);
  const size_t at = bytes.find(names[1]);
  ASSERT_NE(at, std::string::npos) << "the raw text is not in the file";
  bytes[at + 5] = static_cast<char>(bytes[at + 5] ^ 0x01);
  test::write_file(path, bytes);
  const auto file = h5::File::open_read(path);
  test::expect_error<FileError>([&] { file.read_strings("/names"); }, {path, "/names", "checksum"});
}

// Reference: the strings another writer (h5py, earlier cardiobo) stored through the C API as
// variable-length strings, and as fixed-length ones padded with spaces.
TEST(Hdf5Strings, VariableLengthAndSpacePaddedStringsOfOtherWritersAreRead) {
  const std::string path = test::scratch_dir() + "/other_writers.h5";
  const std::vector<std::string> names{"I", "", "aVF"};
  {
    hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    hsize_t n = names.size();
    hid_t space = H5Screate_simple(1, &n, nullptr);
    hid_t variable = H5Tcopy(H5T_C_S1);
    H5Tset_size(variable, H5T_VARIABLE);
    std::vector<const char*> pointers;
    for (const auto& name : names) pointers.push_back(name.c_str());
    hid_t d = H5Dcreate2(f, "/variable", variable, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dwrite(d, variable, H5S_ALL, H5S_ALL, H5P_DEFAULT, pointers.data());
    hid_t scalar = H5Screate(H5S_SCALAR);
    hid_t a = H5Acreate2(d, "note", variable, scalar, H5P_DEFAULT, H5P_DEFAULT);
    const char* note = "written by another tool";
    H5Awrite(a, variable, &note);
    H5Aclose(a);
    H5Dclose(d);
    hid_t padded = H5Tcopy(H5T_C_S1);
    H5Tset_size(padded, 4);
    H5Tset_strpad(padded, H5T_STR_SPACEPAD);
    const char text[] = "I   " "    " "aVF ";
    d = H5Dcreate2(f, "/padded", padded, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dwrite(d, padded, H5S_ALL, H5S_ALL, H5P_DEFAULT, text);
    H5Dclose(d);
    H5Tclose(padded);
    H5Tclose(variable);
    H5Sclose(scalar);
    H5Sclose(space);
    H5Fclose(f);
  }
  ASSERT_TRUE(variable_length_string(path, "/variable", nullptr));
  const auto file = h5::File::open_read(path);
  EXPECT_EQ(file.read_strings("/variable"), names);
  EXPECT_EQ(file.attribute_string("/variable", "note"), "written by another tool");
  EXPECT_EQ(file.read_strings("/padded"), names);
}

// An attribute lives in its object's header (64 KiB at most): a text longer than fits there is
// stored variable-length instead, and round-trips either way.
TEST(Hdf5Strings, ATextTooLongForAnObjectHeaderStillRoundTrips) {
  const std::string path = test::scratch_dir() + "/long_text.h5";
  std::string config;
  while (config.size() < 100000) config += "key_" + std::to_string(config.size()) + ": value\n";
  {
    auto file = h5::File::create(path);
    file.create_group("/meta");
    file.set_attribute("/meta", "config", config);
  }
  EXPECT_TRUE(variable_length_string(path, "/meta", "config"));
  EXPECT_EQ(h5::File::open_read(path).attribute_string("/meta", "config"), config);
}

// ---- attributes ----------------------------------------------------------------------------------

// Reference: the values set. Overwriting (also with another type or length) must leave exactly one
// attribute of that name holding the new value.
TEST(Hdf5Attributes, EveryKindRoundTripsAndCanBeOverwritten) {
  auto rng = seeded_rng(1234567);
  const std::string path = test::scratch_dir() + "/attributes.h5";
  const auto doubles = random_values<double>(17, rng);
  const auto more_doubles = random_values<double>(3, rng);
  const double one = random_values<double>(1, rng)[0];
  const std::int64_t big = std::numeric_limits<std::int64_t>::min() + 12345;
  {
    auto file = h5::File::create(path);
    file.write("/data/x", std::vector<float>{1.0f, 2.0f});
    file.create_group("/empty/group");
    file.set_attribute("/", "units", std::string("µm"));
    file.set_attribute("/", "empty", std::string());
    file.set_attribute("/data/x", "scale", one);
    file.set_attribute("/data/x", "count", big);
    file.set_attribute("/data/x", "weights", doubles);
    file.set_attribute("/empty/group", "note", std::string("first"));
  }
  {
    auto file = h5::File::open_read(path);
    EXPECT_EQ(file.attribute_string("/", "units"), "µm");
    EXPECT_EQ(file.attribute_string("/", "empty"), "");
    EXPECT_EQ(file.attribute_double("/data/x", "scale"), one);
    EXPECT_EQ(file.attribute_int("/data/x", "count"), big);
    EXPECT_EQ(file.attribute_doubles("/data/x", "weights"), doubles);
    EXPECT_EQ(file.attribute_string("/empty/group", "note"), "first");
    EXPECT_TRUE(file.has_attribute("/data/x", "weights"));
    EXPECT_FALSE(file.has_attribute("/data/x", "nothing"));
    EXPECT_FALSE(file.has_attribute("/no/such/object", "units"));
    EXPECT_EQ(file.attribute_names("/data/x"), (std::vector<std::string>{"count", "scale", "weights"}));
    test::expect_error<FileError>([&] { file.attribute_string("/data/x", "nothing"); }, {path, "/data/x", "nothing"});
    test::expect_error<FileError>([&] { file.attribute_int("/data/x", "scale"); }, {path, "/data/x", "scale"});
    test::expect_error<FileError>([&] { file.attribute_string("/data/x", "scale"); }, {path, "/data/x", "scale"});
    test::expect_error<FileError>([&] { file.attribute_double("/data/x", "weights"); }, {path, "weights"});
  }
  {
    auto file = h5::File::open_write(path);
    file.set_attribute("/", "units", std::string("mm"));
    file.set_attribute("/data/x", "scale", static_cast<std::int64_t>(-7));  // another type
    file.set_attribute("/data/x", "count", std::int64_t{42});
    file.set_attribute("/data/x", "weights", more_doubles);                // another length
    file.set_attribute("/empty/group", "note", std::string("second, longer than the first"));
  }
  auto file = h5::File::open_read(path);
  EXPECT_EQ(file.attribute_string("/", "units"), "mm");
  EXPECT_EQ(file.attribute_int("/data/x", "scale"), -7);
  EXPECT_EQ(file.attribute_double("/data/x", "scale"), -7.0);
  EXPECT_EQ(file.attribute_int("/data/x", "count"), 42);
  EXPECT_EQ(file.attribute_doubles("/data/x", "weights"), more_doubles);
  EXPECT_EQ(file.attribute_string("/empty/group", "note"), "second, longer than the first");
  EXPECT_EQ(file.attribute_names("/data/x"), (std::vector<std::string>{"count", "scale", "weights"}));
  EXPECT_EQ(file.attribute_names("/"), (std::vector<std::string>{"empty", "units"}));
}

// ---- list ----------------------------------------------------------------------------------------

// Reference: the hand-written tree below, depth first in name order.
TEST(Hdf5List, ReportsEveryGroupAndDatasetWithShapeAndType) {
  const std::string path = test::scratch_dir() + "/list.h5";
  {
    auto file = h5::File::create(path);
    file.write("/heart/nodes", std::vector<double>(12, 1.0), h5::StorageOptions{});
    file.write_matrix("/heart/tets", Tetrahedra::Constant(5, 4, 2));
    file.write("/heart/fibres/angle", std::vector<float>(7, 0.5f));
    file.write("/heart/fibres/id", std::vector<std::uint64_t>(3, 9));
    file.write("/a_first", std::vector<std::int64_t>(2, -1));
    file.write("/tags", std::vector<std::uint8_t>(4096, 3));
    file.write_strings("/names", {"x", "y"});
    file.create_group("/empty");
  }
  auto file = h5::File::open_read(path);
  struct Expected {
    std::string path;
    bool is_group;
    std::vector<std::uint64_t> shape;
    std::string type;
  };
  const std::vector<Expected> expected{
      {"/a_first", false, {2}, "int64"},
      {"/empty", true, {}, ""},
      {"/heart", true, {}, ""},
      {"/heart/fibres", true, {}, ""},
      {"/heart/fibres/angle", false, {7}, "float32"},
      {"/heart/fibres/id", false, {3}, "uint64"},
      {"/heart/nodes", false, {12}, "float64"},
      {"/heart/tets", false, {5, 4}, "int32"},
      {"/names", false, {2}, "string"},
      {"/tags", false, {4096}, "uint8"},
  };
  const auto entries = file.list();
  ASSERT_EQ(entries.size(), expected.size());
  for (size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(entries[i].path, expected[i].path) << i;
    EXPECT_EQ(entries[i].is_group, expected[i].is_group) << expected[i].path;
    EXPECT_EQ(entries[i].shape, expected[i].shape) << expected[i].path;
    EXPECT_EQ(entries[i].type, expected[i].type) << expected[i].path;
  }
  const auto below = file.list("/heart/fibres");
  ASSERT_EQ(below.size(), 2u);
  EXPECT_EQ(below[0].path, "/heart/fibres/angle");
  EXPECT_EQ(below[1].path, "/heart/fibres/id");
  EXPECT_TRUE(file.exists("/heart/fibres/id"));
  EXPECT_FALSE(file.exists("/heart/fibres/nope"));
  EXPECT_FALSE(file.exists("/nope/deeper"));
  test::expect_error<FileError>([&] { file.list("/heart/nodes"); }, {path, "/heart/nodes"});
}

// ---- /meta ---------------------------------------------------------------------------------------

std::time_t parse_utc(const std::string& text) {
  std::tm tm{};
  std::istringstream in(text);
  in >> std::get_time(&tm, "%Y-%m-%dT%H:%M:%SZ");
  if (in.fail()) return -1;
  return timegm(&tm);
}

// Reference: the arguments of write_meta, the library's version string and the wall clock
// (created_utc must lie between the times taken before and after, to the second).
TEST(Hdf5Meta, WriteAndReadRoundTrip) {
  const std::string path = test::scratch_dir() + "/meta.h5";
  const std::string config = "name: patient1\nheart:\n  nodes: 1500\n  units: µm\n";
  const std::uint64_t seed = 0xF00DFACECAFEBEEFull;  // above 2^63: the full uint64 range must survive
  // The library's clock: std::time reads the kernel's coarse clock, which can still show the
  // previous second for a few milliseconds after system_clock has passed it (seen in CI).
  auto now = [] { return std::chrono::system_clock::to_time_t(std::chrono::system_clock::now()); };
  const std::time_t before = now();
  {
    auto file = h5::File::create(path);
    h5::write_meta(file, "cardiobo.heart", 3, config, seed);
  }
  const std::time_t after = now();
  auto file = h5::File::open_read(path);
  const h5::Meta meta = h5::read_meta(file);
  EXPECT_EQ(meta.schema, "cardiobo.heart");
  EXPECT_EQ(meta.schema_version, 3);
  EXPECT_EQ(meta.config_yaml, config);
  EXPECT_EQ(meta.seed, seed);
  EXPECT_EQ(meta.cardiobo_version, version_string());
  const std::time_t created = parse_utc(meta.created_utc);
  ASSERT_NE(created, -1) << "created_utc '" << meta.created_utc << "' is not YYYY-MM-DDTHH:MM:SSZ";
  EXPECT_EQ(meta.created_utc.size(), 20u) << meta.created_utc;
  EXPECT_GE(created, before);
  EXPECT_LE(created, after);
  const h5::Meta checked = h5::require_schema(file, "cardiobo.heart", 3);
  EXPECT_EQ(checked.seed, seed);
}

TEST(Hdf5Meta, RequireSchemaNamesWhatWasFound) {
  const std::string dir = test::scratch_dir();
  const std::string path = dir + "/model.h5";
  const std::string bare = dir + "/bare.h5";
  {
    auto file = h5::File::create(path);
    h5::write_meta(file, "cardiobo.model", 2, "", 7);
    auto other = h5::File::create(bare);
    other.write("/x", std::vector<double>{1.0});
  }
  auto file = h5::File::open_read(path);
  EXPECT_NO_THROW(h5::require_schema(file, "cardiobo.model", 2));
  EXPECT_NO_THROW(h5::require_schema(file, "cardiobo.model", 5));
  test::expect_error<FileError>([&] { h5::require_schema(file, "cardiobo.heart", 2); },
                                {path, "/meta/schema", "cardiobo.model", "cardiobo.heart"});
  test::expect_error<FileError>([&] { h5::require_schema(file, "cardiobo.model", 1); }, {path, "schema_version", "2", "1"});
  auto bare_file = h5::File::open_read(bare);
  test::expect_error<FileError>([&] { h5::read_meta(bare_file); }, {bare, "/meta"});
  test::expect_error<FileError>([&] { h5::require_schema(bare_file, "cardiobo.model", 1); }, {bare});
}

// ---- shapes and bad files ------------------------------------------------------------------------

TEST(Hdf5Errors, WrongMatrixShapeNamesFileDatasetAndBothShapes) {
  const std::string path = test::scratch_dir() + "/shape.h5";
  {
    auto file = h5::File::create(path);
    file.write_matrix("/heart/nodes", Points::Constant(10, 3, 1.25));
    file.write("/flat", std::vector<double>(6, 2.0));
  }
  auto file = h5::File::open_read(path);
  test::expect_error<FileError>([&] { file.read_matrix<double>("/heart/nodes", 10, 4); },
                                {path, "/heart/nodes", "10×3", "10×4"});
  test::expect_error<FileError>([&] { file.read_matrix<double>("/heart/nodes", -1, 4); }, {path, "/heart/nodes", "10×3", "×4"});
  test::expect_error<FileError>([&] { file.read_matrix<double>("/heart/nodes", 11, 3); }, {path, "/heart/nodes", "10×3", "11×3"});
  test::expect_error<FileError>([&] { file.read_matrix<double>("/flat", -1, 6); }, {path, "/flat", "6"});
  test::expect_error<FileError>([&] { file.read_vector<double>("/heart/nodes", -1); }, {path, "/heart/nodes", "10×3"});
  test::expect_error<FileError>([&] { file.read_vector<double>("/flat", 7); }, {path, "/flat", "6", "7"});
}

TEST(Hdf5Errors, OpenReadRejectsMissingTextAndTruncatedFiles) {
  auto rng = seeded_rng(271828);
  const std::string dir = test::scratch_dir();
  const std::string missing = dir + "/missing.h5";
  const std::string text = dir + "/notes.h5";
  const std::string valid = dir + "/valid.h5";
  const std::string truncated = dir + "/truncated.h5";
  test::write_file(text, "name: patient1\nthis is a text file, not HDF5\n");
  {
    auto file = h5::File::create(valid);
    file.write("/values", random_values<double>(20000, rng));
    file.write("/small", random_values<std::int32_t>(100, rng));
    h5::write_meta(file, "cardiobo.heart", 1, "seed: 1\n", 1);
  }
  ASSERT_NO_THROW(h5::File::open_read(valid));
  const std::string bytes = test::file_bytes(valid);
  ASSERT_GT(bytes.size(), 1000u);
  test::write_file(truncated, bytes.substr(0, bytes.size() / 2));

  test::expect_error<FileError>([&] { h5::File::open_read(missing); }, {missing});
  test::expect_error<FileError>([&] { h5::File::open_read(text); }, {text, "not an HDF5 file"});
  test::expect_error<FileError>([&] { h5::File::open_read(truncated); }, {truncated});
  test::expect_error<FileError>([&] { h5::File::open_read(dir); }, {dir});
  test::expect_error<FileError>([&] { h5::File::open_write(missing); }, {missing});
  test::expect_error<FileError>([&] { h5::File::open_write(text); }, {text});
  test::expect_error<FileError>([&] { h5::File::create(dir + "/no/such/folder/x.h5"); }, {dir + "/no/such/folder/x.h5"});
}

TEST(Hdf5File, RewritingAndRemovingDatasets) {
  auto rng = seeded_rng(99991);
  const std::string path = test::scratch_dir() + "/rewrite.h5";
  const auto first = random_values<double>(50, rng);
  const auto second = random_values<std::int32_t>(9, rng);
  {
    auto file = h5::File::create(path);
    file.write("/stage/out", first);
    file.write("/stage/keep", first);
  }
  {
    auto file = h5::File::open_write(path);
    file.write("/stage/out", second);  // another type and length at the same path
    file.remove("/stage/keep");
    file.remove("/never/existed");
  }
  auto file = h5::File::open_read(path);
  EXPECT_EQ(file.read<std::int32_t>("/stage/out"), second);
  EXPECT_FALSE(file.exists("/stage/keep"));
  EXPECT_TRUE(file.exists("/stage"));
}

// ---- AtomicOutput --------------------------------------------------------------------------------

// Reference: the bytes of the existing file, read before the failed write.
TEST(AtomicOutput, WithoutCommitTheTemporaryGoesAndTheOldFileStays) {
  auto rng = seeded_rng(31415);
  const std::string dir = test::scratch_dir();
  const std::string final_path = dir + "/result.h5";
  {
    auto old = h5::File::create(final_path);
    old.write("/values", random_values<double>(300, rng));
  }
  const std::string old_bytes = test::file_bytes(final_path);
  std::string temporary;
  try {
    AtomicOutput output(final_path);
    temporary = output.temporary_path();
    // A name of its own beside the output: "<output>.<pid>-<n>.tmp".
    EXPECT_EQ(temporary.rfind(final_path + ".", 0), 0u) << temporary;
    EXPECT_EQ(temporary.substr(temporary.size() - 4), ".tmp") << temporary;
    EXPECT_NE(AtomicOutput(final_path).temporary_path(), temporary) << "two outputs share a temporary";
    EXPECT_EQ(output.final_path(), final_path);
    auto file = h5::File::create(output.temporary_path());
    file.set_display_name(output.final_path());
    file.write("/values", random_values<double>(5000, rng));
    ASSERT_TRUE(fs::exists(temporary));
    // A failed read on the temporary reports the final name, which is what the user asked for.
    test::expect_error<FileError>([&] { file.read<double>("/absent"); }, {final_path + ": /absent"});
    try {
      file.read<double>("/absent");
    } catch (const FileError& e) {
      EXPECT_EQ(std::string(e.what()).find(".tmp"), std::string::npos) << e.what();
    }
    throw std::runtime_error("simulated failure half-way through the stage");
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "simulated failure half-way through the stage");
  }
  EXPECT_FALSE(fs::exists(temporary)) << temporary << " left behind";
  EXPECT_EQ(test::file_bytes(final_path), old_bytes);
  EXPECT_FALSE(has_tmp_file(dir));
}

TEST(AtomicOutput, CommitReplacesTheFileAndLeavesNoTemporary) {
  auto rng = seeded_rng(16180);
  const std::string dir = test::scratch_dir();
  const std::string final_path = dir + "/result.h5";
  const auto old_values = random_values<double>(100, rng);
  const auto new_values = random_values<std::int64_t>(6000, rng);
  {
    auto old = h5::File::create(final_path);
    old.write("/values", old_values);
  }
  {
    AtomicOutput output(final_path);
    {
      auto file = h5::File::create(output.temporary_path());
      file.write("/values", new_values);
      h5::write_meta(file, "cardiobo.test", 1, "", 16180);
    }
    // Until commit() the old file is what readers see.
    EXPECT_EQ(h5::File::open_read(final_path).read<double>("/values"), old_values);
    output.commit();
  }
  EXPECT_FALSE(has_tmp_file(dir));
  auto file = h5::File::open_read(final_path);
  EXPECT_EQ(file.read<std::int64_t>("/values"), new_values);
  EXPECT_EQ(h5::read_meta(file).seed, 16180u);

  // And a first output, where nothing was there before.
  const std::string fresh = dir + "/fresh.h5";
  {
    AtomicOutput output(fresh);
    h5::File::create(output.temporary_path()).write("/x", std::vector<std::uint8_t>{1, 2, 3});
    output.commit();
  }
  EXPECT_EQ(h5::File::open_read(fresh).read<std::uint8_t>("/x"), (std::vector<std::uint8_t>{1, 2, 3}));
  EXPECT_FALSE(has_tmp_file(dir));
}

TEST(AtomicOutput, MissingFolderOrFolderAsFileNameThrows) {
  const std::string dir = test::scratch_dir();
  const std::string folder = dir + "/no_such_folder";
  test::expect_error<FileError>([&] { AtomicOutput output(folder + "/out.h5"); }, {folder, "does not exist"});
  test::expect_error<FileError>([&] { write_text_file_atomically(folder + "/out.xdmf", "x"); }, {folder});
  fs::create_directory(dir + "/a_folder");
  test::expect_error<FileError>([&] { AtomicOutput output(dir + "/a_folder"); }, {dir + "/a_folder"});
  EXPECT_FALSE(fs::exists(folder));
}

// Reference: the text written, byte for byte, including bytes that text mode could alter.
TEST(AtomicOutput, WriteTextFileAtomically) {
  auto rng = seeded_rng(2718);
  const std::string dir = test::scratch_dir();
  const std::string path = dir + "/table.csv";
  test::write_file(path, "old contents that are longer than the new ones, so a missing truncation shows\n");
  std::string text = "name,x,y,z\nV1,1.5,-2,3\r\nµm ✓\n";
  std::uniform_int_distribution<int> byte(0, 255);
  for (int i = 0; i < 64; ++i) text.push_back(static_cast<char>(byte(rng)));
  write_text_file_atomically(path, text);
  EXPECT_EQ(test::file_bytes(path), text);
  EXPECT_FALSE(has_tmp_file(dir));
  write_text_file_atomically(path, "");
  EXPECT_TRUE(fs::exists(path));
  EXPECT_EQ(test::file_bytes(path), "");
  EXPECT_FALSE(has_tmp_file(dir));
}

}  // namespace
}  // namespace cardiobo

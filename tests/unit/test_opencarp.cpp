// openCARP text mesh formats: exact round trips of a jittered tet mesh, the header-less .lon
// variant, and one FileError naming file and line for each kind of malformed input.

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "cardiobo/support/error.hpp"
#include "cardiobo/io/opencarp.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

using test::write_file;

template <typename Matrix>
::testing::AssertionResult same_matrix(const Matrix& expected, const Matrix& actual) {
  if (expected.rows() != actual.rows() || expected.cols() != actual.cols()) {
    return ::testing::AssertionFailure() << "shape " << actual.rows() << "x" << actual.cols() << ", expected "
                                         << expected.rows() << "x" << expected.cols();
  }
  for (Eigen::Index i = 0; i < expected.rows(); ++i) {
    for (Eigen::Index j = 0; j < expected.cols(); ++j) {
      if (!(expected(i, j) == actual(i, j))) {
        return ::testing::AssertionFailure() << "entry (" << i << "," << j << ") is " << actual(i, j) << ", expected "
                                             << expected(i, j);
      }
    }
  }
  return ::testing::AssertionSuccess();
}

Points random_unit_vectors(Eigen::Index rows, std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  Points v(rows, 3);
  for (Eigen::Index i = 0; i < rows; ++i) {
    for (int k = 0; k < 3; ++k) v(i, k) = normal(rng);
    v.row(i).normalize();
  }
  return v;
}

// A row of `n_cubes` unit cubes (edge 1000 µm, as openCARP meshes are in µm), each split into the
// 6 tetrahedra of the Kuhn triangulation (one per ordering of the axes along the main diagonal).
// Nodes are jittered so that no coordinate is a short decimal, tags and directions are random:
// a swapped or dropped index, row or digit shows up as a mismatch.
TetMesh jittered_cube_mesh(int n_cubes, std::uint64_t seed) {
  std::printf("OpenCarp mesh seed: %llu\n", static_cast<unsigned long long>(seed));
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.2, 0.2);
  std::uniform_int_distribution<std::int32_t> tag(-3, 40);
  const int nx = n_cubes + 1;
  auto node = [&](int i, int j, int k) { return i + nx * (j + 2 * k); };
  TetMesh mesh;
  mesh.points.resize(nx * 4, 3);
  for (int k = 0; k < 2; ++k) {
    for (int j = 0; j < 2; ++j) {
      for (int i = 0; i < nx; ++i) {
        const int corner[3] = {i, j, k};
        for (int a = 0; a < 3; ++a) mesh.points(node(i, j, k), a) = 1000.0 * (corner[a] + jitter(rng));
      }
    }
  }
  const int orders[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  mesh.tets.resize(6 * n_cubes, 4);
  for (int c = 0; c < n_cubes; ++c) {
    for (int t = 0; t < 6; ++t) {
      int corner[3] = {c, 0, 0};
      mesh.tets(6 * c + t, 0) = node(corner[0], corner[1], corner[2]);
      for (int step = 0; step < 3; ++step) {
        ++corner[orders[t][step]];
        mesh.tets(6 * c + t, step + 1) = node(corner[0], corner[1], corner[2]);
      }
    }
  }
  for (Eigen::Index e = 0; e < mesh.tets.rows(); ++e) mesh.tags.push_back(tag(rng));
  mesh.fibres = random_unit_vectors(mesh.tets.rows(), rng);
  mesh.sheets = random_unit_vectors(mesh.tets.rows(), rng);
  return mesh;
}

void expect_same_mesh(const TetMesh& expected, const TetMesh& actual) {
  EXPECT_TRUE(same_matrix(expected.points, actual.points)) << "points";
  EXPECT_TRUE(same_matrix(expected.tets, actual.tets)) << "tets";
  EXPECT_EQ(expected.tags, actual.tags);
  EXPECT_TRUE(same_matrix(expected.fibres, actual.fibres)) << "fibres";
  EXPECT_TRUE(same_matrix(expected.sheets, actual.sheets)) << "sheets";
}

// Reference: the mesh itself. Shortest round-trip decimal output and correctly rounded parsing
// make the round trip bit-exact, so the tolerance is zero.
TEST(OpenCarp, RoundTripIsExactWithFibresAndSheets) {
  const std::string base = test::scratch_dir() + "/heart";
  const TetMesh mesh = jittered_cube_mesh(2, 20240611);
  write_opencarp(base, mesh);
  expect_same_mesh(mesh, read_opencarp(base));
  expect_same_mesh(mesh, read_opencarp(base + ".pts"));
}

TEST(OpenCarp, RoundTripWithFibresOnlyAndWithoutLon) {
  const std::string dir = test::scratch_dir();
  TetMesh mesh = jittered_cube_mesh(1, 77);
  mesh.sheets.resize(0, 3);
  write_opencarp(dir + "/fibres_only", mesh);
  expect_same_mesh(mesh, read_opencarp(dir + "/fibres_only"));

  mesh.fibres.resize(0, 3);
  write_opencarp(dir + "/no_lon.pts", mesh);
  EXPECT_FALSE(std::ifstream(dir + "/no_lon.lon").good());
  expect_same_mesh(mesh, read_opencarp(dir + "/no_lon"));

  // Points alone: no .elem is written, and reading gives empty element arrays.
  TetMesh cloud;
  cloud.points = mesh.points;
  write_opencarp(dir + "/cloud", cloud);
  const TetMesh read = read_opencarp(dir + "/cloud");
  EXPECT_TRUE(same_matrix(cloud.points, read.points));
  EXPECT_EQ(read.tets.rows(), 0);
  EXPECT_TRUE(read.tags.empty());
  EXPECT_EQ(read.fibres.rows(), 0);
  EXPECT_EQ(read.sheets.rows(), 0);
}

// Reference: the literals below, which the compiler and the reader both round correctly.
TEST(OpenCarp, ReadsHeaderlessLonAndUntaggedElements) {
  const std::string base = test::scratch_dir() + "/old";
  write_file(base + ".pts", "5\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 1 1\n");
  write_file(base + ".elem", "2\nTt 0 1 2 3\nTt 1 2 3 4 7\n");
  write_file(base + ".lon", "0.6 0.8 0\n  -0.1 2.5e-3 +1.0\n\n");
  TetMesh mesh = read_opencarp(base);
  EXPECT_EQ(mesh.tags, (std::vector<std::int32_t>{0, 7}));
  Points fibres(2, 3);
  fibres << 0.6, 0.8, 0.0, -0.1, 2.5e-3, 1.0;
  EXPECT_TRUE(same_matrix(fibres, mesh.fibres));
  EXPECT_EQ(mesh.sheets.rows(), 0);

  write_file(base + ".lon", "1 0 0 0 1 0\n0 0 1 1 0 0\n");
  mesh = read_opencarp(base);
  Points sheets(2, 3);
  sheets << 0, 1, 0, 1, 0, 0;
  EXPECT_TRUE(same_matrix(sheets, mesh.sheets));
}

TEST(OpenCarp, VtxRoundTripAndExtraDomain) {
  const std::string dir = test::scratch_dir();
  const std::vector<std::int32_t> nodes{17, 3, 3, 250000, 0};
  write_vtx(dir + "/stim.vtx", nodes);
  EXPECT_EQ(read_vtx(dir + "/stim.vtx"), nodes);
  write_file(dir + "/bath.vtx", "2\nextra\n5\n1\n");
  EXPECT_EQ(read_vtx(dir + "/bath.vtx"), (std::vector<std::int32_t>{5, 1}));
}

TEST(OpenCarp, WriterRejectsMeshesItCouldNotReadBack) {
  const std::string base = test::scratch_dir() + "/bad";
  TetMesh mesh = jittered_cube_mesh(1, 5);
  mesh.tags.pop_back();
  EXPECT_THROW(write_opencarp(base, mesh), InputError);
  mesh = jittered_cube_mesh(1, 5);
  mesh.tets(2, 1) = static_cast<std::int32_t>(mesh.points.rows());
  EXPECT_THROW(write_opencarp(base, mesh), InputError);
  mesh = jittered_cube_mesh(1, 5);
  mesh.sheets.conservativeResize(3, 3);
  EXPECT_THROW(write_opencarp(base, mesh), InputError);
  EXPECT_THROW(write_vtx(base + ".vtx", {1, -2}), InputError);
  EXPECT_FALSE(std::ifstream(base + ".pts").good()) << "nothing may be written for a rejected mesh";
}

struct MalformedCase {
  const char* extension;  ///< the file of the valid 8-node, 6-tet mesh that is replaced
  const char* content;
  int line;             ///< expected line in "<file>:<line>: ", 0 when the message names no line
  const char* problem;  ///< expected text after "<file>:<line>: "
};

const MalformedCase malformed_cases[] = {
    {".pts", "4\n0 0 0\n1 0 0\n0 1 0\n", 5, "file ends after 3 of 4 nodes"},
    {".pts", "2\n0 0 0\n1 0 0\n0 1 0\n", 4, "more node lines than the 2 announced"},
    {".pts", "eight\n0 0 0\n", 1, "expected an integer for the number of nodes, found 'eight'"},
    {".pts", "8 3\n", 1, "expected the number of nodes alone on the line"},
    {".pts", "", 1, "file is empty"},
    {".pts", "3\n0 0 0\nnan 0 0\n0 1 0\n", 3, "coordinate 'nan' is not a finite number"},
    {".pts", "3\n0 0 0\n1 0 0\n0 -inf 0\n", 4, "coordinate '-inf' is not a finite number"},
    {".pts", "3\n0 0 0\n1.0 abc 2.0\n0 1 0\n", 3, "expected a number for the coordinate, found 'abc'"},
    {".pts", "3\n0 0 0\n1.0 2.0\n0 1 0\n", 3, "expected 3 coordinates"},
    {".pts", "3\n0 0 0\n1.0 2.0 3.0 4.0\n0 1 0\n", 3, "expected 3 coordinates"},
    {".elem", "2\nTt 0 1 2 3 1\nTt 0 1 2 8 1\n", 3, "node index 8 is out of range (the mesh has 8 nodes)"},
    {".elem", "2\nTt 0 1 2 3 1\nTt 0 -1 2 7 1\n", 3, "node index -1 is out of range"},
    {".elem", "2\nTt 0 1 2 3 1\nTt 0 1.5 2 7 1\n", 3, "expected an integer for the node index, found '1.5'"},
    {".elem", "1\nHx 0 1 2 3 4 5 6 7 1\n", 2, "element type 'Hx' is not supported (tetrahedral meshes only)"},
    {".elem", "2\nTt 0 1 2 3 1\nTr 0 1 2 1\n", 3, "element type 'Tr' is not supported (tetrahedral meshes only)"},
    {".elem", "3\nTt 0 1 2 3 1\n\nTt 1 2 3 4 1\n", 5, "file ends after 2 of 3 elements"},
    {".elem", "1\nTt 0 1 2 3 1\nTt 1 2 3 4 1\n", 3, "more element lines than the 1 announced"},
    {".elem", "1\nTt 0 1 2\n", 2, "expected 'Tt n0 n1 n2 n3 [tag]', found 4 values"},
    {".elem", "1\nTt 0 1 2 3 x\n", 2, "expected an integer for the element tag, found 'x'"},
    {".lon", "3\n1 0 0\n", 1, "expected the number of directions per element, 1 or 2, found 3"},
    {".lon", "1\n1 0 0\n0 nan 0\n", 3, "direction component 'nan' is not a finite number"},
    {".lon", "2\n1 0 0 0 1 0\n1 0 0\n", 3, "expected 6 direction components, found 3 values"},
    {".lon", "1 0\n", 1, "expected a header '1' or '2', or 3 or 6 direction components, found 2 values"},
    {".vtx", "intra\n3\n0\n1\n2\n", 1, "expected an integer for the number of nodes, found 'intra'"},
    {".vtx", "3\n0\nintra\n1\n2\n", 2, "expected the domain 'intra' or 'extra', found '0'"},
    {".vtx", "3\nintra\n0\n1\n", 5, "file ends after 2 of 3 node indices"},
    {".vtx", "2\nintra\n0\n1\n2\n", 5, "more node indices than the 2 announced"},
    {".vtx", "2\nintra\n0 1\n", 3, "expected one node index, found 2 values"},
    {".vtx", "2\nintra\n0\n-4\n", 4, "node index -4 is out of range"},
};

TEST(OpenCarp, MalformedFilesNameFileAndLine) {
  const std::string base = test::scratch_dir() + "/mesh";
  const TetMesh valid = jittered_cube_mesh(1, 3);
  for (const MalformedCase& c : malformed_cases) {
    SCOPED_TRACE(std::string(c.extension) + " holding:\n" + c.content);
    write_opencarp(base, valid);
    const std::string path = base + c.extension;
    write_file(path, c.content);
    const std::string expected = path + ":" + std::to_string(c.line) + ": " + c.problem;
    try {
      if (std::string(c.extension) == ".vtx") {
        read_vtx(path);
      } else {
        read_opencarp(base);
      }
      ADD_FAILURE() << "no FileError, expected '" << expected << "'";
    } catch (const FileError& error) {
      EXPECT_NE(std::string(error.what()).find(expected), std::string::npos)
          << "message '" << error.what() << "', expected it to contain '" << expected << "'";
    }
  }
}

TEST(OpenCarp, LonElemMismatchAndMissingFilesNameTheFiles) {
  const std::string dir = test::scratch_dir();
  const std::string base = dir + "/mesh";
  write_opencarp(base, jittered_cube_mesh(1, 11));
  write_file(base + ".lon", "1\n1 0 0\n0 1 0\n0 0 1\n1 0 0\n0 1 0\n");
  try {
    read_opencarp(base);
    ADD_FAILURE() << "no FileError for a 5-element .lon beside a 6-element .elem";
  } catch (const FileError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find(base + ".lon"), std::string::npos) << message;
    EXPECT_NE(message.find(base + ".elem"), std::string::npos) << message;
    EXPECT_NE(message.find("5 elements"), std::string::npos) << message;
    EXPECT_NE(message.find("6 elements"), std::string::npos) << message;
  }

  std::remove((base + ".elem").c_str());
  EXPECT_THROW(read_opencarp(base), FileError) << "a .lon without .elem";

  // A mesh of no nodes is named as such (it blamed a missing .elem before).
  write_file(base + ".pts", "0\n");
  std::remove((base + ".lon").c_str());
  try {
    read_opencarp(base);
    ADD_FAILURE() << "no FileError for a .pts of 0 nodes";
  } catch (const FileError& error) {
    EXPECT_NE(std::string(error.what()).find(base + ".pts: holds no nodes"), std::string::npos) << error.what();
  }

  for (const std::string& missing : {dir + "/absent", dir + "/absent.pts"}) {
    try {
      read_opencarp(missing);
      ADD_FAILURE() << "no FileError for " << missing;
    } catch (const FileError& error) {
      EXPECT_EQ(std::string(error.what()), dir + "/absent.pts: cannot open");
    }
  }
  try {
    read_vtx(dir + "/absent.vtx");
    ADD_FAILURE() << "no FileError for a missing .vtx";
  } catch (const FileError& error) {
    EXPECT_EQ(std::string(error.what()), dir + "/absent.vtx: cannot open");
  }
}

}  // namespace
}  // namespace cardiobo

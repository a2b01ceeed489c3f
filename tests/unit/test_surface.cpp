// Tests of include/cardiobo/geometry/surface.hpp and io/surface_io.hpp: topology census, volume and area, winding number,
// closest point, ray casting, the .obj/.ply/.vtk readers and writers and the electrode CSV.
// Meshes are built here (a cube, a subdivided icosahedron projected to a sphere) so that every
// expected value comes from an independent analytic or brute-force reference.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "cardiobo/support/error.hpp"
#include "cardiobo/io/surface_io.hpp"
#include "cardiobo/geometry/surface.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

using test::expect_error;
using test::write_file;

constexpr double pi = 3.14159265358979323846;

/// Axis-aligned cube [origin, origin + side]³ as 12 triangles, counter-clockwise from outside.
/// Vertex i sits at origin + side·(bit0, bit1, bit2) of i.
TriangleMesh make_cube(double side, const Eigen::Vector3d& origin) {
  TriangleMesh mesh;
  mesh.vertices.resize(8, 3);
  for (int i = 0; i < 8; ++i) {
    mesh.vertices.row(i) =
        (origin + side * Eigen::Vector3d(i & 1, (i >> 1) & 1, (i >> 2) & 1)).transpose();
  }
  // Each face as a quad a, b, c, d counter-clockwise seen from outside, split along a–c.
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  mesh.triangles.resize(12, 3);
  for (int f = 0; f < 6; ++f) {
    mesh.triangles.row(2 * f) << quads[f][0], quads[f][1], quads[f][2];
    mesh.triangles.row(2 * f + 1) << quads[f][0], quads[f][2], quads[f][3];
  }
  return mesh;
}

/// Icosahedron (vertices (0, ±1, ±φ) and cyclic permutations, faces outward counter-clockwise),
/// each triangle split into four @p levels times, every vertex projected onto the sphere of
/// radius @p radius about the origin. 20·4^levels triangles.
TriangleMesh make_icosphere(int levels, double radius) {
  const double phi = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> vertices = {
      {-1, phi, 0}, {1, phi, 0}, {-1, -phi, 0}, {1, -phi, 0}, {0, -1, phi}, {0, 1, phi},
      {0, -1, -phi}, {0, 1, -phi}, {phi, 0, -1}, {phi, 0, 1}, {-phi, 0, -1}, {-phi, 0, 1}};
  std::vector<std::array<int, 3>> faces = {
      {0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
      {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
      {3, 8, 9},  {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (auto& v : vertices) v.normalize();
  for (int level = 0; level < levels; ++level) {
    std::map<std::pair<int, int>, int> midpoints;
    const auto midpoint = [&](int a, int b) {
      const std::pair<int, int> key(std::min(a, b), std::max(a, b));
      const auto found = midpoints.find(key);
      if (found != midpoints.end()) return found->second;
      vertices.push_back((vertices[a] + vertices[b]).normalized());
      const int index = static_cast<int>(vertices.size()) - 1;
      midpoints.emplace(key, index);
      return index;
    };
    std::vector<std::array<int, 3>> refined;
    for (const auto& f : faces) {
      const int ab = midpoint(f[0], f[1]);
      const int bc = midpoint(f[1], f[2]);
      const int ca = midpoint(f[2], f[0]);
      refined.push_back({f[0], ab, ca});
      refined.push_back({f[1], bc, ab});
      refined.push_back({f[2], ca, bc});
      refined.push_back({ab, bc, ca});
    }
    faces = std::move(refined);
  }
  TriangleMesh mesh;
  mesh.vertices.resize(static_cast<Eigen::Index>(vertices.size()), 3);
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    mesh.vertices.row(static_cast<Eigen::Index>(i)) = radius * vertices[i].transpose();
  }
  mesh.triangles.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (std::size_t t = 0; t < faces.size(); ++t) {
    mesh.triangles.row(static_cast<Eigen::Index>(t)) << faces[t][0], faces[t][1], faces[t][2];
  }
  return mesh;
}

/// Smallest distance from the origin to the plane of any triangle: the inscribed polyhedron
/// lies in the shell between this radius and the sphere's, which bounds every sphere test.
double inner_radius(const TriangleMesh& mesh) {
  double smallest = std::numeric_limits<double>::infinity();
  for (Eigen::Index t = 0; t < mesh.triangles.rows(); ++t) {
    const Eigen::Vector3d a = mesh.vertices.row(mesh.triangles(t, 0)).transpose();
    smallest = std::min(smallest, std::abs(triangle_normal(mesh, t).dot(a)));
  }
  return smallest;
}

TriangleMesh flipped(TriangleMesh mesh) {
  mesh.triangles.col(1).swap(mesh.triangles.col(2));
  return mesh;
}

TriangleMesh without_triangle(const TriangleMesh& mesh, Eigen::Index removed) {
  TriangleMesh open;
  open.vertices = mesh.vertices;
  open.triangles.resize(mesh.triangles.rows() - 1, 3);
  for (Eigen::Index t = 0, k = 0; t < mesh.triangles.rows(); ++t) {
    if (t != removed) open.triangles.row(k++) = mesh.triangles.row(t);
  }
  return open;
}

std::mt19937_64 seeded_rng(std::uint64_t seed) {
  std::cout << "[ seed     ] " << seed << '\n';
  return std::mt19937_64(seed);
}

Eigen::Vector3d random_unit_vector(std::mt19937_64& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  return Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
}

// ---- topology -------------------------------------------------------------------------------

// Reference: Euler/edge counting. A closed oriented 2-manifold has every edge in exactly two
// triangles traversed oppositely; the cube has 18 edges and the icosphere 30·4^levels.
TEST(SurfaceTopology, ClosedCubeAndSphereAreConsistentlyOriented) {
  for (const TriangleMesh& mesh : {make_cube(2.0, {0.5, -1.0, 3.0}), make_icosphere(3, 10.0)}) {
    const TopologyReport report = check_topology(mesh);
    EXPECT_EQ(report.boundary_edges, 0);
    EXPECT_EQ(report.non_manifold_edges, 0);
    EXPECT_EQ(report.inconsistent_edges, 0);
    EXPECT_TRUE(report.closed());
    EXPECT_TRUE(report.consistently_oriented());
  }
}

// Reference: removing one triangle frees exactly its three edges.
TEST(SurfaceTopology, RemovedTriangleLeavesBoundaryEdges) {
  for (const TriangleMesh& mesh : {make_cube(1.0, {0, 0, 0}), make_icosphere(2, 1.0)}) {
    const TopologyReport report = check_topology(without_triangle(mesh, 5));
    EXPECT_EQ(report.boundary_edges, 3);
    EXPECT_EQ(report.non_manifold_edges, 0);
    EXPECT_FALSE(report.closed());
    EXPECT_FALSE(report.consistently_oriented());
  }
}

// Reference: reversing one triangle makes each of its three edges traversed twice the same way.
TEST(SurfaceTopology, FlippedTriangleGivesInconsistentEdges) {
  TriangleMesh mesh = make_icosphere(1, 1.0);
  std::swap(mesh.triangles(7, 1), mesh.triangles(7, 2));
  const TopologyReport report = check_topology(mesh);
  EXPECT_TRUE(report.closed());
  EXPECT_EQ(report.inconsistent_edges, 3);
  EXPECT_FALSE(report.consistently_oriented());
}

// Reference: a "fin" triangle glued to one cube edge puts that edge in three triangles and leaves
// the fin's other two edges free.
TEST(SurfaceTopology, FinTriangleIsNonManifold) {
  TriangleMesh mesh = make_cube(1.0, {0, 0, 0});
  mesh.vertices.conservativeResize(9, 3);
  mesh.vertices.row(8) << 0.5, -1.0, -1.0;
  mesh.triangles.conservativeResize(13, 3);
  mesh.triangles.row(12) << 0, 1, 8;
  const TopologyReport report = check_topology(mesh);
  EXPECT_EQ(report.non_manifold_edges, 1);
  EXPECT_EQ(report.boundary_edges, 2);
  EXPECT_FALSE(report.closed());
}

// ---- volume, area, normals ------------------------------------------------------------------

// Reference: side³ and 6·side². Side and offsets are dyadic, so every product in the divergence
// sum is exact and the volume must come out bit-exact, also far from the origin.
TEST(SurfaceMeasures, CubeVolumeAndAreaAreExact) {
  const double side = 1.5;
  for (const Eigen::Vector3d& origin :
       {Eigen::Vector3d(0.25, -2.5, 3.0), Eigen::Vector3d(1000.25, -2000.5, 3000.75)}) {
    const TriangleMesh cube = make_cube(side, origin);
    EXPECT_EQ(signed_volume(cube), side * side * side);
    EXPECT_EQ(surface_area(cube), 6.0 * side * side);
    EXPECT_EQ(signed_volume(flipped(cube)), -side * side * side);
  }
}

// Reference: the outward normal of each cube face is the unit vector from the cube's centre to
// the triangle's centroid, rounded to the dominant axis.
TEST(SurfaceMeasures, CubeNormalsPointOutward) {
  const TriangleMesh cube = make_cube(2.0, {1.0, 2.0, 3.0});
  const Eigen::Vector3d centre(2.0, 3.0, 4.0);
  for (Eigen::Index t = 0; t < cube.triangles.rows(); ++t) {
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) centroid += cube.vertices.row(cube.triangles(t, k)).transpose();
    const Eigen::Vector3d offset = centroid / 3.0 - centre;
    Eigen::Index axis = 0;
    offset.cwiseAbs().maxCoeff(&axis);
    const Eigen::Vector3d expected = Eigen::Vector3d::Unit(axis) * (offset(axis) > 0 ? 1.0 : -1.0);
    EXPECT_NEAR((triangle_normal(cube, t) - expected).norm(), 0.0, 1e-15) << "triangle " << t;
  }
  EXPECT_THROW(triangle_normal(cube, 12), InputError);
}

// Reference: 4/3·πR³ and 4πR². The inscribed polyhedron misses a shell whose thickness is the
// sagitta ∝ h², so the volume deficit must be positive and shrink ≈4× per refinement (h halves).
TEST(SurfaceMeasures, SphereVolumeConvergesQuadratically) {
  const double radius = 7.0;
  const double exact_volume = 4.0 / 3.0 * pi * radius * radius * radius;
  const double exact_area = 4.0 * pi * radius * radius;
  double previous_error = 0.0;
  for (int level = 1; level <= 4; ++level) {
    const TriangleMesh sphere = make_icosphere(level, radius);
    const double error = exact_volume - signed_volume(sphere);
    const double area_error = exact_area - surface_area(sphere);
    EXPECT_GT(error, 0.0) << "level " << level;
    EXPECT_GT(area_error, 0.0) << "level " << level;
    if (level > 1) {
      const double ratio = previous_error / error;
      EXPECT_GT(ratio, 3.5) << "level " << level;
      EXPECT_LT(ratio, 4.5) << "level " << level;
    }
    previous_error = error;
  }
}

// Reference: the polyhedron is convex with every face plane at least inner_radius from the
// centre, so it contains that ball and lies inside the sphere: 4/3·π·r_in³ ≤ V ≤ 4/3·πR³.
TEST(SurfaceMeasures, SphereVolumeBetweenInscribedAndCircumscribedBalls) {
  const double radius = 7.0;
  for (int level = 0; level <= 4; ++level) {
    const TriangleMesh sphere = make_icosphere(level, radius);
    const double r_in = inner_radius(sphere);
    const double volume = signed_volume(sphere);
    EXPECT_GE(volume, 4.0 / 3.0 * pi * r_in * r_in * r_in) << "level " << level;
    EXPECT_LE(volume, 4.0 / 3.0 * pi * radius * radius * radius) << "level " << level;
  }
}

// Reference: reversing every triangle negates each term v0·(v1×v2) exactly (swapping the cross
// product's factors negates it bit for bit), so the volume is the exact negative.
TEST(SurfaceMeasures, FlippedSphereHasNegativeVolume) {
  const TriangleMesh sphere = make_icosphere(3, 4.0);
  const double volume = signed_volume(sphere);
  EXPECT_GT(volume, 0.0);
  EXPECT_DOUBLE_EQ(signed_volume(flipped(sphere)), -volume);
}

// ---- winding number -------------------------------------------------------------------------

// Reference: the triangle with vertices on the three unit axes covers exactly one octant as seen
// from the origin, a solid angle of 4π/8, so its winding number is 1/8 (positive: the origin is
// behind its counter-clockwise face).
TEST(SurfaceWinding, OctantTriangleSubtendsOneEighth) {
  TriangleMesh octant;
  octant.vertices = Points::Identity(3, 3);
  octant.triangles.resize(1, 3);
  octant.triangles << 0, 1, 2;
  EXPECT_NEAR(winding_number(octant, Eigen::Vector3d::Zero()), 0.125, 1e-15);
  EXPECT_NEAR(winding_number(flipped(octant), Eigen::Vector3d::Zero()), -0.125, 1e-15);
}

// Reference: |p| < R is inside. Points within 2 % of R are skipped: the polyhedron's faces sag by
// at most R − inner_radius (≈0.3 % of R at level 3). For a closed surface the solid angles sum
// to exactly 4π or 0, so the winding number is 1 or 0 up to rounding (~T·ε ≈ 1e-12).
TEST(SurfaceWinding, RandomPointsAgainstSphere) {
  const double radius = 5.0;
  const TriangleMesh sphere = make_icosphere(3, radius);
  ASSERT_GT(inner_radius(sphere), 0.98 * radius);
  auto rng = seeded_rng(20240611);
  std::uniform_real_distribution<double> coordinate(-1.5 * radius, 1.5 * radius);
  int inside = 0;
  int outside = 0;
  while (inside < 100 || outside < 100) {
    const Eigen::Vector3d p(coordinate(rng), coordinate(rng), coordinate(rng));
    const double r = p.norm();
    if (std::abs(r - radius) < 0.02 * radius) continue;
    const double expected = r < radius ? 1.0 : 0.0;
    EXPECT_NEAR(winding_number(sphere, p), expected, 1e-9) << "p = " << p.transpose();
    EXPECT_EQ(contains(sphere, p), r < radius) << "p = " << p.transpose();
    (r < radius ? inside : outside)++;
  }
}

// Reference: the analytic cube. Points 1e-6·side inside and outside each face centre, and near a
// corner, are classified correctly: the formula has no tolerance near the surface.
TEST(SurfaceWinding, CubePointsCloseToTheFaces) {
  const double side = 3.0;
  const Eigen::Vector3d origin(-1.0, 2.0, 0.5);
  const TriangleMesh cube = make_cube(side, origin);
  const Eigen::Vector3d centre = origin + Eigen::Vector3d::Constant(side / 2);
  for (int axis = 0; axis < 3; ++axis) {
    for (double sign : {-1.0, 1.0}) {
      const Eigen::Vector3d face = centre + sign * side / 2 * Eigen::Vector3d::Unit(axis);
      const Eigen::Vector3d step = 1e-6 * side * sign * Eigen::Vector3d::Unit(axis);
      EXPECT_NEAR(winding_number(cube, face - step), 1.0, 1e-9);
      EXPECT_NEAR(winding_number(cube, face + step), 0.0, 1e-9);
    }
  }
  EXPECT_TRUE(contains(cube, origin + Eigen::Vector3d::Constant(1e-6)));
  EXPECT_FALSE(contains(cube, origin - Eigen::Vector3d::Constant(1e-6)));
}

// ---- closest point --------------------------------------------------------------------------

// Reference: analytic projections onto the square [0,2]² in the plane z = 0 (two triangles): a
// point above the interior drops straight down, one beside an edge lands on the edge, one
// beyond a corner lands on the corner.
TEST(SurfaceClosestPoint, PlanarSquareRegions) {
  TriangleMesh square;
  square.vertices.resize(4, 3);
  square.vertices << 0, 0, 0, 2, 0, 0, 2, 2, 0, 0, 2, 0;
  square.triangles.resize(2, 3);
  square.triangles << 0, 1, 2, 0, 2, 3;
  struct Case {
    Eigen::Vector3d query;
    Eigen::Vector3d nearest;
  };
  const std::vector<Case> cases = {
      {{0.5, 1.5, 3.0}, {0.5, 1.5, 0.0}},   // above the interior of triangle 1
      {{1.5, 0.25, -2.0}, {1.5, 0.25, 0.0}},  // below the interior of triangle 0
      {{3.0, 1.0, 1.0}, {2.0, 1.0, 0.0}},   // beside edge x = 2
      {{0.7, -4.0, 0.5}, {0.7, 0.0, 0.0}},  // beside edge y = 0
      {{-1.0, 3.0, 2.0}, {0.0, 2.0, 0.0}},  // beyond corner (0, 2)
      {{5.0, 5.0, 0.0}, {2.0, 2.0, 0.0}},   // beyond corner (2, 2), in the plane
  };
  for (const Case& c : cases) {
    const SurfacePoint nearest = closest_point(square, c.query);
    EXPECT_NEAR((nearest.point - c.nearest).norm(), 0.0, 1e-14) << c.query.transpose();
    EXPECT_NEAR(nearest.distance, (c.query - c.nearest).norm(), 1e-14);
    ASSERT_GE(nearest.triangle, 0);
    Eigen::Vector3d rebuilt = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) {
      rebuilt += nearest.barycentric(k) *
                 square.vertices.row(square.triangles(nearest.triangle, k)).transpose();
    }
    EXPECT_NEAR((rebuilt - nearest.point).norm(), 0.0, 1e-14);
  }
  EXPECT_THROW(closest_point(TriangleMesh{}, Eigen::Vector3d::Zero()), InputError);
}

// Reference: brute force over a barycentric grid of n = 120 steps on a random triangle. Grid
// points lie on the triangle, so the exact distance d satisfies d ≤ d_grid ≤ d + h, h being the
// grid cell diameter (≤ longest edge / n).
TEST(SurfaceClosestPoint, MatchesBruteForceSampling) {
  auto rng = seeded_rng(77031);
  std::uniform_real_distribution<double> coordinate(-2.0, 2.0);
  const int n = 120;
  for (int trial = 0; trial < 20; ++trial) {
    TriangleMesh triangle;
    triangle.vertices.resize(3, 3);
    for (int i = 0; i < 9; ++i) triangle.vertices(i / 3, i % 3) = coordinate(rng);
    triangle.triangles.resize(1, 3);
    triangle.triangles << 0, 1, 2;
    const Eigen::Vector3d a = triangle.vertices.row(0).transpose();
    const Eigen::Vector3d b = triangle.vertices.row(1).transpose();
    const Eigen::Vector3d c = triangle.vertices.row(2).transpose();
    const double h = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()}) / n;
    for (int q = 0; q < 10; ++q) {
      const Eigen::Vector3d p(2 * coordinate(rng), 2 * coordinate(rng), 2 * coordinate(rng));
      double grid_distance = std::numeric_limits<double>::infinity();
      for (int i = 0; i <= n; ++i) {
        for (int j = 0; i + j <= n; ++j) {
          const Eigen::Vector3d x = a + (b - a) * (double(i) / n) + (c - a) * (double(j) / n);
          grid_distance = std::min(grid_distance, (p - x).norm());
        }
      }
      const SurfacePoint nearest = closest_point(triangle, p);
      EXPECT_LE(nearest.distance, grid_distance + 1e-12) << "trial " << trial;
      EXPECT_GE(nearest.distance, grid_distance - h) << "trial " << trial;
      EXPECT_NEAR(nearest.barycentric.sum(), 1.0, 1e-12);
      EXPECT_GE(nearest.barycentric.minCoeff(), -1e-12);
      const Eigen::Vector3d rebuilt =
          nearest.barycentric(0) * a + nearest.barycentric(1) * b + nearest.barycentric(2) * c;
      EXPECT_NEAR((rebuilt - nearest.point).norm(), 0.0, 1e-12);
      EXPECT_NEAR((p - nearest.point).norm(), nearest.distance, 1e-12);
    }
  }
}

// Reference: the nearest point of a sphere of radius R to q is R·q/|q| at distance |q| − R. The
// polyhedron lies between inner_radius and R, so its nearest distance lies in
// [|q| − R, |q| − inner_radius] and the nearest point's radius in [inner_radius, R].
TEST(SurfaceClosestPoint, SphereNearestPointIsRadial) {
  const double radius = 3.0;
  const TriangleMesh sphere = make_icosphere(3, radius);
  const double r_in = inner_radius(sphere);
  auto rng = seeded_rng(4242);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Vector3d direction = random_unit_vector(rng);
    const double query_radius = trial % 2 == 0 ? 2.0 * radius : 0.5 * radius;
    const SurfacePoint nearest = closest_point(sphere, query_radius * direction);
    const double r_lo = std::abs(query_radius - radius);
    const double r_hi = std::abs(query_radius - r_in);
    EXPECT_GE(nearest.distance, std::min(r_lo, r_hi) - 1e-12);
    EXPECT_LE(nearest.distance, std::max(r_lo, r_hi) + 1e-12);
    EXPECT_GE(nearest.point.norm(), r_in - 1e-12);
    EXPECT_LE(nearest.point.norm(), radius + 1e-12);
    // Within one triangle's angular size (≈ edge / R ≈ 0.14 rad at level 3) of the radial point.
    EXPECT_GT(nearest.point.normalized().dot(direction), std::cos(0.15));
  }
}

// ---- rays -----------------------------------------------------------------------------------

// Reference: a ray from the centre of a sphere leaves it at distance R; the inscribed polyhedron
// is crossed in [inner_radius, R]. Cast from the hit point outward, the convex surface has no
// further intersection, which also checks that the start point itself is not reported.
TEST(SurfaceRay, FromCentreHitsSphereAtRadius) {
  const double radius = 6.0;
  const TriangleMesh sphere = make_icosphere(3, radius);
  const double r_in = inner_radius(sphere);
  auto rng = seeded_rng(99);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Vector3d direction = random_unit_vector(rng) * (0.5 + trial);  // not unit
    const auto hit = intersect_ray(sphere, Eigen::Vector3d::Zero(), direction);
    ASSERT_TRUE(hit.has_value()) << direction.transpose();
    EXPECT_GE(hit->distance, r_in - 1e-12);
    EXPECT_LE(hit->distance, radius + 1e-12);
    EXPECT_NEAR(hit->point.norm(), hit->distance, 1e-12);
    EXPECT_NEAR(hit->barycentric.sum(), 1.0, 1e-12);
    EXPECT_GE(hit->barycentric.minCoeff(), 0.0);
    EXPECT_FALSE(intersect_ray(sphere, hit->point, direction).has_value());
    EXPECT_FALSE(intersect_ray(sphere, 3.0 * radius * direction.normalized(), direction));
  }
  EXPECT_THROW(intersect_ray(sphere, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()),
               InputError);
}

// Reference: a ray from the centre of a cube along +x meets the face x = max at side/2; from
// inside, along −y, it meets y = min; a ray outside running parallel to a face misses. The
// nearest of several crossings is reported: from outside, the near face, not the far one.
TEST(SurfaceRay, CubeAxisHitsAndMisses) {
  const double side = 2.0;
  const Eigen::Vector3d origin(1.0, -3.0, 0.5);
  const TriangleMesh cube = make_cube(side, origin);
  const Eigen::Vector3d centre = origin + Eigen::Vector3d::Constant(side / 2);

  const auto along_x = intersect_ray(cube, centre, {3.0, 0.0, 0.0});
  ASSERT_TRUE(along_x.has_value());
  EXPECT_NEAR(along_x->distance, side / 2, 1e-14);
  EXPECT_NEAR(along_x->point.x(), origin.x() + side, 1e-14);
  EXPECT_NEAR(triangle_normal(cube, along_x->triangle).x(), 1.0, 1e-15);

  const auto from_outside = intersect_ray(cube, centre + Eigen::Vector3d(0.3, -5.0, 0.2),
                                          {0.0, 1.0, 0.0});
  ASSERT_TRUE(from_outside.has_value());
  EXPECT_NEAR(from_outside->distance, 5.0 - side / 2, 1e-13);
  EXPECT_NEAR(from_outside->point.y(), origin.y(), 1e-13);

  EXPECT_FALSE(intersect_ray(cube, centre + Eigen::Vector3d(0.0, 0.0, 2.0 * side),
                             {1.0, 0.0, 0.0}));
}

// ---- validation -----------------------------------------------------------------------------

// Reference: each defect is planted in an otherwise valid cube; the message must name the source
// and the vertex or triangle at fault.
TEST(SurfaceValidate, RejectsEachDefectWithItsLocation) {
  EXPECT_NO_THROW(validate_surface(make_cube(1.0, {0, 0, 0}), "cube.obj"));

  TriangleMesh nan_vertex = make_cube(1.0, {0, 0, 0});
  nan_vertex.vertices(3, 1) = std::nan("");
  expect_error<InputError>([&] { validate_surface(nan_vertex, "torso.obj"); },
                           {"torso.obj: vertex 3: coordinate is NaN"});

  TriangleMesh inf_vertex = make_cube(1.0, {0, 0, 0});
  inf_vertex.vertices(5, 2) = -std::numeric_limits<double>::infinity();
  expect_error<InputError>([&] { validate_surface(inf_vertex, "torso.obj"); },
                           {"torso.obj: vertex 5: coordinate is infinite"});

  TriangleMesh bad_index = make_cube(1.0, {0, 0, 0});
  bad_index.triangles(4, 2) = 8;
  expect_error<InputError>([&] { validate_surface(bad_index, "torso.ply"); },
                           {"torso.ply: triangle 4: vertex index 8 out of range (mesh has 8"});

  TriangleMesh repeated = make_cube(1.0, {0, 0, 0});
  repeated.triangles(6, 2) = repeated.triangles(6, 0);
  expect_error<InputError>([&] { validate_surface(repeated, "torso.vtk"); },
                           {"torso.vtk: triangle 6: repeated vertex"});

  // Vertex 8 on the segment between vertices 0 and 1: triangle (0, 1, 8) has zero area.
  TriangleMesh collinear = make_cube(1.0, {0, 0, 0});
  collinear.vertices.conservativeResize(9, 3);
  collinear.vertices.row(8) << 0.25, 0.0, 0.0;
  collinear.triangles.conservativeResize(13, 3);
  collinear.triangles.row(12) << 0, 1, 8;
  expect_error<InputError>([&] { validate_surface(collinear, "torso.obj"); },
                           {"torso.obj: triangle 12: degenerate (zero area"});
}

// ---- surface files --------------------------------------------------------------------------

// Reference: the mesh itself. 17 significant digits identify every binary64, so writing and
// reading back must reproduce every coordinate bit for bit, in every format.
TEST(SurfaceIo, RoundTripAllFormatsIsExact) {
  TriangleMesh mesh = make_icosphere(2, 1.0);
  auto rng = seeded_rng(5150);
  std::uniform_real_distribution<double> jitter(0.9, 1.1);
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v) {
    mesh.vertices.row(v) = mesh.vertices.row(v) * (123.456789 * jitter(rng));
    mesh.vertices.row(v) += Eigen::RowVector3d(-1e3 / 3.0, 1e-7, 2.0 / 3.0);
  }
  const std::string dir = test::scratch_dir();
  for (const std::string name : {"torso.obj", "torso.ply", "torso.vtk", "TORSO.OBJ"}) {
    const std::string path = dir + "/" + name;
    write_surface(path, mesh);
    const TriangleMesh back = read_surface(path);
    ASSERT_EQ(back.vertices.rows(), mesh.vertices.rows()) << name;
    ASSERT_EQ(back.triangles.rows(), mesh.triangles.rows()) << name;
    EXPECT_TRUE(back.vertices == mesh.vertices) << name;
    EXPECT_TRUE(back.triangles == mesh.triangles) << name;
  }
}

// Reference: hand-counted. The OBJ uses v/vt/vn, v//vn and plain references, negative (relative)
// indices, a quad (fanned into 2 triangles), comments, and lines that carry no geometry.
TEST(SurfaceIo, ObjReferenceFormsAndPolygons) {
  const std::string path = test::scratch_dir() + "/forms.obj";
  write_file(path,
             "# a square pyramid\r\n"
             "mtllib pyramid.mtl\n"
             "o pyramid\n"
             "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
             "vt 0 0\nvt 1 0\nvn 0 0 -1\n"
             "v 0.5 0.5 1.0 1.0  # with w\n"
             "usemtl stone\ns off\n"
             "f 1/1/1 4/2/1 3//1 2\n"  // base quad, counter-clockwise seen from below
             "f -5 -4 -1\n"            // 1 2 5
             "f 2/1 3/2 5\n"
             "f 3 4 -1\n"              // 3 4 5
             "f -2 1 5\n"
             "l 1 2\n");
  const TriangleMesh mesh = read_surface(path);
  ASSERT_EQ(mesh.vertices.rows(), 5);
  ASSERT_EQ(mesh.triangles.rows(), 6);
  Triangles expected(6, 3);
  expected << 0, 3, 2, 0, 2, 1, 0, 1, 4, 1, 2, 4, 2, 3, 4, 3, 0, 4;
  EXPECT_TRUE(mesh.triangles == expected) << mesh.triangles;
  EXPECT_EQ(mesh.vertices(4, 2), 1.0);
  EXPECT_TRUE(check_topology(mesh).consistently_oriented());
  EXPECT_DOUBLE_EQ(signed_volume(mesh), 1.0 / 3.0);  // base 1 × height 1 / 3
}

// Reference: the hand-written file. Extra vertex properties (normals, colour) are skipped, a quad
// is fanned, and an element the reader does not know ("edge") is skipped.
TEST(SurfaceIo, AsciiPlyWithExtraPropertiesAndQuad) {
  const std::string path = test::scratch_dir() + "/tet.ply";
  write_file(path,
             "ply\r\nformat ascii 1.0\r\ncomment tetrahedron plus a quad cap\r\n"
             "element vertex 5\nproperty float nx\nproperty double x\nproperty double y\n"
             "property uchar red\nproperty double z\n"
             "element face 2\nproperty uchar flags\nproperty list uchar int vertex_indices\n"
             "element edge 1\nproperty int vertex1\nproperty int vertex2\n"
             "end_header\n"
             "9 0.5 0.25 255 -1.5\n9 1.5 0.25 0 -1.5\n9 1.5 1.25 0 -1.5\n9 0.5 1.25 0 -1.5\n"
             "9 1 0.75 0 2.5\n"
             "7 4 0 1 2 3\n"
             "7 3 0 1 4\n"
             "0 1\n");
  const TriangleMesh mesh = read_surface(path);
  ASSERT_EQ(mesh.vertices.rows(), 5);
  EXPECT_EQ(mesh.vertices.row(0), Eigen::RowVector3d(0.5, 0.25, -1.5));
  EXPECT_EQ(mesh.vertices.row(4), Eigen::RowVector3d(1.0, 0.75, 2.5));
  Triangles expected(3, 3);
  expected << 0, 1, 2, 0, 2, 3, 0, 1, 4;
  EXPECT_TRUE(mesh.triangles == expected) << mesh.triangles;
}

/// Little-endian bytes of a value, written byte by byte so the test does not depend on the host.
template <class T>
void append_le(std::string& bytes, T value) {
  unsigned char raw[sizeof(T)];
  std::memcpy(raw, &value, sizeof(T));
  std::uint64_t bits = 0;
  for (std::size_t b = 0; b < sizeof(T); ++b) bits |= std::uint64_t(raw[b]) << (8 * b);
  const bool host_little = [] {
    const std::uint16_t probe = 1;
    unsigned char first;
    std::memcpy(&first, &probe, 1);
    return first == 1;
  }();
  if (!host_little) {
    std::uint64_t swapped = 0;
    for (std::size_t b = 0; b < sizeof(T); ++b) {
      swapped |= ((bits >> (8 * b)) & 0xff) << (8 * (sizeof(T) - 1 - b));
    }
    bits = swapped;
  }
  for (std::size_t b = 0; b < sizeof(T); ++b) bytes.push_back(char((bits >> (8 * b)) & 0xff));
}

// Reference: the values written. A binary_little_endian PLY with float x y z, an extra int
// property between them, a uchar-counted int vertex_indices list with a quad, and a trailing
// element to skip; every float chosen exactly representable.
TEST(SurfaceIo, BinaryLittleEndianPlyFloatUcharInt) {
  const float xyz[4][3] = {{0.5f, -1.25f, 3.0f}, {2.5f, -1.25f, 3.0f}, {2.5f, 0.75f, 3.0f},
                           {0.5f, 0.75f, 3.0f}};
  std::string bytes =
      "ply\nformat binary_little_endian 1.0\n"
      "element vertex 5\nproperty float x\nproperty int label\nproperty float y\nproperty float z\n"
      "element face 3\nproperty list uchar int vertex_indices\nproperty float quality\n"
      "element material 1\nproperty list uchar uchar name\n"
      "end_header\n";
  for (int v = 0; v < 4; ++v) {
    append_le(bytes, xyz[v][0]);
    append_le(bytes, std::int32_t(-7 * v));
    append_le(bytes, xyz[v][1]);
    append_le(bytes, xyz[v][2]);
  }
  append_le(bytes, 1.5f);
  append_le(bytes, std::int32_t(1));
  append_le(bytes, -0.25f);
  append_le(bytes, 4.0f);
  append_le(bytes, std::uint8_t(4));  // quad 0 1 2 3
  for (std::int32_t i : {0, 1, 2, 3}) append_le(bytes, i);
  append_le(bytes, 0.5f);
  append_le(bytes, std::uint8_t(3));
  for (std::int32_t i : {0, 4, 1}) append_le(bytes, i);
  append_le(bytes, 0.5f);
  append_le(bytes, std::uint8_t(3));
  for (std::int32_t i : {1, 4, 2}) append_le(bytes, i);
  append_le(bytes, 0.5f);
  append_le(bytes, std::uint8_t(2));
  append_le(bytes, std::uint8_t('a'));
  append_le(bytes, std::uint8_t('b'));

  const std::string path = test::scratch_dir() + "/binary.ply";
  write_file(path, bytes);
  const TriangleMesh mesh = read_surface(path);
  ASSERT_EQ(mesh.vertices.rows(), 5);
  for (int v = 0; v < 4; ++v) {
    EXPECT_EQ(mesh.vertices.row(v), Eigen::RowVector3d(xyz[v][0], xyz[v][1], xyz[v][2]));
  }
  EXPECT_EQ(mesh.vertices.row(4), Eigen::RowVector3d(1.5, -0.25, 4.0));
  Triangles expected(4, 3);
  expected << 0, 1, 2, 0, 2, 3, 0, 4, 1, 1, 4, 2;
  EXPECT_TRUE(mesh.triangles == expected) << mesh.triangles;

  // Cut inside the face list: the reader must say the file ends early, not read past it.
  const std::string truncated_path = test::scratch_dir() + "/truncated.ply";
  write_file(truncated_path, bytes.substr(0, bytes.size() - 30));
  expect_error<FileError>([&] { read_surface(truncated_path); },
                          {"truncated.ply", "face", "unexpected end of file"});
}

// Reference: the values written. Double x y z, a uint-counted uint "vertex_index" list (the
// other common spelling), a closed tetrahedron.
TEST(SurfaceIo, BinaryLittleEndianPlyDoubleUintVertexIndex) {
  const double xyz[4][3] = {{0.1, 0.2, 0.3}, {1.0 / 3.0, 0.0, 0.0}, {0.0, 1e-3, 0.0},
                            {0.0, 0.0, 7.0}};
  const std::uint32_t faces[4][3] = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {2, 0, 3}};
  std::string bytes =
      "ply\nformat binary_little_endian 1.0\nobj_info test\n"
      "element vertex 4\nproperty double x\nproperty double y\nproperty double z\n"
      "element face 4\nproperty list uint uint vertex_index\nend_header\n";
  for (const auto& v : xyz) {
    for (double c : v) append_le(bytes, c);
  }
  for (const auto& f : faces) {
    append_le(bytes, std::uint32_t(3));
    for (std::uint32_t i : f) append_le(bytes, i);
  }
  const std::string path = test::scratch_dir() + "/tet.ply";
  write_file(path, bytes);
  const TriangleMesh mesh = read_surface(path);
  for (int v = 0; v < 4; ++v) {
    EXPECT_EQ(mesh.vertices.row(v), Eigen::RowVector3d(xyz[v][0], xyz[v][1], xyz[v][2]));
  }
  for (int t = 0; t < 4; ++t) {
    for (int k = 0; k < 3; ++k) EXPECT_EQ(mesh.triangles(t, k), std::int32_t(faces[t][k]));
  }
  EXPECT_TRUE(check_topology(mesh).consistently_oriented());
}

// Reference: hand-counted. Classic legacy layout with numbers wrapped across lines, a polygon of
// four, a LINES section to skip and trailing POINT_DATA.
TEST(SurfaceIo, VtkPolygonsAndIgnoredSections) {
  const std::string path = test::scratch_dir() + "/patch.vtk";
  write_file(path,
             "# vtk DataFile Version 3.0\nsome title\nASCII\n\nDATASET POLYDATA\n"
             "POINTS 5 float\n0 0 0 1 0 0 1 1\n0 0 1 0\n0.5 0.5 0.75\n"
             "LINES 1 3\n2 0 1\n"
             "POLYGONS 2 9\n4 0 1 2 3\n3 0 1 4\n"
             "POINT_DATA 5\nSCALARS t float 1\nLOOKUP_TABLE default\n1 2 3 4 5\n");
  const TriangleMesh mesh = read_surface(path);
  ASSERT_EQ(mesh.vertices.rows(), 5);
  EXPECT_EQ(mesh.vertices.row(3), Eigen::RowVector3d(0.0, 1.0, 0.0));
  EXPECT_EQ(mesh.vertices.row(4), Eigen::RowVector3d(0.5, 0.5, 0.75));
  Triangles expected(3, 3);
  expected << 0, 1, 2, 0, 2, 3, 0, 1, 4;
  EXPECT_TRUE(mesh.triangles == expected) << mesh.triangles;
}

// Reference: hand-counted. The VTK 5.1 layout (OFFSETS / CONNECTIVITY arrays, METADATA block)
// that VTK 9 writes by default holds the same cells as the classic one.
TEST(SurfaceIo, Vtk51OffsetsConnectivity) {
  const std::string path = test::scratch_dir() + "/patch51.vtk";
  write_file(path,
             "# vtk DataFile Version 5.1\nvtk output\nASCII\nDATASET POLYDATA\n"
             "POINTS 5 double\n0 0 0 1 0 0 1 1 0\n0 1 0 0.5 0.5 0.75\n"
             "METADATA\nINFORMATION 0\n\n"
             "POLYGONS 3 7\nOFFSETS vtktypeint64\n0 4 7\nCONNECTIVITY vtktypeint64\n"
             "0 1 2 3 0 1 4\n");
  const TriangleMesh mesh = read_surface(path);
  Triangles expected(3, 3);
  expected << 0, 1, 2, 0, 2, 3, 0, 1, 4;
  EXPECT_TRUE(mesh.triangles == expected) << mesh.triangles;
}

// Reference: the defect planted in each file. Syntax and structure problems are FileError with
// file and line; valid syntax holding invalid geometry is InputError from validate_surface.
TEST(SurfaceIo, MalformedFilesThrowWithTheFileName) {
  const std::string dir = test::scratch_dir();
  const auto file = [&](const std::string& name, const std::string& content) {
    const std::string path = dir + "/" + name;
    write_file(path, content);
    return path;
  };
  const std::string vertices5 = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 1 1 1\n";

  const std::string bad_index = file("bad_index.obj", vertices5 + "f 1 2 3\nf 1 2 7\n");
  expect_error<FileError>([&] { read_surface(bad_index); },
                          {"bad_index.obj:7: face index 7 out of range (mesh has 5 vertices)"});

  const std::string relative = file("relative.obj", vertices5 + "f -1 -2 -6\n");
  expect_error<FileError>([&] { read_surface(relative); }, {"relative.obj:6:", "-6"});

  const std::string nan = file("nan.obj", "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n");
  expect_error<InputError>([&] { read_surface(nan); }, {"nan.obj: vertex 1: coordinate is NaN"});

  const std::string text = file("text.obj", "v 0 0 0\nv 1 zero 0\n");
  expect_error<FileError>([&] { read_surface(text); }, {"text.obj:2:", "'zero' is not a number"});

  const std::string degenerate =
      file("degenerate.obj", vertices5 + "v 0.5 0 0\nf 1 2 3\nf 1 2 6\n");
  expect_error<InputError>([&] { read_surface(degenerate); },
                           {"degenerate.obj: triangle 1: degenerate"});

  const std::string no_faces = file("no_faces.obj", vertices5);
  expect_error<FileError>([&] { read_surface(no_faces); }, {"no_faces.obj", "no faces"});

  const std::string ply_header = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                 "property float y\nproperty float z\nelement face 1\n"
                                 "property list uchar int vertex_indices\nend_header\n";
  const std::string short_ply = file("short.ply", ply_header + "0 0 0\n1 0 0\n");
  expect_error<FileError>([&] { read_surface(short_ply); },
                          {"short.ply", "vertex 2", "unexpected end of file"});

  const std::string bad_ply_index =
      file("index.ply", ply_header + "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n");
  expect_error<FileError>([&] { read_surface(bad_ply_index); },
                          {"index.ply:13: face 0: vertex index 3 out of range (mesh has 3"});

  const std::string no_vertex =
      file("novertex.ply", "ply\nformat ascii 1.0\nelement face 0\n"
                           "property list uchar int vertex_indices\nend_header\n");
  expect_error<FileError>([&] { read_surface(no_vertex); },
                          {"novertex.ply: header: no 'vertex' element"});

  const std::string big_endian =
      file("big.ply", "ply\nformat binary_big_endian 1.0\nelement vertex 0\nend_header\n");
  expect_error<FileError>([&] { read_surface(big_endian); },
                          {"big.ply:2: header:", "binary_big_endian"});

  const std::string no_end = file("noend.ply", "ply\nformat ascii 1.0\nelement vertex 3\n");
  expect_error<FileError>([&] { read_surface(no_end); }, {"noend.ply", "end_header"});

  const std::string vtk_head = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\n";
  const std::string short_vtk = file("short.vtk", vtk_head + "POINTS 3 float\n0 0 0 1 0 0 0 1\n");
  expect_error<FileError>([&] { read_surface(short_vtk); },
                          {"short.vtk", "unexpected end of file while reading POINTS"});

  const std::string vtk_index =
      file("index.vtk", vtk_head + "POINTS 3 float\n0 0 0 1 0 0 0 1 0\nPOLYGONS 1 4\n3 0 1 5\n");
  expect_error<FileError>([&] { read_surface(vtk_index); },
                          {"index.vtk:8: POLYGONS cell 0: vertex index 5 out of range"});

  const std::string binary_vtk =
      file("binary.vtk", "# vtk DataFile Version 3.0\nt\nBINARY\nDATASET POLYDATA\n");
  expect_error<FileError>([&] { read_surface(binary_vtk); }, {"binary.vtk:3:", "BINARY"});

  const std::string grid = file("grid.vtk", "# vtk DataFile Version 3.0\nt\nASCII\n"
                                            "DATASET UNSTRUCTURED_GRID\n");
  expect_error<FileError>([&] { read_surface(grid); }, {"grid.vtk:4:", "UNSTRUCTURED_GRID"});

  const std::string stl = file("torso.stl", "solid\n");
  expect_error<FileError>([&] { read_surface(stl); }, {"torso.stl", ".obj", ".ply", ".vtk"});
  expect_error<FileError>([&] { write_surface(dir + "/out.stl", make_cube(1.0, {0, 0, 0})); },
                          {"out.stl", ".obj"});

  expect_error<FileError>([&] { read_surface(dir + "/missing.obj"); },
                          {"missing.obj: cannot open"});
}

// Reference: write_surface refuses what read_surface would refuse, and leaves no file behind.
TEST(SurfaceIo, WriterRefusesInvalidMesh) {
  TriangleMesh mesh = make_cube(1.0, {0, 0, 0});
  mesh.vertices(2, 0) = std::nan("");
  const std::string path = test::scratch_dir() + "/bad.obj";
  expect_error<InputError>([&] { write_surface(path, mesh); }, {"bad.obj: vertex 2"});
  EXPECT_FALSE(std::ifstream(path).good());
}

// ---- electrodes CSV -------------------------------------------------------------------------

// Reference: the values written. Header columns in any order and case, comments, blank lines,
// CRLF line ends and spaces around fields.
TEST(ElectrodeCsv, HeaderInAnyOrder) {
  const std::string path = test::scratch_dir() + "/electrodes.csv";
  write_file(path,
             "# torso electrodes\r\n"
             "Z, Name ,x,Y\r\n"
             "\r\n"
             "3.5, V1 , 1.25,-2\r\n"
             "# a comment between rows\n"
             "1e-3,LA,0,0.5\n");
  const ElectrodeTable table = read_electrodes_csv(path);
  ASSERT_EQ(table.names.size(), 2u);
  EXPECT_EQ(table.names[0], "V1");
  EXPECT_EQ(table.names[1], "LA");
  EXPECT_EQ(table.positions.row(0), Eigen::RowVector3d(1.25, -2.0, 3.5));
  EXPECT_EQ(table.positions.row(1), Eigen::RowVector3d(0.0, 0.5, 1e-3));
}

// Reference: the documented defaults, names "E001"… when there is no name column.
TEST(ElectrodeCsv, HeaderlessThreeAndFourColumns) {
  const std::string dir = test::scratch_dir();
  write_file(dir + "/xyz.csv", "1,2,3\n4,5,6\n-7,8.5,+9\n");
  const ElectrodeTable three = read_electrodes_csv(dir + "/xyz.csv");
  ASSERT_EQ(three.names.size(), 3u);
  EXPECT_EQ(three.names[0], "E001");
  EXPECT_EQ(three.names[2], "E003");
  EXPECT_EQ(three.positions.row(2), Eigen::RowVector3d(-7.0, 8.5, 9.0));

  write_file(dir + "/names.csv", "RA,1,2,3\nLL,4,5,6\n");
  const ElectrodeTable four = read_electrodes_csv(dir + "/names.csv");
  ASSERT_EQ(four.names.size(), 2u);
  EXPECT_EQ(four.names[1], "LL");
  EXPECT_EQ(four.positions.row(1), Eigen::RowVector3d(4.0, 5.0, 6.0));

  write_file(dir + "/noname_header.csv", "x,y,z\n1,2,3\n");
  EXPECT_EQ(read_electrodes_csv(dir + "/noname_header.csv").names[0], "E001");
}

// Reference: the table itself; 17 significant digits reproduce every double exactly.
TEST(ElectrodeCsv, RoundTripIsExact) {
  auto rng = seeded_rng(31337);
  std::uniform_real_distribution<double> coordinate(-300.0, 300.0);
  ElectrodeTable table;
  table.positions.resize(12, 3);
  for (int i = 0; i < 12; ++i) {
    table.names.push_back("V" + std::to_string(i + 1));
    for (int k = 0; k < 3; ++k) table.positions(i, k) = coordinate(rng);
  }
  const std::string path = test::scratch_dir() + "/round.csv";
  write_electrodes_csv(path, table);
  const ElectrodeTable back = read_electrodes_csv(path);
  EXPECT_EQ(back.names, table.names);
  EXPECT_TRUE(back.positions == table.positions);

  ElectrodeTable comma = table;
  comma.names[3] = "V,4";
  expect_error<InputError>([&] { write_electrodes_csv(path, comma); },
                           {"round.csv", "electrode 3"});
  ElectrodeTable short_names = table;
  short_names.names.pop_back();
  EXPECT_THROW(write_electrodes_csv(path, short_names), InputError);
}

// Reference: the defect planted in each file; messages are "<file>:<line>: <column>: problem".
TEST(ElectrodeCsv, MalformedRowsNameLineAndColumn) {
  const std::string dir = test::scratch_dir();
  const auto check = [&](const std::string& name, const std::string& content,
                         const std::vector<std::string>& parts) {
    write_file(dir + "/" + name, content);
    expect_error<FileError>([&] { read_electrodes_csv(dir + "/" + name); }, parts);
  };
  check("word.csv", "name,x,y,z\nV1,1,2,3\n\nV2,1,two,3\n",
        {"word.csv:4: y: 'two' is not a number"});
  check("nan.csv", "# c\n1,2,nan\n", {"nan.csv:2: z:", "not finite"});
  check("short.csv", "name,x,y,z\nV1,1,2\n", {"short.csv:2: expected 4 columns, found 3"});
  check("five.csv", "A,1,2,3,4\n", {"five.csv:1: expected 3 (x,y,z) or 4 (name,x,y,z) columns"});
  check("unknown.csv", "name,x,y,z,label\n", {"unknown.csv:1: header: unknown column 'label'"});
  check("missing.csv", "name,x,y\nA,1,2\n", {"missing.csv:1: header: no column 'z'"});
  check("twice.csv", "x,y,z,X\n", {"twice.csv:1: header: column 'x' appears twice"});
  check("dup.csv", "A,1,2,3\nB,1,2,3\nA,4,5,6\n", {"dup.csv:3: name: 'A' already used on line 1"});
  check("empty_name.csv", "name,x,y,z\n,1,2,3\n", {"empty_name.csv:2: name: empty"});
  check("empty.csv", "# nothing\n\n", {"empty.csv: no electrodes"});
  expect_error<FileError>([&] { read_electrodes_csv(dir + "/none.csv"); },
                          {"none.csv: cannot open"});
}

}  // namespace
}  // namespace cardiobo

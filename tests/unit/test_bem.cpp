// Tests of include/cardiobo/forward/bem.hpp: the de Munck linear solid-angle weights, the collocation
// matrix's row sums, the deflated solve and the homogeneous-sphere reference.
//
// Independent references:
//  - the weights: tensor Gauss–Legendre quadrature of λ_k (y−x)·n/|y−x|³ over the triangle, and
//    winding_number() (surface.cpp) for their sum;
//  - the row sums: the solid angle of a vertex's inner tangent cone, by Girard's theorem
//    (2π − Σ exterior dihedral angles of the edges at the vertex) on a sphere mesh, and exactly
//    π/2, π, 2π at the corners, edges and faces of a cube;
//  - the sphere: Frank (1952) closed form (the form in FieldTrip's eeg_leadfield1), itself checked
//    against the Legendre series of the Neumann problem derived in this file;
//  - the deflation: a least-squares (complete orthogonal decomposition) solve of the singular,
//    undeflated system.

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "cardiobo/forward/bem.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/geometry/surface.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

constexpr double pi = 3.14159265358979323846;
constexpr double sigma_s_per_m = 0.2;  // torso-like conductivity; the BEM itself is σ-free
constexpr double radius_mm = 120.0;

// ---------------------------------------------------------------------------------------------
// Meshes

/// Icosahedron inscribed in the unit sphere. Its faces are found, not typed in: the triples of
/// vertices at mutual distance equal to the edge length, oriented so the normal points away
/// from the centre.
TriangleMesh icosahedron() {
  const double g = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v;
  for (double s1 : {-1.0, 1.0}) {
    for (double s2 : {-1.0, 1.0}) {
      v.emplace_back(0.0, s1, s2 * g);
      v.emplace_back(s1, s2 * g, 0.0);
      v.emplace_back(s2 * g, 0.0, s1);
    }
  }
  const double edge = 2.0;  // the distance of neighbouring vertices before normalisation
  auto adjacent = [&](int a, int b) { return std::abs((v[a] - v[b]).norm() - edge) < 1e-9; };
  std::vector<std::array<int, 3>> faces;
  for (int a = 0; a < 12; ++a) {
    for (int b = a + 1; b < 12; ++b) {
      for (int c = b + 1; c < 12; ++c) {
        if (!adjacent(a, b) || !adjacent(b, c) || !adjacent(a, c)) continue;
        const Eigen::Vector3d normal = (v[b] - v[a]).cross(v[c] - v[a]);
        if (normal.dot(v[a] + v[b] + v[c]) > 0.0) {
          faces.push_back({a, b, c});
        } else {
          faces.push_back({a, c, b});
        }
      }
    }
  }
  TriangleMesh mesh;
  mesh.vertices.resize(12, 3);
  for (int i = 0; i < 12; ++i) mesh.vertices.row(i) = v[i].normalized().transpose();
  mesh.triangles.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (std::size_t t = 0; t < faces.size(); ++t) {
    for (int k = 0; k < 3; ++k) mesh.triangles(static_cast<Eigen::Index>(t), k) = faces[t][k];
  }
  return mesh;
}

/// Subdivided icosahedron (each triangle into four by edge midpoints, the midpoints pushed onto
/// the sphere) scaled to @p radius and shifted by @p centre: 10·4^level + 2 vertices.
TriangleMesh icosphere(int level, double radius, const Eigen::Vector3d& centre = Eigen::Vector3d::Zero()) {
  TriangleMesh mesh = icosahedron();
  std::vector<Eigen::Vector3d> vertices;
  for (Eigen::Index i = 0; i < mesh.vertices.rows(); ++i) vertices.push_back(mesh.vertices.row(i).transpose());
  std::vector<std::array<std::int32_t, 3>> triangles;
  for (Eigen::Index t = 0; t < mesh.triangles.rows(); ++t) {
    triangles.push_back({mesh.triangles(t, 0), mesh.triangles(t, 1), mesh.triangles(t, 2)});
  }
  for (int l = 0; l < level; ++l) {
    std::map<std::pair<std::int32_t, std::int32_t>, std::int32_t> midpoints;
    auto midpoint = [&](std::int32_t a, std::int32_t b) {
      const auto key = std::make_pair(std::min(a, b), std::max(a, b));
      const auto found = midpoints.find(key);
      if (found != midpoints.end()) return found->second;
      vertices.push_back((vertices[a] + vertices[b]).normalized());
      const auto index = static_cast<std::int32_t>(vertices.size() - 1);
      midpoints[key] = index;
      return index;
    };
    std::vector<std::array<std::int32_t, 3>> finer;
    for (const auto& t : triangles) {
      const std::int32_t m01 = midpoint(t[0], t[1]);
      const std::int32_t m12 = midpoint(t[1], t[2]);
      const std::int32_t m20 = midpoint(t[2], t[0]);
      finer.push_back({t[0], m01, m20});
      finer.push_back({m01, t[1], m12});
      finer.push_back({m20, m12, t[2]});
      finer.push_back({m01, m12, m20});
    }
    triangles = std::move(finer);
  }
  TriangleMesh sphere;
  sphere.vertices.resize(static_cast<Eigen::Index>(vertices.size()), 3);
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    sphere.vertices.row(static_cast<Eigen::Index>(i)) = (centre + radius * vertices[i]).transpose();
  }
  sphere.triangles.resize(static_cast<Eigen::Index>(triangles.size()), 3);
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) sphere.triangles(static_cast<Eigen::Index>(t), k) = triangles[t][k];
  }
  return sphere;
}

/// Cube [0, side]³ with every face split into n×n squares of two triangles, counter-clockwise
/// from outside. Returns also, per vertex, how many of its coordinates lie on the cube's
/// boundary planes (3: corner, 2: edge, 1: face interior).
TriangleMesh grid_cube(int n, double side, std::vector<int>& boundary_planes) {
  std::map<std::array<int, 3>, std::int32_t> index;
  std::vector<Eigen::Vector3d> vertices;
  auto vertex = [&](const std::array<int, 3>& ijk) {
    const auto found = index.find(ijk);
    if (found != index.end()) return found->second;
    vertices.emplace_back(side * ijk[0] / n, side * ijk[1] / n, side * ijk[2] / n);
    int planes = 0;
    for (int c : ijk) planes += (c == 0 || c == n) ? 1 : 0;
    boundary_planes.push_back(planes);
    const auto id = static_cast<std::int32_t>(vertices.size() - 1);
    index[ijk] = id;
    return id;
  };
  std::vector<std::array<std::int32_t, 3>> triangles;
  for (int a = 0; a < 3; ++a) {
    // (b, c) cyclic after a, so e_b × e_c = e_a: counter-clockwise in (b, c) faces +e_a.
    const int b = (a + 1) % 3;
    const int c = (a + 2) % 3;
    for (int level : {0, n}) {
      for (int u = 0; u < n; ++u) {
        for (int w = 0; w < n; ++w) {
          std::array<std::array<int, 3>, 4> quad;
          const int corners[4][2] = {{u, w}, {u + 1, w}, {u + 1, w + 1}, {u, w + 1}};
          for (int q = 0; q < 4; ++q) {
            quad[q][a] = level;
            quad[q][b] = corners[q][0];
            quad[q][c] = corners[q][1];
          }
          std::array<std::int32_t, 4> id;
          for (int q = 0; q < 4; ++q) id[q] = vertex(quad[q]);
          if (level == n) {
            triangles.push_back({id[0], id[1], id[2]});
            triangles.push_back({id[0], id[2], id[3]});
          } else {
            triangles.push_back({id[0], id[2], id[1]});
            triangles.push_back({id[0], id[3], id[2]});
          }
        }
      }
    }
  }
  TriangleMesh mesh;
  mesh.vertices.resize(static_cast<Eigen::Index>(vertices.size()), 3);
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    mesh.vertices.row(static_cast<Eigen::Index>(i)) = vertices[i].transpose();
  }
  mesh.triangles.resize(static_cast<Eigen::Index>(triangles.size()), 3);
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) mesh.triangles(static_cast<Eigen::Index>(t), k) = triangles[t][k];
  }
  return mesh;
}

Eigen::Vector3d corner(const TriangleMesh& mesh, Eigen::Index t, int k) {
  return mesh.vertices.row(mesh.triangles(t, k)).transpose();
}

// ---------------------------------------------------------------------------------------------
// Analytic references for a sphere of radius R centred at the origin

/// Frank (1952), as in FieldTrip eeg_leadfield1: with e = r − r0, e = |e|,
/// V(r) = (1/4πσ) p·[2e/e³ + (e r + R e)/(R e (R e + r·e))], for |r| = R.
double frank_potential(const Eigen::Vector3d& r, const Eigen::Vector3d& r0, const Eigen::Vector3d& p, double sigma,
                       double radius) {
  const Eigen::Vector3d e = r - r0;
  const double el = e.norm();
  const Eigen::Vector3d bracket =
      2.0 * e / (el * el * el) + (el * r + radius * e) / (radius * el * (radius * el + r.dot(e)));
  return p.dot(bracket) / (4.0 * pi * sigma);
}

/// Legendre series of the same Neumann problem, derived independently: a unit point source at
/// r0 has, on the sphere, V = (1/4πσ) Σ_n (2n+1)/n · b^n/R^{n+1} P_n(cos γ) (b = |r0|, cos γ =
/// r̂·r̂0; the infinite-medium expansion plus the interior harmonic making ∂V/∂r = 0 at R).
/// The dipole is its derivative along p: the radial part p_r differentiates b^n, the tangential
/// part p_t turns cos γ by (r̂·p_t)/b, so
/// V = (1/4πσ) Σ_{n≥1} (2n+1)/n · b^{n−1}/R^{n+1} [n p_r P_n(cos γ) + (r̂·p_t) P_n'(cos γ)].
double legendre_series_potential(const Eigen::Vector3d& r, const Eigen::Vector3d& r0, const Eigen::Vector3d& p,
                                 double sigma, double radius) {
  const double b = r0.norm();
  const Eigen::Vector3d r0_hat = b > 0.0 ? Eigen::Vector3d(r0 / b) : Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d r_hat = r.normalized();
  const double p_radial = p.dot(r0_hat);
  const Eigen::Vector3d p_tangential = p - p_radial * r0_hat;
  const double x = r_hat.dot(r0_hat);
  double p_previous = 1.0;  // P_0
  double p_current = x;     // P_1
  double dp_previous = 0.0; // P_0'
  double dp_current = 1.0;  // P_1'
  // b^{n−1}/R^{n+1} = (b/R)^{n−1}/R², kept as a ratio so that neither power overflows.
  const double ratio = b / radius;
  double ratio_power = 1.0;  // (b/R)^{n−1}
  double sum = 0.0;
  for (int n = 1; n <= 400; ++n) {
    const double term = (2.0 * n + 1.0) / n * ratio_power / (radius * radius) *
                        (n * p_radial * p_current + r_hat.dot(p_tangential) * dp_current);
    sum += term;
    // Bonnet: (n+1) P_{n+1} = (2n+1) x P_n − n P_{n−1};  P_{n+1}' = P_{n−1}' + (2n+1) P_n.
    const double p_next = ((2.0 * n + 1.0) * x * p_current - n * p_previous) / (n + 1.0);
    const double dp_next = dp_previous + (2.0 * n + 1.0) * p_current;
    p_previous = p_current;
    p_current = p_next;
    dp_previous = dp_current;
    dp_current = dp_next;
    ratio_power *= ratio;
  }
  return sum / (4.0 * pi * sigma);
}

Eigen::VectorXd zero_mean(Eigen::VectorXd v) {
  v.array() -= v.mean();
  return v;
}

Eigen::VectorXd infinite_potential(const TriangleMesh& mesh, const Eigen::Vector3d& r0, const Eigen::Vector3d& p) {
  Eigen::VectorXd phi(mesh.vertices.rows());
  for (Eigen::Index i = 0; i < phi.size(); ++i) {
    phi(i) = dipole_potential_infinite(mesh.vertices.row(i).transpose(), r0, p, sigma_s_per_m);
  }
  return phi;
}

/// Analytic zero-mean potential at the vertices of a sphere of radius R centred at @p centre.
Eigen::VectorXd frank_at_vertices(const TriangleMesh& mesh, const Eigen::Vector3d& centre, double radius,
                                  const Eigen::Vector3d& r0, const Eigen::Vector3d& p) {
  Eigen::VectorXd phi(mesh.vertices.rows());
  for (Eigen::Index i = 0; i < phi.size(); ++i) {
    phi(i) = frank_potential(mesh.vertices.row(i).transpose() - centre, r0 - centre, p, sigma_s_per_m, radius);
  }
  return zero_mean(phi);
}

double relative_l2(const Eigen::VectorXd& value, const Eigen::VectorXd& reference) {
  return (value - reference).norm() / reference.norm();
}

/// A direction not aligned with any symmetry axis of the icosphere, so no error cancels by symmetry.
Eigen::Vector3d oblique_direction() { return Eigen::Vector3d(1.0, 2.0, 3.0).normalized(); }

/// Built once per level and shared by the tests: the LU of the 2562² system is the slow part.
struct SphereModel {
  TriangleMesh mesh;
  std::unique_ptr<BemSolver> solver;
};

const SphereModel& sphere_model(int level) {
  static std::map<int, SphereModel> models;
  auto found = models.find(level);
  if (found == models.end()) {
    SphereModel model;
    model.mesh = icosphere(level, radius_mm);
    model.solver = std::make_unique<BemSolver>(model.mesh, "icosphere level " + std::to_string(level));
    found = models.emplace(level, std::move(model)).first;
  }
  return found->second;
}

// ---------------------------------------------------------------------------------------------
// Gauss–Legendre nodes on [0, 1] by Golub–Welsch (eigenvalues of the Jacobi matrix of the
// Legendre recurrence, off-diagonal k/√(4k²−1); weights 2 v₀²), halved onto [0, 1].
void gauss_legendre(int order, std::vector<double>& nodes, std::vector<double>& weights) {
  Eigen::MatrixXd jacobi = Eigen::MatrixXd::Zero(order, order);
  for (int k = 1; k < order; ++k) {
    jacobi(k, k - 1) = jacobi(k - 1, k) = k / std::sqrt(4.0 * k * k - 1.0);
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(jacobi);
  nodes.resize(order);
  weights.resize(order);
  for (int k = 0; k < order; ++k) {
    nodes[k] = 0.5 * (eigen.eigenvalues()(k) + 1.0);
    weights[k] = eigen.eigenvectors()(0, k) * eigen.eigenvectors()(0, k);  // 2 v₀² / 2
  }
}

/// ∫_T λ_k (y − x)·n/|y − x|³ dS by the Duffy map y = a + s(b − a) + s t(c − b), dS = s·2|T| ds dt,
/// λ = (1 − s, s(1 − t), s t), with an order×order tensor Gauss–Legendre rule.
Eigen::Vector3d quadrature_weights(const Eigen::Vector3d& x, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                   const Eigen::Vector3d& c, int order) {
  std::vector<double> nodes, weights;
  gauss_legendre(order, nodes, weights);
  const Eigen::Vector3d twice_area_vector = (b - a).cross(c - a);
  const Eigen::Vector3d n = twice_area_vector.normalized();
  const double twice_area = twice_area_vector.norm();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int i = 0; i < order; ++i) {
    for (int j = 0; j < order; ++j) {
      const double s = nodes[i];
      const double t = nodes[j];
      const Eigen::Vector3d y = a + s * (b - a) + s * t * (c - b) - x;
      const double kernel = y.dot(n) / std::pow(y.norm(), 3) * s * twice_area * weights[i] * weights[j];
      sum += kernel * Eigen::Vector3d(1.0 - s, s * (1.0 - t), s * t);
    }
  }
  return sum;
}

// ---------------------------------------------------------------------------------------------

TEST(BemReference, FrankFormulaMatchesLegendreSeriesAndCentredLimit) {
  // Reference: the series above (derived here from the Neumann problem), summed to 400 terms,
  // so its truncation error is below 400²·0.9^400 ~ 1e-13 of the leading term at e = 0.9 and
  // nil below; otherwise rounding (observed ~1e-16 relative). The potential near the dipole
  // grows like 1/(1 − e)², the terms' sum like 1/(1 − e)³, hence the scaled tolerance. Also the
  // centred closed form V = 3 p·r̂/(4πσR²).
  const unsigned seed = 20240611;
  std::printf("BemReference seed %u\n", seed);
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss;
  for (double eccentricity : {0.0, 0.3, 0.5, 0.7, 0.9}) {
    for (int trial = 0; trial < 20; ++trial) {
      const Eigen::Vector3d direction = Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized();
      const Eigen::Vector3d r0 = eccentricity * radius_mm * direction;
      const Eigen::Vector3d p(gauss(rng), gauss(rng), gauss(rng));
      const Eigen::Vector3d r = radius_mm * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized();
      const double frank = frank_potential(r, r0, p, sigma_s_per_m, radius_mm);
      const double series = legendre_series_potential(r, r0, p, sigma_s_per_m, radius_mm);
      const double scale = p.norm() / (4.0 * pi * sigma_s_per_m * radius_mm * radius_mm);
      EXPECT_NEAR(frank, series, 1e-13 * scale / std::pow(1.0 - eccentricity, 3)) << "eccentricity " << eccentricity;
      if (eccentricity == 0.0) {
        EXPECT_NEAR(frank, 3.0 * p.dot(r.normalized()) * scale / p.norm(), 1e-14 * scale);
      }
    }
  }
}

TEST(BemReference, InfiniteDipoleIsTheDerivativeOfAPointSource) {
  // φ∞ = p·(x − r0)/(4πσ|x − r0|³): check against the numerical derivative of the point-source
  // potential 1/(4πσ|x − r0|) along p (central differences, step 1e-4 of the distance: error
  // O(step²) ~1e-8 relative, observed 7e-9).
  const Eigen::Vector3d r0(3.0, -2.0, 5.0);
  const Eigen::Vector3d p(0.4, -1.1, 0.7);
  const Eigen::Vector3d x(20.0, 14.0, -9.0);
  auto monopole = [&](const Eigen::Vector3d& source) { return 1.0 / (4.0 * pi * sigma_s_per_m * (x - source).norm()); };
  const double h = 1e-4 * (x - r0).norm() / p.norm();
  const double numeric = (monopole(r0 + h * p) - monopole(r0 - h * p)) / (2.0 * h);
  const double analytic = dipole_potential_infinite(x, r0, p, sigma_s_per_m);
  EXPECT_NEAR(analytic, numeric, 1e-7 * std::abs(analytic));
}

TEST(BemSolidAngle, LinearWeightsMatchQuadratureAndSumToTheSolidAngle) {
  // Reference: 48×48 Gauss–Legendre on the Duffy map. The observation points stay at least
  // ~0.4 triangle sizes from the triangle, where the integrand is analytic and the rule
  // converges geometrically; the 48- and 64-point results agree to < 1e-13 (asserted), and the
  // analytic form rounds at ~1e-15 (observed ≤ 2e-15), so 1e-12.
  // The sum is checked against winding_number() of a one-triangle mesh (Van Oosterom–Strackee).
  const Eigen::Vector3d a(0.3, -0.2, 0.1);
  const Eigen::Vector3d b(2.1, 0.4, -0.3);
  const Eigen::Vector3d c(0.7, 1.9, 0.5);
  TriangleMesh one;
  one.vertices.resize(3, 3);
  one.vertices << a.transpose(), b.transpose(), c.transpose();
  one.triangles.resize(1, 3);
  one.triangles << 0, 1, 2;
  const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
  const Eigen::Vector3d centroid = (a + b + c) / 3.0;
  const std::vector<Eigen::Vector3d> points = {
      centroid - 1.0 * n,                                // behind, over the interior: Ω > 0
      centroid + 0.8 * n,                                // in front: Ω < 0
      a + 1.5 * (a - centroid) - 0.5 * n,                // behind, projecting outside the triangle
      b + Eigen::Vector3d(2.0, -1.0, 0.5),               // oblique and far
      c + 0.6 * (c - centroid).normalized() - 0.6 * n};  // near a corner
  for (const Eigen::Vector3d& x : points) {
    const Eigen::Vector3d analytic = linear_solid_angle_weights(x, a, b, c);
    const Eigen::Vector3d reference = quadrature_weights(x, a, b, c, 48);
    const Eigen::Vector3d finer = quadrature_weights(x, a, b, c, 64);
    ASSERT_LT((reference - finer).cwiseAbs().maxCoeff(), 1e-13) << "quadrature not converged";
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(analytic(k), reference(k), 1e-12) << "corner " << k;
    EXPECT_NEAR(analytic.sum(), 4.0 * pi * winding_number(one, x), 1e-13);
  }
  // In the plane (outside the triangle, and at a corner) everything vanishes.
  EXPECT_EQ(linear_solid_angle_weights(a + 2.0 * (a - centroid), a, b, c), Eigen::Vector3d::Zero());
  EXPECT_EQ(linear_solid_angle_weights(b, a, b, c), Eigen::Vector3d::Zero());
}

TEST(BemSolidAngle, RowSumsAreTheInnerConeAngleOnACube) {
  // Reference: the inner tangent cone of a cube is an octant (π/2) at a corner, a half-space
  // wedge (π) on an edge and a half-space (2π) on a face; Σ_j Ω_ij = −cone exactly, so the
  // tolerance is rounding (~1e-14 × 4π summed over 96 triangles). The 3×3 grid puts many
  // vertices on the lines of non-adjacent triangles' edges, the in-plane case of the weights.
  std::vector<int> planes;
  const TriangleMesh cube = grid_cube(3, 7.5, planes);
  ASSERT_TRUE(check_topology(cube).consistently_oriented());
  ASSERT_GT(signed_volume(cube), 0.0);
  const Eigen::MatrixXd omega = bem_solid_angle_matrix(cube);
  ASSERT_TRUE(omega.allFinite());
  const double cone[4] = {0.0, 2.0 * pi, pi, pi / 2.0};
  for (Eigen::Index i = 0; i < omega.rows(); ++i) {
    EXPECT_NEAR(omega.row(i).sum(), -cone[planes[i]], 1e-12) << "vertex " << i << " on " << planes[i] << " planes";
    EXPECT_EQ(omega(i, i), 0.0) << "a vertex's own hat function lives on triangles flat through it";
  }
}

TEST(BemSolidAngle, RowSumsMatchGirardOnASphereAndApproachMinusTwoPi) {
  // Reference: Girard's theorem for the convex cone at vertex i, cone = 2π − Σ_{edges at i} β_e,
  // β_e the angle between the outward normals of the edge's two triangles. Rounding-level
  // tolerance. Then the smooth-point limit: max |Σ_j Ω_ij + 2π| must fall with refinement
  // (like O(h): about six exterior dihedral angles of size ~h/R meet at a vertex).
  double previous_defect = 1e300;
  for (int level : {1, 2, 3}) {
    const TriangleMesh sphere = icosphere(level, radius_mm);
    const Eigen::MatrixXd omega = bem_solid_angle_matrix(sphere);
    std::map<std::pair<int, int>, std::vector<Eigen::Index>> edge_triangles;
    for (Eigen::Index t = 0; t < sphere.triangles.rows(); ++t) {
      for (int k = 0; k < 3; ++k) {
        const int u = sphere.triangles(t, k);
        const int w = sphere.triangles(t, (k + 1) % 3);
        edge_triangles[{std::min(u, w), std::max(u, w)}].push_back(t);
      }
    }
    Eigen::VectorXd cone = Eigen::VectorXd::Constant(sphere.vertices.rows(), 2.0 * pi);
    for (const auto& [edge, triangles] : edge_triangles) {
      ASSERT_EQ(triangles.size(), 2u);
      const Eigen::Vector3d n1 = triangle_normal(sphere, triangles[0]);
      const Eigen::Vector3d n2 = triangle_normal(sphere, triangles[1]);
      const double beta = std::atan2(n1.cross(n2).norm(), n1.dot(n2));
      cone(edge.first) -= beta;
      cone(edge.second) -= beta;
    }
    const Eigen::VectorXd row_sums = omega.rowwise().sum();
    EXPECT_LT((row_sums + cone).cwiseAbs().maxCoeff(), 1e-11) << "level " << level;
    const double defect = (row_sums.array() + 2.0 * pi).abs().maxCoeff();
    std::printf("BemSolidAngle level %d (%ld vertices): max |row sum + 2pi| = %.3e\n", level,
                static_cast<long>(sphere.vertices.rows()), defect);
    EXPECT_LT(defect, previous_defect);
    previous_defect = defect;
  }
}

TEST(BemSolidAngle, SystemMatrixAnnihilatesConstantsAndIsThreadCountIndependent) {
  // A·1 = 0 by construction of the diagonal (rounding: V terms of size ≤ 1); the assembly sums
  // each row in triangle order on one thread, so 1 and 2 threads agree bitwise.
  const TriangleMesh sphere = icosphere(3, radius_mm);
  const Eigen::MatrixXd one_thread = bem_solid_angle_matrix(sphere, 1);
  const Eigen::MatrixXd two_threads = bem_solid_angle_matrix(sphere, 2);
  EXPECT_TRUE(one_thread == two_threads);
  const Eigen::MatrixXd system = bem_system_matrix(sphere, 2);
  EXPECT_LT((system * Eigen::VectorXd::Ones(system.cols())).cwiseAbs().maxCoeff(), 1e-13);
  // The diagonal is the polyhedral jump coefficient (twice Ω_cone/4π), Ω_cone = −Σ_j Ω_ij, not
  // the smooth-point 1: on this mesh the cone deficit 2π − Ω_cone is O(h), up to 0.56 sr.
  const Eigen::VectorXd cone = -one_thread.rowwise().sum();
  EXPECT_LT((system.diagonal() - cone / (2.0 * pi)).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LT(system.diagonal().maxCoeff(), 1.0);
}

TEST(BemSolver, DeflationMatchesLeastSquaresOfTheSingularSystem) {
  // Reference: the minimum-norm least-squares solution of the undeflated A φ = b by complete
  // orthogonal decomposition. For a consistent b = A x it is x − mean(x), and so must the
  // deflated solve be (to rounding times the condition number, ~1e-12). For a dipole, b is
  // consistent only up to the discretisation error, so the two may differ — but by less than
  // either differs from the analytic sphere potential.
  const SphereModel& model = sphere_model(2);
  const Eigen::MatrixXd system = bem_system_matrix(model.mesh);
  const Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(system);
  EXPECT_EQ(cod.rank(), system.rows() - 1);

  const unsigned seed = 7411;
  std::printf("BemSolver deflation seed %u\n", seed);
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss;
  Eigen::VectorXd x(system.rows());
  for (Eigen::Index i = 0; i < x.size(); ++i) x(i) = gauss(rng) + 3.0;
  const Eigen::VectorXd consistent = system * x;  // = 2 φ∞ for φ∞ = consistent/2
  const Eigen::VectorXd deflated = model.solver->solve(Eigen::VectorXd(consistent / 2.0));
  const Eigen::VectorXd least_squares = cod.solve(consistent);
  EXPECT_LT(relative_l2(deflated, zero_mean(x)), 1e-12);
  EXPECT_LT(relative_l2(least_squares, zero_mean(x)), 1e-12);
  EXPECT_LT(std::abs(deflated.mean()), 1e-14 * deflated.norm());

  const Eigen::Vector3d r0 = 0.5 * radius_mm * oblique_direction();
  const Eigen::Vector3d p(0.3, -0.8, 0.5);
  const Eigen::VectorXd phi_inf = infinite_potential(model.mesh, r0, p);
  const Eigen::VectorXd bem = model.solver->solve(phi_inf);
  const Eigen::VectorXd ls = zero_mean(cod.solve(Eigen::VectorXd(2.0 * phi_inf)));
  const Eigen::VectorXd analytic = frank_at_vertices(model.mesh, Eigen::Vector3d::Zero(), radius_mm, r0, p);
  const double between = relative_l2(bem, ls);
  const double discretisation = relative_l2(bem, analytic);
  std::printf("BemSolver deflated vs least squares %.3e, vs analytic %.3e\n", between, discretisation);
  EXPECT_LT(between, discretisation);
}

TEST(BemSphere, ErrorBelowFivePercentAndFallingWithRefinement) {
  // Reference: Frank (1952), zero-mean referenced like the BEM. Relative L2 over the vertices.
  struct Case {
    double eccentricity;
    bool radial;
  };
  std::vector<Case> cases;
  for (double e : {0.0, 0.3, 0.5, 0.7}) {
    cases.push_back({e, true});
    cases.push_back({e, false});
  }
  const Eigen::Vector3d direction = oblique_direction();
  const Eigen::Vector3d tangent = direction.cross(Eigen::Vector3d::UnitZ()).normalized();
  const std::vector<int> levels = {2, 3, 4};
  std::map<std::pair<int, int>, double> error;  // (case, level)
  std::printf("| vertices | eccentricity | moment | relative L2 error |\n|---|---|---|---|\n");
  for (int level : levels) {
    const SphereModel& model = sphere_model(level);
    Eigen::MatrixXd rhs(model.mesh.vertices.rows(), static_cast<Eigen::Index>(cases.size()));
    for (std::size_t k = 0; k < cases.size(); ++k) {
      const Eigen::Vector3d r0 = cases[k].eccentricity * radius_mm * direction;
      const Eigen::Vector3d p = 2.5 * (cases[k].radial ? direction : tangent);
      rhs.col(static_cast<Eigen::Index>(k)) = infinite_potential(model.mesh, r0, p);
    }
    const Eigen::MatrixXd phi = model.solver->solve(rhs);
    for (std::size_t k = 0; k < cases.size(); ++k) {
      const Eigen::Vector3d r0 = cases[k].eccentricity * radius_mm * direction;
      const Eigen::Vector3d p = 2.5 * (cases[k].radial ? direction : tangent);
      const Eigen::VectorXd analytic = frank_at_vertices(model.mesh, Eigen::Vector3d::Zero(), radius_mm, r0, p);
      const double e = relative_l2(phi.col(static_cast<Eigen::Index>(k)), analytic);
      error[{static_cast<int>(k), level}] = e;
      std::printf("| %ld | %.1f | %s | %.4f |\n", static_cast<long>(model.mesh.vertices.rows()),
                  cases[k].eccentricity, cases[k].radial ? "radial" : "tangential", e);
    }
  }
  for (std::size_t k = 0; k < cases.size(); ++k) {
    const std::string name = std::to_string(cases[k].eccentricity) + (cases[k].radial ? " radial" : " tangential");
    const auto at = [&](int level) { return error.at({static_cast<int>(k), level}); };
    EXPECT_LT(at(3), at(2)) << name;
    EXPECT_LT(at(4), at(3)) << name;
    EXPECT_LT(at(4), 0.05) << name;
  }
}

TEST(BemSolver, TranslationInvariance) {
  // Moving sphere and dipole together changes nothing: solid angles and φ∞ depend on differences
  // only. Reference: the untranslated solve; tolerance from rounding of coordinates ~|shift|/R
  // larger than R times the system's modest condition number: 1e-10.
  const SphereModel& model = sphere_model(2);
  const Eigen::Vector3d shift(370.0, -125.0, 48.0);
  const TriangleMesh moved = icosphere(2, radius_mm, shift);
  const BemSolver moved_solver(moved, "moved sphere");
  const Eigen::Vector3d r0 = 0.6 * radius_mm * oblique_direction();
  const Eigen::Vector3d p(-0.7, 0.2, 1.3);
  const Eigen::VectorXd here = model.solver->solve(infinite_potential(model.mesh, r0, p));
  const Eigen::VectorXd there = moved_solver.solve(infinite_potential(moved, r0 + shift, p));
  EXPECT_LT(relative_l2(there, here), 1e-10);
}

TEST(BemSolver, LinearityAndManyRightHandSides) {
  // The solve is a fixed linear map: a combination of right-hand sides gives the combination of
  // solutions, and the matrix solve equals column-by-column solves (rounding level).
  const SphereModel& model = sphere_model(2);
  const Eigen::Vector3d r1 = 0.4 * radius_mm * oblique_direction();
  const Eigen::Vector3d r2 = -0.55 * radius_mm * Eigen::Vector3d(0.2, -0.9, 0.4).normalized();
  const Eigen::VectorXd b1 = infinite_potential(model.mesh, r1, Eigen::Vector3d(1.0, 0.5, -0.2));
  const Eigen::VectorXd b2 = infinite_potential(model.mesh, r2, Eigen::Vector3d(-0.3, 0.8, 0.6));
  const double alpha = 1.7;
  const double beta = -0.45;
  const Eigen::VectorXd phi1 = model.solver->solve(b1);
  const Eigen::VectorXd phi2 = model.solver->solve(b2);
  const Eigen::VectorXd combined = model.solver->solve(Eigen::VectorXd(alpha * b1 + beta * b2));
  EXPECT_LT(relative_l2(combined, alpha * phi1 + beta * phi2), 1e-12);
  Eigen::MatrixXd both(b1.size(), 2);
  both << b1, b2;
  const Eigen::MatrixXd phi = model.solver->solve(both);
  EXPECT_LT(relative_l2(phi.col(0), phi1), 1e-14);
  EXPECT_LT(relative_l2(phi.col(1), phi2), 1e-14);
  EXPECT_EQ(model.solver->size(), model.mesh.vertices.rows());
}

TEST(BemSolver, DoublingTheSphereQuartersThePotential) {
  // A sphere of radius 2R with the dipole at 2 r0 and the same moment: solid angles are scale
  // free and φ∞ ∝ 1/distance², so φ_2R(2x) = φ_R(x)/4 (rounding level). The analytic formula
  // scales the same way, which also checks the reference.
  const SphereModel& model = sphere_model(2);
  const TriangleMesh doubled = icosphere(2, 2.0 * radius_mm);
  const BemSolver doubled_solver(doubled, "doubled sphere");
  const Eigen::Vector3d r0 = 0.45 * radius_mm * oblique_direction();
  const Eigen::Vector3d p(0.9, 0.1, -0.4);
  const Eigen::VectorXd small = model.solver->solve(infinite_potential(model.mesh, r0, p));
  const Eigen::VectorXd large = doubled_solver.solve(infinite_potential(doubled, 2.0 * r0, p));
  EXPECT_LT(relative_l2(large, small / 4.0), 1e-12);
  const Eigen::VectorXd analytic_small = frank_at_vertices(model.mesh, Eigen::Vector3d::Zero(), radius_mm, r0, p);
  const Eigen::VectorXd analytic_large =
      frank_at_vertices(doubled, Eigen::Vector3d::Zero(), 2.0 * radius_mm, 2.0 * r0, p);
  EXPECT_LT(relative_l2(analytic_large, analytic_small / 4.0), 1e-13);
}

TEST(BemSolver, RejectsOpenInwardAndMismatchedInput) {
  const TriangleMesh sphere = icosphere(1, radius_mm);
  TriangleMesh open = sphere;
  open.triangles.conservativeResize(open.triangles.rows() - 1, 3);
  test::expect_error<InputError>([&] { BemSolver solver(open, "open_torso.obj"); }, {"open_torso.obj"});
  test::expect_error<InputError>([&] { BemSolver solver(open, "open_torso.obj"); }, {"boundary edges"});

  TriangleMesh flipped = sphere;
  flipped.triangles.col(1).swap(flipped.triangles.col(2));
  test::expect_error<InputError>([&] { BemSolver solver(flipped, "flipped_torso.ply"); }, {"flipped_torso.ply"});
  test::expect_error<InputError>([&] { BemSolver solver(flipped, "flipped_torso.ply"); }, {"inward"});

  const BemSolver solver(sphere, "sphere");
  const Eigen::VectorXd too_long = Eigen::VectorXd::Ones(sphere.vertices.rows() + 1);
  test::expect_error<InputError>([&] { solver.solve(too_long); }, {"sphere"});
}

}  // namespace
}  // namespace cardiobo

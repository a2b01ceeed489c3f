// Tests of include/cardiobo/forward/meshfree.hpp: MLS shape functions (partition of unity, linear
// reproduction, gradients against finite differences), the background quadrature (exact cover of
// a box, Gauss exactness), and the assembled EFG operators (symmetry, K·1 = 0, PSD, the energy of
// linear fields, anisotropy, the gradient operator, the patch test, determinism across threads).
// Every cloud is a jittered lattice built here, so the references are analytic: a linear field
// u = a·x has ∇u = a, and ∫_box ∇uᵀ D ∇u = aᵀ D a · volume.

#include <gtest/gtest.h>
#include <omp.h>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "cardiobo/support/error.hpp"
#include "cardiobo/forward/meshfree.hpp"

namespace cardiobo {
namespace {

/// A jittered lattice of nx×ny×nz nodes with spacing h in the box [0, (n−1)h] per axis.
/// Every coordinate is jittered uniformly in ±jitter·h, except the normal coordinate of nodes on
/// a box face, which stays on the face: the nodes' bounding box is then the box itself, so the
/// background grid (padded by half a cell) puts the faces at cell centres (see CoversTheBox).
struct Cloud {
  Points nodes;
  Eigen::Vector3d hi;  ///< the box is [0, hi]
  double h = 1.0;
  double volume() const { return hi.prod(); }
  bool inside(const Eigen::Vector3d& x) const { return (x.array() >= 0.0).all() && (x.array() <= hi.array()).all(); }
  std::function<bool(const Eigen::Vector3d&)> predicate() const {
    const Eigen::Vector3d top = hi;
    return [top](const Eigen::Vector3d& x) { return (x.array() >= 0.0).all() && (x.array() <= top.array()).all(); };
  }
};

Cloud make_cloud(int nx, int ny, int nz, double h, double jitter, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-jitter * h, jitter * h);
  Cloud c;
  c.h = h;
  c.hi = Eigen::Vector3d((nx - 1) * h, (ny - 1) * h, (nz - 1) * h);
  const int n[3] = {nx, ny, nz};
  c.nodes.resize(static_cast<long>(nx) * ny * nz, 3);
  long row = 0;
  for (int k = 0; k < nz; ++k) {
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i, ++row) {
        const int index[3] = {i, j, k};
        for (int d = 0; d < 3; ++d) {
          const bool on_face = index[d] == 0 || index[d] == n[d] - 1;
          c.nodes(row, d) = index[d] * h + (on_face ? 0.0 : u(rng));
        }
      }
    }
  }
  return c;
}

Points random_fibres(long n, std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Points f(n, 3);
  for (long i = 0; i < n; ++i) {
    Eigen::Vector3d v(g(rng), g(rng), g(rng));
    f.row(i) = v.normalized().transpose();
  }
  return f;
}

Eigen::Vector3d random_point(const Cloud& c, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  return Eigen::Vector3d(u(rng), u(rng), u(rng)).cwiseProduct(c.hi);
}

std::uint64_t announce_seed(std::uint64_t seed) {
  std::printf("[ seed     ] %llu\n", static_cast<unsigned long long>(seed));
  return seed;
}

double max_abs(const SparseMatrixRM& m) {
  double v = 0.0;
  for (long i = 0; i < m.outerSize(); ++i) {
    for (SparseMatrixRM::InnerIterator it(m, i); it; ++it) v = std::max(v, std::abs(it.value()));
  }
  return v;
}

/// Nodal values of u(x) = a·x + b.
Eigen::VectorXd linear_field(const Points& nodes, const Eigen::Vector3d& a, double b) {
  return (nodes * a).array() + b;
}

// ---- shape functions ------------------------------------------------------------------------

// Reference: MLS with a linear basis reproduces constants and linear fields exactly, and so do
// its derivatives (Belytschko et al. 1994): Σφ_j = 1, Σφ_j x_j = x, Σ∇φ_j = 0, Σ x_j ∇φ_jᵀ = I.
// Tolerance 1e-10: each sum has ~30–70 O(1) terms and A is well conditioned on this lattice, so
// rounding gives ~1e-14; 1e-10 leaves room without hiding an O(h) consistency error.
TEST(MeshfreeShape, PartitionOfUnityAndLinearReproduction) {
  std::mt19937_64 rng(announce_seed(20240611));
  const Cloud cloud = make_cloud(8, 6, 5, 1.0, 0.2, rng);
  for (double factor : {2.0, 2.5}) {
    const MlsBasis basis(cloud.nodes, factor * cloud.h);
    for (int trial = 0; trial < 300; ++trial) {
      const Eigen::Vector3d x = random_point(cloud, rng);
      const ShapeFunctions sf = basis.evaluate(x);
      ASSERT_EQ(sf.nodes.size(), sf.values.size());
      ASSERT_EQ(sf.nodes.size(), sf.gradients.size());
      double sum = 0.0;
      Eigen::Vector3d first = Eigen::Vector3d::Zero(), grad_sum = Eigen::Vector3d::Zero();
      Eigen::Matrix3d grad_first = Eigen::Matrix3d::Zero();
      for (std::size_t j = 0; j < sf.nodes.size(); ++j) {
        const Eigen::Vector3d xj = cloud.nodes.row(sf.nodes[j]).transpose();
        EXPECT_LT((xj - x).norm(), basis.support_radius());
        sum += sf.values[j];
        first += sf.values[j] * xj;
        grad_sum += sf.gradients[j];
        grad_first += xj * sf.gradients[j].transpose();
      }
      EXPECT_NEAR(sum, 1.0, 1e-10) << "at " << x.transpose();
      EXPECT_LT((first - x).norm(), 1e-10 * (1.0 + x.norm())) << "at " << x.transpose();
      EXPECT_LT(grad_sum.norm(), 1e-10) << "at " << x.transpose();
      EXPECT_LT((grad_first - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-10) << "at " << x.transpose();
    }
  }
}

// Reference: central differences (φ(x + δe_k) − φ(x − δe_k))/2δ with δ = 1e-5 mm. φ is C² (the
// cubic spline's w, w′, w″ vanish at s = 1), so the truncation error is δ²/6·|φ‴| ~ 1e-11/mm and
// the cancellation error ε/δ ~ 1e-11; 1e-6 relative to the largest |∇φ_j| at the point is safe.
TEST(MeshfreeShape, GradientsMatchCentralDifferences) {
  std::mt19937_64 rng(announce_seed(977));
  const Cloud cloud = make_cloud(8, 6, 5, 1.0, 0.2, rng);
  const double step = 1e-5;
  for (double factor : {2.0, 2.5}) {
    const MlsBasis basis(cloud.nodes, factor * cloud.h);
    for (int trial = 0; trial < 100; ++trial) {
      const Eigen::Vector3d x = random_point(cloud, rng);
      const ShapeFunctions sf = basis.evaluate(x);
      std::map<std::int32_t, Eigen::Vector3d> fd;
      for (int k = 0; k < 3; ++k) {
        const ShapeFunctions plus = basis.evaluate(x + step * Eigen::Vector3d::Unit(k));
        const ShapeFunctions minus = basis.evaluate(x - step * Eigen::Vector3d::Unit(k));
        for (std::size_t j = 0; j < plus.nodes.size(); ++j) {
          fd.try_emplace(plus.nodes[j], Eigen::Vector3d::Zero()).first->second(k) += plus.values[j] / (2 * step);
        }
        for (std::size_t j = 0; j < minus.nodes.size(); ++j) {
          fd.try_emplace(minus.nodes[j], Eigen::Vector3d::Zero()).first->second(k) -= minus.values[j] / (2 * step);
        }
      }
      double scale = 0.0;
      std::map<std::int32_t, Eigen::Vector3d> analytic;
      for (std::size_t j = 0; j < sf.nodes.size(); ++j) {
        analytic[sf.nodes[j]] = sf.gradients[j];
        scale = std::max(scale, sf.gradients[j].cwiseAbs().maxCoeff());
      }
      ASSERT_GT(scale, 0.0);
      for (const auto& [node, g] : fd) {
        const auto found = analytic.find(node);
        const Eigen::Vector3d exact = found == analytic.end() ? Eigen::Vector3d::Zero() : found->second;
        EXPECT_LT((exact - g).cwiseAbs().maxCoeff(), 1e-6 * scale) << "node " << node << " at " << x.transpose();
      }
    }
  }
}

// ---- quadrature -----------------------------------------------------------------------------

// Reference: the box volume. The nodes' bounding box is the box, so its faces lie at the centres
// of the half-cell-padded grid's boundary cells; an even Gauss rule is symmetric about the cell
// centre, puts no point on it and gives each half exactly half the weight, so the kept weights sum
// to the volume up to rounding (1e-12 relative; with c = 1 mm every weight is a power of two).
TEST(MeshfreeQuadrature, CoversTheBox) {
  std::mt19937_64 rng(announce_seed(31337));
  const Cloud cloud = make_cloud(8, 6, 5, 1.0, 0.2, rng);
  for (int per_axis : {2, 4}) {
    const Quadrature q = background_quadrature(cloud.nodes, cloud.h, per_axis, cloud.predicate());
    ASSERT_EQ(static_cast<long>(q.weights.size()), q.points.rows());
    double total = 0.0;
    for (long i = 0; i < q.points.rows(); ++i) {
      EXPECT_TRUE(cloud.inside(q.points.row(i).transpose()));
      EXPECT_GT(q.weights[static_cast<std::size_t>(i)], 0.0);
      total += q.weights[static_cast<std::size_t>(i)];
    }
    // 8×6×5 cells, of which 7×5×4 whole cells' worth lies in the box.
    EXPECT_EQ(q.points.rows(), 7L * 5 * 4 * per_axis * per_axis * per_axis);
    EXPECT_NEAR(total, cloud.volume(), 1e-12 * cloud.volume()) << per_axis << " points per axis";
  }
}

// Reference: an n-point Gauss–Legendre rule integrates polynomials of degree 2n − 1 exactly. With
// inside ≡ true the rule covers the padded grid [lo, lo + N c]³, where the monomial x^a y^b z^c
// integrates to Π (t₁^{p+1} − t₀^{p+1})/(p + 1). Tolerance 1e-12 relative: sums of ~10⁴ positive terms.
TEST(MeshfreeQuadrature, GaussRulesAreExactToTheirDegree) {
  std::mt19937_64 rng(announce_seed(4242));
  const Cloud cloud = make_cloud(5, 4, 3, 1.0, 0.2, rng);
  const double cell = 0.7;
  // Grid from min − c/2; the 5×4×3 box of side (4, 3, 2) needs ceil((L + c)/c) cells per axis.
  const Eigen::Vector3d lo = Eigen::Vector3d::Constant(-cell / 2);
  Eigen::Vector3d top;
  for (int k = 0; k < 3; ++k) top(k) = lo(k) + cell * std::ceil((cloud.hi(k) + cell) / cell);
  for (int n = 1; n <= 4; ++n) {
    const Quadrature q = background_quadrature(cloud.nodes, cell, n, [](const Eigen::Vector3d&) { return true; });
    const int degree = 2 * n - 1;
    for (int trial = 0; trial < 6; ++trial) {
      std::uniform_int_distribution<int> pick(0, degree);
      const int p[3] = {pick(rng), pick(rng), pick(rng)};
      double exact = 1.0, numeric = 0.0;
      for (int k = 0; k < 3; ++k) exact *= (std::pow(top(k), p[k] + 1) - std::pow(lo(k), p[k] + 1)) / (p[k] + 1);
      double magnitude = 0.0;
      for (long i = 0; i < q.points.rows(); ++i) {
        double term = q.weights[static_cast<std::size_t>(i)];
        for (int k = 0; k < 3; ++k) term *= std::pow(q.points(i, k), p[k]);
        numeric += term;
        magnitude += std::abs(term);
      }
      EXPECT_NEAR(numeric, exact, 1e-12 * magnitude) << n << " points, x^" << p[0] << " y^" << p[1] << " z^" << p[2];
    }
  }
  EXPECT_THROW(background_quadrature(cloud.nodes, cell, 5, [](const Eigen::Vector3d&) { return true; }), InputError);
  EXPECT_THROW(background_quadrature(cloud.nodes, -1.0, 2, [](const Eigen::Vector3d&) { return true; }), InputError);
}

// Reference: the definition (nearest node within the radius), checked by brute force; the
// predicate must keep working after the caller's array is gone.
TEST(MeshfreeQuadrature, NodeCloudDomainIsAUnionOfBalls) {
  std::mt19937_64 rng(announce_seed(555));
  const Cloud cloud = make_cloud(5, 4, 3, 1.0, 0.2, rng);
  std::function<bool(const Eigen::Vector3d&)> domain;
  {
    const Points copy = cloud.nodes;
    domain = node_cloud_domain(copy, 0.62 * cloud.h);
  }
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  for (int trial = 0; trial < 2000; ++trial) {
    const Eigen::Vector3d x(u(rng) + 2.0, u(rng) * 1.5 + 1.5, u(rng) + 1.0);
    const double nearest = (cloud.nodes.rowwise() - x.transpose()).rowwise().norm().minCoeff();
    if (std::abs(nearest - 0.62) < 1e-9) continue;
    EXPECT_EQ(domain(x), nearest <= 0.62) << x.transpose();
  }
}

// ---- assembly -------------------------------------------------------------------------------

struct Assembled {
  Cloud cloud;
  Points fibres;
  MeshfreeOperators ops;
};

Assembled assemble_box(std::uint64_t seed, int nx, int ny, int nz, double factor, const Conductivity& sigma,
                       const Points* fixed_fibres = nullptr, int per_axis = 2, bool with_gradient = true) {
  std::mt19937_64 rng(seed);
  Assembled a;
  a.cloud = make_cloud(nx, ny, nz, 1.0, 0.2, rng);
  a.fibres = fixed_fibres ? *fixed_fibres : random_fibres(a.cloud.nodes.rows(), rng);
  const MlsBasis basis(a.cloud.nodes, factor * a.cloud.h);
  const Quadrature q = background_quadrature(a.cloud.nodes, a.cloud.h, per_axis, a.cloud.predicate());
  a.ops = assemble_meshfree(a.cloud.nodes, a.fibres, sigma, basis, q, with_gradient);
  return a;
}

bool bitwise_equal(const SparseMatrixRM& x, const SparseMatrixRM& y) {
  if (x.rows() != y.rows() || x.cols() != y.cols() || x.nonZeros() != y.nonZeros()) return false;
  return std::equal(x.outerIndexPtr(), x.outerIndexPtr() + x.outerSize() + 1, y.outerIndexPtr()) &&
         std::equal(x.innerIndexPtr(), x.innerIndexPtr() + x.nonZeros(), y.innerIndexPtr()) &&
         std::equal(x.valuePtr(), x.valuePtr() + x.nonZeros(), y.valuePtr());
}

// References: K = Σ_q w_q Bᵀ D B with D symmetric positive definite is symmetric and PSD; K·1 = 0
// because Σ_j∇φ_j = 0. Symmetry is exact by construction (K_ij and K_ji add the same bitwise-
// symmetric terms in the same order), which the test confirms; the brief's bound 1e-12‖K‖_max is
// checked too. K·1: ~100 terms of size ‖K‖ per row, so 1e-12 relative is ~100× rounding.
// PSD: dense eigenvalues are accurate to ~N ε ‖K‖ ≈ 1e-13 ‖K‖; the bound is −1e-10 ‖K‖.
TEST(MeshfreeAssembly, StiffnessIsSymmetricPsdWithZeroRowSums) {
  const std::uint64_t seed = announce_seed(8675309);
  const Conductivity sigma{1.3, 0.3};
  const Assembled a = assemble_box(seed, 8, 6, 5, 2.0, sigma);
  const SparseMatrixRM& K = a.ops.stiffness;
  const long n = a.cloud.nodes.rows();
  ASSERT_EQ(K.rows(), n);
  ASSERT_EQ(K.cols(), n);
  const double k_max = max_abs(K);
  ASSERT_GT(k_max, 0.0);

  const Eigen::MatrixXd dense = Eigen::MatrixXd(K);
  const double asymmetry = (dense - dense.transpose()).cwiseAbs().maxCoeff();
  std::printf("[ K        ] ‖K − Kᵀ‖_max = %.3e (‖K‖_max = %.3e)\n", asymmetry, k_max);
  EXPECT_LE(asymmetry, 1e-12 * k_max);
  EXPECT_EQ(asymmetry, 0.0) << "symmetry is exact by construction";

  const Eigen::VectorXd row_sums = K * Eigen::VectorXd::Ones(n);
  EXPECT_LT(row_sums.cwiseAbs().maxCoeff(), 1e-12 * k_max);

  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(dense, Eigen::EigenvaluesOnly);
  const double norm2 = eig.eigenvalues().cwiseAbs().maxCoeff();
  std::printf("[ K        ] eigenvalues: min %.3e, second %.3e, max %.3e\n", eig.eigenvalues()(0),
              eig.eigenvalues()(1), eig.eigenvalues()(n - 1));
  EXPECT_GE(eig.eigenvalues()(0), -1e-10 * norm2);
  // Only the constants are in the kernel: the second eigenvalue is clearly positive.
  EXPECT_GT(eig.eigenvalues()(1), 1e-6 * norm2);
}

// Reference: ∫_box ∇uᵀ D ∇u dV = d |a|² V for u = a·x + b and isotropic D = d I. MLS reproduces
// ∇u = a exactly at every quadrature point, so uᵀKu = Σ_q w_q d |a|² = d |a|² Σ_q w_q, and Σ_q w_q
// is V to rounding (CoversTheBox): the figures agree to rounding, not merely to quadrature
// accuracy (1e-10 relative). Likewise Σ_i M_i = Σ_q w_q Σ_i φ_i = V.
TEST(MeshfreeAssembly, EnergyOfLinearFieldsAndMass) {
  const std::uint64_t seed = announce_seed(1618);
  const double d = 0.7;
  for (double factor : {2.0, 2.5}) {
    const Assembled a = assemble_box(seed, 8, 6, 5, factor, Conductivity{d, d});
    const double volume = a.cloud.volume();
    double weights = 0.0;
    for (double w : a.ops.quadrature.weights) weights += w;
    EXPECT_NEAR(weights, volume, 1e-12 * volume);
    EXPECT_NEAR(a.ops.lumped_mass.sum(), volume, 1e-10 * volume);
    EXPECT_GT(a.ops.lumped_mass.minCoeff(), 0.0);
    std::mt19937_64 rng(seed + 1);
    std::normal_distribution<double> g(0.0, 1.0);
    for (int trial = 0; trial < 3; ++trial) {
      const Eigen::Vector3d grad(g(rng), g(rng), g(rng));
      const Eigen::VectorXd u = linear_field(a.cloud.nodes, grad, g(rng));
      const double energy = u.dot(a.ops.stiffness * u);
      const double exact = d * grad.squaredNorm() * volume;
      EXPECT_NEAR(energy, exact, 1e-10 * exact) << "support factor " << factor;
    }
  }
}

// Reference: with every fibre along ±x (random signs: the interpolation must be sign-free),
// D = diag(d_l, d_t, d_t) everywhere, so uᵀKu = d_l V for u = x and d_t V for u = y or z
// (1e-10 relative, by the argument of EnergyOfLinearFieldsAndMass).
TEST(MeshfreeAssembly, AnisotropyFollowsTheFibres) {
  const std::uint64_t seed = announce_seed(2718);
  std::mt19937_64 rng(seed + 7);
  std::bernoulli_distribution flip(0.5);
  Points fibres(8 * 6 * 5, 3);
  for (long i = 0; i < fibres.rows(); ++i) fibres.row(i) << (flip(rng) ? 1.0 : -1.0) * 1.0, 0.0, 0.0;
  const Conductivity sigma{1.2, 0.3};
  const Assembled a = assemble_box(seed, 8, 6, 5, 2.0, sigma, &fibres);
  const double volume = a.cloud.volume();
  const double expected[3] = {sigma.longitudinal * volume, sigma.transverse * volume, sigma.transverse * volume};
  for (int k = 0; k < 3; ++k) {
    const Eigen::VectorXd u = linear_field(a.cloud.nodes, Eigen::Vector3d::Unit(k), 0.5);
    EXPECT_NEAR(u.dot(a.ops.stiffness * u), expected[k], 1e-10 * expected[k]) << "u = x_" << k;
  }
  const Eigen::VectorXd u = linear_field(a.cloud.nodes, Eigen::Vector3d(1.0, 2.0, 0.0), 0.0);
  const double mixed = (sigma.longitudinal * 1.0 + sigma.transverse * 4.0) * volume;
  EXPECT_NEAR(u.dot(a.ops.stiffness * u), mixed, 1e-10 * mixed);
  ASSERT_EQ(a.ops.quadrature_fibres.rows(), a.ops.quadrature.points.rows());
  for (long q = 0; q < a.ops.quadrature_fibres.rows(); ++q) {
    EXPECT_LT((a.ops.quadrature_fibres.row(q) - Eigen::RowVector3d(1, 0, 0)).norm(), 1e-12) << "point " << q;
  }
}

// Reference: ∇u = a for u = a·x + b, reproduced exactly by MLS (1e-10 absolute on |a| ~ 1/mm:
// each row sums ~30–70 products of O(1) gradients and O(10) nodal values).
TEST(MeshfreeAssembly, GradientOperatorReproducesLinearFields) {
  const std::uint64_t seed = announce_seed(3141);
  const Assembled a = assemble_box(seed, 8, 6, 5, 2.5, Conductivity{});
  const long q = a.ops.quadrature.points.rows();
  ASSERT_EQ(a.ops.gradient.rows(), 3 * q);
  ASSERT_EQ(a.ops.gradient.cols(), a.cloud.nodes.rows());
  std::mt19937_64 rng(seed + 3);
  std::normal_distribution<double> g(0.0, 1.0);
  const Eigen::Vector3d grad(g(rng), g(rng), g(rng));
  const Eigen::VectorXd u = linear_field(a.cloud.nodes, grad, 3.0);
  const Eigen::VectorXd gu = a.ops.gradient * u;
  for (long i = 0; i < q; ++i) {
    EXPECT_LT((gu.segment<3>(3 * i) - grad).cwiseAbs().maxCoeff(), 1e-10) << "point " << i;
  }
}

// Reference: the EFG patch test. For u linear and D uniform, (K u)_i = Σ_q w_q ∇φ_i(x_q)ᵀ D a,
// since ∇u_h = a exactly; for a node whose support lies inside the box, ∫∇φ_i = ∮φ_i n = 0.
// (1) K's residual must equal the directly computed Σ_q w_q ∇φ_iᵀ D a to rounding (1e-10 relative
//     to ‖K‖‖u‖): the assembly adds no error of its own.
// (2) Σ_q w_q ∇φ_i(x_q) itself is a Gauss-quadrature error of a rational, piecewise function
//     across cells not aligned with the supports, which is not zero to rounding (Dolbow &
//     Belytschko 1999, "Numerical integration of the Galerkin weak form in meshfree methods").
//     It is printed for 2 and 4 points per axis and must shrink as the rule is refined.
TEST(MeshfreeAssembly, PatchTestAtInteriorNodes) {
  const std::uint64_t seed = announce_seed(1729);
  const Conductivity sigma{1.0, 0.25};
  std::mt19937_64 rng(seed);
  const Cloud cloud = make_cloud(11, 10, 9, 1.0, 0.2, rng);
  Points fibres(cloud.nodes.rows(), 3);
  const Eigen::Vector3d f = Eigen::Vector3d(1.0, 2.0, 2.0) / 3.0;
  for (long i = 0; i < fibres.rows(); ++i) fibres.row(i) = f.transpose();
  const Eigen::Matrix3d D = sigma.transverse * Eigen::Matrix3d::Identity() +
                            (sigma.longitudinal - sigma.transverse) * f * f.transpose();
  const Eigen::Vector3d grad(0.8, -0.5, 0.3);
  const Eigen::VectorXd u = linear_field(cloud.nodes, grad, 1.0);
  const double factor = 2.0;
  const MlsBasis basis(cloud.nodes, factor * cloud.h);
  const double r = basis.support_radius();
  std::vector<long> interior;
  for (long i = 0; i < cloud.nodes.rows(); ++i) {
    const Eigen::Vector3d x = cloud.nodes.row(i).transpose();
    if ((x.array() >= r).all() && (x.array() <= cloud.hi.array() - r).all()) interior.push_back(i);
  }
  ASSERT_GE(interior.size(), 20u);
  std::vector<double> defects;
  for (int per_axis : {2, 4}) {
    const Quadrature q = background_quadrature(cloud.nodes, cloud.h, per_axis, cloud.predicate());
    const MeshfreeOperators ops = assemble_meshfree(cloud.nodes, fibres, sigma, basis, q);
    const double scale = max_abs(ops.stiffness) * u.cwiseAbs().maxCoeff();
    // Σ_q w_q ∇φ_i(x_q) for every node, straight from the basis.
    Points integral = Points::Zero(cloud.nodes.rows(), 3);
    for (long p = 0; p < q.points.rows(); ++p) {
      const ShapeFunctions sf = basis.evaluate(q.points.row(p).transpose());
      for (std::size_t j = 0; j < sf.nodes.size(); ++j) {
        integral.row(sf.nodes[j]) += q.weights[static_cast<std::size_t>(p)] * sf.gradients[j].transpose();
      }
    }
    const Eigen::VectorXd residual = ops.stiffness * u;
    double worst = 0.0;
    for (long i : interior) {
      const double predicted = integral.row(i).dot(D * grad);
      EXPECT_NEAR(residual(i), predicted, 1e-10 * scale) << "node " << i;
      worst = std::max(worst, std::abs(residual(i)) / scale);
    }
    std::printf("[ patch    ] %d Gauss points per axis: max_i |(K u)_i| / (‖K‖_max ‖u‖_max) = %.3e over %zu interior nodes\n",
                per_axis, worst, interior.size());
    defects.push_back(worst);
  }
  EXPECT_LT(defects[1], defects[0]);
}

// Reference: the same assembly with 1 and 2 OpenMP threads must give bitwise-identical K, M and
// gradient operator (rows are summed over quadrature points in one fixed order).
TEST(MeshfreeAssembly, DeterministicAcrossThreadCounts) {
  const std::uint64_t seed = announce_seed(99991);
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  const Assembled one = assemble_box(seed, 8, 6, 5, 2.5, Conductivity{1.0, 0.25});
  omp_set_num_threads(2);
  const Assembled two = assemble_box(seed, 8, 6, 5, 2.5, Conductivity{1.0, 0.25});
  omp_set_num_threads(saved);
  EXPECT_TRUE(bitwise_equal(one.ops.stiffness, two.ops.stiffness));
  EXPECT_TRUE(bitwise_equal(one.ops.gradient, two.ops.gradient));
  EXPECT_TRUE((one.ops.lumped_mass.array() == two.ops.lumped_mass.array()).all());
  EXPECT_TRUE((one.ops.quadrature_fibres.array() == two.ops.quadrature_fibres.array()).all());
}

// Reference: the assembly with the gradient operator. Skipping it (what the simulation alone
// asks for) must leave K, M and the fibres bitwise as they were, and no gradient operator.
TEST(MeshfreeAssembly, WithoutTheGradientOperatorTheRestIsUnchanged) {
  const std::uint64_t seed = announce_seed(271828);
  const Assembled with = assemble_box(seed, 8, 6, 5, 2.5, Conductivity{1.0, 0.25});
  const Assembled without = assemble_box(seed, 8, 6, 5, 2.5, Conductivity{1.0, 0.25}, nullptr, 2, false);
  ASSERT_GT(with.ops.gradient.nonZeros(), 0);
  EXPECT_EQ(without.ops.gradient.rows(), 0);
  EXPECT_EQ(without.ops.gradient.nonZeros(), 0);
  EXPECT_TRUE(bitwise_equal(with.ops.stiffness, without.ops.stiffness));
  EXPECT_TRUE((with.ops.lumped_mass.array() == without.ops.lumped_mass.array()).all());
  EXPECT_TRUE((with.ops.quadrature_fibres.array() == without.ops.quadrature_fibres.array()).all());
}

// Reference: the definition A = −M⁻¹K, row by row; and A·1 = 0 from K·1 = 0. Also reports the
// stencil width (non-zeros per row of K) at support factors 2.0 and 2.5 (docs/simulation.md).
TEST(MeshfreeAssembly, DiffusionOperatorAndStencilWidth) {
  const std::uint64_t seed = announce_seed(6174);
  for (double factor : {2.0, 2.5}) {
    const Assembled a = assemble_box(seed, 8, 6, 5, factor, Conductivity{1.0, 0.25});
    const SparseMatrixRM& K = a.ops.stiffness;
    const SparseMatrixRM A = diffusion_operator(a.ops);
    ASSERT_EQ(A.nonZeros(), K.nonZeros());
    const Eigen::MatrixXd dense_k = Eigen::MatrixXd(K), dense_a = Eigen::MatrixXd(A);
    for (long i = 0; i < K.rows(); ++i) {
      EXPECT_LT((dense_a.row(i) * -a.ops.lumped_mass(i) - dense_k.row(i)).cwiseAbs().maxCoeff(),
                1e-14 * dense_k.row(i).cwiseAbs().maxCoeff());
    }
    const double a_max = max_abs(A);
    EXPECT_LT((A * Eigen::VectorXd::Ones(A.cols())).cwiseAbs().maxCoeff(), 1e-12 * a_max);
    long min_row = K.cols(), max_row = 0;
    for (long i = 0; i < K.rows(); ++i) {
      const long nnz = K.outerIndexPtr()[i + 1] - K.outerIndexPtr()[i];
      min_row = std::min(min_row, nnz);
      max_row = std::max(max_row, nnz);
    }
    std::printf("[ stencil  ] support factor %.1f: %ld nodes, %.1f non-zeros per row of K (min %ld, max %ld), "
                "%.1f%% dense, %ld quadrature points\n",
                factor, static_cast<long>(K.rows()), static_cast<double>(K.nonZeros()) / K.rows(), min_row, max_row,
                100.0 * K.nonZeros() / (static_cast<double>(K.rows()) * K.cols()),
                static_cast<long>(a.ops.quadrature.points.rows()));
  }
}

// ---- bad input ------------------------------------------------------------------------------

// Reference: a support radius of half the spacing covers fewer than 4 nodes almost everywhere,
// and a flat cloud cannot support a 3D linear basis; both must say where and what to change.
TEST(MeshfreeErrors, SupportRadiusTooSmallNamesThePoint) {
  std::mt19937_64 rng(announce_seed(404));
  const Cloud cloud = make_cloud(6, 5, 4, 1.0, 0.2, rng);
  const MlsBasis basis(cloud.nodes, 0.5 * cloud.h);
  const Eigen::Vector3d x(2.5, 2.5, 1.5);
  try {
    basis.evaluate(x);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("meshfree: point (2.5000, 2.5000, 1.5000) mm"), std::string::npos) << message;
    EXPECT_NE(message.find("within the support radius 0.5 mm"), std::string::npos) << message;
    EXPECT_NE(message.find("increase meshfree.support_factor"), std::string::npos) << message;
  }
  const Quadrature q = background_quadrature(cloud.nodes, cloud.h, 2, cloud.predicate());
  const Points fibres = random_fibres(cloud.nodes.rows(), rng);
  EXPECT_THROW(assemble_meshfree(cloud.nodes, fibres, Conductivity{}, basis, q), InputError);

  // A single layer z = 0: every moment matrix is singular in z.
  Points flat(30, 3);
  for (long i = 0; i < 30; ++i) flat.row(i) << static_cast<double>(i % 6), static_cast<double>(i / 6), 0.0;
  const MlsBasis flat_basis(flat, 2.5);
  try {
    flat_basis.evaluate(Eigen::Vector3d(2.5, 2.0, 0.0));
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ill-conditioned"), std::string::npos) << e.what();
  }

  EXPECT_THROW(MlsBasis(cloud.nodes, 0.0), InputError);
  const MlsBasis good(cloud.nodes, 2.0);
  EXPECT_THROW(assemble_meshfree(cloud.nodes, Points(fibres.topRows(5)), Conductivity{}, good, q), InputError);
  EXPECT_THROW(assemble_meshfree(cloud.nodes, Points::Zero(cloud.nodes.rows(), 3), Conductivity{}, good, q),
               InputError);
}

}  // namespace
}  // namespace cardiobo

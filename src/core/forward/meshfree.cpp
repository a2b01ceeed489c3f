#include "cardiobo/forward/meshfree.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <exception>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "cardiobo/support/error.hpp"
#include "cardiobo/geometry/kdtree.hpp"
#include "cardiobo/support/progress.hpp"

namespace cardiobo {

namespace {

/// Moment matrices whose 2-norm reciprocal condition number λ_min/λ_max falls below this are
/// rejected (meshfree.hpp). The basis is scaled by r_s (see evaluate), so the figure does not
/// depend on the unit of length or on r_s itself, only on how the supports are arranged.
constexpr double min_reciprocal_condition = 1e-10;
/// Below this reciprocal condition number of the moment matrix the linear basis is replaced by the
/// constant one (see MlsBasis::evaluate); above it every linear field is reproduced exactly.
constexpr double kLinearBasisConditioning = 1e-4;

std::string point_text(const Eigen::Vector3d& x) {
  return fmt::format("({:.4f}, {:.4f}, {:.4f})", x.x(), x.y(), x.z());
}

/// Cubic spline weight and its derivative dw/ds (Belytschko, Lu & Gu 1994, eq. 10; Nguyen et al.
/// 2008, eq. 23): w(s) = 2/3 − 4s² + 4s³ for s ≤ 1/2, 4/3 − 4s + 4s² − 4s³/3 for 1/2 < s ≤ 1,
/// 0 beyond. w, w′ and w″ vanish at s = 1, so φ is C² across the support boundary.
std::pair<double, double> cubic_spline(double s) {
  if (s <= 0.5) return {2.0 / 3.0 - 4.0 * s * s + 4.0 * s * s * s, -8.0 * s + 12.0 * s * s};
  if (s < 1.0) {
    const double t = 1.0 - s;  // 4/3 − 4s + 4s² − 4s³/3 = (4/3)(1 − s)³, derivative −4(1 − s)²
    return {4.0 / 3.0 * t * t * t, -4.0 * t * t};
  }
  return {0.0, 0.0};
}

/// One support covering the evaluation point: node index, d = (x_j − x)/r_s and s = |d|.
struct Neighbour {
  std::int32_t node;
  Eigen::Vector3d d;
  double s;
};

/// Gauss–Legendre abscissae and weights on [−1, 1] (Abramowitz & Stegun 1964, table 25.4).
void gauss_legendre(int n, std::vector<double>& xi, std::vector<double>& wt) {
  switch (n) {
    case 1:
      xi = {0.0};
      wt = {2.0};
      break;
    case 2: {
      const double a = 1.0 / std::sqrt(3.0);
      xi = {-a, a};
      wt = {1.0, 1.0};
      break;
    }
    case 3: {
      const double a = std::sqrt(3.0 / 5.0);
      xi = {-a, 0.0, a};
      wt = {5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0};
      break;
    }
    case 4: {
      const double inner = std::sqrt(3.0 / 7.0 - 2.0 / 7.0 * std::sqrt(6.0 / 5.0));
      const double outer = std::sqrt(3.0 / 7.0 + 2.0 / 7.0 * std::sqrt(6.0 / 5.0));
      const double w_inner = (18.0 + std::sqrt(30.0)) / 36.0;
      const double w_outer = (18.0 - std::sqrt(30.0)) / 36.0;
      xi = {-outer, -inner, inner, outer};
      wt = {w_outer, w_inner, w_inner, w_outer};
      break;
    }
    default:
      throw InputError(fmt::format(
          "meshfree: background quadrature: {} Gauss points per axis requested; expected 1 to 4 "
          "(meshfree.quadrature_points)",
          n));
  }
}

/// What assembly keeps of one quadrature point: its supports, φ, ∇φ, and h_j = (w_q D)^{1/2} ∇φ_j
/// so that w_q ∇φ_iᵀ D ∇φ_j = h_i · h_j.
struct PointData {
  std::vector<std::int32_t> nodes;
  std::vector<double> gradients;  ///< 3 per support (only for the gradient operator)
  std::vector<double> scaled;     ///< h_j, 3 per support
  std::vector<double> shepard;    ///< W_j / Σ_k W_k, the positive partition of unity of the weights
};

/// A compressed row-major @p rows × @p cols matrix whose row r holds the entries
/// [@p row_start[r], row_start[r + 1]), written by @p fill(r, columns, values) in ascending column
/// order; rows are filled in parallel, straight into the matrix's own arrays.
template <class Fill>
SparseMatrixRM compressed_rows(long rows, long cols, const std::vector<std::size_t>& row_start, Fill&& fill) {
  SparseMatrixRM matrix(rows, cols);
  matrix.resizeNonZeros(static_cast<Eigen::Index>(row_start.back()));
  std::int32_t* outer = matrix.outerIndexPtr();
  for (long r = 0; r <= rows; ++r) outer[r] = static_cast<std::int32_t>(row_start[static_cast<std::size_t>(r)]);
#pragma omp parallel for schedule(static)
  for (long r = 0; r < rows; ++r) {
    const std::size_t at = row_start[static_cast<std::size_t>(r)];
    fill(r, matrix.innerIndexPtr() + at, matrix.valuePtr() + at);
  }
  return matrix;
}

}  // namespace

// ---- MLS basis ------------------------------------------------------------------------------

struct MlsBasis::Impl {
  KdTree tree;
  explicit Impl(const Points& nodes) : tree(nodes) {}
};

MlsBasis::MlsBasis(const Points& nodes, double support_radius_mm)
    : nodes_(&nodes), support_radius_(support_radius_mm) {
  if (!(std::isfinite(support_radius_mm) && support_radius_mm > 0.0)) {
    throw InputError(fmt::format("meshfree: support radius {} mm; expected a positive finite length",
                                 support_radius_mm));
  }
  if (nodes.rows() < 4) {
    throw InputError(fmt::format("meshfree: {} nodes; a linear MLS basis needs at least 4", nodes.rows()));
  }
  if (nodes.rows() > std::numeric_limits<std::int32_t>::max()) {
    throw InputError(fmt::format("meshfree: {} nodes exceed the 32-bit sparse index range", nodes.rows()));
  }
  for (long i = 0; i < nodes.rows(); ++i) {
    if (!nodes.row(i).allFinite()) {
      throw InputError(fmt::format("meshfree: node {} has non-finite coordinates", i));
    }
  }
  impl_ = std::make_unique<Impl>(nodes);
}

MlsBasis::~MlsBasis() = default;
MlsBasis::MlsBasis(MlsBasis&&) noexcept = default;
MlsBasis& MlsBasis::operator=(MlsBasis&&) noexcept = default;

ShapeFunctions MlsBasis::evaluate(const Eigen::Vector3d& x) const {
  if (!x.allFinite()) throw InputError("meshfree: evaluation point " + point_text(x) + " is not finite");
  const double r = support_radius_;
  const Points& nodes = *nodes_;

  std::vector<Neighbour> supports;
  for (const auto& [index, squared] : impl_->tree.within_radius(x, r)) {
    const double s = std::sqrt(squared) / r;
    if (s >= 1.0) continue;  // w(1) = 0: a node on the support boundary contributes nothing
    supports.push_back({static_cast<std::int32_t>(index), (nodes.row(index).transpose() - x) / r, s});
  }
  // Index order makes the output (and every sum over it) independent of the tree's tie-breaking.
  std::sort(supports.begin(), supports.end(),
            [](const Neighbour& a, const Neighbour& b) { return a.node < b.node; });
  const auto n = supports.size();
  if (n < 4) {
    throw InputError(fmt::format(
        "meshfree: point {} mm: only {} node{} within the support radius {:.4g} mm (a linear basis needs 4); "
        "increase meshfree.support_factor",
        point_text(x), n, n == 1 ? "" : "s", r));
  }

  // Basis p(x_j) = [1, (x_j − x)/r_s]: shifted to x (so p(x) = e₀) and scaled by r_s, which keeps
  // A's entries O(1) whatever the unit and the support size. It is a fixed invertible linear map
  // S of p = [1, x, y, z], and φ_j = p(x)ᵀ Ã⁻¹ p(x_j) w_j is invariant under such maps.
  std::vector<double> w(n);
  std::vector<Eigen::Vector3d> dw(n);  // ∂w_j/∂x; ∂s/∂x = (x − x_j)/(|x − x_j| r) = −d/(s r)
  std::vector<Eigen::Vector4d> p(n);
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
  std::array<Eigen::Matrix4d, 3> dA = {Eigen::Matrix4d::Zero(), Eigen::Matrix4d::Zero(),
                                       Eigen::Matrix4d::Zero()};
  for (std::size_t j = 0; j < n; ++j) {
    const auto& nb = supports[j];
    const auto [wj, dwds] = cubic_spline(nb.s);
    w[j] = wj;
    // w′(0) = 0, so the derivative is 0 (not 0/0) at a node that coincides with x.
    dw[j] = nb.s > 0.0 ? Eigen::Vector3d(-dwds / (nb.s * r) * nb.d) : Eigen::Vector3d::Zero();
    p[j] << 1.0, nb.d;
    const Eigen::Matrix4d ppT = p[j] * p[j].transpose();
    A += wj * ppT;
    for (int k = 0; k < 3; ++k) dA[k] += dw[j](k) * ppT;
  }

  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> spectrum(A, Eigen::EigenvaluesOnly);
  const double rcond = spectrum.eigenvalues()(0) / spectrum.eigenvalues()(3);
  if (!(rcond >= min_reciprocal_condition)) {
    throw InputError(fmt::format(
        "meshfree: point {} mm: the moment matrix of its {} supports (radius {:.4g} mm) is ill-conditioned "
        "(reciprocal condition number {:.2e} < {:.0e}: the nodes are nearly coplanar); increase "
        "meshfree.support_factor",
        point_text(x), n, r, rcond, min_reciprocal_condition));
  }
  ShapeFunctions out;
  out.nodes.resize(n);
  out.values.resize(n);
  out.gradients.resize(n);
  if (rcond < kLinearBasisConditioning) {
    // Nearly coplanar supports (a wall under about two spacings thick): the linear basis leaves the
    // normal derivative undetermined and its gradients grow without bound, which would make K and
    // ρ(A) explode. Drop to the constant basis there — Shepard functions ψ_j = w_j / Σ w_k, still a
    // partition of unity (K·1 = 0 holds), bounded, but reproducing constants only.
    double sum = 0.0;
    Eigen::Vector3d dsum = Eigen::Vector3d::Zero();
    for (std::size_t j = 0; j < n; ++j) sum += w[j], dsum += dw[j];
    for (std::size_t j = 0; j < n; ++j) {
      out.nodes[j] = supports[j].node;
      out.values[j] = w[j] / sum;
      out.gradients[j] = (dw[j] * sum - w[j] * dsum) / (sum * sum);
    }
    return out;
  }
  const Eigen::LLT<Eigen::Matrix4d> chol(A);

  // γ = A⁻¹ p(x) with p(x) = e₀. Differentiating φ_j = γᵀ p_j w_j in the unshifted basis (where
  // p_j is fixed and p(x) moves) and mapping by S at the current x gives (Belytschko et al. 1994,
  // eq. 14; Nguyen et al. 2008, eq. 41):
  //   A ∂_kγ = S ∂_k p(x) − ∂_kA γ = e_{k+1}/r − ∂_kA γ,   ∂_kA = Σ_j ∂_k w_j p_j p_jᵀ,
  //   ∂_kφ_j = ∂_kγᵀ p_j w_j + γᵀ p_j ∂_k w_j.
  // (In the shifted basis p(x) = e₀ is constant but p_j moves with x; the term e_{k+1}/r is what
  // that motion contributes, and dropping it is the usual mistake.)
  const Eigen::Vector4d gamma = chol.solve(Eigen::Vector4d::UnitX());
  std::array<Eigen::Vector4d, 3> dgamma;
  for (int k = 0; k < 3; ++k) {
    dgamma[k] = chol.solve(Eigen::Vector4d::Unit(k + 1) / r - dA[k] * gamma);
  }

  for (std::size_t j = 0; j < n; ++j) {
    const double gp = gamma.dot(p[j]);
    out.nodes[j] = supports[j].node;
    out.values[j] = gp * w[j];
    for (int k = 0; k < 3; ++k) out.gradients[j](k) = dgamma[k].dot(p[j]) * w[j] + gp * dw[j](k);
  }
  return out;
}

// ---- quadrature and domain ------------------------------------------------------------------

Quadrature background_quadrature(const Points& nodes, double cell_mm, int points_per_axis,
                                 const std::function<bool(const Eigen::Vector3d&)>& inside) {
  if (nodes.rows() == 0) throw InputError("meshfree: background quadrature: no nodes");
  if (!(std::isfinite(cell_mm) && cell_mm > 0.0)) {
    throw InputError(fmt::format(
        "meshfree: background quadrature: cell size {} mm; expected a positive finite length (meshfree.cell_factor)",
        cell_mm));
  }
  if (!inside) throw InputError("meshfree: background quadrature: no domain predicate");
  std::vector<double> xi, wt;
  gauss_legendre(points_per_axis, xi, wt);

  // Cells of side c from min − c/2, enough to reach max + c/2: nodes on the bounding box then sit
  // half a cell inside the grid. The 1e-9 keeps rounding in (extent + c)/c from adding an empty layer.
  const Eigen::Vector3d lo = nodes.colwise().minCoeff().transpose() - Eigen::Vector3d::Constant(cell_mm / 2);
  const Eigen::Vector3d extent = (nodes.colwise().maxCoeff() - nodes.colwise().minCoeff()).transpose();
  std::array<long, 3> cells{};
  for (int k = 0; k < 3; ++k) {
    cells[k] = std::max(1L, static_cast<long>(std::ceil((extent(k) + cell_mm) / cell_mm - 1e-9)));
  }
  const double total = static_cast<double>(cells[0]) * cells[1] * cells[2] * std::pow(points_per_axis, 3);
  if (total > 2e9) {
    throw InputError(fmt::format(
        "meshfree: background quadrature: {}×{}×{} cells of {} mm with {}³ points are too many; increase "
        "meshfree.cell_factor",
        cells[0], cells[1], cells[2], cell_mm, points_per_axis));
  }

  // Tensor-product Gauss rule on each cell: x = centre + (c/2) ξ, weight (c/2)³ w_a w_b w_c
  // (the product of the weights normalised to the unit interval, times the cell volume c³).
  const double half = cell_mm / 2;
  const double jacobian = half * half * half;
  std::vector<Eigen::Vector3d> kept;
  std::vector<double> weights;
  for (long iz = 0; iz < cells[2]; ++iz) {
    for (long iy = 0; iy < cells[1]; ++iy) {
      for (long ix = 0; ix < cells[0]; ++ix) {
        const Eigen::Vector3d centre = lo + cell_mm * Eigen::Vector3d(ix + 0.5, iy + 0.5, iz + 0.5);
        for (int c = 0; c < points_per_axis; ++c) {
          for (int b = 0; b < points_per_axis; ++b) {
            for (int a = 0; a < points_per_axis; ++a) {
              const Eigen::Vector3d x = centre + half * Eigen::Vector3d(xi[a], xi[b], xi[c]);
              if (!inside(x)) continue;
              kept.push_back(x);
              weights.push_back(jacobian * wt[a] * wt[b] * wt[c]);
            }
          }
        }
      }
    }
  }
  Quadrature q;
  q.points.resize(static_cast<long>(kept.size()), 3);
  for (std::size_t i = 0; i < kept.size(); ++i) q.points.row(static_cast<long>(i)) = kept[i].transpose();
  q.weights = std::move(weights);
  return q;
}

std::function<bool(const Eigen::Vector3d&)> node_cloud_domain(const Points& nodes, double radius_mm) {
  if (nodes.rows() == 0) throw InputError("meshfree: node cloud domain: no nodes");
  if (!(std::isfinite(radius_mm) && radius_mm > 0.0)) {
    throw InputError(fmt::format("meshfree: node cloud domain: radius {} mm; expected a positive finite length",
                                 radius_mm));
  }
  // The predicate owns a copy of the nodes: it may outlive the caller's array, and KdTree needs
  // its points to stay put (the struct is never moved once make_shared has built it).
  struct Cloud {
    Points points;
    KdTree tree;
    explicit Cloud(const Points& p) : points(p), tree(points) {}
  };
  auto cloud = std::make_shared<const Cloud>(nodes);
  const double r2 = radius_mm * radius_mm;
  return [cloud, r2](const Eigen::Vector3d& x) { return cloud->tree.nearest(x).second <= r2; };
}

// ---- assembly -------------------------------------------------------------------------------

MeshfreeOperators assemble_meshfree(const Points& nodes, const Points& fibres, const Conductivity& conductivity,
                                    const MlsBasis& basis, const Quadrature& quadrature, bool with_gradient) {
  const long n_nodes = nodes.rows();
  const long n_points = quadrature.points.rows();
  if (fibres.rows() != n_nodes) {
    throw InputError(fmt::format("meshfree: {} fibre directions for {} nodes", fibres.rows(), n_nodes));
  }
  if (basis.nodes().rows() != n_nodes || (basis.nodes().array() != nodes.array()).any()) {
    throw InputError("meshfree: the MLS basis was built on a different node cloud than the one assembled");
  }
  if (static_cast<long>(quadrature.weights.size()) != n_points) {
    throw InputError(fmt::format("meshfree: quadrature has {} points but {} weights", n_points,
                                 quadrature.weights.size()));
  }
  if (n_points == 0) throw InputError("meshfree: quadrature has no points (is the domain predicate ever true?)");
  if (3 * n_points > std::numeric_limits<std::int32_t>::max()) {
    throw InputError(fmt::format("meshfree: {} quadrature points exceed the 32-bit sparse index range", n_points));
  }
  const double d_l = conductivity.longitudinal;
  const double d_t = conductivity.transverse;
  if (!(std::isfinite(d_l) && std::isfinite(d_t) && d_l > 0.0 && d_t > 0.0)) {
    throw InputError(fmt::format(
        "meshfree: conductivities d_l = {}, d_t = {} mm²/ms; expected positive finite values", d_l, d_t));
  }
  Points unit_fibres(n_nodes, 3);
  for (long i = 0; i < n_nodes; ++i) {
    const double norm = fibres.row(i).norm();
    if (!(std::isfinite(norm) && norm > 1e-12)) {
      throw InputError(fmt::format("meshfree: fibre of node {} is ({}, {}, {}); expected a direction", i,
                                   fibres(i, 0), fibres(i, 1), fibres(i, 2)));
    }
    unit_fibres.row(i) = fibres.row(i) / norm;
  }
  for (long q = 0; q < n_points; ++q) {
    if (!(std::isfinite(quadrature.weights[static_cast<std::size_t>(q)]) &&
          quadrature.weights[static_cast<std::size_t>(q)] > 0.0)) {
      throw InputError(fmt::format("meshfree: quadrature weight {} is {}; expected positive",
                                   q, quadrature.weights[static_cast<std::size_t>(q)]));
    }
  }

  MeshfreeOperators ops;
  ops.support_radius_mm = basis.support_radius();
  ops.quadrature = quadrature;
  ops.quadrature_fibres.resize(n_points, 3);

  // Pass 1, per quadrature point (any order, any thread): shape functions and the factor of w_q D.
  std::vector<PointData> data(static_cast<std::size_t>(n_points));
  long first_failure = n_points;
  std::exception_ptr failure;
  Progress shape_progress("meshfree shape functions", n_points, "quadrature points");
#pragma omp parallel for schedule(dynamic, 32)
  for (long q = 0; q < n_points; ++q) {
    long failed_at;
#pragma omp atomic read
    failed_at = first_failure;
    if (q > failed_at) continue;  // the lowest failing point is reported, whichever thread finds it
    try {
      const Eigen::Vector3d x = quadrature.points.row(q).transpose();
      ShapeFunctions sf = basis.evaluate(x);
      const std::size_t n = sf.nodes.size();
      // Sign-free interpolation of the fibre tensor T = Σ_j φ_j f_j f_jᵀ (f and −f are one fibre).
      Eigen::Matrix3d T = Eigen::Matrix3d::Zero();
      for (std::size_t j = 0; j < n; ++j) {
        const Eigen::Vector3d f = unit_fibres.row(sf.nodes[j]).transpose();
        T += sf.values[j] * f * f.transpose();
      }
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(T);
      Eigen::Vector3d principal = eig.eigenvectors().col(2);
      Eigen::Index largest;
      principal.cwiseAbs().maxCoeff(&largest);
      if (principal(largest) < 0) principal = -principal;  // a fixed sign for the stored fibre
      ops.quadrature_fibres.row(q) = principal.transpose();
      // D = d_t I + (d_l − d_t) T = V diag(μ) Vᵀ, μ_k = d_t + (d_l − d_t) λ_k. MLS weights can be
      // negative, so T may leave the convex hull of unit fibre tensors; clamping λ_k to [0, 1]
      // keeps d_t ≤ μ_k ≤ d_l, i.e. D positive definite and K positive semi-definite. Where the
      // fibres agree (λ within [0, 1]) this is D itself.
      const double w_q = quadrature.weights[static_cast<std::size_t>(q)];
      Eigen::Vector3d root;
      for (int k = 0; k < 3; ++k) {
        const double lambda = std::clamp(eig.eigenvalues()(k), 0.0, 1.0);
        root(k) = std::sqrt(w_q * (d_t + (d_l - d_t) * lambda));
      }
      const Eigen::Matrix3d factor = root.asDiagonal() * eig.eigenvectors().transpose();  // (w_q D)^{1/2}
      PointData& pd = data[static_cast<std::size_t>(q)];
      pd.nodes = std::move(sf.nodes);
      pd.shepard.resize(n);
      double weight_sum = 0.0;
      for (std::size_t j = 0; j < n; ++j) {
        const double distance = (nodes.row(pd.nodes[j]).transpose() - x).norm();
        pd.shepard[j] = cubic_spline(distance / basis.support_radius()).first;
        weight_sum += pd.shepard[j];
      }
      for (double& value : pd.shepard) value /= weight_sum;
      if (with_gradient) pd.gradients.resize(3 * n);
      pd.scaled.resize(3 * n);
      for (std::size_t j = 0; j < n; ++j) {
        const Eigen::Vector3d h = factor * sf.gradients[j];
        for (int k = 0; k < 3; ++k) {
          if (with_gradient) pd.gradients[3 * j + k] = sf.gradients[j](k);
          pd.scaled[3 * j + k] = h(k);
        }
      }
      shape_progress.advance();
    } catch (...) {
#pragma omp critical(cardiobo_meshfree_failure)
      if (q < first_failure) {
#pragma omp atomic write
        first_failure = q;
        failure = std::current_exception();
      }
    }
  }
  if (failure) std::rethrow_exception(failure);
  shape_progress.finish();

  // Which (point, local support) pairs touch each node, in ascending point order: rows are then
  // summed over q in one fixed order, whatever the thread count.
  std::vector<long> touch_start(static_cast<std::size_t>(n_nodes) + 1, 0);
  for (const auto& pd : data) {
    for (auto j : pd.nodes) ++touch_start[static_cast<std::size_t>(j) + 1];
  }
  for (long i = 0; i < n_nodes; ++i) touch_start[i + 1] += touch_start[i];
  std::vector<std::pair<std::int32_t, std::int32_t>> touches(static_cast<std::size_t>(touch_start.back()));
  {
    std::vector<long> fill(touch_start.begin(), touch_start.end() - 1);
    for (long q = 0; q < n_points; ++q) {
      const auto& pd = data[static_cast<std::size_t>(q)];
      for (std::size_t a = 0; a < pd.nodes.size(); ++a) {
        touches[static_cast<std::size_t>(fill[pd.nodes[a]]++)] = {static_cast<std::int32_t>(q),
                                                                  static_cast<std::int32_t>(a)};
      }
    }
  }

  // Pass 2, per row i: K_ij = Σ_q h_i · h_j and the lumped mass M_i = Σ_q w_q ψ_i(x_q) with ψ the
  // Shepard partition of unity ψ_i = W_i / Σ_j W_j of the same weight: positive, bounded by the
  // support's volume, and summing to the domain volume. The row sum Σ_q w_q φ_i turns negative at
  // boundary nodes, where MLS functions dip below zero over the few quadrature points of their
  // support (A = −M⁻¹K would be anti-diffusive there), and HRZ's Σ_q w_q φ_i² explodes where a wall
  // is under a spacing thick and |φ| grows large (a node would then barely couple). A dot product of two
  // 3-vectors is the same bit pattern either way round (each product commutes, and the sum runs
  // over k in one order), and K_ij and K_ji add the same terms in the same q order, so K comes
  // out exactly symmetric; no (K + Kᵀ)/2 is needed.
  std::vector<std::vector<std::int32_t>> row_columns(static_cast<std::size_t>(n_nodes));
  std::vector<std::vector<double>> row_values(static_cast<std::size_t>(n_nodes));
  ops.lumped_mass = Eigen::VectorXd::Zero(n_nodes);
  Progress row_progress("meshfree stiffness", n_nodes, "rows");
#pragma omp parallel
  {
    std::vector<double> accumulator(static_cast<std::size_t>(n_nodes), 0.0);
    std::vector<char> seen(static_cast<std::size_t>(n_nodes), 0);
    std::vector<std::int32_t> columns;
#pragma omp for schedule(dynamic, 8)
    for (long i = 0; i < n_nodes; ++i) {
      columns.clear();
      double mass = 0.0;
      for (long t = touch_start[i]; t < touch_start[i + 1]; ++t) {
        const auto [q, a] = touches[static_cast<std::size_t>(t)];
        const PointData& pd = data[static_cast<std::size_t>(q)];
        mass += quadrature.weights[static_cast<std::size_t>(q)] * pd.shepard[static_cast<std::size_t>(a)];
        const double* hi = &pd.scaled[3 * static_cast<std::size_t>(a)];
        for (std::size_t b = 0; b < pd.nodes.size(); ++b) {
          const double* hj = &pd.scaled[3 * b];
          const auto j = static_cast<std::size_t>(pd.nodes[b]);
          if (!seen[j]) {
            seen[j] = 1;
            columns.push_back(pd.nodes[b]);
          }
          accumulator[j] += hi[0] * hj[0] + hi[1] * hj[1] + hi[2] * hj[2];
        }
      }
      std::sort(columns.begin(), columns.end());
      auto& values = row_values[static_cast<std::size_t>(i)];
      values.resize(columns.size());
      for (std::size_t c = 0; c < columns.size(); ++c) {
        const auto j = static_cast<std::size_t>(columns[c]);
        values[c] = accumulator[j];
        accumulator[j] = 0.0;
        seen[j] = 0;
      }
      row_columns[static_cast<std::size_t>(i)] = columns;
      ops.lumped_mass(i) = mass;
      row_progress.advance();
    }
  }
  row_progress.finish();

  // CSR arrays written in place, row by row in parallel: concatenated serially and then copied
  // into the matrix, they took 60% of the assembly at 50 k nodes (9.8 of 16.7 s, most of it
  // first-touch page faults of the gradient operator's 3 × 335 k rows).
  auto check_range = [](std::size_t nnz, const char* what) {
    if (nnz > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max())) {
      throw InputError(fmt::format("meshfree: {} has {} non-zeros, beyond the 32-bit sparse index range", what, nnz));
    }
  };
  {
    std::vector<std::size_t> row_start(static_cast<std::size_t>(n_nodes) + 1, 0);
    for (std::size_t i = 0; i < row_columns.size(); ++i) row_start[i + 1] = row_start[i] + row_columns[i].size();
    check_range(row_start.back(), "the stiffness matrix");
    ops.stiffness = compressed_rows(n_nodes, n_nodes, row_start, [&](long i, std::int32_t* columns, double* values) {
      const auto& c = row_columns[static_cast<std::size_t>(i)];
      const auto& v = row_values[static_cast<std::size_t>(i)];
      std::copy(c.begin(), c.end(), columns);
      std::copy(v.begin(), v.end(), values);
    });
  }
  if (with_gradient) {
    // Rows 3q + k hold ∂_kφ_j(x_q) for the supports j of x_q (already in ascending node order).
    std::vector<std::size_t> row_start(3 * static_cast<std::size_t>(n_points) + 1, 0);
    for (std::size_t row = 0; row + 1 < row_start.size(); ++row) {
      row_start[row + 1] = row_start[row] + data[row / 3].nodes.size();
    }
    check_range(row_start.back(), "the gradient operator");
    ops.gradient = compressed_rows(3 * n_points, n_nodes, row_start, [&](long row, std::int32_t* columns, double* values) {
      const PointData& pd = data[static_cast<std::size_t>(row / 3)];
      const auto k = static_cast<std::size_t>(row % 3);
      for (std::size_t b = 0; b < pd.nodes.size(); ++b) {
        columns[b] = pd.nodes[b];
        values[b] = pd.gradients[3 * b + k];
      }
    });
  }
  return ops;
}

SparseMatrixRM diffusion_operator(const MeshfreeOperators& operators) {
  const SparseMatrixRM& K = operators.stiffness;
  if (operators.lumped_mass.size() != K.rows()) {
    throw InputError(fmt::format("meshfree: lumped mass has {} entries for a {}-row stiffness matrix",
                                 operators.lumped_mass.size(), K.rows()));
  }
  for (long i = 0; i < K.rows(); ++i) {
    const double m = operators.lumped_mass(i);
    if (!(std::isfinite(m) && m > 0.0)) {
      throw InputError(fmt::format(
          "meshfree: node {} has lumped mass {} mm³; expected positive (its support holds too few quadrature "
          "points: decrease meshfree.cell_factor or increase meshfree.support_factor)",
          i, m));
    }
  }
  SparseMatrixRM A = K;
  A.makeCompressed();
  for (long i = 0; i < A.rows(); ++i) {
    const double scale = -1.0 / operators.lumped_mass(i);
    for (SparseMatrixRM::InnerIterator it(A, i); it; ++it) it.valueRef() *= scale;
  }
  return A;
}

}  // namespace cardiobo

#pragma once
/// @file forward/meshfree.hpp
/// @brief Element-free Galerkin operators on a node cloud (docs/simulation.md): moving-least-squares
///        shape functions with a linear basis and a compact cubic-spline weight, background-cell
///        Gauss quadrature, the anisotropic stiffness K, the lumped mass M, and per-quadrature-point
///        gradient operators for the ECG source.

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <functional>
#include <memory>
#include <vector>

#include "cardiobo/support/types.hpp"

namespace cardiobo {

/// @brief Row-major sparse matrix of doubles (CSR).
using SparseMatrixRM = Eigen::SparseMatrix<double, Eigen::RowMajor, std::int32_t>;

/// @brief MLS shape functions at one point: for each neighbour j (support containing x),
///        φ_j(x) and ∇φ_j(x).
struct ShapeFunctions {
  std::vector<std::int32_t> nodes;         ///< indices of the nodes whose support contains x
  std::vector<double> values;              ///< φ_j(x)
  std::vector<Eigen::Vector3d> gradients;  ///< ∇φ_j(x), 1/mm
};

/// @brief MLS approximant with linear basis p = [1, x, y, z] and the cubic-spline weight of
///        support radius r_s (Belytschko, Lu & Gu 1994, "Element-free Galerkin methods").
class MlsBasis {
 public:
  /// @brief @p nodes must outlive the basis. @p support_radius_mm is r_s = α h.
  MlsBasis(const Points& nodes, double support_radius_mm);
  ~MlsBasis();
  MlsBasis(MlsBasis&&) noexcept;
  MlsBasis& operator=(MlsBasis&&) noexcept;

  /// @brief φ and ∇φ at @p x. InputError when fewer than 4 supports cover x or the 4×4 moment
  ///        matrix is ill-conditioned (reciprocal condition number below 1e-10): the support
  ///        radius is too small there.
  ShapeFunctions evaluate(const Eigen::Vector3d& x) const;
  double support_radius() const { return support_radius_; }
  const Points& nodes() const { return *nodes_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  const Points* nodes_;
  double support_radius_;
};

/// @brief Integration points and weights (mm³).
struct Quadrature {
  Points points;
  std::vector<double> weights;
};

/// @brief Gauss–Legendre points (@p points_per_axis per axis) of the cells of a regular grid of
///        spacing @p cell_mm covering the bounding box of @p nodes; a point is kept where
///        @p inside is true.
Quadrature background_quadrature(const Points& nodes, double cell_mm, int points_per_axis,
                                 const std::function<bool(const Eigen::Vector3d&)>& inside);

/// @brief The domain of a node cloud with no surface description: the union of balls of radius
///        @p radius_mm about the nodes (a Voronoi-like volume of about h³ per node for radius ≈ 0.62 h).
std::function<bool(const Eigen::Vector3d&)> node_cloud_domain(const Points& nodes, double radius_mm);

/// @brief Anisotropic diffusion D(x) = d_t I + (d_l − d_t) f fᵀ (docs/simulation.md); at a quadrature
///        point the fibre tensor f fᵀ is the MLS interpolant of the nodal tensors (sign-free).
struct Conductivity {
  double longitudinal = 1.0;  ///< d_l along the fibre
  double transverse = 0.25;   ///< d_t across it
};

/// @brief The assembled EFG operators of one node cloud.
struct MeshfreeOperators {
  SparseMatrixRM stiffness;        ///< K_ij = Σ_q w_q ∇φ_iᵀ D ∇φ_j: N×N, symmetric, PSD, K·1 = 0
  Eigen::VectorXd lumped_mass;     ///< M_i = Σ_q w_q ψ_i(x_q), ψ the Shepard functions of the weight (mm³)
  Quadrature quadrature;           ///< the points used (Q of them)
  SparseMatrixRM gradient;         ///< 3Q×N: rows 3q..3q+2 give ∇u(x_q) = Σ_j ∇φ_j(x_q) u_j (0×0 when not asked for)
  Points quadrature_fibres;        ///< Q×3 principal eigenvector of the interpolated fibre tensor
  double support_radius_mm = 0.0;
};

/// @brief Assembles K, M and — if @p with_gradient — the gradient operator over @p quadrature
///        (OpenMP over points; deterministic: the result does not depend on the thread count).
///        Only the ECG's source term needs the gradient operator, the largest of the three
///        (3Q rows of a point's support each: 1.8 GB at 50 k nodes).
MeshfreeOperators assemble_meshfree(const Points& nodes, const Points& fibres, const Conductivity& conductivity,
                                    const MlsBasis& basis, const Quadrature& quadrature, bool with_gradient = true);

/// @brief The simulated operator A = −M⁻¹K (row i of K divided by −M_i).
SparseMatrixRM diffusion_operator(const MeshfreeOperators& operators);

}  // namespace cardiobo

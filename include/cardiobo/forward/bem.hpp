#pragma once
/// @file forward/bem.hpp
/// @brief Boundary-element model of a homogeneous volume conductor bounded by a closed triangle
///        surface (docs/simulation.md): the surface potential φ from the infinite-medium potential φ∞,
///        φ(x) = 2 φ∞(x) − (1/2π) ∫_S φ dΩ_x, by vertex collocation with linear interpolation of φ
///        over the triangles (de Munck 1992 solid-angle weights) and deflation of the constant
///        null space (Lynn & Timlake 1968).

#include <Eigen/Core>
#include <memory>
#include <string>

#include "cardiobo/geometry/surface.hpp"

namespace cardiobo {

/// @brief Infinite-medium potential of a current dipole: φ∞(x) = p·(x − r0) / (4π σ |x − r0|³).
double dipole_potential_infinite(const Eigen::Vector3d& x, const Eigen::Vector3d& r0, const Eigen::Vector3d& p,
                                 double sigma);

/// @brief Integrals of the three linear (barycentric) basis functions of the flat triangle
///        (a, b, c) against the solid angle seen from @p x: w_k = ∫_T λ_k(y) dΩ_x(y), with
///        dΩ_x(y) = (y − x)·n / |y − x|³ dS and n the right-hand normal of (a, b, c), so Σ_k w_k is
///        the signed solid angle of the triangle, positive when @p x is behind it (inside a closed
///        outward surface), as in winding_number(). Analytic (de Munck 1992, IEEE TBME 39:986); zero
///        when @p x lies in the triangle's plane.
Eigen::Vector3d linear_solid_angle_weights(const Eigen::Vector3d& x, const Eigen::Vector3d& a,
                                           const Eigen::Vector3d& b, const Eigen::Vector3d& c);

/// @brief The V×V collocation matrix Ω_ij = −Σ_{T ∋ j} ∫_T λ_j dΩ_{x_i} (sign convention of
///        φ_i = 2 φ∞_i − (1/2π) Σ_j Ω_ij φ_j), triangles having x_i as a corner contributing 0. Row i
///        sums to minus the solid angle of the surface's inner tangent cone at x_i (2π at a smooth
///        point). No checks of the surface; @p threads = 0 uses the OpenMP default. The result does
///        not depend on the thread count (each row is summed in triangle order by one thread).
Eigen::MatrixXd bem_solid_angle_matrix(const TriangleMesh& surface, int threads = 0);

/// @brief The undeflated system A = I + Ω'/(2π) of A φ = 2 φ∞, where Ω' is
///        bem_solid_angle_matrix() with its diagonal set so that every row of Ω' sums to −2π (the
///        jump coefficient Ω_cone/4π of the boundary equation at a corner of the polyhedral
///        surface, the "auto solid angle"), so A·1 = 0
///        exactly: the constant null space that BemSolver deflates.
Eigen::MatrixXd bem_system_matrix(const TriangleMesh& surface, int threads = 0);

/// @brief The solved BEM of one surface: maps φ∞ at the V vertices to φ at the vertices, with φ
///        referenced to zero mean over the vertices.
class BemSolver {
 public:
  /// @brief Builds and factorises the V×V system; InputError (naming @p source) for an open or
  ///        inward surface.
  explicit BemSolver(const TriangleMesh& surface, const std::string& source = "torso");
  ~BemSolver();
  BemSolver(BemSolver&&) noexcept;
  BemSolver& operator=(BemSolver&&) noexcept;

  /// @brief φ at the vertices for φ∞ given at the vertices (zero mean over the vertices).
  Eigen::VectorXd solve(const Eigen::VectorXd& infinite_potential) const;
  /// @brief The same for many right-hand sides at once: V×K → V×K.
  Eigen::MatrixXd solve(const Eigen::MatrixXd& infinite_potentials) const;
  /// @brief Number of vertices.
  long size() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cardiobo

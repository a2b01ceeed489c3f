#include "cardiobo/forward/bem.hpp"

#include <omp.h>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "cardiobo/support/error.hpp"
#include "cardiobo/support/types.hpp"

namespace cardiobo {

namespace {

constexpr double pi = 3.14159265358979323846;

/// |y| + y·u for a unit vector u, without the cancellation that the direct sum suffers when y
/// points nearly along −u (an observation point just beyond an edge's start, on the edge's line):
/// |y| + y·u = (|y|² − (y·u)²)/(|y| − y·u) = |y × u|²/(|y| − y·u).
double edge_log_argument(const Eigen::Vector3d& y, const Eigen::Vector3d& u) {
  const double length = y.norm();
  const double along = y.dot(u);
  if (along >= 0.0) return length + along;
  return y.cross(u).squaredNorm() / (length - along);
}

}  // namespace

double dipole_potential_infinite(const Eigen::Vector3d& x, const Eigen::Vector3d& r0, const Eigen::Vector3d& p,
                                 double sigma) {
  const Eigen::Vector3d e = x - r0;
  const double distance = e.norm();
  return p.dot(e) / (4.0 * pi * sigma * distance * distance * distance);
}

Eigen::Vector3d linear_solid_angle_weights(const Eigen::Vector3d& x, const Eigen::Vector3d& a,
                                           const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  // Corners relative to the observation point.
  const Eigen::Vector3d y[3] = {a - x, b - x, c - x};
  const Eigen::Vector3d twice_area_vector = (b - a).cross(c - a);
  const double twice_area = twice_area_vector.norm();
  const Eigen::Vector3d n = twice_area_vector / twice_area;
  // Signed height of the plane above x along n; the same for every point of the flat triangle.
  const double d = y[0].dot(n);
  const double scale = std::max({y[0].norm(), y[1].norm(), y[2].norm()});
  // In the plane (a triangle with x as a corner, or a coplanar neighbour) the solid angle and every
  // weight vanish; the edge logarithms below may be infinite there (x on an edge's line), so the
  // product d·log is not formed.
  if (std::abs(d) <= 1e-14 * scale) return Eigen::Vector3d::Zero();

  // Solid angle, Van Oosterom & Strackee (IEEE TBME 30:125, 1983):
  //   tan(Ω/2) = y0·(y1×y2) / (|y0||y1||y2| + (y0·y1)|y2| + (y0·y2)|y1| + (y1·y2)|y0|).
  const double l0 = y[0].norm();
  const double l1 = y[1].norm();
  const double l2 = y[2].norm();
  const double omega = 2.0 * std::atan2(y[0].dot(y[1].cross(y[2])),
                                        l0 * l1 * l2 + y[0].dot(y[1]) * l2 + y[0].dot(y[2]) * l1 +
                                            y[1].dot(y[2]) * l0);

  // Linear basis functions (de Munck 1992, eq. for the "linear solid angle"). With (i, j, k)
  // cyclic, λ_i(y) = ((y_j − y) × (y_k − y))·n / A = [(y_j × y_k)·n + y·((y_j − y_k) × n)] / A,
  // A = twice the area. Since dΩ = d/|y|³ dS and (y_j − y_k) × n lies in the plane,
  //   w_i = [(y_j × y_k)·n Ω + ((y_j − y_k) × n)·∫_T d y_∥/|y|³ dS] / A,
  // and ∫_T y_∥/|y|³ dS = −∫_T ∇_∥(1/|y|) dS = −Σ_e m_e ∫_e dl/|y| (divergence theorem in the
  // plane; m_e = u_e × n the outward edge normal, u_e the unit edge direction). Because
  // ((y_j − y_k) × n)·(u_e × n) = (y_j − y_k)·u_e for in-plane vectors,
  //   w_i = [(y_j × y_k)·n Ω + d Σ_e ((y_k − y_j)·u_e) γ_e] / A,
  // with γ_e = ∫_e dl/|y| = ln[(|y_end| + y_end·u_e) / (|y_start| + y_start·u_e)].
  double gamma[3];
  Eigen::Vector3d u[3];
  for (int e = 0; e < 3; ++e) {
    const Eigen::Vector3d& start = y[e];
    const Eigen::Vector3d& end = y[(e + 1) % 3];
    u[e] = (end - start).normalized();
    gamma[e] = std::log(edge_log_argument(end, u[e]) / edge_log_argument(start, u[e]));
  }
  Eigen::Vector3d weights;
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d& yj = y[(i + 1) % 3];
    const Eigen::Vector3d& yk = y[(i + 2) % 3];
    const Eigen::Vector3d across = yk - yj;
    double edge_sum = 0.0;
    for (int e = 0; e < 3; ++e) edge_sum += across.dot(u[e]) * gamma[e];
    weights(i) = (yj.cross(yk).dot(n) * omega + d * edge_sum) / twice_area;
  }
  return weights;
}

Eigen::MatrixXd bem_solid_angle_matrix(const TriangleMesh& surface, int threads) {
  const Eigen::Index vertex_count = surface.vertices.rows();
  const Eigen::Index triangle_count = surface.triangles.rows();
  // Row-major during assembly: thread-owned rows are contiguous, so threads never share a cache
  // line of output.
  MatrixRM omega = MatrixRM::Zero(vertex_count, vertex_count);
  const int thread_count = threads > 0 ? threads : omp_get_max_threads();
  // Each row is summed by one thread in triangle order, so the result is bitwise the same for
  // every thread count.
#pragma omp parallel for schedule(dynamic, 16) num_threads(thread_count)
  for (Eigen::Index i = 0; i < vertex_count; ++i) {
    const Eigen::Vector3d x = surface.vertices.row(i).transpose();
    for (Eigen::Index t = 0; t < triangle_count; ++t) {
      const int corner[3] = {surface.triangles(t, 0), surface.triangles(t, 1), surface.triangles(t, 2)};
      // A triangle with x_i as a corner is flat through x_i: zero solid angle.
      if (corner[0] == i || corner[1] == i || corner[2] == i) continue;
      const Eigen::Vector3d w = linear_solid_angle_weights(
          x, surface.vertices.row(corner[0]).transpose(), surface.vertices.row(corner[1]).transpose(),
          surface.vertices.row(corner[2]).transpose());
      // Ω_ij carries the sign of φ = 2φ∞ − (1/2π) ∫ φ dΩ: minus the solid angle seen from inside.
      for (int k = 0; k < 3; ++k) omega(i, corner[k]) -= w(k);
    }
  }
  return Eigen::MatrixXd(omega);
}

Eigen::MatrixXd bem_system_matrix(const TriangleMesh& surface, int threads) {
  Eigen::MatrixXd system = bem_solid_angle_matrix(surface, threads);
  const Eigen::Index vertex_count = system.rows();
  // At a vertex the polyhedral surface has an inner tangent cone of solid angle Ω_cone,i =
  // −Σ_j Ω_ij, and the collocated boundary equation carries the jump coefficient Ω_cone,i/4π
  // instead of the smooth-point 1/2 (the "auto solid angle"; at a smooth point both agree).
  // On a sphere mesh the deficit 2π − Ω_cone,i is the sum of the exterior dihedral angles of the
  // edges at i, O(h) rather than O(h²), so keeping the bare identity would cost accuracy. Setting
  // Ω'_ii = −2π − Σ_{j≠i} Ω_ij gives exactly that and makes every row of I + Ω'/2π sum to zero,
  // so the constants are an exact null space for the deflation to remove.
  const Eigen::VectorXd off_diagonal_sums = system.rowwise().sum() - system.diagonal();
  for (Eigen::Index i = 0; i < vertex_count; ++i) {
    system(i, i) = -2.0 * pi - off_diagonal_sums(i);
  }
  system /= 2.0 * pi;
  system.diagonal().array() += 1.0;
  return system;
}

struct BemSolver::Impl {
  Eigen::PartialPivLU<Eigen::MatrixXd> lu;
  long vertex_count = 0;
  std::string source;
};

BemSolver::BemSolver(const TriangleMesh& surface, const std::string& source) : impl_(std::make_unique<Impl>()) {
  validate_surface(surface, source);
  const TopologyReport topology = check_topology(surface);
  if (!topology.closed()) {
    std::ostringstream message;
    message << source << ": surface: not a closed surface (" << topology.boundary_edges << " boundary edges, "
            << topology.non_manifold_edges << " non-manifold edges); the BEM needs a closed, watertight torso";
    throw InputError(message.str());
  }
  if (!topology.consistently_oriented()) {
    std::ostringstream message;
    message << source << ": surface: inconsistently oriented triangles (" << topology.inconsistent_edges
            << " edges traversed twice in the same direction)";
    throw InputError(message.str());
  }
  const double volume = signed_volume(surface);
  if (!(volume > 0.0)) {
    std::ostringstream message;
    message << source << ": surface: triangles are oriented inward (signed volume " << volume
            << " mm^3); the BEM needs counter-clockwise triangles seen from outside";
    throw InputError(message.str());
  }

  const long vertex_count = static_cast<long>(surface.vertices.rows());
  Eigen::MatrixXd system = bem_system_matrix(surface);
  // Deflation (Lynn & Timlake 1968): A has the right null vector 1, so A + (1/V) 1 1ᵀ is
  // non-singular, and for a consistent right-hand side its solution is the one solution of A φ = b
  // with 1ᵀφ = 0. The added rank-one term has norm 1, like the identity part of A, so it does not
  // spoil the conditioning.
  system.array() += 1.0 / static_cast<double>(vertex_count);
  impl_->lu.compute(system);
  impl_->vertex_count = vertex_count;
  impl_->source = source;
}

BemSolver::~BemSolver() = default;
BemSolver::BemSolver(BemSolver&&) noexcept = default;
BemSolver& BemSolver::operator=(BemSolver&&) noexcept = default;

Eigen::VectorXd BemSolver::solve(const Eigen::VectorXd& infinite_potential) const {
  return solve(Eigen::MatrixXd(infinite_potential)).col(0);
}

Eigen::MatrixXd BemSolver::solve(const Eigen::MatrixXd& infinite_potentials) const {
  if (infinite_potentials.rows() != impl_->vertex_count) {
    throw InputError(impl_->source + ": BEM right-hand side has " + std::to_string(infinite_potentials.rows()) +
                     " rows, expected one per surface vertex (" + std::to_string(impl_->vertex_count) + ")");
  }
  Eigen::MatrixXd potentials = impl_->lu.solve(2.0 * infinite_potentials);
  // A physical right-hand side is consistent only up to the discretisation error, so the deflated
  // solution's mean is small but not zero; the zero-mean reference is imposed here.
  potentials.rowwise() -= potentials.colwise().mean();
  return potentials;
}

long BemSolver::size() const { return impl_->vertex_count; }

}  // namespace cardiobo

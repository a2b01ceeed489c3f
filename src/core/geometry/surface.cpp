#include "cardiobo/geometry/surface.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "cardiobo/support/error.hpp"

namespace cardiobo {

namespace {

constexpr double pi = 3.14159265358979323846;

Eigen::Vector3d vertex(const TriangleMesh& mesh, long t, int corner) {
  return mesh.vertices.row(mesh.triangles(t, corner)).transpose();
}

/// Squared diagonal of the vertices' bounding box: the length scale that makes the degeneracy
/// and ray tolerances independent of the mesh's units and size.
double squared_bbox_diagonal(const Points& vertices) {
  if (vertices.rows() == 0) return 0.0;
  return (vertices.colwise().maxCoeff() - vertices.colwise().minCoeff()).squaredNorm();
}

void require_triangle_index(const TriangleMesh& mesh, long t, const char* function) {
  if (t < 0 || t >= mesh.triangles.rows()) {
    throw InputError(std::string(function) + ": triangle " + std::to_string(t) +
                     " out of range (mesh has " + std::to_string(mesh.triangles.rows()) +
                     " triangles)");
  }
}

void require_triangles(const TriangleMesh& mesh, const char* function) {
  if (mesh.triangles.rows() == 0) {
    throw InputError(std::string(function) + ": the mesh has no triangles");
  }
}

/// Closest point on triangle abc to p, with its barycentric weights: Ericson, Real-Time Collision
/// Detection (2005) §5.1.5, ClosestPtPointTriangle. The Voronoi regions of the three vertices,
/// then the three edges, are tested before falling back to the face interior, so only dot
/// products are needed and the result is exact up to rounding in every region.
void closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                         const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                         Eigen::Vector3d& point, Eigen::Vector3d& weights) {
  const Eigen::Vector3d ab = b - a;
  const Eigen::Vector3d ac = c - a;
  const Eigen::Vector3d ap = p - a;
  const double d1 = ab.dot(ap);
  const double d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) {
    point = a;
    weights = {1.0, 0.0, 0.0};
    return;
  }
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp);
  const double d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) {
    point = b;
    weights = {0.0, 1.0, 0.0};
    return;
  }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    const double v = d1 / (d1 - d3);
    point = a + v * ab;
    weights = {1.0 - v, v, 0.0};
    return;
  }
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp);
  const double d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) {
    point = c;
    weights = {0.0, 0.0, 1.0};
    return;
  }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    const double w = d2 / (d2 - d6);
    point = a + w * ac;
    weights = {1.0 - w, 0.0, w};
    return;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    point = b + w * (c - b);
    weights = {0.0, 1.0 - w, w};
    return;
  }
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom;
  const double w = vc * denom;
  point = a + v * ab + w * ac;
  weights = {1.0 - v - w, v, w};
}

}  // namespace

TopologyReport check_topology(const TriangleMesh& mesh) {
  // Each directed edge a→b is stored under its undirected key (min, max) with +1 when a < b and
  // −1 otherwise; after sorting, the uses of one edge are adjacent. Two uses in opposite
  // directions sum to 0, which is what a consistently oriented manifold requires.
  struct EdgeUse {
    std::uint64_t key;
    int direction;
  };
  std::vector<EdgeUse> uses;
  uses.reserve(static_cast<std::size_t>(3 * mesh.triangles.rows()));
  for (Eigen::Index t = 0; t < mesh.triangles.rows(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const auto a = static_cast<std::uint32_t>(mesh.triangles(t, k));
      const auto b = static_cast<std::uint32_t>(mesh.triangles(t, (k + 1) % 3));
      const std::uint32_t lo = std::min(a, b);
      const std::uint32_t hi = std::max(a, b);
      uses.push_back({(static_cast<std::uint64_t>(lo) << 32) | hi, a < b ? 1 : -1});
    }
  }
  std::sort(uses.begin(), uses.end(),
            [](const EdgeUse& x, const EdgeUse& y) { return x.key < y.key; });

  TopologyReport report;
  for (std::size_t i = 0; i < uses.size();) {
    std::size_t j = i;
    int direction_sum = 0;
    while (j < uses.size() && uses[j].key == uses[i].key) {
      direction_sum += uses[j].direction;
      ++j;
    }
    const std::size_t count = j - i;
    if (count == 1) {
      ++report.boundary_edges;
    } else if (count == 2) {
      if (direction_sum != 0) ++report.inconsistent_edges;
    } else {
      ++report.non_manifold_edges;
    }
    i = j;
  }
  return report;
}

void validate_surface(const TriangleMesh& mesh, const std::string& source) {
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v) {
    for (int k = 0; k < 3; ++k) {
      const double x = mesh.vertices(v, k);
      if (std::isnan(x)) {
        throw InputError(source + ": vertex " + std::to_string(v) + ": coordinate is NaN");
      }
      if (std::isinf(x)) {
        throw InputError(source + ": vertex " + std::to_string(v) + ": coordinate is infinite");
      }
    }
  }
  const Eigen::Index n_vertices = mesh.vertices.rows();
  for (Eigen::Index t = 0; t < mesh.triangles.rows(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const std::int32_t index = mesh.triangles(t, k);
      if (index < 0 || index >= n_vertices) {
        throw InputError(source + ": triangle " + std::to_string(t) + ": vertex index " +
                         std::to_string(index) + " out of range (mesh has " +
                         std::to_string(n_vertices) + " vertices)");
      }
    }
    const auto& tri = mesh.triangles;
    if (tri(t, 0) == tri(t, 1) || tri(t, 1) == tri(t, 2) || tri(t, 0) == tri(t, 2)) {
      throw InputError(source + ": triangle " + std::to_string(t) + ": repeated vertex (" +
                       std::to_string(tri(t, 0)) + ", " + std::to_string(tri(t, 1)) + ", " +
                       std::to_string(tri(t, 2)) + ")");
    }
  }
  // Relative to the squared bounding-box diagonal so that the test means the same in µm and mm;
  // 1e-12 is far above rounding (~1e-16) and far below any triangle a mesher would emit.
  const double min_area = 1e-12 * squared_bbox_diagonal(mesh.vertices);
  for (Eigen::Index t = 0; t < mesh.triangles.rows(); ++t) {
    const Eigen::Vector3d a = vertex(mesh, t, 0);
    const double area = 0.5 * (vertex(mesh, t, 1) - a).cross(vertex(mesh, t, 2) - a).norm();
    if (!(area > min_area)) {
      std::ostringstream message;
      message << source << ": triangle " << t << ": degenerate (zero area: " << area
              << " mm² is below 1e-12 of the squared bounding-box diagonal)";
      throw InputError(message.str());
    }
  }
}

double signed_volume(const TriangleMesh& mesh) {
  // Divergence theorem: V = Σ_t v0·(v1×v2)/6. For a closed surface the sum is the same about any
  // reference point, so the vertices are taken relative to the bounding-box centre: this keeps
  // the triple products small when the mesh lies far from the origin (less cancellation).
  if (mesh.vertices.rows() == 0) return 0.0;
  const Eigen::RowVector3d centre =
      0.5 * (mesh.vertices.colwise().maxCoeff() + mesh.vertices.colwise().minCoeff());
  double six_volume = 0.0;
  for (Eigen::Index t = 0; t < mesh.triangles.rows(); ++t) {
    const Eigen::Vector3d a = vertex(mesh, t, 0) - centre.transpose();
    const Eigen::Vector3d b = vertex(mesh, t, 1) - centre.transpose();
    const Eigen::Vector3d c = vertex(mesh, t, 2) - centre.transpose();
    six_volume += a.dot(b.cross(c));
  }
  return six_volume / 6.0;
}

double surface_area(const TriangleMesh& mesh) {
  double twice_area = 0.0;
  for (Eigen::Index t = 0; t < mesh.triangles.rows(); ++t) {
    const Eigen::Vector3d a = vertex(mesh, t, 0);
    twice_area += (vertex(mesh, t, 1) - a).cross(vertex(mesh, t, 2) - a).norm();
  }
  return 0.5 * twice_area;
}

Eigen::Vector3d triangle_normal(const TriangleMesh& mesh, long t) {
  require_triangle_index(mesh, t, "triangle_normal");
  const Eigen::Vector3d a = vertex(mesh, t, 0);
  return (vertex(mesh, t, 1) - a).cross(vertex(mesh, t, 2) - a).normalized();
}

double winding_number(const TriangleMesh& mesh, const Eigen::Vector3d& p) {
  // Solid angle of triangle (a, b, c) seen from p, with a, b, c relative to p (Van Oosterom &
  // Strackee, IEEE Trans. Biomed. Eng. 30(2):125–126, 1983):
  //   tan(Ω/2) = a·(b×c) / (|a||b||c| + (a·b)|c| + (a·c)|b| + (b·c)|a|).
  // atan2 keeps the quadrant, so Ω ∈ (−2π, 2π] and the sum over a closed surface is 4π inside and
  // 0 outside (Jacobson et al. 2013, generalised winding numbers).
  double total_solid_angle = 0.0;
  for (Eigen::Index t = 0; t < mesh.triangles.rows(); ++t) {
    const Eigen::Vector3d a = vertex(mesh, t, 0) - p;
    const Eigen::Vector3d b = vertex(mesh, t, 1) - p;
    const Eigen::Vector3d c = vertex(mesh, t, 2) - p;
    const double la = a.norm();
    const double lb = b.norm();
    const double lc = c.norm();
    const double numerator = a.dot(b.cross(c));
    const double denominator = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    total_solid_angle += 2.0 * std::atan2(numerator, denominator);
  }
  return total_solid_angle / (4.0 * pi);
}

bool contains(const TriangleMesh& mesh, const Eigen::Vector3d& p) {
  return winding_number(mesh, p) > 0.5;
}

SurfacePoint closest_point(const TriangleMesh& mesh, const Eigen::Vector3d& p) {
  require_triangles(mesh, "closest_point");
  SurfacePoint best;
  double best_squared = std::numeric_limits<double>::infinity();
  Eigen::Vector3d point;
  Eigen::Vector3d weights;
  for (Eigen::Index t = 0; t < mesh.triangles.rows(); ++t) {
    closest_on_triangle(p, vertex(mesh, t, 0), vertex(mesh, t, 1), vertex(mesh, t, 2), point,
                        weights);
    const double squared = (p - point).squaredNorm();
    if (squared < best_squared) {
      best_squared = squared;
      best.triangle = static_cast<long>(t);
      best.point = point;
      best.barycentric = weights;
    }
  }
  best.distance = std::sqrt(best_squared);
  return best;
}

std::optional<SurfacePoint> intersect_ray(const TriangleMesh& mesh, const Eigen::Vector3d& origin,
                                          const Eigen::Vector3d& direction) {
  const double direction_norm = direction.norm();
  if (!(direction_norm > 0.0) || !std::isfinite(direction_norm)) {
    throw InputError("intersect_ray: direction must be a finite non-zero vector");
  }
  // Hits closer than 1e-9 of the mesh size are ignored so that a ray cast from a point on the
  // surface (e.g. the previous hit) does not find that same point again.
  const double min_s = 1e-9 * std::sqrt(squared_bbox_diagonal(mesh.vertices)) / direction_norm;

  std::optional<SurfacePoint> nearest;
  double nearest_s = std::numeric_limits<double>::infinity();
  for (Eigen::Index t = 0; t < mesh.triangles.rows(); ++t) {
    // Möller & Trumbore, "Fast, minimum storage ray/triangle intersection", J. Graphics Tools
    // 2(1):21–28, 1997: solve origin + s·d = v0 + u·e1 + v·e2 by Cramer's rule.
    const Eigen::Vector3d v0 = vertex(mesh, t, 0);
    const Eigen::Vector3d e1 = vertex(mesh, t, 1) - v0;
    const Eigen::Vector3d e2 = vertex(mesh, t, 2) - v0;
    const Eigen::Vector3d pvec = direction.cross(e2);
    const double det = e1.dot(pvec);
    // det = −d·(e1×e2): a ray within ~1e-12 rad of the triangle's plane is treated as parallel.
    if (std::abs(det) <= 1e-12 * direction_norm * e1.cross(e2).norm()) continue;
    const double inv_det = 1.0 / det;
    const Eigen::Vector3d tvec = origin - v0;
    const double u = tvec.dot(pvec) * inv_det;
    if (u < 0.0 || u > 1.0) continue;
    const Eigen::Vector3d qvec = tvec.cross(e1);
    const double v = direction.dot(qvec) * inv_det;
    if (v < 0.0 || u + v > 1.0) continue;
    const double s = e2.dot(qvec) * inv_det;
    if (s <= min_s || s >= nearest_s) continue;
    nearest_s = s;
    SurfacePoint hit;
    hit.triangle = static_cast<long>(t);
    hit.point = origin + s * direction;
    hit.barycentric = {1.0 - u - v, u, v};
    hit.distance = s * direction_norm;
    nearest = hit;
  }
  return nearest;
}

}  // namespace cardiobo

#pragma once
/// @file geometry/surface.hpp
/// @brief Closed triangle surfaces (the torso): checks, volume, inside/outside, closest point,
///        ray casting. Backend-neutral geometry used by the geometry builder and its tests.
///        Surfaces and electrode tables in files: io/surface_io.hpp.

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "cardiobo/support/types.hpp"

namespace cardiobo {

/// @brief A triangulated surface; triangles are counter-clockwise seen from outside when oriented.
struct TriangleMesh {
  Points vertices;      ///< V×3, mm
  Triangles triangles;  ///< T×3, 0-based
};

/// @brief What check_topology() found.
struct TopologyReport {
  long boundary_edges = 0;        ///< edges used by exactly one triangle
  long non_manifold_edges = 0;    ///< edges used by three or more triangles
  long inconsistent_edges = 0;    ///< edges whose two triangles traverse it in the same direction
  bool closed() const { return boundary_edges == 0 && non_manifold_edges == 0; }
  bool consistently_oriented() const { return closed() && inconsistent_edges == 0; }
};

/// @brief Edge census: a closed, oriented 2-manifold has every edge in exactly two triangles,
///        traversed in opposite directions.
TopologyReport check_topology(const TriangleMesh& mesh);

/// @brief Throws InputError "<source>: <field>: problem" for NaN/Inf coordinates, indices out of
///        range, repeated vertices in a triangle, or a degenerate triangle (area below 1e-12 of the
///        squared bounding-box diagonal). @p source names the file the mesh came from.
void validate_surface(const TriangleMesh& mesh, const std::string& source);

/// @brief Signed enclosed volume by the divergence theorem, Σ_t v0·(v1×v2)/6 (mm³); positive when
///        the triangles are oriented outward.
double signed_volume(const TriangleMesh& mesh);

/// @brief Total surface area (mm²).
double surface_area(const TriangleMesh& mesh);

/// @brief Unit normal of triangle @p t from its vertex order (right-hand rule).
Eigen::Vector3d triangle_normal(const TriangleMesh& mesh, long t);

/// @brief Generalised winding number of the surface about @p p (Σ of signed solid angles / 4π,
///        Van Oosterom & Strackee 1983): ≈1 inside a closed outward surface, ≈0 outside.
double winding_number(const TriangleMesh& mesh, const Eigen::Vector3d& p);

/// @brief True when @p p is inside (winding number > 0.5).
bool contains(const TriangleMesh& mesh, const Eigen::Vector3d& p);

/// @brief The nearest point of the surface to a query point.
struct SurfacePoint {
  long triangle = -1;               ///< triangle holding the point
  Eigen::Vector3d point;            ///< the point itself (mm)
  Eigen::Vector3d barycentric;      ///< weights of the triangle's three vertices, summing to 1
  double distance = 0.0;            ///< |query − point| (mm)
};

/// @brief Exact closest point on the surface (Ericson, Real-Time Collision Detection §5.1.5),
///        by a scan over all triangles.
SurfacePoint closest_point(const TriangleMesh& mesh, const Eigen::Vector3d& p);

/// @brief First intersection of the ray origin + s·direction (s > 0) with the surface
///        (Möller–Trumbore); empty when the ray misses.
std::optional<SurfacePoint> intersect_ray(const TriangleMesh& mesh, const Eigen::Vector3d& origin,
                                          const Eigen::Vector3d& direction);

/// @brief Named electrode positions, as an electrode table lists them (io/surface_io.hpp).
struct ElectrodeTable {
  std::vector<std::string> names;  ///< one per row; "E001"… when the file has no name column
  Points positions;                ///< L×3, mm
};

}  // namespace cardiobo

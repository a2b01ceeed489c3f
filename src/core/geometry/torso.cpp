// The generated torso: an icosphere mapped radially onto a superquadric (docs/geometry.md).

#include <array>
#include <cmath>
#include <map>

#include "cardiobo/geometry/geometry.hpp"

namespace cardiobo {

namespace {

/// Radius along the unit direction u of the surface T(x) = 1 with
/// T(x) = (|x/a|^p + |y/b|^p)^(q/p) + |z/c|^q, b the front or back half-depth. T is homogeneous of
/// degree q, T(ρu) = ρ^q T(u), so ρ = T(u)^(−1/q): the surface is star-shaped about the origin and
/// the radial map keeps the icosphere closed and outward.
double superquadric_radius(const TorsoConfig& config, const Eigen::Vector3d& u) {
  const double p = config.squareness, q = config.height_exponent;
  const double b = u.y() >= 0.0 ? config.half_depth_front_mm : config.half_depth_back_mm;
  const double transverse = std::pow(std::abs(u.x()) / config.half_width_mm, p) + std::pow(std::abs(u.y()) / b, p);
  const double value = std::pow(transverse, q / p) + std::pow(std::abs(u.z()) / config.half_height_mm, q);
  return std::pow(value, -1.0 / q);
}

struct Icosphere {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<std::int32_t, 3>> triangles;
};

Icosphere icosahedron() {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  Icosphere ico;
  const double raw[12][3] = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                             {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (const auto& v : raw) ico.vertices.push_back(Eigen::Vector3d(v[0], v[1], v[2]).normalized());
  ico.triangles = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                   {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
                   {3, 8, 9},  {4, 9, 5},  {2, 4, 11},  {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  return ico;
}

void subdivide(Icosphere& ico) {
  std::map<std::pair<std::int32_t, std::int32_t>, std::int32_t> midpoint;
  auto middle = [&](std::int32_t a, std::int32_t b) {
    auto key = std::minmax(a, b);
    auto it = midpoint.find(key);
    if (it != midpoint.end()) return it->second;
    ico.vertices.push_back((ico.vertices[a] + ico.vertices[b]).normalized());
    const auto index = static_cast<std::int32_t>(ico.vertices.size() - 1);
    midpoint.emplace(key, index);
    return index;
  };
  std::vector<std::array<std::int32_t, 3>> refined;
  refined.reserve(ico.triangles.size() * 4);
  for (const auto& tri : ico.triangles) {
    const std::int32_t ab = middle(tri[0], tri[1]), bc = middle(tri[1], tri[2]), ca = middle(tri[2], tri[0]);
    refined.push_back({tri[0], ab, ca});
    refined.push_back({tri[1], bc, ab});
    refined.push_back({tri[2], ca, bc});
    refined.push_back({ab, bc, ca});
  }
  ico.triangles = std::move(refined);
}

}  // namespace

TriangleMesh generate_torso(const TorsoConfig& config) {
  Icosphere ico = icosahedron();
  for (int level = 0; level < config.subdivisions; ++level) subdivide(ico);
  TriangleMesh mesh;
  mesh.vertices.resize(static_cast<long>(ico.vertices.size()), 3);
  for (size_t i = 0; i < ico.vertices.size(); ++i) {
    const Eigen::Vector3d& u = ico.vertices[i];
    mesh.vertices.row(static_cast<long>(i)) = (superquadric_radius(config, u) * u).transpose();
  }
  mesh.triangles.resize(static_cast<long>(ico.triangles.size()), 3);
  for (size_t t = 0; t < ico.triangles.size(); ++t) {
    for (int c = 0; c < 3; ++c) mesh.triangles(static_cast<long>(t), c) = ico.triangles[t][c];
  }
  return mesh;
}

}  // namespace cardiobo

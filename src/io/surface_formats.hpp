#pragma once
// The surface formats read_surface and write_surface pick by extension (surface_obj.cpp,
// surface_ply.cpp, surface_vtk.cpp), and what they and electrodes_csv.cpp share: each format keeps
// a file of its own, while tokens, integers, quoting, number output and fan triangulation are
// written once so that every format reads, reports and writes alike. Private to src/io.

#include <cstdint>
#include <limits>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "cardiobo/support/error.hpp"
#include "cardiobo/geometry/surface.hpp"

namespace cardiobo::surface_formats {

constexpr long long max_vertices = std::numeric_limits<std::int32_t>::max();

std::string lowercase(std::string_view text);
std::vector<std::string_view> split_whitespace(std::string_view text);
bool parse_integer(std::string_view token, long long& value);
std::string in_quotes(std::string_view token);

/// A stream for text output that writes doubles so that reading them back gives the same bits
/// (17 significant digits suffice for IEEE binary64) and ignores the global locale.
std::ostringstream exact_text_stream();

/// Collects vertices and fan-triangulated polygons while a file is parsed.
struct MeshBuilder {
  std::vector<double> coordinates;
  std::vector<std::int32_t> corners;

  long long vertex_count() const { return static_cast<long long>(coordinates.size() / 3); }

  void add_vertex(double x, double y, double z) {
    coordinates.push_back(x);
    coordinates.push_back(y);
    coordinates.push_back(z);
  }

  /// A convex polygon (v0, …, vn−1) becomes the fan (v0, vk, vk+1), k = 1…n−2, which keeps the
  /// polygon's orientation.
  void add_polygon(const std::vector<std::int32_t>& polygon) {
    for (std::size_t k = 1; k + 1 < polygon.size(); ++k) {
      corners.push_back(polygon[0]);
      corners.push_back(polygon[k]);
      corners.push_back(polygon[k + 1]);
    }
  }

  TriangleMesh finish(const std::string& path) const {
    if (corners.empty()) throw FileError(path + ": no faces (a surface needs triangles)");
    TriangleMesh mesh;
    mesh.vertices = Eigen::Map<const Points>(coordinates.data(),
                                             static_cast<Eigen::Index>(coordinates.size() / 3), 3);
    mesh.triangles = Eigen::Map<const Triangles>(
        corners.data(), static_cast<Eigen::Index>(corners.size() / 3), 3);
    return mesh;
  }
};

TriangleMesh parse_obj(const std::string& path, std::string_view text);
std::string format_obj(const TriangleMesh& mesh);

TriangleMesh parse_ply(const std::string& path, const std::string& content);
std::string format_ply(const TriangleMesh& mesh);

TriangleMesh parse_vtk(const std::string& path, const std::string& content);
std::string format_vtk(const TriangleMesh& mesh);

}  // namespace cardiobo::surface_formats

// Wavefront OBJ surfaces (v and f lines) for read_surface and write_surface.
//
// Format: Wavefront Technologies, "Object Files (.obj)", Advanced Visualizer manual, appendix B1.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "cardiobo/support/error.hpp"
#include "io/surface_formats.hpp"
#include "io/text_fields.hpp"

namespace cardiobo::surface_formats {

using text::parse_double;
using text::split_lines;

TriangleMesh parse_obj(const std::string& path, std::string_view text) {
  MeshBuilder builder;
  // Positive indices may in principle refer to vertices listed later, so they are checked
  // against the final vertex count; each face remembers its line for the message.
  struct FaceCorner {
    long long index;  // 0-based
    long long written;  // as in the file
    long line;
  };
  std::vector<FaceCorner> face_corners;
  std::vector<std::size_t> face_starts;

  const auto lines = split_lines(text);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const long line_number = static_cast<long>(i) + 1;
    const auto where = [&] { return path + ":" + std::to_string(line_number) + ": "; };
    std::string_view line = lines[i];
    if (const auto hash = line.find('#'); hash != std::string_view::npos) {
      line = line.substr(0, hash);
    }
    const auto tokens = split_whitespace(line);
    if (tokens.empty()) continue;

    if (tokens[0] == "v") {
      // "v x y z [w]" or the common "v x y z r g b" colour extension: the first three count.
      if (tokens.size() < 4) {
        throw FileError(where() + "vertex: expected 3 coordinates, found " +
                        std::to_string(tokens.size() - 1));
      }
      double xyz[3];
      for (int k = 0; k < 3; ++k) {
        if (!parse_double(tokens[k + 1], xyz[k])) {
          throw FileError(where() + "vertex: " + in_quotes(tokens[k + 1]) + " is not a number");
        }
      }
      if (builder.vertex_count() >= max_vertices) {
        throw FileError(where() + "more vertices than 32-bit indices can address");
      }
      builder.add_vertex(xyz[0], xyz[1], xyz[2]);
    } else if (tokens[0] == "f") {
      if (tokens.size() < 4) {
        throw FileError(where() + "face has " + std::to_string(tokens.size() - 1) +
                        " vertices, expected at least 3");
      }
      face_starts.push_back(face_corners.size());
      for (std::size_t k = 1; k < tokens.size(); ++k) {
        // "v", "v/vt", "v//vn" or "v/vt/vn": only the position index matters here.
        const std::string_view reference = tokens[k].substr(0, tokens[k].find('/'));
        long long written = 0;
        if (!parse_integer(reference, written)) {
          throw FileError(where() + "face: " + in_quotes(tokens[k]) + " is not a vertex reference");
        }
        if (written == 0) throw FileError(where() + "face index 0 is invalid (OBJ counts from 1)");
        // Negative indices count back from the last vertex defined so far (OBJ spec, B1-6).
        const long long index = written > 0 ? written - 1 : builder.vertex_count() + written;
        if (index < 0) {
          throw FileError(where() + "face index " + std::to_string(written) +
                          " refers before the first vertex (" +
                          std::to_string(builder.vertex_count()) + " vertices so far)");
        }
        face_corners.push_back({index, written, line_number});
      }
    }
    // vt, vn, g, o, s, usemtl, mtllib, l, … carry nothing a surface needs.
  }

  std::vector<std::int32_t> polygon;
  for (std::size_t f = 0; f < face_starts.size(); ++f) {
    const std::size_t end = f + 1 < face_starts.size() ? face_starts[f + 1] : face_corners.size();
    polygon.clear();
    for (std::size_t k = face_starts[f]; k < end; ++k) {
      const FaceCorner& corner = face_corners[k];
      if (corner.index >= builder.vertex_count()) {
        throw FileError(path + ":" + std::to_string(corner.line) + ": face index " +
                        std::to_string(corner.written) + " out of range (mesh has " +
                        std::to_string(builder.vertex_count()) + " vertices)");
      }
      polygon.push_back(static_cast<std::int32_t>(corner.index));
    }
    builder.add_polygon(polygon);
  }
  return builder.finish(path);
}

std::string format_obj(const TriangleMesh& mesh) {
  auto out = exact_text_stream();
  out << "# cardiobo surface: " << mesh.vertices.rows() << " vertices, " << mesh.triangles.rows()
      << " triangles\n";
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v) {
    out << "v " << mesh.vertices(v, 0) << ' ' << mesh.vertices(v, 1) << ' ' << mesh.vertices(v, 2)
        << '\n';
  }
  for (Eigen::Index t = 0; t < mesh.triangles.rows(); ++t) {
    out << "f " << mesh.triangles(t, 0) + 1 << ' ' << mesh.triangles(t, 1) + 1 << ' '
        << mesh.triangles(t, 2) + 1 << '\n';
  }
  return out.str();
}

}  // namespace cardiobo::surface_formats

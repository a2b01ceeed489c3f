// Legacy VTK surfaces (ASCII POLYDATA) for read_surface and write_surface.
//
// Format: Kitware, "VTK File Formats", VTK User's Guide, simple legacy formats, versions 2.0–5.1.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "cardiobo/support/error.hpp"
#include "io/surface_formats.hpp"
#include "io/text_fields.hpp"

namespace cardiobo::surface_formats {

namespace {

using text::is_space;
using text::parse_double;
using text::split_lines;
using text::trim;

/// Whitespace-separated tokens with the line each came from: legacy VTK wraps numbers across
/// lines freely, so sections are read as a token stream.
class VtkTokens {
 public:
  VtkTokens(const std::string& path, std::string_view text, std::size_t offset, long line)
      : path_(path), text_(text), position_(offset), line_(line) {}

  /// The next token, or an empty view at the end of the file.
  std::string_view next() {
    skip_space();
    const std::size_t start = position_;
    while (position_ < text_.size() && !is_space(text_[position_])) ++position_;
    token_line_ = line_;
    return text_.substr(start, position_ - start);
  }

  std::string_view peek() {
    const std::size_t saved_position = position_;
    const long saved_line = line_;
    const long saved_token_line = token_line_;
    const std::string_view token = next();
    position_ = saved_position;
    line_ = saved_line;
    token_line_ = saved_token_line;
    return token;
  }

  /// Skips a METADATA block, which legacy VTK 5.1 ends with a blank line.
  void skip_block() {
    bool line_has_text = true;
    while (position_ < text_.size()) {
      const char c = text_[position_++];
      if (c == '\n') {
        ++line_;
        if (!line_has_text) return;
        line_has_text = false;
      } else if (!is_space(c)) {
        line_has_text = true;
      }
    }
  }

  /// Line of the token last returned by next().
  long line() const { return token_line_; }
  std::string where() const { return path_ + ":" + std::to_string(token_line_) + ": "; }

  std::string_view expect(const char* what) {
    const std::string_view token = next();
    if (token.empty()) {
      throw FileError(path_ + ": unexpected end of file while reading " + what +
                      " (truncated file?)");
    }
    return token;
  }

  long long expect_integer(const char* what) {
    const std::string_view token = expect(what);
    long long value = 0;
    if (!parse_integer(token, value)) {
      throw FileError(where() + what + ": " + in_quotes(token) + " is not an integer");
    }
    return value;
  }

  double expect_double(const char* what) {
    const std::string_view token = expect(what);
    double value = 0.0;
    if (!parse_double(token, value)) {
      throw FileError(where() + what + ": " + in_quotes(token) + " is not a number");
    }
    return value;
  }

 private:
  void skip_space() {
    while (position_ < text_.size() && is_space(text_[position_])) {
      if (text_[position_] == '\n') ++line_;
      ++position_;
    }
  }

  const std::string& path_;
  std::string_view text_;
  std::size_t position_;
  long line_;
  long token_line_ = 0;
};

/// A VTK cell array as offsets into a connectivity list (cell c is connectivity[offsets[c] …
/// offsets[c+1]]), read from either the classic "n size" + "k i0 … ik−1" layout or the 5.1
/// OFFSETS/CONNECTIVITY layout.
struct VtkCells {
  std::vector<long long> offsets{0};
  std::vector<long long> connectivity;
  std::vector<long> lines;  // line where each cell starts, for messages
};

VtkCells read_vtk_cells(VtkTokens& tokens, const std::string& section) {
  const std::string header_what = section + " header";
  const long long first = tokens.expect_integer(header_what.c_str());
  const long long second = tokens.expect_integer(header_what.c_str());
  if (first < 0 || second < 0) throw FileError(tokens.where() + section + ": negative size");
  VtkCells cells;
  if (tokens.peek() == "OFFSETS") {
    // VTK 5.1: "<section> n_offsets n_connectivity", then two typed arrays.
    tokens.next();
    tokens.expect("OFFSETS type");
    for (long long i = 0; i < first; ++i) {
      const long long offset = tokens.expect_integer("OFFSETS");
      if (i == 0 ? offset != 0 : offset < cells.offsets.back()) {
        throw FileError(tokens.where() + section + " OFFSETS: must start at 0 and not decrease");
      }
      if (i > 0) {
        cells.offsets.push_back(offset);
        cells.lines.push_back(0);
      }
    }
    if (cells.offsets.back() != second) {
      throw FileError(tokens.where() + section + " OFFSETS: last offset " +
                      std::to_string(cells.offsets.back()) +
                      " differs from the connectivity size " + std::to_string(second));
    }
    if (tokens.expect("CONNECTIVITY") != "CONNECTIVITY") {
      throw FileError(tokens.where() + section + ": expected CONNECTIVITY after OFFSETS");
    }
    tokens.expect("CONNECTIVITY type");
    std::size_t cell = 0;
    for (long long i = 0; i < second; ++i) {
      cells.connectivity.push_back(tokens.expect_integer("CONNECTIVITY"));
      for (; cell < cells.lines.size() && cells.offsets[cell] == i; ++cell) {
        cells.lines[cell] = tokens.line();
      }
    }
    for (; cell < cells.lines.size(); ++cell) cells.lines[cell] = tokens.line();
    return cells;
  }
  // Classic layout: n cells, then "size" integers in all, each cell its length and its indices.
  long long used = 0;
  for (long long c = 0; c < first; ++c) {
    const long long length = tokens.expect_integer(section.c_str());
    if (length < 0) throw FileError(tokens.where() + section + ": negative cell length");
    cells.lines.push_back(tokens.line());
    for (long long k = 0; k < length; ++k) {
      cells.connectivity.push_back(tokens.expect_integer(section.c_str()));
    }
    cells.offsets.push_back(static_cast<long long>(cells.connectivity.size()));
    used += 1 + length;
  }
  if (used != second) {
    throw FileError(tokens.where() + section + ": the header declares " + std::to_string(second) +
                    " integers, the cells hold " + std::to_string(used));
  }
  return cells;
}

}  // namespace

TriangleMesh parse_vtk(const std::string& path, const std::string& content) {
  const auto lines = split_lines(content);
  if (lines.empty() || trim(lines[0]).rfind("# vtk DataFile", 0) != 0) {
    throw FileError(path + ":1: not a legacy VTK file (expected '# vtk DataFile Version …')");
  }
  if (lines.size() < 3) throw FileError(path + ": unexpected end of file in the header");
  const std::string encoding = lowercase(trim(lines[2]));
  if (encoding == "binary") {
    throw FileError(path + ":3: BINARY legacy VTK is not supported; write it as ASCII");
  }
  if (encoding != "ascii") {
    throw FileError(path + ":3: expected ASCII or BINARY, found " + in_quotes(trim(lines[2])));
  }
  // The body starts after the third line.
  std::size_t offset = 0;
  for (int k = 0; k < 3; ++k) {
    offset = content.find('\n', offset);
    offset = offset == std::string::npos ? content.size() : offset + 1;
  }
  VtkTokens tokens(path, content, offset, 4);
  if (tokens.expect("DATASET") != "DATASET") {
    throw FileError(tokens.where() + "expected 'DATASET POLYDATA'");
  }
  const std::string_view dataset = tokens.expect("DATASET type");
  if (dataset != "POLYDATA") {
    throw FileError(tokens.where() + "DATASET " + std::string(dataset) +
                    " is not supported (expected POLYDATA)");
  }

  MeshBuilder builder;
  bool have_points = false;
  bool have_polygons = false;
  for (std::string_view keyword = tokens.next(); !keyword.empty(); keyword = tokens.next()) {
    const std::string section(keyword);
    if (section == "POINTS") {
      const long long n = tokens.expect_integer("POINTS header");
      tokens.expect("POINTS type");
      if (n < 0 || n > max_vertices) {
        throw FileError(tokens.where() + "POINTS: count " + std::to_string(n) + " out of range");
      }
      for (long long i = 0; i < n; ++i) {
        const double x = tokens.expect_double("POINTS");
        const double y = tokens.expect_double("POINTS");
        const double z = tokens.expect_double("POINTS");
        builder.add_vertex(x, y, z);
      }
      have_points = true;
    } else if (section == "POLYGONS" || section == "VERTICES" || section == "LINES") {
      if (section == "POLYGONS" && !have_points) {
        throw FileError(tokens.where() + "POLYGONS before POINTS");
      }
      const VtkCells cells = read_vtk_cells(tokens, section);
      if (section != "POLYGONS") continue;  // points and polylines are not part of a surface
      have_polygons = true;
      std::vector<std::int32_t> polygon;
      for (std::size_t c = 0; c + 1 < cells.offsets.size(); ++c) {
        const std::string cell = path + ":" + std::to_string(cells.lines[c]) + ": POLYGONS cell " +
                                 std::to_string(c) + ": ";
        const long long length = cells.offsets[c + 1] - cells.offsets[c];
        if (length < 3) {
          throw FileError(cell + "has " + std::to_string(length) +
                          " vertices, expected at least 3");
        }
        polygon.clear();
        for (long long k = cells.offsets[c]; k < cells.offsets[c + 1]; ++k) {
          const long long index = cells.connectivity[static_cast<std::size_t>(k)];
          if (index < 0 || index >= builder.vertex_count()) {
            throw FileError(cell + "vertex index " + std::to_string(index) +
                            " out of range (mesh has " + std::to_string(builder.vertex_count()) +
                            " vertices)");
          }
          polygon.push_back(static_cast<std::int32_t>(index));
        }
        builder.add_polygon(polygon);
      }
    } else if (section == "TRIANGLE_STRIPS") {
      throw FileError(tokens.where() + "TRIANGLE_STRIPS are not supported (store POLYGONS)");
    } else if (section == "METADATA") {
      tokens.skip_block();
    } else if (section == "POINT_DATA" || section == "CELL_DATA" || section == "FIELD") {
      break;  // attributes come after the geometry in legacy VTK and are not needed here
    } else {
      throw FileError(tokens.where() + "unknown section " + in_quotes(keyword));
    }
  }
  if (!have_points) throw FileError(path + ": no POINTS section");
  if (!have_polygons) throw FileError(path + ": no POLYGONS section");
  return builder.finish(path);
}

std::string format_vtk(const TriangleMesh& mesh) {
  auto out = exact_text_stream();
  out << "# vtk DataFile Version 3.0\ncardiobo surface\nASCII\nDATASET POLYDATA\n"
      << "POINTS " << mesh.vertices.rows() << " double\n";
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v) {
    out << mesh.vertices(v, 0) << ' ' << mesh.vertices(v, 1) << ' ' << mesh.vertices(v, 2) << '\n';
  }
  out << "POLYGONS " << mesh.triangles.rows() << ' ' << 4 * mesh.triangles.rows() << '\n';
  for (Eigen::Index t = 0; t < mesh.triangles.rows(); ++t) {
    out << "3 " << mesh.triangles(t, 0) << ' ' << mesh.triangles(t, 1) << ' '
        << mesh.triangles(t, 2) << '\n';
  }
  return out.str();
}

}  // namespace cardiobo::surface_formats

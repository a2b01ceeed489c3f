// Surface meshes (.obj, .ply, .vtk) and electrode tables (.csv): readers and writers.
//
// Formats: Wavefront OBJ (Wavefront Technologies, "Object Files (.obj)", Advanced Visualizer
// manual, appendix B1); PLY (G. Turk, "The PLY Polygon File Format", 1994); legacy VTK (Kitware,
// "VTK File Formats", VTK User's Guide, simple legacy formats, versions 2.0–5.1).

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <locale>
#include <map>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "cardiobo/error.hpp"
#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/surface_io.hpp"
#include "io/text_fields.hpp"

namespace cardiobo {

namespace {

namespace fs = std::filesystem;
using text::is_space;
using text::parse_double;
using text::read_whole_file;
using text::split_csv;
using text::split_lines;
using text::trim;

constexpr const char* accepted_surface_extensions = ".obj, .ply, .vtk";
constexpr long long max_vertices = std::numeric_limits<std::int32_t>::max();

std::string lowercase(std::string_view text) {
  std::string result(text);
  for (char& c : result) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return result;
}

std::vector<std::string_view> split_whitespace(std::string_view text) {
  std::vector<std::string_view> tokens;
  std::size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && is_space(text[i])) ++i;
    const std::size_t start = i;
    while (i < text.size() && !is_space(text[i])) ++i;
    if (i > start) tokens.push_back(text.substr(start, i - start));
  }
  return tokens;
}

bool parse_integer(std::string_view token, long long& value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  const char* end = token.data() + token.size();
  const auto result = std::from_chars(token.data(), end, value);
  return result.ec == std::errc() && result.ptr == end && !token.empty();
}

std::string in_quotes(std::string_view token) { return "'" + std::string(token) + "'"; }

std::string surface_extension(const std::string& path) {
  return lowercase(fs::path(path).extension().string());
}

/// A stream for text output that writes doubles so that reading them back gives the same bits
/// (17 significant digits suffice for IEEE binary64) and ignores the global locale.
std::ostringstream exact_text_stream() {
  std::ostringstream out;
  out.imbue(std::locale::classic());
  out << std::setprecision(17);
  return out;
}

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

// ---- OBJ ------------------------------------------------------------------------------------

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

// ---- PLY ------------------------------------------------------------------------------------

enum class PlyType { int8, uint8, int16, uint16, int32, uint32, float32, float64 };

bool ply_type_from_name(std::string_view name, PlyType& type) {
  static const std::map<std::string_view, PlyType> names = {
      {"char", PlyType::int8},     {"int8", PlyType::int8},       {"uchar", PlyType::uint8},
      {"uint8", PlyType::uint8},   {"short", PlyType::int16},     {"int16", PlyType::int16},
      {"ushort", PlyType::uint16}, {"uint16", PlyType::uint16},   {"int", PlyType::int32},
      {"int32", PlyType::int32},   {"uint", PlyType::uint32},     {"uint32", PlyType::uint32},
      {"float", PlyType::float32}, {"float32", PlyType::float32}, {"double", PlyType::float64},
      {"float64", PlyType::float64}};
  const auto found = names.find(name);
  if (found == names.end()) return false;
  type = found->second;
  return true;
}

std::size_t ply_type_size(PlyType type) {
  switch (type) {
    case PlyType::int8:
    case PlyType::uint8: return 1;
    case PlyType::int16:
    case PlyType::uint16: return 2;
    case PlyType::int32:
    case PlyType::uint32:
    case PlyType::float32: return 4;
    case PlyType::float64: return 8;
  }
  return 0;
}

bool ply_type_is_integer(PlyType type) {
  return type != PlyType::float32 && type != PlyType::float64;
}

struct PlyProperty {
  std::string name;
  bool is_list = false;
  PlyType count_type = PlyType::uint8;  // lists only
  PlyType value_type = PlyType::float32;
};

struct PlyElement {
  std::string name;
  long long count = 0;
  std::vector<PlyProperty> properties;
};

enum class PlyFormat { ascii, binary_little_endian };

struct PlyHeader {
  PlyFormat format = PlyFormat::ascii;
  std::vector<PlyElement> elements;
  std::size_t body_offset = 0;  // first byte after the "end_header" line
  long body_first_line = 0;     // line number of that byte, for ASCII messages
};

PlyHeader parse_ply_header(const std::string& path, const std::string& content) {
  PlyHeader header;
  bool have_format = false;
  bool ended = false;
  std::size_t position = 0;
  long line_number = 0;
  while (position < content.size() && !ended) {
    std::size_t end = content.find('\n', position);
    if (end == std::string::npos) end = content.size();
    const std::string_view line(content.data() + position, end - position);
    position = end + 1;
    ++line_number;
    const auto where = [&] { return path + ":" + std::to_string(line_number) + ": header: "; };
    const auto tokens = split_whitespace(line);
    if (line_number == 1) {
      if (tokens.size() != 1 || tokens[0] != "ply") {
        throw FileError(path + ": header: first line is not 'ply' (not a PLY file)");
      }
      continue;
    }
    if (tokens.empty() || tokens[0] == "comment" || tokens[0] == "obj_info") continue;
    if (tokens[0] == "format") {
      if (tokens.size() < 2) throw FileError(where() + "format line without a format");
      if (tokens[1] == "ascii") {
        header.format = PlyFormat::ascii;
      } else if (tokens[1] == "binary_little_endian") {
        header.format = PlyFormat::binary_little_endian;
      } else {
        throw FileError(where() + "format " + std::string(tokens[1]) +
                        " is not supported (ascii and binary_little_endian are)");
      }
      have_format = true;
    } else if (tokens[0] == "element") {
      long long count = 0;
      if (tokens.size() != 3 || !parse_integer(tokens[2], count) || count < 0) {
        throw FileError(where() + "expected 'element <name> <count>'");
      }
      header.elements.push_back({std::string(tokens[1]), count, {}});
    } else if (tokens[0] == "property") {
      if (header.elements.empty()) throw FileError(where() + "property before any element");
      PlyProperty property;
      if (tokens.size() == 5 && tokens[1] == "list") {
        property.is_list = true;
        if (!ply_type_from_name(tokens[2], property.count_type) ||
            !ply_type_from_name(tokens[3], property.value_type)) {
          throw FileError(where() + "unknown type in " + in_quotes(line));
        }
        if (!ply_type_is_integer(property.count_type)) {
          throw FileError(where() + "list count type of '" + std::string(tokens[4]) +
                          "' must be an integer type");
        }
        property.name = std::string(tokens[4]);
      } else if (tokens.size() == 3) {
        if (!ply_type_from_name(tokens[1], property.value_type)) {
          throw FileError(where() + "unknown property type " + in_quotes(tokens[1]));
        }
        property.name = std::string(tokens[2]);
      } else {
        throw FileError(where() + "malformed property line " + in_quotes(line));
      }
      header.elements.back().properties.push_back(property);
    } else if (tokens[0] == "end_header") {
      ended = true;
    } else {
      throw FileError(where() + "unknown keyword " + in_quotes(tokens[0]));
    }
  }
  if (!ended) throw FileError(path + ": header: no 'end_header' line (truncated file?)");
  if (!have_format) throw FileError(path + ": header: no 'format' line");
  header.body_offset = std::min(position, content.size());
  header.body_first_line = line_number + 1;
  return header;
}

/// Where the vertex positions and face indices sit in the element layout of a PLY header.
struct PlyLayout {
  std::size_t vertex_element = 0;
  std::size_t face_element = 0;
  std::size_t xyz[3] = {0, 0, 0};
  std::size_t indices = 0;
};

PlyLayout find_ply_layout(const std::string& path, const PlyHeader& header) {
  PlyLayout layout;
  const auto find_element = [&](const char* name) {
    for (std::size_t e = 0; e < header.elements.size(); ++e) {
      if (header.elements[e].name == name) return e;
    }
    throw FileError(path + ": header: no '" + std::string(name) + "' element");
  };
  layout.vertex_element = find_element("vertex");
  layout.face_element = find_element("face");

  const PlyElement& vertex = header.elements[layout.vertex_element];
  if (vertex.count > max_vertices) {
    throw FileError(path + ": header: " + std::to_string(vertex.count) +
                    " vertices are more than 32-bit indices can address");
  }
  const char* axes[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    bool found = false;
    for (std::size_t p = 0; p < vertex.properties.size(); ++p) {
      if (vertex.properties[p].name == axes[k] && !vertex.properties[p].is_list) {
        layout.xyz[k] = p;
        found = true;
      }
    }
    if (!found) {
      throw FileError(path + ": header: element 'vertex' has no scalar property '" +
                      std::string(axes[k]) + "'");
    }
  }

  const PlyElement& face = header.elements[layout.face_element];
  bool found = false;
  for (std::size_t p = 0; p < face.properties.size(); ++p) {
    const PlyProperty& property = face.properties[p];
    if (property.is_list &&
        (property.name == "vertex_indices" || property.name == "vertex_index")) {
      if (!ply_type_is_integer(property.value_type)) {
        throw FileError(path + ": header: face property '" + property.name +
                        "' must hold integers");
      }
      layout.indices = p;
      found = true;
    }
  }
  if (!found) {
    throw FileError(path + ": header: element 'face' has no list property 'vertex_indices' "
                    "(or 'vertex_index')");
  }
  return layout;
}

/// Reads the body one value at a time in either encoding, so that the element walk that follows
/// is written once. Every PLY type (at most 32-bit integers, binary64) is exact in a double.
class PlyBodyReader {
 public:
  PlyBodyReader(const std::string& path, const std::string& content, const PlyHeader& header)
      : path_(path), content_(content), format_(header.format), position_(header.body_offset),
        line_number_(header.body_first_line - 1) {}

  /// Starts element instance @p index of @p element (ASCII: one instance per line).
  void begin_instance(const std::string& element, long long index) {
    element_ = &element;
    index_ = index;
    if (format_ != PlyFormat::ascii) return;
    tokens_.clear();
    next_token_ = 0;
    while (tokens_.empty()) {
      if (position_ >= content_.size()) fail_truncated();
      std::size_t end = content_.find('\n', position_);
      if (end == std::string::npos) end = content_.size();
      tokens_ = split_whitespace(std::string_view(content_.data() + position_, end - position_));
      position_ = end + 1;
      ++line_number_;
    }
  }

  void end_instance() {
    if (format_ == PlyFormat::ascii && next_token_ != tokens_.size()) {
      throw FileError(where() + std::to_string(tokens_.size() - next_token_) +
                      " values more than the header declares");
    }
  }

  double read(PlyType type) {
    if (format_ == PlyFormat::ascii) return read_ascii(type);
    return read_binary(type);
  }

  std::string where() const {
    std::string location = path_ + ":";
    if (format_ == PlyFormat::ascii) location += std::to_string(line_number_) + ":";
    return location + " " + *element_ + " " + std::to_string(index_) + ": ";
  }

 private:
  [[noreturn]] void fail_truncated() const {
    throw FileError(path_ + ": " + *element_ + " " + std::to_string(index_) +
                    ": unexpected end of file (the header declares more; truncated file?)");
  }

  double read_ascii(PlyType type) {
    if (next_token_ >= tokens_.size()) {
      throw FileError(where() + "fewer values than the header declares");
    }
    const std::string_view token = tokens_[next_token_++];
    if (ply_type_is_integer(type)) {
      long long value = 0;
      if (!parse_integer(token, value)) {
        throw FileError(where() + in_quotes(token) + " is not an integer");
      }
      return static_cast<double>(value);
    }
    double value = 0.0;
    if (!parse_double(token, value)) {
      throw FileError(where() + in_quotes(token) + " is not a number");
    }
    return value;
  }

  double read_binary(PlyType type) {
    const std::size_t size = ply_type_size(type);
    if (content_.size() - std::min(position_, content_.size()) < size) fail_truncated();
    // Assembled byte by byte so the result does not depend on the host's byte order.
    std::uint64_t bits = 0;
    for (std::size_t b = 0; b < size; ++b) {
      bits |= static_cast<std::uint64_t>(static_cast<unsigned char>(content_[position_ + b]))
              << (8 * b);
    }
    position_ += size;
    switch (type) {
      case PlyType::int8: return static_cast<std::int8_t>(bits);
      case PlyType::uint8: return static_cast<std::uint8_t>(bits);
      case PlyType::int16: return static_cast<std::int16_t>(bits);
      case PlyType::uint16: return static_cast<std::uint16_t>(bits);
      case PlyType::int32: return static_cast<std::int32_t>(bits);
      case PlyType::uint32: return static_cast<std::uint32_t>(bits);
      case PlyType::float32: {
        const auto narrow = static_cast<std::uint32_t>(bits);
        float value;
        std::memcpy(&value, &narrow, sizeof value);
        return value;
      }
      case PlyType::float64: {
        double value;
        std::memcpy(&value, &bits, sizeof value);
        return value;
      }
    }
    return 0.0;
  }

  const std::string& path_;
  const std::string& content_;
  PlyFormat format_;
  std::size_t position_;
  long line_number_;
  const std::string* element_ = nullptr;
  long long index_ = 0;
  std::vector<std::string_view> tokens_;
  std::size_t next_token_ = 0;
};

TriangleMesh parse_ply(const std::string& path, const std::string& content) {
  const PlyHeader header = parse_ply_header(path, content);
  const PlyLayout layout = find_ply_layout(path, header);
  const long long n_vertices = header.elements[layout.vertex_element].count;

  MeshBuilder builder;
  PlyBodyReader reader(path, content, header);
  std::vector<std::int32_t> polygon;
  for (std::size_t e = 0; e < header.elements.size(); ++e) {
    const PlyElement& element = header.elements[e];
    // An instance without properties takes no bytes of a binary body: walking a declared count
    // of 10^12 of them one by one would read nothing and never end.
    if (header.format == PlyFormat::binary_little_endian && element.properties.empty()) continue;
    for (long long i = 0; i < element.count; ++i) {
      reader.begin_instance(element.name, i);
      double xyz[3] = {0.0, 0.0, 0.0};
      for (std::size_t p = 0; p < element.properties.size(); ++p) {
        const PlyProperty& property = element.properties[p];
        if (!property.is_list) {
          const double value = reader.read(property.value_type);
          if (e == layout.vertex_element) {
            for (int k = 0; k < 3; ++k) {
              if (p == layout.xyz[k]) xyz[k] = value;
            }
          }
          continue;
        }
        const double count = reader.read(property.count_type);
        if (count < 0) throw FileError(reader.where() + property.name + ": negative list length");
        const bool is_face = e == layout.face_element && p == layout.indices;
        if (is_face && count < 3) {
          throw FileError(reader.where() + "face has " + std::to_string(static_cast<long>(count)) +
                          " vertices, expected at least 3");
        }
        polygon.clear();
        for (long long k = 0; k < static_cast<long long>(count); ++k) {
          const double value = reader.read(property.value_type);
          if (!is_face) continue;
          if (value < 0 || value >= static_cast<double>(n_vertices)) {
            throw FileError(reader.where() + "vertex index " +
                            std::to_string(static_cast<long long>(value)) +
                            " out of range (mesh has " + std::to_string(n_vertices) +
                            " vertices)");
          }
          polygon.push_back(static_cast<std::int32_t>(value));
        }
        if (is_face) builder.add_polygon(polygon);
      }
      if (e == layout.vertex_element) builder.add_vertex(xyz[0], xyz[1], xyz[2]);
      reader.end_instance();
    }
  }
  return builder.finish(path);
}

std::string format_ply(const TriangleMesh& mesh) {
  auto out = exact_text_stream();
  out << "ply\nformat ascii 1.0\ncomment written by cardiobo\n"
      << "element vertex " << mesh.vertices.rows() << '\n'
      << "property double x\nproperty double y\nproperty double z\n"
      << "element face " << mesh.triangles.rows() << '\n'
      << "property list uchar int vertex_indices\nend_header\n";
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v) {
    out << mesh.vertices(v, 0) << ' ' << mesh.vertices(v, 1) << ' ' << mesh.vertices(v, 2) << '\n';
  }
  for (Eigen::Index t = 0; t < mesh.triangles.rows(); ++t) {
    out << "3 " << mesh.triangles(t, 0) << ' ' << mesh.triangles(t, 1) << ' '
        << mesh.triangles(t, 2) << '\n';
  }
  return out.str();
}

// ---- legacy VTK -----------------------------------------------------------------------------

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

// ---- electrodes CSV -------------------------------------------------------------------------

std::string default_electrode_name(std::size_t index) {
  std::ostringstream name;
  name << 'E' << std::setw(3) << std::setfill('0') << index + 1;
  return name.str();
}

}  // namespace

TriangleMesh read_surface(const std::string& path) {
  const std::string extension = surface_extension(path);
  if (extension != ".obj" && extension != ".ply" && extension != ".vtk") {
    throw FileError(path + ": unknown surface format '" + extension + "' (accepted: " +
                    accepted_surface_extensions + ")");
  }
  const std::string content = read_whole_file(path);
  TriangleMesh mesh = extension == ".obj"   ? parse_obj(path, content)
                      : extension == ".ply" ? parse_ply(path, content)
                                            : parse_vtk(path, content);
  validate_surface(mesh, path);
  return mesh;
}

void write_surface(const std::string& path, const TriangleMesh& mesh) {
  const std::string extension = surface_extension(path);
  if (extension != ".obj" && extension != ".ply" && extension != ".vtk") {
    throw FileError(path + ": unknown surface format '" + extension + "' (accepted: " +
                    accepted_surface_extensions + ")");
  }
  // A mesh that read_surface would refuse is refused here, so every file written reads back.
  validate_surface(mesh, path);
  const std::string text = extension == ".obj"   ? format_obj(mesh)
                           : extension == ".ply" ? format_ply(mesh)
                                                 : format_vtk(mesh);
  write_text_file_atomically(path, text);
}

ElectrodeTable read_electrodes_csv(const std::string& path) {
  const std::string content = read_whole_file(path);
  // Column positions of name, x, y, z in a row; name is −1 when the file has none.
  int name_column = -1;
  int xyz_columns[3] = {0, 1, 2};
  std::size_t n_columns = 0;
  bool layout_known = false;
  const char* axis_names[3] = {"x", "y", "z"};

  std::vector<std::string> names;
  std::vector<double> coordinates;
  std::map<std::string, long> first_line_of_name;

  const auto lines = split_lines(content);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const long line_number = static_cast<long>(i) + 1;
    const std::string where = path + ":" + std::to_string(line_number) + ": ";
    const std::string_view line = trim(lines[i]);
    if (line.empty() || line.front() == '#') continue;
    const auto fields = split_csv(line);

    if (!layout_known) {
      layout_known = true;
      n_columns = fields.size();
      // Data rows hold three numbers; a header holds column names, none of them a number.
      const bool is_header = std::none_of(fields.begin(), fields.end(), [](std::string_view f) {
        double ignored = 0.0;
        return parse_double(f, ignored);
      });
      if (is_header) {
        int found[4] = {-1, -1, -1, -1};  // name, x, y, z
        const char* known[4] = {"name", "x", "y", "z"};
        for (std::size_t c = 0; c < fields.size(); ++c) {
          const std::string column = lowercase(fields[c]);
          const auto match = std::find_if(std::begin(known), std::end(known),
                                          [&](const char* k) { return column == k; });
          if (match == std::end(known)) {
            throw FileError(where + "header: unknown column " + in_quotes(fields[c]) +
                            " (expected name, x, y, z)");
          }
          int& slot = found[match - std::begin(known)];
          if (slot >= 0) {
            throw FileError(where + "header: column " + in_quotes(column) + " appears twice");
          }
          slot = static_cast<int>(c);
        }
        for (int k = 0; k < 3; ++k) {
          if (found[k + 1] < 0) {
            throw FileError(where + "header: no column '" + std::string(axis_names[k]) + "'");
          }
          xyz_columns[k] = found[k + 1];
        }
        name_column = found[0];
        continue;
      }
      if (n_columns == 4) {
        name_column = 0;
        for (int k = 0; k < 3; ++k) xyz_columns[k] = k + 1;
      } else if (n_columns != 3) {
        throw FileError(where + "expected 3 (x,y,z) or 4 (name,x,y,z) columns, found " +
                        std::to_string(n_columns));
      }
    }

    if (fields.size() != n_columns) {
      throw FileError(where + "expected " + std::to_string(n_columns) + " columns, found " +
                      std::to_string(fields.size()));
    }
    for (int k = 0; k < 3; ++k) {
      const std::string_view field = fields[static_cast<std::size_t>(xyz_columns[k])];
      double value = 0.0;
      if (!parse_double(field, value)) {
        throw FileError(where + axis_names[k] + ": " + in_quotes(field) + " is not a number");
      }
      if (!std::isfinite(value)) {
        throw FileError(where + axis_names[k] + ": " + in_quotes(field) + " is not finite");
      }
      coordinates.push_back(value);
    }
    std::string name = name_column >= 0 ? std::string(fields[static_cast<std::size_t>(name_column)])
                                        : default_electrode_name(names.size());
    if (name.empty()) throw FileError(where + "name: empty");
    const auto [previous, inserted] = first_line_of_name.emplace(name, line_number);
    if (!inserted) {
      throw FileError(where + "name: " + in_quotes(name) + " already used on line " +
                      std::to_string(previous->second));
    }
    names.push_back(std::move(name));
  }
  if (names.empty()) throw FileError(path + ": no electrodes");

  ElectrodeTable table;
  table.names = std::move(names);
  table.positions = Eigen::Map<const Points>(coordinates.data(),
                                             static_cast<Eigen::Index>(coordinates.size() / 3), 3);
  return table;
}

void write_electrodes_csv(const std::string& path, const ElectrodeTable& table) {
  if (static_cast<Eigen::Index>(table.names.size()) != table.positions.rows()) {
    throw InputError(path + ": electrodes: " + std::to_string(table.names.size()) + " names for " +
                     std::to_string(table.positions.rows()) + " positions");
  }
  auto out = exact_text_stream();
  out << "name,x,y,z\n";
  for (std::size_t i = 0; i < table.names.size(); ++i) {
    const std::string& name = table.names[i];
    const std::string where = path + ": electrode " + std::to_string(i) + ": ";
    // The reader trims fields, splits on commas and skips lines starting with '#'; a name that
    // would not survive that is refused rather than written wrongly.
    if (name.empty() || name.front() == '#' || name.find_first_of(",\n\r") != std::string::npos ||
        trim(name).size() != name.size()) {
      throw InputError(where + "name " + in_quotes(name) +
                       " cannot be stored in CSV (empty, leading '#', comma, line break or "
                       "surrounding spaces)");
    }
    const auto row = table.positions.row(static_cast<Eigen::Index>(i));
    if (!row.allFinite()) throw InputError(where + "position is not finite");
    out << name << ',' << row(0) << ',' << row(1) << ',' << row(2) << '\n';
  }
  write_text_file_atomically(path, out.str());
}

}  // namespace cardiobo

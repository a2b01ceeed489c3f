// PLY surfaces (ascii and binary_little_endian) for read_surface and write_surface.
//
// Format: G. Turk, "The PLY Polygon File Format", 1994.

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "cardiobo/support/error.hpp"
#include "io/surface_formats.hpp"
#include "io/text_fields.hpp"

namespace cardiobo::surface_formats {

namespace {

using text::parse_double;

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

}  // namespace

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

}  // namespace cardiobo::surface_formats

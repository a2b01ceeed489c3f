#include "cardiobo/io/opencarp.hpp"

#include <fmt/format.h>

#include <array>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string_view>
#include <system_error>

#include "cardiobo/support/error.hpp"
#include "cardiobo/io/atomic_file.hpp"

namespace cardiobo {

namespace {

namespace fs = std::filesystem;

// The whitespace-separated tokens of one line. The longest record we read has 6 tokens ("Tt" +
// 4 nodes + tag, or two directions in a .lon); a fixed capacity avoids an allocation per line
// on meshes with millions of elements, while `count` still reports how many there really were.
struct Tokens {
  static constexpr std::size_t capacity = 8;
  std::array<std::string_view, capacity> items;
  std::size_t count = 0;
};

Tokens split(std::string_view line) {
  Tokens tokens;
  std::size_t i = 0;
  auto is_space = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; };
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    if (i == line.size()) break;
    std::size_t start = i;
    while (i < line.size() && !is_space(line[i])) ++i;
    if (tokens.count < Tokens::capacity) tokens.items[tokens.count] = line.substr(start, i - start);
    ++tokens.count;
  }
  return tokens;
}

// Reads a text file line by line, skipping blank lines (editors and scripts often leave a
// trailing one), and knows the current line number for error messages.
class LineReader {
 public:
  explicit LineReader(std::string path) : path_(std::move(path)), in_(path_) {
    if (!in_) throw FileError(path_ + ": cannot open");
  }

  // The next non-blank line's tokens; false at the end of the file.
  bool next(Tokens& tokens) {
    while (std::getline(in_, line_)) {
      ++line_number_;
      tokens = split(line_);
      if (tokens.count > 0) return true;
    }
    if (in_.bad()) fail("read error");
    return false;
  }

  [[noreturn]] void fail(const std::string& problem) const { fail_at(line_number_, problem); }

  // For a file that ends early: the line where the missing record was expected.
  [[noreturn]] void fail_at_end(const std::string& problem) const { fail_at(line_number_ + 1, problem); }

  const std::string& path() const { return path_; }

 private:
  [[noreturn]] void fail_at(std::size_t line, const std::string& problem) const {
    throw FileError(fmt::format("{}:{}: {}", path_, line, problem));
  }

  std::string path_;
  std::ifstream in_;
  std::string line_;
  std::size_t line_number_ = 0;
};

std::int64_t parse_integer(const LineReader& reader, std::string_view token, const char* what) {
  std::int64_t value = 0;
  const char* end = token.data() + token.size();
  auto [ptr, ec] = std::from_chars(token.data(), end, value);
  if (ec == std::errc::result_out_of_range) {
    reader.fail(fmt::format("{} '{}' is out of range", what, token));
  }
  if (ec != std::errc() || ptr != end) {
    reader.fail(fmt::format("expected an integer for the {}, found '{}'", what, token));
  }
  return value;
}

std::int32_t parse_int32(const LineReader& reader, std::string_view token, const char* what) {
  std::int64_t value = parse_integer(reader, token, what);
  if (value < std::numeric_limits<std::int32_t>::min() || value > std::numeric_limits<std::int32_t>::max()) {
    reader.fail(fmt::format("{} '{}' is out of range", what, token));
  }
  return static_cast<std::int32_t>(value);
}

// A node index in [0, limit); `bound` names the limit in the message ("the mesh has 8 nodes").
std::int32_t parse_index(const LineReader& reader, std::string_view token, std::int64_t limit, const char* bound) {
  std::int64_t value = parse_integer(reader, token, "node index");
  if (value < 0 || value >= limit) reader.fail(fmt::format("node index {} is out of range ({})", value, bound));
  return static_cast<std::int32_t>(value);
}

double parse_double(const LineReader& reader, std::string_view token, const char* what) {
  // from_chars, unlike strtod, ignores the locale and rejects a leading '+', which some
  // writers emit; strip it so such files still read.
  std::string_view digits = token;
  if (digits.size() > 1 && digits[0] == '+' && digits[1] != '-') digits.remove_prefix(1);
  double value = 0.0;
  const char* end = digits.data() + digits.size();
  auto [ptr, ec] = std::from_chars(digits.data(), end, value);
  if (ec == std::errc::result_out_of_range) {
    reader.fail(fmt::format("{} '{}' is out of the range of a double", what, token));
  }
  if (ec != std::errc() || ptr != end) {
    reader.fail(fmt::format("expected a number for the {}, found '{}'", what, token));
  }
  if (!std::isfinite(value)) reader.fail(fmt::format("{} '{}' is not a finite number", what, token));
  return value;
}

// The count on the first line of .pts, .elem and .vtx files.
std::int64_t read_count(LineReader& reader, const char* what) {
  Tokens tokens;
  if (!reader.next(tokens)) reader.fail_at_end(fmt::format("file is empty, expected the number of {}", what));
  if (tokens.count != 1) {
    reader.fail(fmt::format("expected the number of {} alone on the line, found {} values", what, tokens.count));
  }
  std::int64_t count = parse_integer(reader, tokens.items[0], fmt::format("number of {}", what).c_str());
  if (count < 0) reader.fail(fmt::format("the number of {} is negative ({})", what, count));
  return count;
}

// Called once all `expected` records are read: anything after them means the count is wrong.
void expect_end(LineReader& reader, std::int64_t expected, const char* what) {
  Tokens tokens;
  if (reader.next(tokens)) {
    reader.fail(fmt::format("more {} than the {} announced on the first line", what, expected));
  }
}

Points read_pts(const std::string& path) {
  LineReader reader(path);
  std::int64_t n = read_count(reader, "nodes");
  std::vector<double> coordinates;
  Tokens tokens;
  for (std::int64_t i = 0; i < n; ++i) {
    if (!reader.next(tokens)) reader.fail_at_end(fmt::format("file ends after {} of {} nodes", i, n));
    if (tokens.count != 3) reader.fail(fmt::format("expected 3 coordinates 'x y z', found {} values", tokens.count));
    for (std::size_t k = 0; k < 3; ++k) coordinates.push_back(parse_double(reader, tokens.items[k], "coordinate"));
  }
  expect_end(reader, n, "node lines");
  return Eigen::Map<const Points>(coordinates.data(), static_cast<Eigen::Index>(n), 3);
}

void read_elem(const std::string& path, std::int64_t n_nodes, TetMesh& mesh) {
  LineReader reader(path);
  std::int64_t m = read_count(reader, "elements");
  const std::string bound = fmt::format("the mesh has {} nodes", n_nodes);
  std::vector<std::int32_t> nodes;
  std::vector<std::int32_t> tags;
  Tokens tokens;
  for (std::int64_t e = 0; e < m; ++e) {
    if (!reader.next(tokens)) reader.fail_at_end(fmt::format("file ends after {} of {} elements", e, m));
    if (tokens.items[0] != "Tt") {
      reader.fail(fmt::format("element type '{}' is not supported (tetrahedral meshes only)", tokens.items[0]));
    }
    // The region tag is optional in openCARP's element format; an untagged element is region 0.
    if (tokens.count != 5 && tokens.count != 6) {
      reader.fail(fmt::format("expected 'Tt n0 n1 n2 n3 [tag]', found {} values", tokens.count));
    }
    for (std::size_t k = 1; k <= 4; ++k) nodes.push_back(parse_index(reader, tokens.items[k], n_nodes, bound.c_str()));
    tags.push_back(tokens.count == 6 ? parse_int32(reader, tokens.items[5], "element tag") : 0);
  }
  expect_end(reader, m, "element lines");
  mesh.tets = Eigen::Map<const Tetrahedra>(nodes.data(), static_cast<Eigen::Index>(m), 4);
  mesh.tags = std::move(tags);
}

// Reads fibres (and sheets) and returns the number of element lines, so that the caller can
// compare it with the .elem count.
std::int64_t read_lon(const std::string& path, TetMesh& mesh) {
  LineReader reader(path);
  Tokens tokens;
  if (!reader.next(tokens)) reader.fail_at_end("file is empty, expected the number of directions '1' or '2'");
  // Current files start with the number of directions per element; older ones start directly
  // with the first element's directions (3 or 6 numbers), which a one-token line cannot be.
  bool has_header = tokens.count == 1;
  std::size_t directions = 0;
  if (has_header) {
    std::int64_t header = parse_integer(reader, tokens.items[0], "number of directions");
    if (header != 1 && header != 2) {
      reader.fail(fmt::format("expected the number of directions per element, 1 or 2, found {}", header));
    }
    directions = static_cast<std::size_t>(header);
  } else if (tokens.count == 3 || tokens.count == 6) {
    directions = tokens.count / 3;
  } else {
    reader.fail(fmt::format("expected a header '1' or '2', or 3 or 6 direction components, found {} values",
                            tokens.count));
  }
  const std::size_t per_line = 3 * directions;
  std::vector<double> values;
  bool have_line = !has_header || reader.next(tokens);
  std::int64_t elements = 0;
  while (have_line) {
    if (tokens.count != per_line) {
      reader.fail(fmt::format("expected {} direction components, found {} values", per_line, tokens.count));
    }
    for (std::size_t k = 0; k < per_line; ++k) {
      values.push_back(parse_double(reader, tokens.items[k], "direction component"));
    }
    ++elements;
    have_line = reader.next(tokens);
  }
  if (elements == 0) {
    // A header and no element lines: no data to take column blocks of (the caller compares the
    // count with the .elem file's).
    mesh.fibres = Points(0, 3);
    mesh.sheets = Points(0, 3);
    return 0;
  }
  const auto rows = static_cast<Eigen::Index>(elements);
  Eigen::Map<const MatrixRM> all(values.data(), rows, static_cast<Eigen::Index>(per_line));
  mesh.fibres = all.leftCols<3>();
  mesh.sheets = directions == 2 ? Points(all.rightCols<3>()) : Points(0, 3);
  return elements;
}

std::string strip_pts_extension(const std::string& base) {
  const std::string extension = ".pts";
  if (base.size() > extension.size() && base.compare(base.size() - extension.size(), extension.size(), extension) == 0) {
    return base.substr(0, base.size() - extension.size());
  }
  return base;
}

// Formats into a buffer that goes to the file every MiB, so that large meshes neither make one
// write call per number nor hold the whole text in memory.
class TextSink {
 public:
  explicit TextSink(std::ofstream& out) : out_(out) {}
  TextSink(const TextSink&) = delete;
  TextSink& operator=(const TextSink&) = delete;

  template <typename... Args>
  void print(fmt::format_string<Args...> format, Args&&... args) {
    fmt::format_to(std::back_inserter(buffer_), format, std::forward<Args>(args)...);
    if (buffer_.size() >= (std::size_t{1} << 20)) flush();
  }

  void flush() {
    out_.write(buffer_.data(), static_cast<std::streamsize>(buffer_.size()));
    buffer_.clear();
  }

 private:
  std::ofstream& out_;
  fmt::memory_buffer buffer_;
};

// Writes through a temporary file so a failure never leaves a truncated mesh file behind.
template <typename Body>
void write_atomically(const std::string& path, Body&& body) {
  AtomicOutput output(path);
  {
    std::ofstream out(output.temporary_path(), std::ios::binary | std::ios::trunc);
    if (!out) throw FileError(path + ": cannot open '" + output.temporary_path() + "' for writing");
    TextSink sink(out);
    body(sink);
    sink.flush();
    out.flush();
    if (!out) throw FileError(path + ": write failed");
  }
  output.commit();
}

// The reader rejects what the format cannot hold; check it here so that a file we write always
// reads back.
void check_writable(const std::string& base, const TetMesh& mesh) {
  if (!mesh.points.allFinite()) throw InputError(base + ".pts: node coordinates contain NaN or Inf");
  const Eigen::Index m = mesh.tets.rows();
  if (static_cast<Eigen::Index>(mesh.tags.size()) != m) {
    throw InputError(fmt::format("{}.elem: {} tags for {} tetrahedra", base, mesh.tags.size(), m));
  }
  if (m > 0 && (mesh.tets.minCoeff() < 0 || mesh.tets.maxCoeff() >= mesh.points.rows())) {
    throw InputError(fmt::format("{}.elem: a node index is outside [0, {})", base, mesh.points.rows()));
  }
  if (mesh.fibres.rows() != 0 && mesh.fibres.rows() != m) {
    throw InputError(fmt::format("{}.lon: {} fibre directions for {} tetrahedra", base, mesh.fibres.rows(), m));
  }
  if (mesh.sheets.rows() != 0 && mesh.sheets.rows() != mesh.fibres.rows()) {
    throw InputError(fmt::format("{}.lon: {} sheet directions for {} fibre directions", base, mesh.sheets.rows(),
                                 mesh.fibres.rows()));
  }
  if (!mesh.fibres.allFinite() || !mesh.sheets.allFinite()) {
    throw InputError(base + ".lon: fibre or sheet directions contain NaN or Inf");
  }
}

}  // namespace

TetMesh read_opencarp(const std::string& base) {
  const std::string stem = strip_pts_extension(base);
  const std::string elem_path = stem + ".elem";
  const std::string lon_path = stem + ".lon";
  TetMesh mesh;
  mesh.points = read_pts(stem + ".pts");
  if (mesh.points.rows() == 0) throw FileError(stem + ".pts: holds no nodes (its count line says 0)");
  std::error_code ec;
  const bool has_elem = fs::exists(elem_path, ec);
  if (has_elem) {
    read_elem(elem_path, mesh.points.rows(), mesh);
  } else {
    mesh.tets.resize(0, 4);
  }
  if (fs::exists(lon_path, ec)) {
    std::int64_t lon_elements = read_lon(lon_path, mesh);
    if (!has_elem) {
      throw FileError(fmt::format("{}: holds directions for {} elements but {} does not exist", lon_path, lon_elements,
                                  elem_path));
    }
    if (lon_elements != mesh.tets.rows()) {
      throw FileError(fmt::format("{}: holds directions for {} elements but {} has {} elements", lon_path,
                                  lon_elements, elem_path, mesh.tets.rows()));
    }
  } else {
    mesh.fibres.resize(0, 3);
    mesh.sheets.resize(0, 3);
  }
  return mesh;
}

void write_opencarp(const std::string& base, const TetMesh& mesh) {
  const std::string stem = strip_pts_extension(base);
  check_writable(stem, mesh);
  // "{}" prints the shortest decimal that parses back to the same double, so the round trip is
  // exact without the noise digits of %.17g.
  write_atomically(stem + ".pts", [&](TextSink& out) {
    out.print("{}\n", mesh.points.rows());
    for (Eigen::Index i = 0; i < mesh.points.rows(); ++i) {
      out.print("{} {} {}\n", mesh.points(i, 0), mesh.points(i, 1), mesh.points(i, 2));
    }
  });
  if (mesh.tets.rows() > 0) {
    write_atomically(stem + ".elem", [&](TextSink& out) {
      out.print("{}\n", mesh.tets.rows());
      for (Eigen::Index e = 0; e < mesh.tets.rows(); ++e) {
        out.print("Tt {} {} {} {} {}\n", mesh.tets(e, 0), mesh.tets(e, 1),
                       mesh.tets(e, 2), mesh.tets(e, 3), mesh.tags[static_cast<std::size_t>(e)]);
      }
    });
  }
  if (mesh.fibres.rows() > 0) {
    const bool with_sheets = mesh.sheets.rows() > 0;
    write_atomically(stem + ".lon", [&](TextSink& out) {
      out.print("{}\n", with_sheets ? 2 : 1);
      for (Eigen::Index e = 0; e < mesh.fibres.rows(); ++e) {
        out.print("{} {} {}", mesh.fibres(e, 0), mesh.fibres(e, 1), mesh.fibres(e, 2));
        if (with_sheets) {
          out.print(" {} {} {}", mesh.sheets(e, 0), mesh.sheets(e, 1), mesh.sheets(e, 2));
        }
        out.print("\n");
      }
    });
  }
}

std::vector<std::int32_t> read_vtx(const std::string& path) {
  LineReader reader(path);
  std::int64_t n = read_count(reader, "nodes");
  Tokens tokens;
  if (!reader.next(tokens)) reader.fail_at_end("file ends before the domain line 'intra' or 'extra'");
  if (tokens.count != 1 || (tokens.items[0] != "intra" && tokens.items[0] != "extra")) {
    reader.fail(fmt::format("expected the domain 'intra' or 'extra', found '{}'", tokens.items[0]));
  }
  std::vector<std::int32_t> nodes;
  for (std::int64_t i = 0; i < n; ++i) {
    if (!reader.next(tokens)) reader.fail_at_end(fmt::format("file ends after {} of {} node indices", i, n));
    if (tokens.count != 1) reader.fail(fmt::format("expected one node index, found {} values", tokens.count));
    nodes.push_back(parse_index(reader, tokens.items[0], std::int64_t{std::numeric_limits<std::int32_t>::max()} + 1,
                                "indices run from 0 to 2147483647"));
  }
  expect_end(reader, n, "node indices");
  return nodes;
}

void write_vtx(const std::string& path, const std::vector<std::int32_t>& nodes) {
  for (std::int32_t node : nodes) {
    if (node < 0) throw InputError(fmt::format("{}: negative node index {}", path, node));
  }
  write_atomically(path, [&](TextSink& out) {
    out.print("{}\nintra\n", nodes.size());
    for (std::int32_t node : nodes) out.print("{}\n", node);
  });
}

}  // namespace cardiobo

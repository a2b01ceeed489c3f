#include "cardiobo/io/xdmf.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string_view>
#include <utility>

#include "cardiobo/io/atomic_file.hpp"

namespace cardiobo {

namespace {

struct NumberType {
  const char* name;
  int precision_bytes;
};

NumberType number_type(XdmfNumber number) {
  switch (number) {
    case XdmfNumber::Float32: return {"Float", 4};
    case XdmfNumber::Float64: return {"Float", 8};
    case XdmfNumber::Int32: return {"Int", 4};
    case XdmfNumber::UInt8: return {"UChar", 1};
  }
  throw std::invalid_argument("XdmfWriter: unknown XdmfNumber value");
}

// XML 1.0 cannot represent most control characters at all, not even as character references,
// so a name holding one is refused rather than written into a file no parser accepts.
void check_xml_text(std::string_view text, const char* what) {
  for (char c : text) {
    auto u = static_cast<unsigned char>(c);
    if (u < 0x20 && c != '\t' && c != '\n' && c != '\r') {
      throw std::invalid_argument(fmt::format("XdmfWriter: {} '{}' contains a control character", what, text));
    }
  }
}

// Escapes for both attribute values (quoted with ") and element text.
std::string escaped(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: out += c;
    }
  }
  return out;
}

// Emits indented XML; the document is small (a few lines per grid and time step), so it is
// simply built in memory.
class XmlText {
 public:
  template <typename... Args>
  void line(int depth, fmt::format_string<Args...> format, Args&&... args) {
    text_.append(static_cast<std::size_t>(2 * depth), ' ');
    fmt::format_to(std::back_inserter(text_), format, std::forward<Args>(args)...);
    text_ += '\n';
  }
  std::string take() { return std::move(text_); }

 private:
  std::string text_;
};

std::string dimensions(std::size_t rows, std::size_t columns) {
  return columns == 1 ? fmt::format("{}", rows) : fmt::format("{} {}", rows, columns);
}

}  // namespace

XdmfWriter::XdmfWriter(std::string h5_file_name) : h5_file_name_(std::move(h5_file_name)) {
  if (h5_file_name_.empty()) throw std::invalid_argument("XdmfWriter: the HDF5 file name is empty");
  check_xml_text(h5_file_name_, "HDF5 file name");
}

XdmfWriter::Grid& XdmfWriter::grid_named(const std::string& grid) {
  auto it = std::find_if(grids_.begin(), grids_.end(), [&](const Grid& g) { return g.name == grid; });
  if (it == grids_.end()) {
    throw std::invalid_argument("XdmfWriter: no grid named '" + grid + "' (add_point_cloud or add_surface first)");
  }
  return *it;
}

void XdmfWriter::add_point_cloud(const std::string& grid, const std::string& coords_path, std::size_t n) {
  check_xml_text(grid, "grid name");
  check_xml_text(coords_path, "dataset path");
  if (std::any_of(grids_.begin(), grids_.end(), [&](const Grid& g) { return g.name == grid; })) {
    throw std::invalid_argument("XdmfWriter: a grid named '" + grid + "' already exists");
  }
  Grid g;
  g.name = grid;
  g.coords_path = coords_path;
  g.n_points = n;
  grids_.push_back(std::move(g));
}

// A surface or a volume is a point cloud (its vertices) that also has cells.
void XdmfWriter::add_cells(const std::string& grid, const std::string& coords_path, std::size_t n_points, Cells cells,
                           const std::string& cells_path, std::size_t n_cells) {
  check_xml_text(cells_path, "dataset path");
  add_point_cloud(grid, coords_path, n_points);
  Grid& g = grids_.back();
  g.cells = cells;
  g.cells_path = cells_path;
  g.n_cells = n_cells;
}

void XdmfWriter::add_surface(const std::string& grid, const std::string& vertices_path, std::size_t n_vertices,
                             const std::string& triangles_path, std::size_t n_triangles) {
  add_cells(grid, vertices_path, n_vertices, Cells::Triangles, triangles_path, n_triangles);
}

void XdmfWriter::add_volume(const std::string& grid, const std::string& coords_path, std::size_t n_points,
                            const std::string& tets_path, std::size_t n_tets) {
  add_cells(grid, coords_path, n_points, Cells::Tetrahedra, tets_path, n_tets);
}

void XdmfWriter::add_attribute(const std::string& grid, const std::string& name, const std::string& dataset_path,
                               XdmfNumber number, std::size_t components) {
  Grid& g = grid_named(grid);
  if (components != 1 && components != 3) {
    throw std::invalid_argument(
        fmt::format("XdmfWriter: attribute '{}' of grid '{}' has {} components, expected 1 or 3", name, grid, components));
  }
  check_xml_text(name, "attribute name");
  check_xml_text(dataset_path, "dataset path");
  if (std::any_of(g.attributes.begin(), g.attributes.end(), [&](const Attribute& a) { return a.name == name; })) {
    throw std::invalid_argument("XdmfWriter: grid '" + grid + "' already has an attribute '" + name + "'");
  }
  g.attributes.push_back(Attribute{name, dataset_path, number, components});
}

void XdmfWriter::add_time_series(const std::string& grid, const std::string& name, const std::string& dataset_path,
                                 XdmfNumber number, const std::vector<double>& times_ms) {
  Grid& g = grid_named(grid);
  if (times_ms.empty()) {
    throw std::invalid_argument("XdmfWriter: time series '" + name + "' of grid '" + grid + "' has no times");
  }
  // ParaView orders the steps of a temporal collection by time; equal or unordered times would
  // make steps unreachable or shuffle them.
  for (std::size_t k = 0; k < times_ms.size(); ++k) {
    if (!std::isfinite(times_ms[k]) || (k > 0 && !(times_ms[k] > times_ms[k - 1]))) {
      throw std::invalid_argument("XdmfWriter: the times of series '" + name + "' of grid '" + grid +
                                  "' must be finite and strictly increasing");
    }
  }
  check_xml_text(name, "time series name");
  check_xml_text(dataset_path, "dataset path");
  if (std::any_of(g.series.begin(), g.series.end(), [&](const TimeSeries& s) { return s.name == name; })) {
    throw std::invalid_argument("XdmfWriter: grid '" + grid + "' already has a time series '" + name + "'");
  }
  g.series.push_back(TimeSeries{name, dataset_path, number, times_ms});
}

std::string XdmfWriter::to_string() const {
  XmlText xml;
  auto hdf_item = [&](int depth, const std::string& dims, NumberType type, const std::string& path) {
    xml.line(depth, R"(<DataItem Dimensions="{}" NumberType="{}" Precision="{}" Format="HDF">{}</DataItem>)", dims,
             type.name, type.precision_bytes, escaped(h5_file_name_ + ":" + path));
  };
  // A time step's grid repeats the topology and geometry of its static grid: the DataItems are
  // references into the same HDF5 datasets, and repeating them is read by every XDMF reader,
  // whereas xi:include and Reference support differs between ParaView versions.
  auto topology_and_geometry = [&](int depth, const Grid& g) {
    if (g.cells == Cells::Points) {
      xml.line(depth, R"(<Topology TopologyType="Polyvertex" NumberOfElements="{}" NodesPerElement="1">)", g.n_points);
      std::string ids;
      ids.reserve(8 * g.n_points);
      for (std::size_t i = 0; i < g.n_points; ++i) ids += (i ? " " : "") + std::to_string(i);
      xml.line(depth + 1, R"(<DataItem Dimensions="{}" NumberType="Int" Precision="4" Format="XML">{}</DataItem>)",
               g.n_points, ids);
    } else {
      const bool triangles = g.cells == Cells::Triangles;
      xml.line(depth, R"(<Topology TopologyType="{}" NumberOfElements="{}" NodesPerElement="{}">)",
               triangles ? "Triangle" : "Tetrahedron", g.n_cells, triangles ? 3 : 4);
      hdf_item(depth + 1, dimensions(g.n_cells, triangles ? 3 : 4), number_type(XdmfNumber::Int32), g.cells_path);
    }
    xml.line(depth, "</Topology>");
    xml.line(depth, R"(<Geometry GeometryType="XYZ">)");
    hdf_item(depth + 1, dimensions(g.n_points, 3), number_type(XdmfNumber::Float64), g.coords_path);
    xml.line(depth, "</Geometry>");
  };

  xml.line(0, R"(<?xml version="1.0" encoding="utf-8"?>)");
  xml.line(0, R"(<Xdmf Version="3.0">)");
  xml.line(1, "<Domain>");
  if (!grids_.empty()) {
    xml.line(2, R"(<Grid Name="cardiobo" GridType="Collection" CollectionType="Spatial">)");
    for (const Grid& g : grids_) {
      xml.line(3, R"(<Grid Name="{}" GridType="Uniform">)", escaped(g.name));
      topology_and_geometry(4, g);
      for (const Attribute& a : g.attributes) {
        xml.line(4, R"(<Attribute Name="{}" AttributeType="{}" Center="Node">)", escaped(a.name),
                 a.components == 1 ? "Scalar" : "Vector");
        hdf_item(5, dimensions(g.n_points, a.components), number_type(a.number), a.path);
        xml.line(4, "</Attribute>");
      }
      xml.line(3, "</Grid>");
    }
    xml.line(2, "</Grid>");
  }
  for (const Grid& g : grids_) {
    for (const TimeSeries& s : g.series) {
      const std::size_t n_times = s.times_ms.size();
      xml.line(2, R"(<Grid Name="{}" GridType="Collection" CollectionType="Temporal">)",
               escaped(g.name + " " + s.name));
      for (std::size_t k = 0; k < n_times; ++k) {
        xml.line(3, R"(<Grid Name="{}" GridType="Uniform">)", escaped(g.name));
        // Shortest round-trip form, so that the step times read back exactly.
        xml.line(4, R"(<Time Value="{}"/>)", s.times_ms[k]);
        topology_and_geometry(4, g);
        xml.line(4, R"(<Attribute Name="{}" AttributeType="Scalar" Center="Node">)", escaped(s.name));
        // Row k of the T×n dataset: start (k, 0), stride (1, 1), count (1, n).
        xml.line(5, R"(<DataItem ItemType="HyperSlab" Dimensions="1 {}" Type="HyperSlab">)", g.n_points);
        xml.line(6, R"(<DataItem Dimensions="3 2" NumberType="UInt" Format="XML">{} 0 1 1 1 {}</DataItem>)", k,
                 g.n_points);
        hdf_item(6, fmt::format("{} {}", n_times, g.n_points), number_type(s.number), s.path);
        xml.line(5, "</DataItem>");
        xml.line(4, "</Attribute>");
        xml.line(3, "</Grid>");
      }
      xml.line(2, "</Grid>");
    }
  }
  xml.line(1, "</Domain>");
  xml.line(0, "</Xdmf>");
  return xml.take();
}

void XdmfWriter::write(const std::string& xdmf_path) const { write_text_file_atomically(xdmf_path, to_string()); }

}  // namespace cardiobo

#pragma once
/// @file io/xdmf.hpp
/// @brief XDMF 3 descriptions of fields stored in HDF5, so that ParaView (Xdmf3 reader) opens
///        cardiobo results directly: point clouds (Polyvertex), triangle surfaces, tetrahedral
///        volumes, time series.

#include <cstddef>
#include <string>
#include <vector>

namespace cardiobo {

/// @brief Element type of an HDF5 dataset an XDMF attribute points to.
enum class XdmfNumber { Float32, Float64, Int32, UInt8 };

/// @brief Builds an XDMF document that refers to datasets of one HDF5 file by relative name.
class XdmfWriter {
 public:
  /// @brief @p h5_file_name is written into every DataItem as it is: pass the HDF5 file's name
  ///        relative to the folder the .xdmf goes into (normally just its file name).
  explicit XdmfWriter(std::string h5_file_name);

  /// @brief A grid of @p n points at the n×3 float64 dataset @p coords_path: a Polyvertex
  ///        topology with one vertex cell per point, its connectivity 0 … n−1 inline (without
  ///        it the Xdmf3 reader counts no cells, and ParaView draws nothing).
  void add_point_cloud(const std::string& grid, const std::string& coords_path, std::size_t n);
  /// @brief A tetrahedral volume: n_points×3 float64 points, n_tets×4 int32 tetrahedra.
  void add_volume(const std::string& grid, const std::string& coords_path, std::size_t n_points,
                  const std::string& tets_path, std::size_t n_tets);

  /// @brief A triangle surface: n_vertices×3 float64 vertices, n_triangles×3 int32 triangles.
  void add_surface(const std::string& grid, const std::string& vertices_path, std::size_t n_vertices,
                   const std::string& triangles_path, std::size_t n_triangles);

  /// @brief A node-centred attribute of an existing grid: scalar when @p components is 1, vector
  ///        when 3. The dataset is (grid size)×components, or of length (grid size) for scalars.
  void add_attribute(const std::string& grid, const std::string& name, const std::string& dataset_path,
                     XdmfNumber number, std::size_t components = 1);

  /// @brief A time series over the points of an existing grid: the dataset at @p dataset_path is
  ///        T×n (one row per time, row-major), @p times_ms its T instants. Written as a temporal
  ///        collection whose step k shows row k (an XDMF HyperSlab) as attribute @p name.
  void add_time_series(const std::string& grid, const std::string& name, const std::string& dataset_path,
                       XdmfNumber number, const std::vector<double>& times_ms);

  /// @brief The XML text.
  std::string to_string() const;

  /// @brief Writes the XML to @p xdmf_path atomically.
  void write(const std::string& xdmf_path) const;

 private:
  struct Attribute {
    std::string name, path;
    XdmfNumber number;
    std::size_t components;
  };
  struct TimeSeries {
    std::string name, path;
    XdmfNumber number;
    std::vector<double> times_ms;
  };
  enum class Cells { Points, Triangles, Tetrahedra };
  struct Grid {
    std::string name;
    Cells cells = Cells::Points;
    std::string coords_path, cells_path;
    std::size_t n_points = 0, n_cells = 0;
    std::vector<Attribute> attributes;
    std::vector<TimeSeries> series;
  };
  Grid& grid_named(const std::string& grid);
  void add_cells(const std::string& grid, const std::string& coords_path, std::size_t n_points, Cells cells,
                 const std::string& cells_path, std::size_t n_cells);
  std::string h5_file_name_;
  std::vector<Grid> grids_;
};

}  // namespace cardiobo

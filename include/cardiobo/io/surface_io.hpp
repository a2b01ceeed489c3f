#pragma once
/// @file io/surface_io.hpp
/// @brief Triangle surfaces (surface.hpp) in .obj, .ply and .vtk files, and electrode tables in CSV.

#include <string>

#include "cardiobo/geometry/surface.hpp"

namespace cardiobo {

/// @brief Reads a triangle surface, the format chosen by the extension: .obj (v/f lines; polygons
///        fan-triangulated), .ply (ascii or binary_little_endian; vertex x y z, face vertex_indices),
///        .vtk (legacy ASCII POLYDATA with POINTS and POLYGONS). Validates it (validate_surface).
///        FileError naming the file and the field for anything malformed.
TriangleMesh read_surface(const std::string& path);

/// @brief Writes @p mesh in the format of @p path's extension (.obj, .ply ascii, .vtk legacy ASCII),
///        atomically.
void write_surface(const std::string& path, const TriangleMesh& mesh);

/// @brief Reads electrodes from CSV: a header row naming columns `name,x,y,z` (name optional, any
///        order, case-insensitive), or no header and 3 (x,y,z) or 4 (name,x,y,z) columns.
///        FileError "<file>:<line>: <column>: problem" for malformed rows or non-finite values.
ElectrodeTable read_electrodes_csv(const std::string& path);

/// @brief Writes electrodes as CSV with the header `name,x,y,z`, atomically.
void write_electrodes_csv(const std::string& path, const ElectrodeTable& table);

}  // namespace cardiobo

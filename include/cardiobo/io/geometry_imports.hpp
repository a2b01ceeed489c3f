#pragma once
/// @file io/geometry_imports.hpp
/// @brief The files a geometry config's import section names, read for build_geometry
///        (geometry.hpp).

#include "cardiobo/geometry/geometry.hpp"

namespace cardiobo {

/// @brief Reads import.heart_mesh (openCARP, io/opencarp.hpp), import.torso_surface (.obj, .ply,
///        .vtk) and import.electrodes_csv (io/surface_io.hpp), each where set; FileError naming
///        the file for anything malformed.
GeometryImports read_geometry_imports(const ImportConfig& config);

}  // namespace cardiobo

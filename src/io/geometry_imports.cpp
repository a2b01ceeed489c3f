#include "cardiobo/io/geometry_imports.hpp"

#include "cardiobo/io/opencarp.hpp"
#include "cardiobo/io/surface_io.hpp"

namespace cardiobo {

GeometryImports read_geometry_imports(const ImportConfig& config) {
  GeometryImports imports;
  if (!config.heart_mesh.empty()) imports.heart_mesh = read_opencarp(config.heart_mesh);
  if (!config.torso_surface.empty()) imports.torso = read_surface(config.torso_surface);
  if (!config.electrodes_csv.empty()) imports.electrodes = read_electrodes_csv(config.electrodes_csv);
  return imports;
}

}  // namespace cardiobo

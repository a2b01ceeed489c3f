// cardiobo export: a heart file's meshes in the text formats other tools read.

#include <spdlog/spdlog.h>

#include "app/app.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/opencarp.hpp"
#include "cardiobo/io/surface_io.hpp"
#include "cardiobo/geometry/surface.hpp"

namespace cardiobo::app {

namespace {

struct ExportOptions {
  std::string file;
  std::string opencarp_base;
  std::string torso_path;
  std::string electrodes_path;
};

int run_export(const ExportOptions& options) {
  if (options.opencarp_base.empty() && options.torso_path.empty() && options.electrodes_path.empty()) {
    throw InputError("export: nothing to do; give --opencarp, --torso and/or --electrodes");
  }
  const std::string& base = options.opencarp_base;
  refuse_outputs_over_inputs({base.empty() ? "" : base + ".pts", base.empty() ? "" : base + ".elem",
                              base.empty() ? "" : base + ".lon", options.torso_path, options.electrodes_path},
                             {options.file});
  const Geometry geometry = read_geometry(options.file);
  if (!options.opencarp_base.empty()) {
    write_opencarp(options.opencarp_base, to_opencarp(geometry.heart));
    spdlog::info("wrote {}.pts/.elem/.lon (µm; element tags 1 LV, 2 RV, 3 septum)", options.opencarp_base);
  }
  if (!options.torso_path.empty()) {
    write_surface(options.torso_path, geometry.torso);
    spdlog::info("wrote {}", options.torso_path);
  }
  if (!options.electrodes_path.empty()) {
    write_electrodes_csv(options.electrodes_path, ElectrodeTable{geometry.electrodes.names, geometry.electrodes.positions});
    spdlog::info("wrote {}", options.electrodes_path);
  }
  return 0;
}

}  // namespace

Runner register_export(CLI::App& app) {
  auto options = std::make_shared<ExportOptions>();
  CLI::App* command = app.add_subcommand(
      "export", "Write a heart file's meshes as openCARP .pts/.elem/.lon, a torso surface (.obj/.ply/.vtk) and electrode CSV");
  command->add_option("file", options->file, "Heart file (HDF5)")->required();
  command->add_option("--opencarp", options->opencarp_base, "openCARP base name: writes BASE.pts, BASE.elem, BASE.lon");
  command->add_option("--torso", options->torso_path, "Torso surface file (.obj, .ply or .vtk)");
  command->add_option("--electrodes", options->electrodes_path, "Electrode CSV (name,x,y,z in mm)");
  return [options](const Device&) { return run_export(*options); };
}

}  // namespace cardiobo::app

// cardiobo info: what a cardiobo file holds.

#include <cstdio>
#include <iostream>

#include "app/app.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/hdf5.hpp"

namespace cardiobo::app {

namespace {

struct InfoOptions {
  std::string file;
  bool show_config = false;
};

std::string shape_text(const std::vector<std::uint64_t>& shape) {
  std::string text;
  for (size_t i = 0; i < shape.size(); ++i) text += (i ? " x " : "") + std::to_string(shape[i]);
  return shape.empty() ? "scalar" : text;
}

int run_info(const InfoOptions& options) {
  h5::File file = h5::File::open_read(options.file);
  const h5::Meta meta = h5::read_meta(file);
  std::cout << options.file << ": " << meta.schema << " v" << meta.schema_version << ", written by cardiobo "
            << meta.cardiobo_version << " on " << meta.created_utc << ", seed " << meta.seed << "\n";
  if (options.show_config) {
    std::cout << "config used:\n" << meta.config_yaml;
    return 0;
  }
  for (const auto& entry : file.list("/")) {
    if (entry.path == "/meta") continue;
    if (entry.is_group) {
      std::cout << "  " << entry.path << "/\n";
      for (const auto& name : file.attribute_names(entry.path)) {
        std::string value;
        try {
          value = file.attribute_string(entry.path, name);
        } catch (const std::exception&) {
          const auto numbers = file.attribute_doubles(entry.path, name);
          for (size_t i = 0; i < numbers.size(); ++i) {
            char buffer[32];
            std::snprintf(buffer, sizeof buffer, "%s%.6g", i ? ", " : "", numbers[i]);
            value += buffer;
          }
        }
        std::cout << "      @" << name << " = " << value << "\n";
      }
    } else {
      std::cout << "    " << entry.path << "  " << entry.type << "  [" << shape_text(entry.shape) << "]\n";
    }
  }
  if (meta.schema == kHeartSchema) {
    const Geometry geometry = read_geometry(options.file);
    std::cout << "summary:\n";
    for (const auto& line : describe(geometry)) std::cout << "  " << line << "\n";
  }
  return 0;
}

}  // namespace

Runner register_info(CLI::App& app) {
  auto options = std::make_shared<InfoOptions>();
  CLI::App* command = app.add_subcommand("info", "Describe a cardiobo file: schema, datasets, sizes, key attributes");
  command->add_option("file", options->file, "A cardiobo HDF5 file")->required();
  command->add_flag("--config", options->show_config, "Print the config stored in the file and stop");
  return [options](const Device&) { return run_info(*options); };
}

}  // namespace cardiobo::app

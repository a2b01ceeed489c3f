#pragma once
/// @file io/geometry_config.hpp
/// @brief The geometry config (geometry_config.hpp) read from and written as YAML.

#include <string>

#include "cardiobo/geometry/geometry_config.hpp"
#include "cardiobo/io/config_reader.hpp"

namespace cardiobo {

/// @brief Reads and checks a geometry config; relative import paths are resolved against the
///        config file's folder. ConfigError "file:line: key: problem" on any defect.
GeometryConfig read_geometry_config(ConfigNode root, const std::string& base_folder);

/// @brief The fully resolved config as YAML (stored in every output file).
std::string to_yaml(const GeometryConfig& config);

}  // namespace cardiobo

#pragma once
/// @file io/forward_config.hpp
/// @brief The forward-model config (forward_config.hpp) read from and written as YAML.

#include <string>

#include "cardiobo/forward/forward_config.hpp"
#include "cardiobo/io/config_reader.hpp"

namespace cardiobo {

/// @brief Reads the forward-model sections of a config; ConfigError "file:line: key: problem".
///        Keys of other stages (a geometry config's heart, torso, ...) are rejected as unknown.
ForwardConfig read_forward_config(ConfigNode root);

/// @brief The resolved config as YAML.
std::string to_yaml(const ForwardConfig& config);

}  // namespace cardiobo

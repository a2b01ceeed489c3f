#pragma once
// Numbers for the configs cardiobo writes back (the "config used" in every output file).

#include <yaml-cpp/yaml.h>

#include <cstdio>
#include <string>

namespace cardiobo {

/// A number as the shortest decimal that keeps 15 significant digits: yaml-cpp would store the
/// binary value's 17 digits (0.14999999999999999) when given the double itself.
inline YAML::Node yaml_number(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.15g", value);
  return YAML::Node(std::string(buffer));
}

}  // namespace cardiobo

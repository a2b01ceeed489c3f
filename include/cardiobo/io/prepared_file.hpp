#pragma once
/// @file io/prepared_file.hpp
/// @brief The prepared operators of a heart file (/operators, /ecg; docs/file-formats.md): what
///        `cardiobo prepare` adds to it, a PreparedHeart (forward_model.hpp).

#include <string>

#include "cardiobo/forward/forward_model.hpp"

namespace cardiobo {

/// @brief Adds /operators and /ecg to the heart file at @p path (rewritten atomically).
void write_prepared(const std::string& path, const PreparedHeart& prepared, const std::string& config_yaml);

/// @brief Reads them back; FileError "<path>: /operators: missing; run `cardiobo prepare <path>`".
PreparedHeart read_prepared(const std::string& path);

}  // namespace cardiobo

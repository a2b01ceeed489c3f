#pragma once
/// @file io/study_config.hpp
/// @brief Reads a study YAML (docs/study.md) into a StudyConfig: every error names the file, line
///        and key; unknown keys, methods and acquisitions are refused; paths are resolved against
///        the YAML's folder.

#include <string>

#include "cardiobo/study/study.hpp"

namespace cardiobo {

StudyConfig read_study_config(const std::string& path);

}  // namespace cardiobo

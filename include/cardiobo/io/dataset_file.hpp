#pragma once
/// @file io/dataset_file.hpp
/// @brief The dataset file (cardiobo.dataset, docs/file-formats.md) of an InfarctDataset
///        (dataset.hpp).

#include <cstdint>
#include <string>

#include "cardiobo/learning/dataset.hpp"

namespace cardiobo {

constexpr const char* kDatasetSchema = "cardiobo.dataset";
constexpr std::int64_t kDatasetSchemaVersion = 1;

/// @brief Writes the dataset file atomically (layout: docs/file-formats.md): /masks gzip-chunked,
///        /samples metadata, /meta with the heart's identity and @p heart_name, and the options
///        as the config YAML (with @p heart_file).
void write_dataset(const std::string& path, const InfarctDataset& dataset, const std::string& heart_file,
                   const std::string& heart_name);

/// @brief Reads a dataset file made for the heart @p expected. FileError naming the file and the
///        field for another heart, another schema, a missing or mis-shaped dataset, no samples, or
///        inconsistent contents (mask values other than 0/1, a size fraction that is not the
///        mask's count, indices or labels out of range).
InfarctDataset read_dataset(const std::string& path, const HeartIdentity& expected);

}  // namespace cardiobo

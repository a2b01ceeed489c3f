#pragma once
/// @file io/geometry_file.hpp
/// @brief The heart file (cardiobo.heart, docs/file-formats.md) of a Geometry (geometry.hpp) and
///        its XDMF.

#include <cstdint>
#include <string>
#include <vector>

#include "cardiobo/geometry/geometry.hpp"

namespace cardiobo {

/// @brief Schema name and version of heart files.
constexpr const char* kHeartSchema = "cardiobo.heart";
constexpr std::int64_t kHeartSchemaVersion = 1;

/// @brief Writes a heart file (HDF5, atomically) and its XDMF beside it ("<stem>.xdmf").
void write_geometry(const std::string& path, const Geometry& geometry, const std::string& config_yaml,
                    std::uint64_t seed);

class XdmfWriter;
namespace h5 {
class File;
}

/// @brief A result file's copy of the heart for viewing: /heart/nodes, /heart/segment and, when
///        the heart has them, /heart/tets; and the XDMF grid "heart" on them (tetrahedra, else
///        one vertex cell per node) with the segment attribute.
void write_heart_grid(h5::File& file, XdmfWriter& xdmf, const Heart& heart);

/// @brief Reads a heart file, checking the schema, every dataset's shape, finiteness of the
///        coordinates, fibres and depths, and the range of every label and index.
Geometry read_geometry(const std::string& path);

}  // namespace cardiobo

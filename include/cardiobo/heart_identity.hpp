#pragma once
/// @file heart_identity.hpp
/// @brief Which heart a derived artefact (training set, VAE) was made for: the node count and a
///        64-bit checksum of the node coordinates (DESIGN.md §2.6: "a VAE is never applied to the
///        wrong heart"). Stored as /meta attributes and compared on reading.

#include <cstdint>
#include <string>

#include "cardiobo/geometry.hpp"

namespace cardiobo {

namespace h5 {
class File;
}

/// @brief Node count and FNV-1a 64-bit checksum of the N×3 float64 coordinates (row-major, the
///        bytes as they are stored in the heart file's /heart/nodes).
struct HeartIdentity {
  long nodes = 0;
  std::uint64_t checksum = 0;
  bool operator==(const HeartIdentity& other) const { return nodes == other.nodes && checksum == other.checksum; }
  bool operator!=(const HeartIdentity& other) const { return !(*this == other); }
  /// @brief "1503 nodes, checksum 0x0123456789abcdef".
  std::string describe() const;
};

/// @brief The identity of @p heart. Any change of a coordinate bit changes the checksum (up to
///        FNV-1a collisions, ~2⁻⁶⁴ for unrelated hearts); the order of the nodes counts too,
///        since per-node data (masks, decoder outputs) are indexed by it.
HeartIdentity heart_identity(const Heart& heart);

/// @brief Writes /meta@heart_nodes (int64) and /meta@heart_checksum ("0x" + 16 hex digits: a
///        string, because HDF5 attributes here are signed int64) into @p file's /meta group.
void write_heart_identity(h5::File& file, const HeartIdentity& identity);

/// @brief Reads what write_heart_identity wrote; FileError naming the file and attribute when
///        missing or malformed.
HeartIdentity read_heart_identity(const h5::File& file);

/// @brief FileError "<file>: /meta@heart_checksum: made for another heart (A), this heart has B"
///        unless @p found equals @p expected.
void require_same_heart(const h5::File& file, const HeartIdentity& found, const HeartIdentity& expected);

}  // namespace cardiobo

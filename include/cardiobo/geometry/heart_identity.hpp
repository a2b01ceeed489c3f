#pragma once
/// @file geometry/heart_identity.hpp
/// @brief Which heart a derived artefact (training set, VAE) was made for: the node count and a
///        64-bit checksum of the node coordinates (docs/dataset.md: so that a VAE is never applied to the
///        wrong heart). Files store it as /meta attributes
///        (io/heart_identity.hpp) and compare it on reading.

#include <cstdint>
#include <string>

#include "cardiobo/geometry/geometry.hpp"

namespace cardiobo {

/// @brief Node count and FNV-1a 64-bit checksum (hash.hpp) of the N×3 float64 coordinates
///        (row-major, the bytes as they are stored in the heart file's /heart/nodes).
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

}  // namespace cardiobo

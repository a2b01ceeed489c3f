#pragma once
/// @file io/heart_identity.hpp
/// @brief A HeartIdentity (heart_identity.hpp) in a file's /meta group, and the wrong-heart check
///        on reading.

#include "cardiobo/geometry/heart_identity.hpp"

namespace cardiobo {

namespace h5 {
class File;
}

/// @brief Writes /meta@heart_nodes (int64) and /meta@heart_checksum (hash_text: "0x" + 16 hex
///        digits, a string because HDF5 attributes here are signed int64) into @p file's /meta group.
void write_heart_identity(h5::File& file, const HeartIdentity& identity);

/// @brief Reads what write_heart_identity wrote; FileError naming the file and attribute when
///        missing or malformed.
HeartIdentity read_heart_identity(const h5::File& file);

/// @brief FileError "<file>: /meta@heart_checksum: made for another heart (A), this heart has B"
///        unless @p found equals @p expected.
void require_same_heart(const h5::File& file, const HeartIdentity& found, const HeartIdentity& expected);

}  // namespace cardiobo

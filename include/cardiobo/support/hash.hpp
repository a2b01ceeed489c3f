#pragma once
/// @file support/hash.hpp
/// @brief FNV-1a 64 (Fowler–Noll–Vo), the one hash behind every identity cardiobo stores: the
///        heart checksum (heart_identity.hpp), the training-data checksum of a VAE file
///        (mask_checksum) and the input checksums of an estimate checkpoint. Not cryptographic, but
///        every input byte changes the state, which is all a wrong-input check needs. Stored files
///        hold these values, so the constants and the byte order must never change.

#include <cstddef>
#include <cstdint>
#include <string>

namespace cardiobo {

/// @brief FNV-1a 64 of @p bytes raw bytes at @p data, in memory order (0 bytes: the offset basis
///        0xcbf29ce484222325).
std::uint64_t fnv1a64(const void* data, std::size_t bytes);

/// @brief "0x" + 16 lower-case hex digits: how files store a hash (as a string, since their
///        integer attributes are signed 64-bit) and how messages show one.
std::string hash_text(std::uint64_t hash);

}  // namespace cardiobo

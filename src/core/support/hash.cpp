#include "cardiobo/support/hash.hpp"

#include <fmt/format.h>

namespace cardiobo {

namespace {

// The offset basis and prime of 64-bit FNV-1a from the reference description (Fowler, Noll, Vo).
constexpr std::uint64_t kFnvOffsetBasis = 0xcbf29ce484222325ULL;
constexpr std::uint64_t kFnvPrime = 0x100000001b3ULL;

}  // namespace

std::uint64_t fnv1a64(const void* data, std::size_t bytes) {
  const auto* p = static_cast<const unsigned char*>(data);
  std::uint64_t hash = kFnvOffsetBasis;
  for (std::size_t i = 0; i < bytes; ++i) {
    hash ^= p[i];
    hash *= kFnvPrime;
  }
  return hash;
}

std::string hash_text(std::uint64_t hash) { return fmt::format("0x{:016x}", hash); }

}  // namespace cardiobo

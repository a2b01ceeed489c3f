#include "cardiobo/heart_identity.hpp"

#include <fmt/format.h>

#include <cstring>

#include "cardiobo/error.hpp"
#include "cardiobo/hdf5.hpp"

namespace cardiobo {

namespace {

// FNV-1a, 64-bit (Fowler–Noll–Vo; offset basis and prime from the reference description): not
// cryptographic, but every input byte changes the state, which is all a wrong-heart check needs.
constexpr std::uint64_t kFnvOffsetBasis = 0xcbf29ce484222325ULL;
constexpr std::uint64_t kFnvPrime = 0x100000001b3ULL;

std::string checksum_text(std::uint64_t checksum) { return fmt::format("0x{:016x}", checksum); }

}  // namespace

std::string HeartIdentity::describe() const { return fmt::format("{} nodes, checksum {}", nodes, checksum_text(checksum)); }

HeartIdentity heart_identity(const Heart& heart) {
  std::uint64_t hash = kFnvOffsetBasis;
  // Points is row-major, so data() walks x0 y0 z0 x1 … exactly as /heart/nodes is stored.
  const auto* bytes = reinterpret_cast<const unsigned char*>(heart.nodes.data());
  const std::size_t count = static_cast<std::size_t>(heart.nodes.size()) * sizeof(double);
  for (std::size_t b = 0; b < count; ++b) {
    hash ^= bytes[b];
    hash *= kFnvPrime;
  }
  return {heart.size(), hash};
}

void write_heart_identity(h5::File& file, const HeartIdentity& identity) {
  file.set_attribute("/meta", "heart_nodes", static_cast<std::int64_t>(identity.nodes));
  file.set_attribute("/meta", "heart_checksum", checksum_text(identity.checksum));
}

HeartIdentity read_heart_identity(const h5::File& file) {
  HeartIdentity identity;
  identity.nodes = static_cast<long>(file.attribute_int("/meta", "heart_nodes"));
  const std::string text = file.attribute_string("/meta", "heart_checksum");
  const bool well_formed = text.size() == 18 && text.compare(0, 2, "0x") == 0 &&
                           text.find_first_not_of("0123456789abcdef", 2) == std::string::npos;
  if (!well_formed) {
    throw FileError(file.name() + ": /meta@heart_checksum: '" + text + "', expected 0x and 16 hex digits");
  }
  identity.checksum = std::stoull(text.substr(2), nullptr, 16);
  return identity;
}

void require_same_heart(const h5::File& file, const HeartIdentity& found, const HeartIdentity& expected) {
  if (found == expected) return;
  throw FileError(file.name() + ": /meta@heart_checksum: made for another heart (" + found.describe() +
                  "), this heart has " + expected.describe());
}

}  // namespace cardiobo

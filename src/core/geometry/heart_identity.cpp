#include "cardiobo/geometry/heart_identity.hpp"

#include <fmt/format.h>

#include "cardiobo/support/hash.hpp"

namespace cardiobo {

std::string HeartIdentity::describe() const { return fmt::format("{} nodes, checksum {}", nodes, hash_text(checksum)); }

HeartIdentity heart_identity(const Heart& heart) {
  // Points is row-major, so data() walks x0 y0 z0 x1 … exactly as /heart/nodes is stored.
  const std::size_t bytes = static_cast<std::size_t>(heart.nodes.size()) * sizeof(double);
  return {heart.size(), fnv1a64(heart.nodes.data(), bytes)};
}

}  // namespace cardiobo

#pragma once
/// @file support/counter_rng.hpp
/// @brief Counter-based random numbers: a pure function of (seed, stream, a, b), so that the CPU
///        and a GPU kernel draw the same numbers for the same indices, in any order and with no
///        state to save or transfer. Philox-4x32-10 (Salmon, Moraes, Dror & Shaw, "Parallel random
///        numbers: as easy as 1, 2, 3", SC 2011) — the generator behind cuRAND's Philox, checked
///        here against the Random123 known-answer vectors (tests/unit/test_vae.cpp).
///        Header-only and usable from .cu files: every function is __host__ __device__ there.

#include <math.h>

#include <cstdint>

#include "cardiobo/support/host_device.hpp"


namespace cardiobo {

/// @brief Four 32-bit words: a Philox counter or its output block.
struct PhiloxBlock {
  std::uint32_t word[4];
};

/// @brief Philox-4x32 with 10 rounds of @p counter under the 64-bit key (@p key0, @p key1).
CARDIOBO_HOST_DEVICE inline PhiloxBlock philox4x32_10(PhiloxBlock counter, std::uint32_t key0, std::uint32_t key1) {
  // Multipliers and Weyl key increments of the reference implementation (Random123 philox.h).
  constexpr std::uint32_t kM0 = 0xD2511F53u, kM1 = 0xCD9E8D57u;
  constexpr std::uint32_t kW0 = 0x9E3779B9u, kW1 = 0xBB67AE85u;
  std::uint32_t* c = counter.word;
  for (int round = 0; round < 10; ++round) {
    if (round > 0) key0 += kW0, key1 += kW1;
    const std::uint64_t p0 = static_cast<std::uint64_t>(kM0) * c[0];
    const std::uint64_t p1 = static_cast<std::uint64_t>(kM1) * c[2];
    const std::uint32_t hi0 = static_cast<std::uint32_t>(p0 >> 32), lo0 = static_cast<std::uint32_t>(p0);
    const std::uint32_t hi1 = static_cast<std::uint32_t>(p1 >> 32), lo1 = static_cast<std::uint32_t>(p1);
    const std::uint32_t c1 = c[1], c3 = c[3];
    c[0] = hi1 ^ c1 ^ key0;
    c[1] = lo1;
    c[2] = hi0 ^ c3 ^ key1;
    c[3] = lo0;
  }
  return counter;
}

/// @brief The Philox block of the index tuple (@p stream, @p a, @p b) under @p seed: counter
///        (b, a, stream low, stream high), key = seed. Distinct tuples give independent blocks.
CARDIOBO_HOST_DEVICE inline PhiloxBlock counter_block(std::uint64_t seed, std::uint64_t stream, std::uint32_t a,
                                                      std::uint32_t b) {
  PhiloxBlock counter{{b, a, static_cast<std::uint32_t>(stream), static_cast<std::uint32_t>(stream >> 32)}};
  return philox4x32_10(counter, static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32));
}

/// @brief A uniform in the open interval (0, 1) from 32 bits: (w + ½)·2⁻³², never 0 or 1, so
///        its logarithm is finite.
CARDIOBO_HOST_DEVICE inline double uniform_open(std::uint32_t w) { return (static_cast<double>(w) + 0.5) * 0x1p-32; }

/// @brief 64 uniform bits of (seed, stream, a, b).
CARDIOBO_HOST_DEVICE inline std::uint64_t counter_bits64(std::uint64_t seed, std::uint64_t stream, std::uint32_t a,
                                                         std::uint32_t b) {
  const PhiloxBlock r = counter_block(seed, stream, a, b);
  return (static_cast<std::uint64_t>(r.word[1]) << 32) | r.word[0];
}

/// @brief A uniform in (0, 1) of (seed, stream, a, b).
CARDIOBO_HOST_DEVICE inline double counter_uniform(std::uint64_t seed, std::uint64_t stream, std::uint32_t a,
                                                   std::uint32_t b) {
  return uniform_open(counter_block(seed, stream, a, b).word[0]);
}

/// @brief A standard normal of (seed, stream, a, b) by Box–Muller on the block's first two words
///        (the cosine branch only: one normal per tuple keeps the mapping index → value trivial
///        on every backend; the cost is negligible next to the network). |value| ≤ 6.8.
CARDIOBO_HOST_DEVICE inline double counter_normal(std::uint64_t seed, std::uint64_t stream, std::uint32_t a,
                                                  std::uint32_t b) {
  const PhiloxBlock r = counter_block(seed, stream, a, b);
  const double radius = ::sqrt(-2.0 * ::log(uniform_open(r.word[0])));
  return radius * ::cos(6.283185307179586477 * uniform_open(r.word[1]));
}

/// @brief SplitMix64 (Steele, Lea & Flood 2014) of seed ⊕ f(purpose): derives independent seeds
///        for the different uses of one user seed (initialisation, split, shuffles, noise).
CARDIOBO_HOST_DEVICE inline std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t purpose) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ull * (purpose + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace cardiobo

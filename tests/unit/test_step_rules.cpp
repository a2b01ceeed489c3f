// The CUDA simulator's choice of per-step kernel variant (src/cuda/step_rules.hpp), against the
// launches measured on the H100 (docs/performance.md, "The step paths"): the rules must pick the
// variant that is faster there. The occupancy figures are the H100's limits for these launches —
// 132 SMs, 2 048 threads and 32 blocks an SM, 228 KB of shared memory an SM with 1 KB reserved a
// block — which are what cudaOccupancyMaxActiveBlocksPerMultiprocessor reports where registers do
// not bind first.

#include <gtest/gtest.h>

#include <algorithm>

#include "cuda/step_rules.hpp"

namespace cardiobo::cuda {
namespace {

constexpr int kH100Multiprocessors = 132;
constexpr long kSharedPerMultiprocessor = 228 * 1024, kReservedPerBlock = 1024;

StepOccupancy h100_occupancy(int threads, long shared_bytes) {
  const long by_shared = kSharedPerMultiprocessor / (shared_bytes + kReservedPerBlock);
  const long blocks = std::min({32L, 2048L / threads, by_shared});
  return StepOccupancy{static_cast<int>(blocks), threads / 32};
}

/// A per-step launch of @p nodes rows (slices of 32) and @p fields fields, F per block, with the
/// widest halo of @p max_halo nodes staged.
struct Launch {
  long nodes, fields;
  int per_block;
  long max_halo;

  long blocks() const { return (nodes + 31) / 32 * ((fields + per_block - 1) / per_block); }
  long halo_bytes() const { return max_halo * per_block * 4L; }
  StepOccupancy occupancy(int split) const { return h100_occupancy(32 * lanes_per_row(per_block) * split, halo_bytes()); }
  int row_split(double groups) const {
    return choose_row_split(per_block, blocks(), groups, kH100Multiprocessors, [&](int split) { return occupancy(split); });
  }
  bool gather() const { return prefer_gather(per_block, blocks(), occupancy(1), kH100Multiprocessors); }
};

// 1 197 nodes, 129 non-zeros a row (32 groups of four), widest halo 448 nodes.
constexpr double kSmallHeartGroups = 32.3;
constexpr long kSmallHeartHalo = 448;

TEST(RowSplit, SplitsTheLaunchesWithOneOrTwoWarpsPerBusySm) {
  EXPECT_EQ((Launch{1197, 1, 1, kSmallHeartHalo}.row_split(kSmallHeartGroups)), 8);  // one warp → eight
  EXPECT_EQ((Launch{1197, 5, 8, kSmallHeartHalo}.row_split(kSmallHeartGroups)), 4);  // two warps → eight
}

TEST(RowSplit, KeepsOneThreadPerRowFromEightWarpsPerSm) {
  EXPECT_EQ((Launch{1197, 32, 32, kSmallHeartHalo}.row_split(kSmallHeartGroups)), 1);
  EXPECT_EQ((Launch{1197, 105, 16, kSmallHeartHalo}.row_split(kSmallHeartGroups)), 1);
  EXPECT_EQ((Launch{1197, 256, 32, kSmallHeartHalo}.row_split(kSmallHeartGroups)), 1);  // 18 warps: S = 2 is slower
  EXPECT_EQ((Launch{1197, 1024, 32, kSmallHeartHalo}.row_split(kSmallHeartGroups)), 1);
  EXPECT_EQ((Launch{250151, 1, 1, 1572}.row_split(94.0)), 1);  // a full card: splitting is slower
}

TEST(RowSplit, NeverLeavesAThreadFewerThanFourGroups) {
  // Eight groups a row: S = 2 leaves four each, S = 4 would leave two.
  EXPECT_EQ((Launch{64, 1, 1, 64}.row_split(8.0)), 2);
  EXPECT_EQ((Launch{64, 1, 1, 64}.row_split(3.0)), 1);
}

TEST(Gather, ReadsTheHaloThroughL1WhereStagingHoldsAFullCardToEightWarps) {
  // 250 k nodes, widest halo 1 572: 16 fields stage 100 KB, two blocks of 4 warps an SM; 8 fields
  // stage 50 KB, four blocks of 2 warps.
  EXPECT_TRUE((Launch{250151, 16, 16, 1572}.gather()));
  EXPECT_TRUE((Launch{250151, 32, 16, 1572}.gather()));
  EXPECT_TRUE((Launch{250151, 8, 8, 1572}.gather()));
}

TEST(Gather, StagesTheHaloElsewhere) {
  EXPECT_FALSE((Launch{250151, 4, 4, 1572}.gather()));  // F = 4: one lane a row
  EXPECT_FALSE((Launch{1197, 8, 8, kSmallHeartHalo}.gather()));  // F = 8 on a grid that runs at once
  for (long fields : {32L, 64L, 256L, 1024L}) {         // the grid runs at once or at 24 warps
    EXPECT_FALSE((Launch{1197, fields, 32, kSmallHeartHalo}.gather())) << fields << " fields";
  }
  EXPECT_FALSE((Launch{1197, 105, 16, kSmallHeartHalo}.gather()));
}

}  // namespace
}  // namespace cardiobo::cuda

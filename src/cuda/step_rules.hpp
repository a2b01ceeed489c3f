#pragma once
// Which variant of the per-step kernel a run of the CUDA simulator takes (docs/simulation.md),
// from the occupancy the CUDA runtime reports for each candidate: host arithmetic only, so that
// the rules are unit-tested without a GPU (tests/unit/test_step_rules.cpp).

#include <algorithm>

namespace cardiobo::cuda {

/// How one shape of the per-step kernel fills an SM: the blocks an SM runs at once
/// (cudaOccupancyMaxActiveBlocksPerMultiprocessor) and the warps of a block.
struct StepOccupancy {
  int blocks_per_multiprocessor = 0;
  int block_warps = 0;

  /// Whether a grid of @p blocks blocks has more than run at once on @p multiprocessors SMs.
  bool fills_card(long blocks, int multiprocessors) const {
    return blocks > static_cast<long>(blocks_per_multiprocessor) * multiprocessors;
  }

  /// Warps on each SM that has work, for a grid of @p blocks blocks.
  double warps_per_busy_multiprocessor(long blocks, int multiprocessors) const {
    const long resident = std::min(blocks, static_cast<long>(blocks_per_multiprocessor) * multiprocessors);
    const long busy = std::max(1L, std::min(blocks, static_cast<long>(multiprocessors)));
    return static_cast<double>(resident * block_warps) / static_cast<double>(busy);
  }
};

/// The warps per SM past which the per-step kernel is no faster for more of them: splitting rows
/// pays where one or two warps per SM have work, gains nothing from eight on and costs more than
/// it gains further up (docs/performance.md, "Split rows", has the measured figures).
constexpr double kLatencyHidingWarps = 8.0;

/// Threads per row S the per-step kernel can be launched with.
constexpr int kRowSplits[] = {1, 2, 4, 8};

/// Lanes T that share the F fields of a row, each holding P = min(F, 4) of them.
constexpr int lanes_per_row(int fields) { return fields <= 4 ? 1 : fields / 4; }

/// Threads per row S of the per-step kernel for F = @p fields per block and a grid of @p blocks:
/// the fewest that bring each SM with work to kLatencyHidingWarps warps (or the most there are),
/// while the T·S threads of a row share a warp and each keeps at least four of the row's
/// @p groups groups of non-zeros (below that the shuffles outweigh the shorter chain).
/// @p occupancy_of(S) gives the StepOccupancy of the kernel with S threads per row.
template <class OccupancyOfSplit>
int choose_row_split(int fields, long blocks, double groups, int multiprocessors, OccupancyOfSplit&& occupancy_of) {
  int best = 1;
  for (int split : kRowSplits) {
    if (lanes_per_row(fields) * split > 32) break;
    if (split > 1 && groups / split < 4.0) break;
    best = split;
    if (occupancy_of(split).warps_per_busy_multiprocessor(blocks, multiprocessors) >= kLatencyHidingWarps) break;
  }
  return best;
}

/// Whether a run reads the halo through L1 (gathered_euler_step) rather than staging it: where the
/// staged kernel (@p staged, one thread per row) fills the card at kLatencyHidingWarps warps per SM
/// or fewer — its shared memory is what holds it there — and F ≥ 8, so that the T ≥ 2 lanes of a
/// row share each halo-index load and read at least a 32-byte sector of a node. Where the grid
/// runs at once, or with one lane a row (F = 4), staging pays for itself and the gather is slower
/// (docs/performance.md, "L1 gather", has the measured figures).
inline bool prefer_gather(int fields, long blocks, const StepOccupancy& staged, int multiprocessors) {
  return fields >= 8 && staged.fills_card(blocks, multiprocessors) &&
         staged.warps_per_busy_multiprocessor(blocks, multiprocessors) <= kLatencyHidingWarps;
}

}  // namespace cardiobo::cuda

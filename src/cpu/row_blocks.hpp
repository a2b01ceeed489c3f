#pragma once
// The diffusion operator for batches of one to seven fields on the CPU: the CSR rows in blocks of
// kRows consecutive rows, each block dense over the union of its rows' columns (values column-major
// within the block, a zero where a row lacks the column). A field's product then costs, per column
// of a block, one broadcast of u and (shared by the batch's fields) one vector load of the block's
// values for kRows rows, where the CSR loop pays three scalar loads (value, column, u) per non-zero
// and is bound by the load ports (docs/performance.md, "What bounds it"). The meshfree operator's rows are neighbourhoods of
// nearby nodes, so consecutive rows share most columns: the union is about twice a row's
// non-zeros, which makes the block's values (4 bytes each, half of them zero) as large as the CSR's
// values and columns together.
//
// Each row is still summed over its non-zeros in ascending column order, one rounded product and
// one rounded addition each, so the result is that of the CSR loop bit for bit: a row's zeros add
// 0 · u, and an accumulator that starts at +0 and adds finite terms never holds −0, so adding ±0
// leaves it unchanged (which needs the CSR rows sorted by column, checked when the blocks are made).

#include <algorithm>
#include <cstdint>
#include <vector>

#include <stdexcept>
#include <string>

namespace cardiobo::cpu {

template <class Scalar>
class RowBlocks {
 public:
  /// Rows per block: a float32 AVX2 register's lanes (two registers of float64).
  static constexpr long kRows = 8;
  /// The most fields multiply() takes at once; wider batches use the CSR kernel's register blocks.
  static constexpr long kMaxFields = 7;

  RowBlocks() = default;

  /// The blocks of the CSR matrix (row_start, column, value) of @p rows rows, whose rows are sorted
  /// by column.
  RowBlocks(long rows, const std::int32_t* row_start, const std::int32_t* column, const Scalar* value) {
    const long blocks = (rows + kRows - 1) / kRows;
    block_start_.assign(static_cast<size_t>(blocks + 1), 0);
    for (long b = 0; b < blocks; ++b) {
      const long first = b * kRows, last = std::min(rows, first + kRows);
      for (long r = first; r < last; ++r) {
        if (!std::is_sorted(column + row_start[r], column + row_start[r + 1])) {
          throw std::logic_error("cpu simulator: the diffusion operator's row " + std::to_string(r) +
                              " is not sorted by column");
        }
      }
      const auto begin = column_.size();
      column_.insert(column_.end(), column + row_start[first], column + row_start[last]);
      std::sort(column_.begin() + static_cast<long>(begin), column_.end());
      column_.erase(std::unique(column_.begin() + static_cast<long>(begin), column_.end()), column_.end());
      block_start_[static_cast<size_t>(b + 1)] = static_cast<std::int32_t>(column_.size());
      value_.resize(column_.size() * kRows, Scalar(0));
      for (long r = first; r < last; ++r) {
        auto at = column_.begin() + static_cast<long>(begin);
        for (std::int32_t k = row_start[r]; k < row_start[r + 1]; ++k) {
          at = std::lower_bound(at, column_.end(), column[k]);
          value_[static_cast<size_t>(at - column_.begin()) * kRows + static_cast<size_t>(r - first)] = value[k];
        }
      }
    }
  }

  /// Bytes of the operator (values and columns), for the benchmark's traffic model.
  double bytes() const {
    return static_cast<double>(value_.size() * sizeof(Scalar) + column_.size() * sizeof(std::int32_t));
  }

  /// The products of F fields: out[(i − i0) · out_stride + f] = Σ_k A(i, k) u[k · stride + f] for
  /// the rows i0 … i1 − 1 (i0 a multiple of kRows) and f < F. A block's values are read once for
  /// its F fields; blocks_at_once(F) blocks are summed together, so that at least four independent
  /// chains of dependent 3-cycle additions are in flight. Not inlined: its seven instantiations
  /// inlined into the simulator's step made GCC compile the wide batches' CSR kernel in the same
  /// function worse (1 197 × 64 on one thread at half its speed).
  template <long F>
  [[gnu::noinline]] void multiply(const Scalar* u, long stride, long i0, long i1, Scalar* out, long out_stride) const {
    constexpr long at_once = blocks_at_once(F);
    const long b0 = i0 / kRows, b1 = (i1 + kRows - 1) / kRows;
    Scalar sums[at_once][F][kRows];
    for (long b = b0; b < b1; b += at_once) {
      const long count = std::min(at_once, b1 - b);
      sum_blocks<F>(u, stride, b, count, sums);
      for (long t = 0; t < count; ++t) {
        const long first = (b + t) * kRows;
        for (long r = 0; r < kRows && first + r < i1; ++r) {
          for (long f = 0; f < F; ++f) out[(first + r - i0) * out_stride + f] = sums[t][f][r];
        }
      }
    }
  }

  /// Blocks summed together for F fields: F × blocks ≥ 4 accumulator chains.
  static constexpr long blocks_at_once(long fields) { return fields >= 4 ? 1 : fields >= 3 ? 2 : 4; }

 private:
  static constexpr long kLanes = 32 / static_cast<long>(sizeof(Scalar));
  /// An AVX2 register of Scalars (GCC and Clang vector extension): element-wise arithmetic is the
  /// scalar arithmetic lane by lane.
  using Reg [[gnu::vector_size(32), gnu::aligned(alignof(Scalar)), gnu::may_alias]] = Scalar;
  static constexpr long kRegisters = kRows / kLanes;

  /// @p x in every lane, written as an initialiser list so that it compiles to one broadcast.
  static Reg splat(Scalar x) {
    if constexpr (kLanes == 8) {
      return Reg{x, x, x, x, x, x, x, x};
    } else {
      return Reg{x, x, x, x};
    }
  }
  /// acc[f] += the block's values at position p times field f of u at the position's column.
  template <long F>
  void add_column(const Scalar* u, long stride, long p, Reg (*acc)[kRegisters]) const {
    const Scalar* u_k = u + static_cast<long>(column_[static_cast<size_t>(p)]) * stride;
    const Reg* a = reinterpret_cast<const Reg*>(value_.data() + p * kRows);
#pragma GCC unroll 8
    for (long f = 0; f < F; ++f) {
      const Reg x = splat(u_k[f]);
#pragma GCC unroll 2
      for (long v = 0; v < kRegisters; ++v) acc[f][v] += a[v] * x;
    }
  }
  /// The sums of @p count ≤ blocks_at_once(F) blocks from @p b: over their common length together,
  /// then each block's rest. Every loop over blocks and fields has a constant trip count, so that
  /// the accumulators stay in registers (an index known only at run time would put them in memory,
  /// and each addition would wait on a store).
  template <long F, long At = blocks_at_once(F)>
  void sum_blocks(const Scalar* u, long stride, long b, long count, Scalar (*sums)[F][kRows]) const {
    Reg acc[At][F][kRegisters] = {};
    long start[At], end[At];
#pragma GCC unroll 4
    for (long t = 0; t < At; ++t) {
      const long block = b + (t < count ? t : 0);
      start[t] = block_start_[static_cast<size_t>(block)];
      end[t] = t < count ? block_start_[static_cast<size_t>(block + 1)] : start[t];
    }
    long common = end[0] - start[0];
#pragma GCC unroll 4
    for (long t = 1; t < At; ++t) common = std::min(common, end[t] - start[t]);
    for (long j = 0; j < common; ++j) {
#pragma GCC unroll 4
      for (long t = 0; t < At; ++t) add_column<F>(u, stride, start[t] + j, acc[t]);
    }
#pragma GCC unroll 4
    for (long t = 0; t < At; ++t) {
      for (long p = start[t] + common; p < end[t]; ++p) add_column<F>(u, stride, p, acc[t]);
#pragma GCC unroll 8
      for (long f = 0; f < F; ++f) {
#pragma GCC unroll 2
        for (long v = 0; v < kRegisters; ++v) *reinterpret_cast<Reg*>(sums[t][f] + v * kLanes) = acc[t][f][v];
      }
    }
  }

  std::vector<std::int32_t> block_start_;  ///< per block: its first column position; the last, their number
  std::vector<std::int32_t> column_;       ///< per block, the union of its rows' columns, ascending
  std::vector<Scalar> value_;              ///< position × kRows + the row within the block
};

}  // namespace cardiobo::cpu

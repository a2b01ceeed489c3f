#pragma once
/// @file forward/sliced_operator.hpp
/// @brief The diffusion operator in the layout the GPU kernel streams: nodes reordered so that
///        consecutive groups of rows are compact in space, rows cut into slices of fixed height,
///        and each slice stored with its own "halo" — the distinct columns its rows touch — and
///        its non-zeros as (16-bit index into the halo, value) in column-major (SELL-C) order,
///        four consecutive non-zeros of a row side by side.
///
///        Why: a slice's rows share most of their stencil columns, so a thread block can stage
///        the halo's state once in shared memory and gather every non-zero from there instead of
///        from L2 (Kreutzer et al., SIAM J. Sci. Comput. 36 (2014) C401 for SELL-C-σ; the halo
///        staging is the usual tiling of SpMM). The CPU implementation here is the layout's oracle.

#include <cstdint>
#include <vector>

#include "cardiobo/forward/meshfree.hpp"
#include "cardiobo/support/types.hpp"

namespace cardiobo {

/// @brief A permutation that makes every @p group consecutive nodes a compact cluster:
///        recursive coordinate bisection along the longest axis of each box, cut at a multiple
///        of @p group nearest the median (so the leaves are exactly @p group nodes, the last one
///        possibly fewer). Entry k is the original index of the node placed at position k.
std::vector<long> locality_order(const Points& points, long group);

/// @brief Consecutive non-zeros of one row stored together, so that a GPU thread loads four values
///        (16 bytes) and four halo indices (8 bytes) with one instruction each.
constexpr long kSliceEntryGroup = 4;

/// @brief A square sparse operator sliced for the GPU, in the node order @p order.
///        Within slice s, non-zero k of local row r sits at
///        entry_start[s] + (k / 4)·slice_rows·4 + r·4 + k % 4; rows are padded with zeros to the
///        slice's widest row rounded up to a multiple of 4.
struct SlicedOperator {
  long nodes = 0;
  long slice_rows = 0;                  ///< rows per slice (the last slice may have fewer real rows)
  std::vector<long> order;              ///< position → original node
  std::vector<std::int32_t> halo_start; ///< slices + 1 offsets into halo_nodes
  std::vector<std::int32_t> halo_nodes; ///< per slice: the distinct columns (new numbering), ascending
  std::vector<std::int64_t> entry_start;///< slices + 1 offsets into values / local_columns
  std::vector<float> values;            ///< per slice, width × slice_rows in the layout above; padding 0
  std::vector<std::uint16_t> local_columns;  ///< same layout: index into the slice's halo (padding 0)
  std::vector<std::int32_t> row_nonzeros;    ///< per row (new order): its non-zeros, rounded up to a multiple of 4
  long nonzeros = 0;                    ///< of the operator (without padding)

  long slices() const { return static_cast<long>(halo_start.size()) - 1; }
  long halo_size(long slice) const { return halo_start[static_cast<size_t>(slice) + 1] - halo_start[static_cast<size_t>(slice)]; }
  /// @brief Stored entries per row of @p slice (a multiple of 4).
  long width(long slice) const {
    return static_cast<long>((entry_start[static_cast<size_t>(slice) + 1] - entry_start[static_cast<size_t>(slice)]) / slice_rows);
  }
  /// @brief Index of non-zero @p k of local row @p r of @p slice in values / local_columns.
  std::int64_t entry(long slice, long r, long k) const {
    return entry_start[static_cast<size_t>(slice)] + (k / kSliceEntryGroup) * slice_rows * kSliceEntryGroup +
           r * kSliceEntryGroup + k % kSliceEntryGroup;
  }
  long max_halo() const;
  long padded_entries() const { return static_cast<long>(values.size()); }
};

/// @brief Slices @p a (N×N) in the order @p order (position → original node); DeviceError-free
///        by construction unless a slice touches more than 65 535 distinct columns (InputError).
SlicedOperator slice_operator(const SparseMatrixRM& a, const std::vector<long>& order, long slice_rows = 32);

/// @brief Each 32-row slice of a SlicedOperator as a dense 32 × K tile over its halo (K = the halo
///        rounded up to 8), stored in the register order of the tensor-core instruction
///        mma.m16n8k8 with TF32 inputs (PTX ISA, "Matrix fragments for mma.m16n8k8"): for k-step j
///        (halo columns 8j…8j+7), m-tile t (rows 16t…16t+15) and lane ℓ (g = ℓ / 4, c = ℓ % 4) the
///        four floats at tile_start[s] + ((2j + t)·32 + ℓ)·4 are the entries (g, c), (g + 8, c),
///        (g, c + 4), (g + 8, c + 4) of that 16 × 8 block — one 16-byte load per lane and k-step.
///        Why: a slice's rows touch ~130 of its ~300 halo columns (44% dense at 1.2 k nodes), and
///        a dense tile lets the tensor cores reuse each staged halo value for 16 rows.
struct DenseSliceTiles {
  std::vector<std::int64_t> tile_start;  ///< slices + 1 offsets (floats) into values
  std::vector<std::int32_t> steps;       ///< per slice: K / 8
  std::vector<float> values;

  long max_steps() const;
  /// @brief Entry (@p row, @p column) of the tile of @p slice (0 outside the operator's pattern).
  float at(long slice, long row, long column) const;
};

/// @brief The dense tiles of @p op, which must have 32-row slices (InputError otherwise).
DenseSliceTiles dense_slice_tiles(const SlicedOperator& op);

/// @brief y = A x through the dense tiles (the oracle of their layout), as apply_sliced.
MatrixRM apply_dense_tiles(const SlicedOperator& op, const DenseSliceTiles& tiles, const MatrixRM& x);

/// @brief y = A x in the sliced layout, x and y N×B in the *new* node order (the oracle of the
///        GPU kernel and the test of the layout).
MatrixRM apply_sliced(const SlicedOperator& op, const MatrixRM& x);

}  // namespace cardiobo

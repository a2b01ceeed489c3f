// Node ordering for locality and the sliced (SELL-C with per-slice halo) operator layout.

#include "cardiobo/forward/sliced_operator.hpp"

#include <algorithm>
#include <numeric>

#include "cardiobo/support/error.hpp"

namespace cardiobo {

namespace {

void bisect(const Points& points, std::vector<long>& index, long begin, long end, long group) {
  const long count = end - begin;
  if (count <= group) return;
  Eigen::Vector3d low = Eigen::Vector3d::Constant(1e300), high = Eigen::Vector3d::Constant(-1e300);
  for (long k = begin; k < end; ++k) {
    const Eigen::Vector3d p = points.row(index[static_cast<size_t>(k)]).transpose();
    low = low.cwiseMin(p);
    high = high.cwiseMax(p);
  }
  int axis = 0;
  (high - low).maxCoeff(&axis);
  // Cut at the multiple of `group` nearest the median, so that every leaf but the last is full.
  const long groups = (count + group - 1) / group;
  const long cut = begin + std::max(1L, groups / 2) * group;
  auto by_axis = [&](long a, long b) { return points(a, axis) < points(b, axis); };
  std::nth_element(index.begin() + begin, index.begin() + cut, index.begin() + end, by_axis);
  bisect(points, index, begin, cut, group);
  bisect(points, index, cut, end, group);
}

}  // namespace

std::vector<long> locality_order(const Points& points, long group) {
  if (group < 1) throw InputError("locality_order: group must be at least 1");
  std::vector<long> index(static_cast<size_t>(points.rows()));
  std::iota(index.begin(), index.end(), 0L);
  bisect(points, index, 0, points.rows(), group);
  return index;
}

long SlicedOperator::max_halo() const {
  long largest = 0;
  for (long s = 0; s < slices(); ++s) largest = std::max(largest, halo_size(s));
  return largest;
}

SlicedOperator slice_operator(const SparseMatrixRM& a, const std::vector<long>& order, long slice_rows) {
  const long n = a.rows();
  if (a.cols() != n) throw InputError("slice_operator: the operator is not square");
  if (static_cast<long>(order.size()) != n) throw InputError("slice_operator: the order has the wrong length");
  if (slice_rows < 1) throw InputError("slice_operator: slice_rows must be at least 1");
  std::vector<long> position(static_cast<size_t>(n), -1);
  for (long k = 0; k < n; ++k) {
    const long node = order[static_cast<size_t>(k)];
    if (node < 0 || node >= n || position[static_cast<size_t>(node)] >= 0) {
      throw InputError("slice_operator: the order is not a permutation");
    }
    position[static_cast<size_t>(node)] = k;
  }
  SlicedOperator op;
  op.nodes = n;
  op.slice_rows = slice_rows;
  op.order = order;
  op.nonzeros = a.nonZeros();
  const long slices = (n + slice_rows - 1) / slice_rows;
  op.halo_start.push_back(0);
  op.entry_start.push_back(0);
  std::vector<std::int32_t> halo;
  for (long s = 0; s < slices; ++s) {
    const long first = s * slice_rows, last = std::min(n, first + slice_rows);
    halo.clear();
    long width = 0;
    for (long r = first; r < last; ++r) {
      const long row = order[static_cast<size_t>(r)];
      const long length = a.outerIndexPtr()[row + 1] - a.outerIndexPtr()[row];
      const long rounded = (length + kSliceEntryGroup - 1) / kSliceEntryGroup * kSliceEntryGroup;
      op.row_nonzeros.push_back(static_cast<std::int32_t>(rounded));
      width = std::max(width, rounded);
      for (SparseMatrixRM::InnerIterator it(a, row); it; ++it) {
        halo.push_back(static_cast<std::int32_t>(position[static_cast<size_t>(it.col())]));
      }
    }
    std::sort(halo.begin(), halo.end());
    halo.erase(std::unique(halo.begin(), halo.end()), halo.end());
    if (halo.size() > 65535) {
      throw InputError("slice_operator: slice " + std::to_string(s) + " touches " + std::to_string(halo.size()) +
                       " columns, more than 16-bit halo indices address");
    }
    op.halo_nodes.insert(op.halo_nodes.end(), halo.begin(), halo.end());
    op.halo_start.push_back(static_cast<std::int32_t>(op.halo_nodes.size()));
    op.values.resize(op.values.size() + static_cast<size_t>(width * slice_rows), 0.0f);
    op.local_columns.resize(op.values.size(), 0);
    op.entry_start.push_back(static_cast<std::int64_t>(op.values.size()));
    for (long r = first; r < last; ++r) {
      long k = 0;
      for (SparseMatrixRM::InnerIterator it(a, order[static_cast<size_t>(r)]); it; ++it, ++k) {
        const auto column = static_cast<std::int32_t>(position[static_cast<size_t>(it.col())]);
        const auto entry = static_cast<size_t>(op.entry(s, r - first, k));
        op.values[entry] = static_cast<float>(it.value());
        op.local_columns[entry] =
            static_cast<std::uint16_t>(std::lower_bound(halo.begin(), halo.end(), column) - halo.begin());
      }
    }
  }
  return op;
}

namespace {

constexpr long kTileRows = 16, kTileSteps = 8, kDenseSliceRows = 32;

/// Calls @p visit(slice, local row, entry index) for every stored entry of every real row.
template <class Visit>
void for_each_entry(const SlicedOperator& op, Visit&& visit) {
  for (long s = 0; s < op.slices(); ++s) {
    const long first = s * op.slice_rows;
    for (long r = 0; r < op.slice_rows && first + r < op.nodes; ++r) {
      for (long k = 0; k < op.row_nonzeros[static_cast<size_t>(first + r)]; ++k) visit(s, r, static_cast<size_t>(op.entry(s, r, k)));
    }
  }
}

/// Position in DenseSliceTiles::values, relative to the slice's start, of tile entry (row, column).
long tile_offset(long row, long column) {
  const long step = column / kTileSteps, c = column % kTileSteps, m_tile = row / kTileRows, r = row % kTileRows;
  const long lane = (r % 8) * 4 + c % 4;
  const long element = (r / 8) + 2 * (c / 4);  // (g, c), (g + 8, c), (g, c + 4), (g + 8, c + 4)
  return ((2 * step + m_tile) * 32 + lane) * 4 + element;
}

}  // namespace

long DenseSliceTiles::max_steps() const {
  long most = 0;
  for (std::int32_t s : steps) most = std::max<long>(most, s);
  return most;
}

float DenseSliceTiles::at(long slice, long row, long column) const {
  return values[static_cast<size_t>(tile_start[static_cast<size_t>(slice)] + tile_offset(row, column))];
}

DenseSliceTiles dense_slice_tiles(const SlicedOperator& op) {
  if (op.slice_rows != kDenseSliceRows) {
    throw InputError("dense_slice_tiles: the tiles are made of 32-row slices, this operator has " +
                     std::to_string(op.slice_rows));
  }
  DenseSliceTiles tiles;
  tiles.tile_start.push_back(0);
  for (long s = 0; s < op.slices(); ++s) {
    const long steps = (op.halo_size(s) + kTileSteps - 1) / kTileSteps;
    tiles.steps.push_back(static_cast<std::int32_t>(steps));
    tiles.tile_start.push_back(tiles.tile_start.back() + steps * kTileSteps * kDenseSliceRows);
  }
  tiles.values.assign(static_cast<size_t>(tiles.tile_start.back()), 0.0f);
  for_each_entry(op, [&](long s, long r, size_t entry) {
    tiles.values[static_cast<size_t>(tiles.tile_start[static_cast<size_t>(s)] + tile_offset(r, op.local_columns[entry]))] +=
        op.values[entry];
  });
  return tiles;
}

MatrixRM apply_dense_tiles(const SlicedOperator& op, const DenseSliceTiles& tiles, const MatrixRM& x) {
  if (x.rows() != op.nodes) throw InputError("apply_dense_tiles: x has the wrong row count");
  MatrixRM y = MatrixRM::Zero(op.nodes, x.cols());
  for (long s = 0; s < op.slices(); ++s) {
    const std::int32_t* halo = op.halo_nodes.data() + op.halo_start[static_cast<size_t>(s)];
    const long first = s * op.slice_rows;
    for (long r = 0; r < op.slice_rows && first + r < op.nodes; ++r) {
      for (long c = 0; c < op.halo_size(s); ++c) {
        y.row(first + r) += static_cast<double>(tiles.at(s, r, c)) * x.row(halo[c]);
      }
    }
  }
  return y;
}

MatrixRM apply_sliced(const SlicedOperator& op, const MatrixRM& x) {
  if (x.rows() != op.nodes) throw InputError("apply_sliced: x has the wrong row count");
  MatrixRM y = MatrixRM::Zero(op.nodes, x.cols());
  for_each_entry(op, [&](long s, long r, size_t entry) {
    const std::int32_t* halo = op.halo_nodes.data() + op.halo_start[static_cast<size_t>(s)];
    y.row(s * op.slice_rows + r) += static_cast<double>(op.values[entry]) * x.row(halo[op.local_columns[entry]]);
  });
  return y;
}

}  // namespace cardiobo

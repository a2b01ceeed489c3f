// The sliced operator layout of the GPU kernel. Reference: Eigen's sparse product in the permuted
// order; locality measured against the original (shuffled) order.

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>
#include <utility>

#include "cardiobo/support/error.hpp"
#include "cardiobo/forward/sliced_operator.hpp"

namespace cardiobo {
namespace {

struct Cloud {
  Points points;
  SparseMatrixRM operator_;
};

/// Random points in a slab-like box (a heart wall is thin too), shuffled; a radius graph with
/// values that float represents exactly, so the float layout must reproduce Eigen to rounding.
Cloud random_cloud(long n, double radius, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> x(0.0, 40.0), z(0.0, 6.0);
  Cloud c;
  c.points.resize(n, 3);
  for (long i = 0; i < n; ++i) c.points.row(i) << x(rng), x(rng), z(rng);
  std::vector<Eigen::Triplet<double, std::int32_t>> entries;
  for (long i = 0; i < n; ++i) {
    for (long j = 0; j < n; ++j) {
      const double d = (c.points.row(i) - c.points.row(j)).norm();
      if (d < radius) entries.emplace_back(i, j, static_cast<float>(1.0 - d / radius + 0.25 * (i == j)));
    }
  }
  c.operator_.resize(n, n);
  c.operator_.setFromTriplets(entries.begin(), entries.end());
  return c;
}

double mean_halo(const SlicedOperator& op) {
  double total = 0.0;
  for (long s = 0; s < op.slices(); ++s) total += static_cast<double>(op.halo_size(s));
  return total / static_cast<double>(op.slices());
}

TEST(LocalityOrder, IsAPermutationWithFullLeaves) {
  const Cloud c = random_cloud(1000, 3.0, 3);
  std::vector<long> order = locality_order(c.points, 32);
  ASSERT_EQ(order.size(), 1000u);
  std::vector<long> sorted = order;
  std::sort(sorted.begin(), sorted.end());
  for (long k = 0; k < 1000; ++k) ASSERT_EQ(sorted[static_cast<size_t>(k)], k);
}

TEST(LocalityOrder, ShrinksTheHalosOfSlices) {
  const Cloud c = random_cloud(2000, 3.0, 5);
  std::vector<long> identity(2000);
  std::iota(identity.begin(), identity.end(), 0L);
  const SlicedOperator shuffled = slice_operator(c.operator_, identity, 32);
  const SlicedOperator ordered = slice_operator(c.operator_, locality_order(c.points, 32), 32);
  std::printf("mean halo per 32-row slice: %.0f in random order, %.0f after bisection\n", mean_halo(shuffled),
              mean_halo(ordered));
  // A compact 32-node cluster shares most of its stencil; random rows share almost nothing.
  EXPECT_LT(mean_halo(ordered), 0.5 * mean_halo(shuffled));
}

TEST(SlicedOperator, ProductEqualsEigenInThePermutedOrder) {
  const Cloud c = random_cloud(700, 3.5, 7);
  // Slices of the bisection's own leaves, and the resident kernel's blocks: ⌈N / C⌉ rows of the
  // 32-node order (C = 16 and 8 blocks per cluster here).
  for (const auto& [group, slice_rows] : {std::pair{1L, 1L}, {32L, 32L}, {64L, 64L}, {32L, 44L}, {32L, 88L}}) {
    const std::vector<long> order = locality_order(c.points, group);
    const SlicedOperator op = slice_operator(c.operator_, order, slice_rows);
    std::mt19937_64 rng(11);
    std::normal_distribution<double> normal;
    MatrixRM x(700, 5);
    for (long k = 0; k < x.size(); ++k) x.data()[k] = normal(rng);
    // Reference: y_new(k) = Σ_j A(order[k], j) x_new(position(j)).
    MatrixRM x_original(700, 5);
    for (long k = 0; k < 700; ++k) x_original.row(order[static_cast<size_t>(k)]) = x.row(k);
    const MatrixRM y_original = c.operator_ * x_original;
    const MatrixRM y = apply_sliced(op, x);
    for (long k = 0; k < 700; ++k) {
      const double scale = y_original.row(order[static_cast<size_t>(k)]).norm() + 1.0;
      ASSERT_LT((y.row(k) - y_original.row(order[static_cast<size_t>(k)])).norm(), 1e-12 * scale)
          << "row " << k << ", slice rows " << slice_rows;
    }
    EXPECT_EQ(op.nonzeros, c.operator_.nonZeros());
    long stored = 0;
    for (float value : op.values) stored += value != 0.0f;
    EXPECT_EQ(stored, c.operator_.nonZeros()) << "padding must hold zeros only";
    for (long s = 0; s < op.slices(); ++s) {
      const auto* halo = op.halo_nodes.data() + op.halo_start[static_cast<size_t>(s)];
      EXPECT_TRUE(std::is_sorted(halo, halo + op.halo_size(s)));
      EXPECT_TRUE(std::adjacent_find(halo, halo + op.halo_size(s)) == halo + op.halo_size(s));
    }
  }
}

TEST(DenseSliceTiles, ProductEqualsTheSlicedOneAndEntriesSitInTheMmaFragmentOrder) {
  const Cloud c = random_cloud(700, 3.5, 7);
  const SlicedOperator op = slice_operator(c.operator_, locality_order(c.points, 32), 32);
  const DenseSliceTiles tiles = dense_slice_tiles(op);
  ASSERT_EQ(static_cast<long>(tiles.steps.size()), op.slices());
  std::mt19937_64 rng(13);
  std::normal_distribution<double> normal;
  MatrixRM x(700, 3);
  for (long k = 0; k < x.size(); ++k) x.data()[k] = normal(rng);
  const MatrixRM sliced = apply_sliced(op, x), dense = apply_dense_tiles(op, tiles, x);
  for (long k = 0; k < 700; ++k) ASSERT_LT((dense.row(k) - sliced.row(k)).norm(), 1e-12 * (sliced.row(k).norm() + 1.0)) << k;
  for (long s = 0; s < op.slices(); ++s) {
    EXPECT_EQ(tiles.steps[static_cast<size_t>(s)], (op.halo_size(s) + 7) / 8);
    // Every non-zero of row r, halo column j lands on the tile's (r, j) ...
    long stored = 0;
    for (long r = 0; r < 32 && s * 32 + r < op.nodes; ++r) {
      for (long k = 0; k < op.row_nonzeros[static_cast<size_t>(s * 32 + r)]; ++k) {
        const auto entry = static_cast<size_t>(op.entry(s, r, k));
        if (op.values[entry] == 0.0f) continue;
        EXPECT_EQ(tiles.at(s, r, op.local_columns[entry]), op.values[entry]);
        ++stored;
      }
    }
    // ... and nothing else is stored.
    long nonzero = 0;
    for (long q = tiles.tile_start[static_cast<size_t>(s)]; q < tiles.tile_start[static_cast<size_t>(s) + 1]; ++q) {
      nonzero += tiles.values[static_cast<size_t>(q)] != 0.0f;
    }
    EXPECT_EQ(nonzero, stored);
  }
  // The fragment order spelled out for one entry: row 19 = m-tile 1, g = 3, upper half; column
  // 13 = k-step 1, c = 1, right half → lane 4·3 + 1 = 13, element 2 (the (g, c + 4) register).
  const long slice = 0;
  ASSERT_GE(tiles.steps[slice], 2);
  EXPECT_EQ(tiles.at(slice, 19, 13), tiles.values[static_cast<size_t>(tiles.tile_start[slice] + ((2 * 1 + 1) * 32 + 13) * 4 + 2)]);
  EXPECT_THROW(dense_slice_tiles(slice_operator(c.operator_, locality_order(c.points, 32), 44)), InputError);
}

TEST(SlicedOperator, RefusesAnOrderThatIsNotAPermutation) {
  const Cloud c = random_cloud(50, 3.0, 1);
  std::vector<long> order(50, 0);
  EXPECT_THROW(slice_operator(c.operator_, order, 32), InputError);
  order.resize(49);
  EXPECT_THROW(slice_operator(c.operator_, order, 32), InputError);
}

}  // namespace
}  // namespace cardiobo

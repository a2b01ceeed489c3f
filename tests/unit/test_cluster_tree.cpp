// Tests of include/cardiobo/geometry/cluster_tree.hpp: the average-linkage tree against a tree built by hand
// and against a naive greedy clustering written here (average of all point-to-point distances,
// recomputed from the points at every step, no Lance–Williams), plus the tree's invariants.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "cardiobo/geometry/cluster_tree.hpp"
#include "cardiobo/support/error.hpp"

namespace cardiobo {
namespace {

/// @p xs as points on the x axis.
Points on_a_line(const std::vector<double>& xs) {
  Points p = Points::Zero(static_cast<long>(xs.size()), 3);
  for (size_t i = 0; i < xs.size(); ++i) p(static_cast<long>(i), 0) = xs[i];
  return p;
}

Points random_points(long n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(0.0, 100.0);
  Points p(n, 3);
  for (long i = 0; i < n; ++i)
    for (long c = 0; c < 3; ++c) p(i, c) = uniform(rng);
  return p;
}

struct GreedyMerge {
  std::vector<long> members;  // of the merged cluster, ascending
  double height;
};

/// Textbook UPGMA: merge the two clusters with the smallest mean point-to-point distance, O(N³).
std::vector<GreedyMerge> greedy_average_linkage(const Points& p) {
  std::vector<std::vector<long>> clusters;
  for (long i = 0; i < p.rows(); ++i) clusters.push_back({i});
  std::vector<GreedyMerge> merges;
  while (clusters.size() > 1) {
    double best = std::numeric_limits<double>::infinity();
    size_t bi = 0, bj = 0;
    for (size_t i = 0; i < clusters.size(); ++i)
      for (size_t j = i + 1; j < clusters.size(); ++j) {
        double sum = 0.0;
        for (long a : clusters[i])
          for (long b : clusters[j]) sum += (p.row(a) - p.row(b)).norm();
        const double mean = sum / static_cast<double>(clusters[i].size() * clusters[j].size());
        if (mean < best) best = mean, bi = i, bj = j;
      }
    std::vector<long> merged = clusters[bi];
    merged.insert(merged.end(), clusters[bj].begin(), clusters[bj].end());
    std::sort(merged.begin(), merged.end());
    merges.push_back({merged, best});
    clusters.erase(clusters.begin() + static_cast<long>(bj));
    clusters[bi] = merged;
  }
  return merges;
}

/// The structural invariants every tree must satisfy; returns "" or the first violation.
std::string invariant_violation(const ClusterTree& tree, long n) {
  if (tree.leaves() != n || static_cast<long>(tree.nodes.size()) != 2 * n - 1) return "node count";
  for (long i = 0; i < n; ++i)
    if (!tree.is_leaf(i) || tree.nodes[i].size != 1 || tree.nodes[i].height != 0.0) return "leaf " + std::to_string(i);
  for (long k = n; k < 2 * n - 1; ++k) {
    const auto& node = tree.nodes[k];
    const std::string at = "node " + std::to_string(k) + ": ";
    if (tree.is_leaf(k) || node.left >= node.right || node.right >= k) return at + "children";
    if (node.size != tree.nodes[node.left].size + tree.nodes[node.right].size) return at + "size";
    if (static_cast<long>(tree.members(k).size()) != node.size) return at + "members";
    if (node.height < tree.nodes[node.left].height || node.height < tree.nodes[node.right].height)
      return at + "below a child";
    if (k > n && node.height < tree.nodes[k - 1].height) return at + "out of height order";
  }
  std::vector<long> all(static_cast<size_t>(n));
  std::iota(all.begin(), all.end(), 0L);
  if (tree.members(tree.root()) != all) return "root members";
  return "";
}

TEST(ClusterTree, SixPointsOnALineGiveTheHandBuiltTree) {
  // Points 0..5 at x = 0, 3, 10, 11, 20, 24. Point distances: 01 3, 02 10, 03 11, 04 20, 05 24,
  // 12 7, 13 8, 14 17, 15 21, 23 1, 24 10, 25 14, 34 9, 35 13, 45 4.
  //  node 6 = {2,3} at 1.
  //  node 7 = {0,1} at 3.      Now {0,1}–{2,3} = (10+11+7+8)/4 = 9, {2,3}–4 = (10+9)/2 = 9.5.
  //  node 8 = {4,5} at 4.      {2,3}–{4,5} = (10+14+9+13)/4 = 11.5, {0,1}–{4,5} = 82/4 = 20.5.
  //  node 9 = {0,1}∪{2,3} at 9.
  //  node 10 = all at (20+24+17+21+10+14+9+13)/8 = 16.
  // The chain starting at point 0 finds these in the order 3, 1, 9, 4, 16, so the numbering also
  // checks the reordering by height.
  const ClusterTree tree = average_linkage_tree(on_a_line({0, 3, 10, 11, 20, 24}));
  ASSERT_EQ(tree.nodes.size(), 11u);
  EXPECT_EQ(tree.leaves(), 6);
  EXPECT_EQ(tree.root(), 10);
  const std::vector<std::pair<long, long>> children{{2, 3}, {0, 1}, {4, 5}, {6, 7}, {8, 9}};
  const std::vector<double> heights{1, 3, 4, 9, 16};
  const std::vector<std::vector<long>> members{{2, 3}, {0, 1}, {4, 5}, {0, 1, 2, 3}, {0, 1, 2, 3, 4, 5}};
  for (long k = 0; k < 5; ++k) {
    const auto& node = tree.nodes[6 + k];
    EXPECT_EQ(node.left, children[k].first) << "merge " << k;
    EXPECT_EQ(node.right, children[k].second) << "merge " << k;
    EXPECT_DOUBLE_EQ(node.height, heights[k]) << "merge " << k;
    EXPECT_EQ(tree.members(6 + k), members[k]) << "merge " << k;
  }
  EXPECT_EQ(invariant_violation(tree, 6), "");
}

TEST(ClusterTree, FivePointsOnALineGiveTheHandBuiltTree) {
  // x = 0, 1, 3, 7, 15: each merge absorbs the next point.
  //  {0,1} at 1;  {0,1}–2 = (3+2)/2 = 2.5;  {0,1,2}–3 = (7+6+4)/3 = 17/3;
  //  {0,1,2,3}–4 = (15+14+12+8)/4 = 12.25.
  const ClusterTree tree = average_linkage_tree(on_a_line({0, 1, 3, 7, 15}));
  ASSERT_EQ(tree.nodes.size(), 9u);
  const std::vector<std::pair<long, long>> children{{0, 1}, {2, 5}, {3, 6}, {4, 7}};
  const std::vector<double> heights{1, 2.5, 17.0 / 3.0, 12.25};
  for (long k = 0; k < 4; ++k) {
    EXPECT_EQ(tree.nodes[5 + k].left, children[k].first) << "merge " << k;
    EXPECT_EQ(tree.nodes[5 + k].right, children[k].second) << "merge " << k;
    EXPECT_NEAR(tree.nodes[5 + k].height, heights[k], 1e-14) << "merge " << k;
    EXPECT_EQ(tree.members(5 + k).size(), static_cast<size_t>(k + 2));
  }
  EXPECT_EQ(invariant_violation(tree, 5), "");
}

TEST(ClusterTree, RandomPointsMatchTheNaiveGreedyClustering) {
  const unsigned seed = 20170101;
  const Points p = random_points(60, seed);
  const ClusterTree tree = average_linkage_tree(p);
  const std::vector<GreedyMerge> expected = greedy_average_linkage(p);
  ASSERT_EQ(tree.nodes.size(), 2 * 60u - 1);
  for (size_t k = 0; k < expected.size(); ++k) {
    const long node = 60 + static_cast<long>(k);
    EXPECT_NEAR(tree.nodes[node].height, expected[k].height, 1e-12 * expected[k].height) << "merge " << k << ", seed " << seed;
    EXPECT_EQ(tree.members(node), expected[k].members) << "merge " << k << ", seed " << seed;
  }
}

TEST(ClusterTree, RootHoldsEveryPointSizesAddUpAndHeightsRiseTowardTheRoot) {
  for (const unsigned seed : {1u, 2u, 3u}) {
    const Points p = random_points(300, seed);
    EXPECT_EQ(invariant_violation(average_linkage_tree(p), 300), "") << "seed " << seed;
  }
}

TEST(ClusterTree, EquidistantPointsStillGiveAValidTreeAndTheSameTreeEachTime) {
  // A 4×4×4 integer grid: every point has up to six neighbours at distance 1 (and many more ties
  // further out), which the chain must get through without cycling.
  Points p(64, 3);
  for (long i = 0; i < 64; ++i) p.row(i) << i % 4, (i / 4) % 4, i / 16;
  const ClusterTree a = average_linkage_tree(p), b = average_linkage_tree(p);
  EXPECT_EQ(invariant_violation(a, 64), "");
  ASSERT_EQ(a.nodes.size(), b.nodes.size());
  for (size_t k = 0; k < a.nodes.size(); ++k) {
    EXPECT_EQ(a.nodes[k].left, b.nodes[k].left);
    EXPECT_EQ(a.nodes[k].right, b.nodes[k].right);
  }
  EXPECT_EQ(a.nodes[64].height, 1.0);
  EXPECT_EQ(a.nodes[64].left, 0);  // ties go to the smallest indices: points 0 and 1 first
  EXPECT_EQ(a.nodes[64].right, 1);
}

TEST(ClusterTree, ARegularTetrahedronKeepsItsMergeOrderThoughRoundingUndercutsTheLastHeight) {
  // Corners c·(1,0,0), c·(0,1,0), c·(0,0,1), c·(1,1,1): all six distances are s = c√2, bit for bit.
  // Ties go to the smallest index: {0,1} at s, then {0,1}+2 at (s + s)/2 = s, then +3 at
  // (2s + s)/3, which for c = 1.1 rounds to s − 1 ulp. Ranked by that value, the last merge would
  // be numbered first and the tree rebuilt as {0,3} first, a merge that never happened.
  const double c = 1.1;
  Points p(4, 3);
  p << c, 0, 0, 0, c, 0, 0, 0, c, c, c, c;
  const double s = (p.row(0) - p.row(1)).norm();
  const ClusterTree tree = average_linkage_tree(p);
  ASSERT_EQ(tree.nodes.size(), 7u);
  const std::vector<std::pair<long, long>> children{{0, 1}, {2, 4}, {3, 5}};
  for (long k = 0; k < 3; ++k) {
    EXPECT_EQ(tree.nodes[4 + k].left, children[k].first) << "merge " << k;
    EXPECT_EQ(tree.nodes[4 + k].right, children[k].second) << "merge " << k;
    EXPECT_EQ(tree.nodes[4 + k].height, s) << "merge " << k;
  }
}

TEST(ClusterTree, OnePointIsALeafAndTwoPointsOneMerge) {
  const ClusterTree one = average_linkage_tree(on_a_line({5}));
  ASSERT_EQ(one.nodes.size(), 1u);
  EXPECT_EQ(one.root(), 0);
  EXPECT_EQ(one.leaves(), 1);
  EXPECT_TRUE(one.is_leaf(0));
  EXPECT_EQ(one.members(0), std::vector<long>{0});

  const ClusterTree two = average_linkage_tree(on_a_line({5, 2}));
  ASSERT_EQ(two.nodes.size(), 3u);
  EXPECT_EQ(two.root(), 2);
  EXPECT_EQ(two.nodes[2].height, 3.0);
  EXPECT_EQ(two.members(2), (std::vector<long>{0, 1}));
}

TEST(ClusterTree, NoPointsOrANonFiniteCoordinateThrowsNamingThePoint) {
  EXPECT_THROW(average_linkage_tree(Points(0, 3)), InputError);
  for (const double bad : {std::nan(""), std::numeric_limits<double>::infinity()}) {
    Points p = random_points(5, 7);
    p(3, 1) = bad;
    try {
      average_linkage_tree(p);
      ADD_FAILURE() << "no throw for " << bad;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("point 3"), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(average_linkage_tree(on_a_line({-1e308, 1e308})), InputError);
  EXPECT_THROW(average_linkage_tree(on_a_line({1, 2})).members(3), InputError);
}

}  // namespace
}  // namespace cardiobo

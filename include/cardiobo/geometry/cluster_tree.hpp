#pragma once
/// @file geometry/cluster_tree.hpp
/// @brief The fixed multi-scale hierarchy of the FH baseline (Dhamala et al. 2017, "Spatially
///        adaptive multi-scale optimization for local parameter estimation in cardiac
///        electrophysiology", IEEE TMI): the binary tree of average-linkage (UPGMA) agglomerative
///        clustering of the heart's node coordinates, walked coarse-to-fine from the root.

#include <vector>

#include "cardiobo/support/types.hpp"

namespace cardiobo {

/// @brief A binary merge tree over N points, numbered as SciPy's `linkage` numbers its clusters:
///        nodes[0..N-1] are the leaves (the points, in input order), nodes[N + k] is the k-th merge
///        in non-decreasing height order, and the last node is the root.
struct ClusterTree {
  struct Node {
    long left = -1, right = -1;  ///< the two merged nodes, left < right; -1 for a leaf
    long size = 1;               ///< points under the node
    double height = 0.0;         ///< average-linkage distance of the merge; 0 for a leaf
  };
  std::vector<Node> nodes;

  /// @brief N, the number of points (0 for an empty tree).
  long leaves() const;
  /// @brief Index of the root (-1 for an empty tree).
  long root() const;
  bool is_leaf(long node) const;
  /// @brief The point indices under @p node, ascending; InputError for a node out of range.
  std::vector<long> members(long node) const;
};

/// @brief Average-linkage tree of @p points under the Euclidean distance: the nearest-neighbour
///        chain algorithm on a dense N×N distance matrix (8N² bytes, O(N²) time). Ties go to the
///        smaller index, so the tree is deterministic. InputError for no points or a non-finite
///        coordinate (naming the point).
ClusterTree average_linkage_tree(const Points& points);

}  // namespace cardiobo

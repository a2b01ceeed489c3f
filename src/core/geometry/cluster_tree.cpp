#include "cardiobo/geometry/cluster_tree.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include "cardiobo/support/error.hpp"

namespace cardiobo {

long ClusterTree::leaves() const { return nodes.empty() ? 0 : (static_cast<long>(nodes.size()) + 1) / 2; }

long ClusterTree::root() const { return static_cast<long>(nodes.size()) - 1; }

bool ClusterTree::is_leaf(long node) const { return nodes[static_cast<size_t>(node)].left < 0; }

std::vector<long> ClusterTree::members(long node) const {
  if (node < 0 || node >= static_cast<long>(nodes.size()))
    throw InputError("cluster tree: node " + std::to_string(node) + " is not one of its " +
                     std::to_string(nodes.size()) + " nodes");
  std::vector<long> result, stack{node};
  result.reserve(static_cast<size_t>(nodes[static_cast<size_t>(node)].size));
  while (!stack.empty()) {  // explicit stack: a chain-shaped tree of 3 000 points would be 3 000 frames deep
    const long at = stack.back();
    stack.pop_back();
    const Node& n = nodes[static_cast<size_t>(at)];
    if (n.left < 0) {
      result.push_back(at);
    } else {
      stack.push_back(n.left);
      stack.push_back(n.right);
    }
  }
  std::sort(result.begin(), result.end());
  return result;
}

namespace {

/// One merge as the chain finds it: a point of each merged cluster (the cluster's slot in the
/// distance matrix, which is always one of its points) and the linkage distance.
struct Merge {
  long a, b;
  double height;
};

long find_root(std::vector<long>& parent, long point) {
  while (parent[static_cast<size_t>(point)] != point) {
    parent[static_cast<size_t>(point)] = parent[static_cast<size_t>(parent[static_cast<size_t>(point)])];
    point = parent[static_cast<size_t>(point)];
  }
  return point;
}

}  // namespace

// Nearest-neighbour chain (Müllner 2011, "Modern hierarchical, agglomerative clustering
// algorithms", arXiv:1109.2378, Alg. NN-chain-linkage with the Lance–Williams update of Table 1):
// average linkage is reducible, so every reciprocal nearest pair the chain meets is a merge of the
// greedy algorithm, found in O(N²) time overall instead of O(N³).
ClusterTree average_linkage_tree(const Points& points) {
  const long n = points.rows();
  if (n == 0) throw InputError("average_linkage_tree: no points");
  for (long i = 0; i < n; ++i)
    if (!points.row(i).allFinite())
      throw InputError("average_linkage_tree: point " + std::to_string(i) + " has a non-finite coordinate");

  MatrixRM d(n, n);
  // Both triangles row by row (the two norms of a pair agree to the bit): mirroring one triangle
  // writes down a column, a page per element, which at N = 3 000 cost 5× the norms.
  for (long i = 0; i < n; ++i) {
    for (long j = 0; j < n; ++j) {
      d(i, j) = (points.row(i) - points.row(j)).norm();
      if (!std::isfinite(d(i, j)))  // the chain below needs a finite nearest neighbour
        throw InputError("average_linkage_tree: points " + std::to_string(i) + " and " + std::to_string(j) +
                         " are too far apart for a finite distance");
    }
  }

  std::vector<long> size(static_cast<size_t>(n), 1), alive(static_cast<size_t>(n)), chain;
  std::vector<double> height(static_cast<size_t>(n), 0.0);  // of the cluster now in each slot
  std::iota(alive.begin(), alive.end(), 0L);
  std::vector<Merge> merges;
  merges.reserve(static_cast<size_t>(n - 1));
  while (static_cast<long>(merges.size()) < n - 1) {
    if (chain.empty()) chain.push_back(alive.front());
    const long x = chain.back();
    // Preferring the predecessor on ties is what stops the chain from cycling between equidistant
    // clusters; the strict < then leaves other ties to the smallest slot.
    const long prev = chain.size() >= 2 ? chain[chain.size() - 2] : -1;
    long y = prev;
    double best = prev >= 0 ? d(x, prev) : std::numeric_limits<double>::infinity();
    for (const long k : alive)
      if (k != x && d(x, k) < best) best = d(x, k), y = k;
    if (y != prev) {
      chain.push_back(y);
      continue;
    }
    // Rounding in the update can undercut a child's height by an ulp ((2s + s)/3 < s for s = 1.1√2); the
    // height order below needs parents at or above their children, as exact arithmetic gives.
    const double h = std::max({best, height[static_cast<size_t>(x)], height[static_cast<size_t>(y)]});
    merges.push_back({x, y, h});
    const long keep = std::min(x, y), drop = std::max(x, y);
    const double nx = static_cast<double>(size[static_cast<size_t>(x)]);
    const double ny = static_cast<double>(size[static_cast<size_t>(y)]);
    for (const long k : alive)
      if (k != x && k != y) d(keep, k) = d(k, keep) = (nx * d(x, k) + ny * d(y, k)) / (nx + ny);
    size[static_cast<size_t>(keep)] += size[static_cast<size_t>(drop)];
    height[static_cast<size_t>(keep)] = h;
    alive.erase(std::lower_bound(alive.begin(), alive.end(), drop));
    // Exact arithmetic leaves x and y only at the top; the same ulp-level slack could leave a
    // stale copy lower down, which must not survive into the next merge.
    chain.erase(std::find_if(chain.begin(), chain.end(), [&](long c) { return c == x || c == y; }), chain.end());
  }

  // The chain meets merges out of height order; the greedy order (and SciPy's numbering) is by
  // height, with equal heights in chain order, where a child always precedes its parent.
  std::stable_sort(merges.begin(), merges.end(), [](const Merge& a, const Merge& b) { return a.height < b.height; });
  ClusterTree tree;
  tree.nodes.resize(static_cast<size_t>(n));
  std::vector<long> parent(static_cast<size_t>(n)), node_of(static_cast<size_t>(n));
  std::iota(parent.begin(), parent.end(), 0L);
  std::iota(node_of.begin(), node_of.end(), 0L);
  for (const Merge& m : merges) {
    const long ra = find_root(parent, m.a), rb = find_root(parent, m.b);
    const long na = node_of[static_cast<size_t>(ra)], nb = node_of[static_cast<size_t>(rb)];
    ClusterTree::Node node;
    node.left = std::min(na, nb);
    node.right = std::max(na, nb);
    node.size = tree.nodes[static_cast<size_t>(na)].size + tree.nodes[static_cast<size_t>(nb)].size;
    node.height = m.height;
    parent[static_cast<size_t>(rb)] = ra;
    node_of[static_cast<size_t>(ra)] = static_cast<long>(tree.nodes.size());
    tree.nodes.push_back(node);
  }
  return tree;
}

}  // namespace cardiobo

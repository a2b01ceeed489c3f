// FH as an ask/tell estimator (estimator.hpp): the fixed multi-scale hierarchy of Dhamala et al.
// (IEEE TMI 2017). The partitions are the nodes of an average-linkage tree of the heart's nodes;
// coarse to fine, one BO per level over the θ of the active partitions, the rest held at their
// estimates; an active partition whose estimate lies near the healthy level (or, by the authors'
// rule, near either level) is homogeneous and stops, any other is split into its two children,
// which are active at the next level.

#include <algorithm>

#include "cardiobo/support/counter_rng.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/inference/estimator.hpp"
#include "core/inference/bayes_opt_estimator.hpp"
#include "cardiobo/geometry/infarct.hpp"

namespace cardiobo {

namespace {

/// A level's initial design of @p count points: the current estimate first (each child at its
/// parent's θ), so a level never ends worse than the one before; then that estimate with one
/// partition at a time moved to each level of the box, which asks directly which child holds the
/// infarct (a random design in 8 dimensions moves every partition at once and, from a good
/// estimate, rarely improves on it); a randomised Halton design fills the rest.
MatrixRM level_design(const Eigen::VectorXd& current, const SearchBox& box, long count, std::uint64_t seed) {
  const long k = current.size();
  MatrixRM design = scale_to_box(halton_points(count, k, seed, 0), box);
  long row = 0;
  const auto add = [&](const Eigen::VectorXd& point) {
    if (row < count) design.row(row++) = point.transpose();
  };
  add(current);
  for (long p = 0; p < k; ++p) {
    for (const double level : {box.lower(p), box.upper(p)}) {
      if (current(p) == level) continue;
      Eigen::VectorXd moved = current;
      moved(p) = level;
      add(moved);
    }
  }
  return design;
}

class HierarchyEstimator final : public BayesOptEstimator {
 public:
  HierarchyEstimator(const Heart& heart, ClusterTree tree, const HierarchySearchOptions& options)
      : tree_(std::move(tree)), options_(options), theta_(Eigen::VectorXd::Constant(heart.size(), kHealthyTheta)) {
    if (tree_.leaves() != heart.size()) {
      throw InputError("fh: the cluster tree has " + std::to_string(tree_.leaves()) + " leaves, the heart " +
                       std::to_string(heart.size()) + " nodes");
    }
    if (options_.budget < 2 || options_.evaluations_per_partition < 2 || options_.max_active < 2 ||
        options_.initial_partitions < 1 || options_.initial_partitions > options_.max_active ||
        options_.batch_size < 1 || !(options_.homogeneous_margin >= 0.0 && options_.homogeneous_margin < 0.5)) {
      throw InputError("fh: budget and evaluations per partition must be ≥ 2, max_active ≥ 2, initial partitions "
                       "in [1, max_active], batch ≥ 1 and the homogeneous margin in [0, 0.5)");
    }
    report_.method = "fh";
    report_.budget = options_.budget;
    active_ = top_clusters(options_.initial_partitions);
    start_level();
  }

 private:
  MatrixRM fields_of(const MatrixRM& points) override {
    MatrixRM theta(theta_.size(), points.rows());
    for (long i = 0; i < points.rows(); ++i) theta.col(i) = field_with(points.row(i).transpose());
    return theta;
  }
  long stage() const override { return level_; }
  void budget_spent() override { finish_level(); }

  /// The tree cut into @p count clusters: from the root, the latest merge undone until there are
  /// that many (or only leaves), in node order.
  std::vector<long> top_clusters(long count) const {
    std::vector<long> clusters = {tree_.root()};
    while (static_cast<long>(clusters.size()) < count) {
      // Internal nodes are numbered in merge order, so the largest index is the latest merge.
      const auto latest = std::max_element(clusters.begin(), clusters.end());
      if (tree_.is_leaf(*latest)) break;
      const long node = *latest;
      *latest = tree_.nodes[node].left;
      clusters.push_back(tree_.nodes[node].right);
    }
    std::sort(clusters.begin(), clusters.end());
    return clusters;
  }

  long remaining() const { return options_.budget - report_.evaluations(); }

  Eigen::VectorXd field_with(const Eigen::VectorXd& partition_theta) const {
    Eigen::VectorXd field = theta_;
    for (size_t p = 0; p < active_.size(); ++p) {
      for (long node : members_[p]) field(node) = partition_theta(static_cast<long>(p));
    }
    return field;
  }

  void start_level() {
    const long k = static_cast<long>(active_.size());
    const long level_budget = std::min(options_.evaluations_per_partition * k, remaining());
    if (level_budget < 2) {
      stop("budget");
      return;
    }
    members_.clear();
    for (long partition : active_) members_.push_back(tree_.members(partition));
    bo_ = BayesOptOptions{};
    bo_.box = SearchBox::cube(k, kHealthyTheta, kInfarctTheta);
    bo_.budget = level_budget;
    bo_.initial_points = std::min(std::max<long>(5, 2 * k + 1), level_budget);
    bo_.batch_size = options_.batch_size;
    bo_.acquisition.kind = AcquisitionKind::Ei;
    bo_.seed = derive_seed(options_.seed, static_cast<std::uint64_t>(level_));
    Eigen::VectorXd current(k);
    for (long p = 0; p < k; ++p) current(p) = theta_(members_[static_cast<size_t>(p)].front());
    bo_.initial_sampler = [current, box = bo_.box](long count, std::uint64_t seed) {
      return level_design(current, box, count, seed);
    };
    state_ = BayesOptState{};
  }

  void finish_level() {
    const Eigen::VectorXd best = state_.points.row(state_.best_index()).transpose();
    const double margin = options_.homogeneous_margin * (kInfarctTheta - kHealthyTheta);
    std::vector<long> heterogeneous;
    for (size_t p = 0; p < active_.size(); ++p) {
      const double estimate = best(static_cast<long>(p));
      for (long node : members_[p]) theta_(node) = estimate;
      const bool homogeneous =
          estimate <= kHealthyTheta + margin || (options_.stop_at_infarct && estimate >= kInfarctTheta - margin);
      const long partition = active_[p];
      if (!homogeneous && !tree_.is_leaf(partition) &&
          tree_.nodes[partition].size >= options_.min_partition_nodes) {
        heterogeneous.push_back(partition);
      }
      report_.hierarchy.push_back({level_, partition, tree_.nodes[partition].size, estimate, false});
    }
    // Split the largest first; the others wait for a later level (the BO dimension stays ≤ max_active).
    waiting_.insert(waiting_.end(), heterogeneous.begin(), heterogeneous.end());
    std::stable_sort(waiting_.begin(), waiting_.end(),
                     [this](long a, long b) { return tree_.nodes[a].size > tree_.nodes[b].size; });
    const size_t splits = std::min(waiting_.size(), static_cast<size_t>(options_.max_active / 2));
    active_.clear();
    for (size_t s = 0; s < splits; ++s) {
      const long partition = waiting_[s];
      active_.push_back(tree_.nodes[partition].left);
      active_.push_back(tree_.nodes[partition].right);
      // A partition that waited was decided at an earlier level: its latest decision is the one.
      const auto decided = std::find_if(report_.hierarchy.rbegin(), report_.hierarchy.rend(),
                                        [partition](const HierarchyDecision& d) { return d.partition == partition; });
      decided->split = true;
    }
    waiting_.erase(waiting_.begin(), waiting_.begin() + static_cast<long>(splits));
    ++level_;
    if (active_.empty()) {
      stop("tree resolved");
      return;
    }
    start_level();
  }


  ClusterTree tree_;
  HierarchySearchOptions options_;
  Eigen::VectorXd theta_;  ///< the current estimate of every node
  long level_ = 0;
  std::vector<long> active_, waiting_;
  std::vector<std::vector<long>> members_;  ///< of each active partition
};

}  // namespace

std::unique_ptr<Estimator> make_hierarchy_estimator(const Heart& heart, ClusterTree tree,
                                                    const HierarchySearchOptions& options) {
  return std::make_unique<HierarchyEstimator>(heart, std::move(tree), options);
}

}  // namespace cardiobo

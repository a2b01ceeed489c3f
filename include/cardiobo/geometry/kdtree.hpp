#pragma once
/// @file geometry/kdtree.hpp
/// @brief Nearest-neighbour queries on a fixed point cloud (a nanoflann k-d tree), used for
///        surface distances, meshfree supports and the k-NN graph of region growing.

#include <Eigen/Core>
#include <memory>
#include <utility>
#include <vector>

#include "cardiobo/support/types.hpp"

namespace cardiobo {

/// @brief A k-d tree over the rows of a Points array (the array must outlive the tree).
class KdTree {
 public:
  explicit KdTree(const Points& points);
  ~KdTree();
  KdTree(KdTree&&) noexcept;
  KdTree& operator=(KdTree&&) noexcept;

  /// @brief Index of the nearest point and its squared distance.
  std::pair<long, double> nearest(const Eigen::Vector3d& query) const;
  /// @brief The @p k nearest points, nearest first (fewer when the cloud is smaller).
  std::vector<std::pair<long, double>> k_nearest(const Eigen::Vector3d& query, long k) const;
  /// @brief All points within @p radius (squared distances returned), nearest first.
  std::vector<std::pair<long, double>> within_radius(const Eigen::Vector3d& query, double radius) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cardiobo

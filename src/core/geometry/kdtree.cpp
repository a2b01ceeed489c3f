#include "cardiobo/geometry/kdtree.hpp"

#include <nanoflann.hpp>

namespace cardiobo {

namespace {

/// nanoflann's dataset adaptor over a row-major N×3 array.
struct PointsAdaptor {
  const Points* points;
  size_t kdtree_get_point_count() const { return static_cast<size_t>(points->rows()); }
  double kdtree_get_pt(size_t index, size_t dim) const { return (*points)(static_cast<long>(index), static_cast<long>(dim)); }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};

using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, PointsAdaptor>, PointsAdaptor, 3,
                                                 size_t>;

}  // namespace

struct KdTree::Impl {
  PointsAdaptor adaptor;
  Tree tree;
  explicit Impl(const Points& points)
      : adaptor{&points}, tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16)) {
    tree.buildIndex();
  }
};

KdTree::KdTree(const Points& points) : impl_(std::make_unique<Impl>(points)) {}
KdTree::~KdTree() = default;
KdTree::KdTree(KdTree&&) noexcept = default;
KdTree& KdTree::operator=(KdTree&&) noexcept = default;

std::pair<long, double> KdTree::nearest(const Eigen::Vector3d& query) const {
  auto found = k_nearest(query, 1);
  return found.empty() ? std::pair<long, double>{-1, 0.0} : found.front();
}

std::vector<std::pair<long, double>> KdTree::k_nearest(const Eigen::Vector3d& query, long k) const {
  const long n = std::min<long>(k, static_cast<long>(impl_->adaptor.kdtree_get_point_count()));
  std::vector<size_t> indices(static_cast<size_t>(std::max<long>(n, 0)));
  std::vector<double> distances(indices.size());
  if (n <= 0) return {};
  const double point[3] = {query.x(), query.y(), query.z()};
  size_t found = impl_->tree.knnSearch(point, static_cast<size_t>(n), indices.data(), distances.data());
  std::vector<std::pair<long, double>> result;
  for (size_t i = 0; i < found; ++i) result.emplace_back(static_cast<long>(indices[i]), distances[i]);
  return result;
}

std::vector<std::pair<long, double>> KdTree::within_radius(const Eigen::Vector3d& query, double radius) const {
  const double point[3] = {query.x(), query.y(), query.z()};
  std::vector<std::pair<size_t, double>> matches;
  nanoflann::SearchParams params;
  params.sorted = true;
  impl_->tree.radiusSearch(point, radius * radius, matches, params);
  std::vector<std::pair<long, double>> result;
  result.reserve(matches.size());
  for (const auto& m : matches) result.emplace_back(static_cast<long>(m.first), m.second);
  return result;
}

}  // namespace cardiobo

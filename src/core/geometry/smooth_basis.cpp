// Gaussian bumps over the heart at farthest-point centres (smooth_basis.hpp).

#include "cardiobo/geometry/smooth_basis.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "cardiobo/support/error.hpp"

namespace cardiobo {

MatrixRM smooth_bump_basis(const Heart& heart, long count) {
  const long n = heart.size();
  if (count < 2 || count > n) {
    throw InputError("smooth basis: " + std::to_string(count) + " bumps on " + std::to_string(n) +
                     " nodes (2 to the node count)");
  }
  const Eigen::RowVector3d centroid = heart.nodes.colwise().mean();
  long first = 0;
  (heart.nodes.rowwise() - centroid).rowwise().squaredNorm().minCoeff(&first);
  std::vector<long> centres{first};
  // Squared distance from each node to its nearest centre so far.
  Eigen::VectorXd nearest = (heart.nodes.rowwise() - heart.nodes.row(first)).rowwise().squaredNorm();
  while (static_cast<long>(centres.size()) < count) {
    long next = 0;
    nearest.maxCoeff(&next);
    centres.push_back(next);
    nearest = nearest.cwiseMin((heart.nodes.rowwise() - heart.nodes.row(next)).rowwise().squaredNorm());
  }
  double spacing = 0.0;
  for (const long a : centres) {
    double closest = std::numeric_limits<double>::infinity();
    for (const long b : centres) {
      if (a != b) closest = std::min(closest, (heart.nodes.row(a) - heart.nodes.row(b)).squaredNorm());
    }
    spacing += std::sqrt(closest);
  }
  const double sigma = 0.5 * spacing / static_cast<double>(count);
  MatrixRM basis(n, count);
  for (long k = 0; k < count; ++k) {
    const long centre = centres[static_cast<size_t>(k)];
    const Eigen::VectorXd squared = (heart.nodes.rowwise() - heart.nodes.row(centre)).rowwise().squaredNorm();
    basis.col(k) = (-squared.array() / (2.0 * sigma * sigma)).exp().matrix();
  }
  return basis;
}

}  // namespace cardiobo

// The smooth bumps of a refinement past the decoder (include/cardiobo/geometry/smooth_basis.hpp)
// against a brute-force farthest-point sampling of the same nodes.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <set>
#include <vector>

#include "cardiobo/geometry/smooth_basis.hpp"
#include "cardiobo/support/error.hpp"

namespace cardiobo {
namespace {

/// A 9 × 7 × 3 lattice of 2 mm, slightly sheared so that no two distances tie.
Heart lattice_heart() {
  Heart heart;
  heart.nodes.resize(9 * 7 * 3, 3);
  long row = 0;
  for (int i = 0; i < 9; ++i) {
    for (int j = 0; j < 7; ++j) {
      for (int k = 0; k < 3; ++k) {
        heart.nodes.row(row++) << 2.0 * i + 0.013 * j, 2.0 * j + 0.007 * k * k, 2.0 * k + 0.003 * i;
      }
    }
  }
  return heart;
}

TEST(SmoothBumpBasis, CentresAreTheFarthestPointsAndBumpsOverlapTheirNeighbours) {
  const Heart heart = lattice_heart();
  const long count = 6;
  const MatrixRM basis = smooth_bump_basis(heart, count);
  ASSERT_EQ(basis.rows(), heart.size());
  ASSERT_EQ(basis.cols(), count);
  // Each column peaks at 1 on one node: its centre.
  std::vector<long> centres;
  for (long k = 0; k < count; ++k) {
    long centre = 0;
    EXPECT_DOUBLE_EQ(basis.col(k).maxCoeff(&centre), 1.0);
    EXPECT_GT(basis.col(k).minCoeff(), 0.0);
    centres.push_back(centre);
  }
  // Brute force: the node nearest the centroid, then each next the node whose nearest centre is farthest.
  const Eigen::RowVector3d centroid = heart.nodes.colwise().mean();
  std::vector<long> expected;
  double closest = std::numeric_limits<double>::infinity();
  long first = -1;
  for (long i = 0; i < heart.size(); ++i) {
    const double d = (heart.nodes.row(i) - centroid).norm();
    if (d < closest) closest = d, first = i;
  }
  expected.push_back(first);
  while (static_cast<long>(expected.size()) < count) {
    double farthest = -1.0;
    long next = -1;
    for (long i = 0; i < heart.size(); ++i) {
      double nearest = std::numeric_limits<double>::infinity();
      for (const long c : expected) nearest = std::min(nearest, (heart.nodes.row(i) - heart.nodes.row(c)).norm());
      if (nearest > farthest) farthest = nearest, next = i;
    }
    expected.push_back(next);
  }
  EXPECT_EQ(centres, expected);
  // σ is half the mean nearest-centre distance: a bump is exp(−d²/2σ²) of the distance to its centre.
  double spacing = 0.0;
  for (const long a : expected) {
    double nearest = std::numeric_limits<double>::infinity();
    for (const long b : expected) {
      if (a != b) nearest = std::min(nearest, (heart.nodes.row(a) - heart.nodes.row(b)).norm());
    }
    spacing += nearest;
  }
  const double sigma = 0.5 * spacing / static_cast<double>(count);
  for (long k = 0; k < count; ++k) {
    for (long i = 0; i < heart.size(); i += 7) {
      const double d = (heart.nodes.row(i) - heart.nodes.row(expected[static_cast<size_t>(k)])).norm();
      EXPECT_NEAR(basis(i, k), std::exp(-d * d / (2.0 * sigma * sigma)), 1e-12) << "node " << i << ", bump " << k;
    }
  }
  EXPECT_EQ(smooth_bump_basis(heart, count), basis) << "not deterministic";
  EXPECT_THROW(smooth_bump_basis(heart, 1), InputError);
  EXPECT_THROW(smooth_bump_basis(heart, heart.size() + 1), InputError);
}

}  // namespace
}  // namespace cardiobo

// Coronary occlusions as θ (geometry/coronary.hpp) on patient1 at 600 nodes, against the
// definitions checked node by node: the core is the artery's segments at or apical of the
// occlusion's level (and the inner half of the wall when subendocardial), the border zone every
// other node within border_mm of the core (brute-force distances), the rest healthy.

#include <gtest/gtest.h>

#include <algorithm>

#include "cardiobo/geometry/coronary.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/support/error.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

using test::small_generated_heart;

/// 0 at the base plane, 1 at the most apical node.
double level_of(const Heart& heart, long i) {
  double apex = heart.base_height_mm;
  for (long k = 0; k < heart.size(); ++k) apex = std::min(apex, heart.frame.to_heart(heart.nodes.row(k).transpose()).z());
  return (heart.base_height_mm - heart.frame.to_heart(heart.nodes.row(i).transpose()).z()) / (heart.base_height_mm - apex);
}

bool in_territory(const Heart& heart, long i, CoronaryArtery artery) {
  const std::vector<int> segments = coronary_territory(artery);
  return std::count(segments.begin(), segments.end(), heart.segment[static_cast<size_t>(i)]) > 0;
}

TEST(Coronary, TheCoreIsTheTerritoryDownstreamOfTheOcclusionInTheChosenLayer) {
  const Heart& heart = small_generated_heart();
  for (CoronaryArtery artery : {CoronaryArtery::Lad, CoronaryArtery::Lcx, CoronaryArtery::Rca}) {
    for (double position : {0.0, 0.4}) {
      for (bool transmural : {true, false}) {
        CoronaryOcclusion o;
        o.artery = artery;
        o.position = position;
        o.transmural = transmural;
        const Eigen::VectorXd theta = coronary_theta(heart, o);
        long core = 0;
        for (long i = 0; i < heart.size(); ++i) {
          const bool expected = in_territory(heart, i, artery) && level_of(heart, i) >= position - 1e-12 &&
                                (transmural || heart.depth[static_cast<size_t>(i)] < 0.5);
          ASSERT_EQ(theta(i), expected ? o.theta : kHealthyTheta)
              << to_string(artery) << " at " << position << (transmural ? " transmural" : " subendocardial") << ", node " << i;
          core += expected;
        }
        EXPECT_GT(core, 0) << to_string(artery) << " at " << position;
      }
    }
  }
}

TEST(Coronary, TheBorderZoneIsEveryOtherNodeWithinItsWidthOfTheCore) {
  const Heart& heart = small_generated_heart();
  CoronaryOcclusion o;
  o.artery = CoronaryArtery::Lad;
  o.position = 0.3;
  o.border_mm = 1.5 * heart.spacing_mm;
  const Eigen::VectorXd theta = coronary_theta(heart, o);
  long border = 0;
  for (long i = 0; i < heart.size(); ++i) {
    if (theta(i) == o.theta) continue;
    double nearest = 1e300;
    for (long k = 0; k < heart.size(); ++k) {
      if (theta(k) == o.theta) nearest = std::min(nearest, (heart.nodes.row(i) - heart.nodes.row(k)).norm());
    }
    ASSERT_EQ(theta(i), nearest <= o.border_mm ? o.border_theta : kHealthyTheta) << "node " << i << " at " << nearest << " mm";
    border += nearest <= o.border_mm;
  }
  EXPECT_GT(border, 10);
}

TEST(Coronary, AnOcclusionOutOfRangeOrWithoutDownstreamNodesIsAnInputError) {
  const Heart& heart = small_generated_heart();
  CoronaryOcclusion o;
  o.position = 1.0;
  EXPECT_THROW(coronary_theta(heart, o), InputError);
  // The most apical node is segment 17, the LAD's: past the LCx's last node nothing is downstream.
  o.artery = CoronaryArtery::Lcx;
  o.position = 0.999;
  try {
    coronary_theta(heart, o);
    FAIL() << "an LCx occlusion at the apex gave an infarct";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("no node downstream"), std::string::npos) << error.what();
  }
  EXPECT_THROW(parse_coronary_artery("lmca", "territory.artery"), InputError);
}

}  // namespace
}  // namespace cardiobo

// Coronary occlusions as θ fields (geometry/coronary.hpp). The level along the long axis is the
// heart frame's z, 0 at the base plane and 1 at the most apical node, so that "downstream" follows
// an epicardial artery's run from the base to the apex.

#include "cardiobo/geometry/coronary.hpp"

#include <algorithm>
#include <cmath>

#include "cardiobo/geometry/kdtree.hpp"
#include "cardiobo/support/error.hpp"

namespace cardiobo {

std::string to_string(CoronaryArtery artery) {
  switch (artery) {
    case CoronaryArtery::Lad: return "lad";
    case CoronaryArtery::Lcx: return "lcx";
    case CoronaryArtery::Rca: return "rca";
  }
  return "lad";
}

CoronaryArtery parse_coronary_artery(const std::string& text, const std::string& where) {
  if (text == "lad") return CoronaryArtery::Lad;
  if (text == "lcx") return CoronaryArtery::Lcx;
  if (text == "rca") return CoronaryArtery::Rca;
  throw InputError(where + ": '" + text + "' is not an artery (lad, lcx, rca)");
}

std::vector<int> coronary_territory(CoronaryArtery artery) {
  switch (artery) {
    case CoronaryArtery::Lad: return {1, 2, 7, 8, 13, 14, 17};
    case CoronaryArtery::Lcx: return {5, 6, 11, 12, 16};
    case CoronaryArtery::Rca: return {3, 4, 9, 10, 15, 18};
  }
  return {};
}

Eigen::VectorXd coronary_theta(const Heart& heart, const CoronaryOcclusion& occlusion) {
  const std::string where = "occlusion of the " + to_string(occlusion.artery);
  if (!(occlusion.position >= 0.0 && occlusion.position < 1.0)) {
    throw InputError(where + ": position " + std::to_string(occlusion.position) + " (expected in [0, 1))");
  }
  if (!(occlusion.border_mm >= 0.0) || !std::isfinite(occlusion.border_mm)) {
    throw InputError(where + ": border_mm " + std::to_string(occlusion.border_mm) + " (expected ≥ 0)");
  }
  const long n = heart.size();
  std::vector<double> height(static_cast<size_t>(n));
  double apex = heart.base_height_mm;
  for (long i = 0; i < n; ++i) {
    height[static_cast<size_t>(i)] = heart.frame.to_heart(heart.nodes.row(i).transpose()).z();
    apex = std::min(apex, height[static_cast<size_t>(i)]);
  }
  const double length = heart.base_height_mm - apex;
  const std::vector<int> territory = coronary_territory(occlusion.artery);
  Eigen::VectorXd theta = Eigen::VectorXd::Constant(n, kHealthyTheta);
  std::vector<long> core;
  std::vector<char> in_core(static_cast<size_t>(n), 0);
  for (long i = 0; i < n; ++i) {
    const auto node = static_cast<size_t>(i);
    if (std::find(territory.begin(), territory.end(), heart.segment[node]) == territory.end()) continue;
    const double level = length > 0.0 ? (heart.base_height_mm - height[node]) / length : 0.0;
    if (level < occlusion.position) continue;
    if (!occlusion.transmural && heart.depth[node] >= 0.5) continue;
    core.push_back(i);
    in_core[node] = 1;
  }
  if (core.empty()) throw InputError(where + " at position " + std::to_string(occlusion.position) + ": no node downstream");
  for (long i : core) theta(i) = occlusion.theta;
  if (occlusion.border_mm > 0.0) {
    Points core_nodes(static_cast<long>(core.size()), 3);
    for (size_t k = 0; k < core.size(); ++k) core_nodes.row(static_cast<long>(k)) = heart.nodes.row(core[k]);
    const KdTree tree(core_nodes);
    for (long i = 0; i < n; ++i) {
      if (in_core[static_cast<size_t>(i)]) continue;
      const double distance = std::sqrt(tree.nearest(heart.nodes.row(i).transpose()).second);
      if (distance <= occlusion.border_mm) theta(i) = occlusion.border_theta;
    }
  }
  return theta;
}

}  // namespace cardiobo

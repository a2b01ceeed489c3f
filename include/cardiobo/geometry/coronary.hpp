#pragma once
/// @file geometry/coronary.hpp
/// @brief Infarcts of a coronary occlusion (docs/study.md, "Territory cases"): the myocardium
///        downstream of an occlusion on the LAD, LCx or RCA, by the AHA 17-segment perfusion map
///        (Cerqueira et al., Circulation 105, 2002), transmural or subendocardial, with a border
///        zone of intermediate θ around the core.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/geometry/infarct.hpp"

namespace cardiobo {

enum class CoronaryArtery { Lad, Lcx, Rca };
/// @brief "lad", "lcx", "rca".
std::string to_string(CoronaryArtery artery);
/// @brief InputError naming @p where for any other text.
CoronaryArtery parse_coronary_artery(const std::string& text, const std::string& where);

/// @brief The segments an artery perfuses: LAD 1, 2, 7, 8, 13, 14, 17; LCx 5, 6, 11, 12, 16;
///        RCA 3, 4, 9, 10, 15 and the RV free wall (18).
std::vector<int> coronary_territory(CoronaryArtery artery);

struct CoronaryOcclusion {
  CoronaryArtery artery = CoronaryArtery::Lad;
  /// Where along the artery's course, base (0, proximal) to apex (1, distal): the core is the
  /// territory's nodes at or apical of this level.
  double position = 0.0;
  bool transmural = true;        ///< false: the inner half of the wall only (depth < 0.5)
  double theta = kInfarctTheta;  ///< the core's θ
  double border_mm = 0.0;        ///< width of the border zone around the core (0: none)
  double border_theta = 0.3;     ///< the border zone's θ, between healthy and the core's
};

/// @brief θ of @p occlusion on @p heart: the core at occlusion.theta, the nodes within border_mm
///        of it at border_theta, the rest healthy. InputError naming the field for values out of
///        range, or an occlusion whose core holds no node.
Eigen::VectorXd coronary_theta(const Heart& heart, const CoronaryOcclusion& occlusion);

}  // namespace cardiobo

#pragma once
/// @file geometry/infarct.hpp
/// @brief Infarcts as θ fields: the healthy and infarcted excitability of the Aliev–Panfilov
///        model, and θ from an infarct specification (`cardiobo simulate --infarct`, `synth`).

#include <Eigen/Core>
#include <string>

#include "cardiobo/geometry/geometry.hpp"

namespace cardiobo {

/// @brief Healthy and infarcted excitability (Aliev & Panfilov θ; the paper's levels).
constexpr double kHealthyTheta = 0.15;
constexpr double kInfarctTheta = 0.5;

/// @brief θ of an infarct given as "segments=7,8 theta=0.5" (optionally "healthy=0.15",
///        "layer=endo|epi|all"): the listed AHA segments at θ, the rest healthy. InputError naming
///        the specification for malformed text or a selection without nodes.
Eigen::VectorXd infarct_theta(const Heart& heart, const std::string& specification);

}  // namespace cardiobo

#pragma once
/// @file inference/recalibration.hpp
/// @brief P(infarct) recalibrated on held-out cases: the isotonic regression of the truth
///        (1 where infarcted) on the raw P, pooled over the nodes of cases whose truth is known
///        (Zadrozny & Elkan, KDD 2002). The map is the non-decreasing function closest to the
///        observed infarct rate in least squares, found by pool-adjacent-violators (Barlow et al.
///        1972); between its blocks it is interpolated linearly, outside them constant. It keeps
///        the order of the nodes' P and moves every level to the rate at which such nodes were
///        infarcted — the error of the decoder and of the model that the posterior does not see
///        (docs/study.md, "Uncertainty").

#include <Eigen/Core>
#include <string>
#include <vector>

namespace cardiobo {

/// @brief A non-decreasing map [0, 1] → [0, 1] given at its knots.
struct RecalibrationMap {
  std::vector<double> probability;  ///< the knots' raw P, non-decreasing
  std::vector<double> calibrated;   ///< the map at each knot, non-decreasing, in [0, 1]

  /// The map at @p p: linear between the knots around it, the end value outside them; NaN for NaN.
  double operator()(double p) const;
  Eigen::VectorXd apply(const Eigen::VectorXd& p) const;
};

/// @brief InputError "<where>: <field>: ..." unless @p map has ≥ 1 knot, as many values as
///        knots, every number finite in [0, 1], the knots strictly increasing and the values
///        non-decreasing.
void check_recalibration_map(const RecalibrationMap& map, const std::string& where);

/// @brief The isotonic regression of @p infarcted on @p probability (equal P pooled first, so
///        the map is a function of P), as knots at each block's lowest and highest P.
///        InputError on no pairs, mismatched sizes or a P that is not finite in [0, 1].
RecalibrationMap fit_isotonic_recalibration(const std::vector<double>& probability, const std::vector<bool>& infarcted);

/// @brief Held-out recalibration within one set of cases: case k's P through the map fitted on
///        every other case (leave one case out), so no node is scored by a map that saw it.
///        Needs ≥ 2 cases; InputError otherwise or on mismatched sizes.
std::vector<Eigen::VectorXd> leave_one_case_out_recalibration(const std::vector<Eigen::VectorXd>& probability,
                                                              const std::vector<std::vector<bool>>& infarcted);

}  // namespace cardiobo

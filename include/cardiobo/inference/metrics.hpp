#pragma once
/// @file inference/metrics.hpp
/// @brief How good an estimated θ field is (the paper's §4): RMSE against the truth, and Dice of the
///        infarct masks — the truth's by a fixed threshold between the tissue levels, the
///        estimate's by its own Otsu threshold — with the Otsu threshold and Dice themselves, which
///        the VAE's held-out quality uses too. One module, so that `estimate`, `train` and
///        `experiment` score every method alike (docs/estimate.md, "Metrics").

#include <Eigen/Core>
#include <vector>

namespace cardiobo {

/// @brief Otsu's threshold (Otsu 1979), exact on the sorted values rather than on a histogram:
///        the midpoint between the two neighbours that split the values into the two classes of
///        largest between-class variance w₀w₁(m₀ − m₁)². All values equal: that value.
double otsu_threshold(std::vector<double> values);

/// @brief Dice = 2|A ∩ B|/(|A| + |B|) of two masks of equal length (1 when both are empty).
double dice_coefficient(const std::vector<bool>& a, const std::vector<bool>& b);

/// @brief √(mean of (a − b)²); InputError when the lengths differ or are 0.
double root_mean_square_error(const Eigen::VectorXd& a, const Eigen::VectorXd& b);

/// @brief A summary of one θ field: the infarct fraction by Otsu (docs/estimate.md: nodes ≥ the
///        field's own Otsu threshold) and the mean θ. A uniform field has no second class for Otsu
///        to split off: it is all infarct or all healthy by the truth's rule (θ ≥ 0.18), so that
///        a uniformly healthy estimate is no infarct (a saturated decoder's output, a 0% case).
struct ThetaSummary {
  double infarct_fraction = 0.0;
  double mean_theta = 0.0;
  double threshold = 0.0;  ///< the Otsu threshold (kTruthInfarctThreshold for a uniform field)
};
ThetaSummary summarise_theta(const Eigen::VectorXd& theta);

/// @brief The metrics (RMSE and Dice; docs/estimate.md) of an estimate against a known θ.
struct EstimateMetrics {
  double rmse = 0.0;          ///< √(mean over nodes of (θ̂ − θ)²)
  double dice = 0.0;          ///< truth ≥ 0.18 against estimate ≥ its Otsu threshold
  double truth_infarct_fraction = 0.0;
  double estimate_infarct_fraction = 0.0;
  double estimate_threshold = 0.0;  ///< the estimate's Otsu threshold
};

/// @brief The truth threshold (docs/estimate.md): any value between the two tissue levels separates
///        them; 0.18 is the one the paper's authors used.
constexpr double kTruthInfarctThreshold = 0.18;

/// @brief Throws InputError when the lengths differ or are 0.
EstimateMetrics compare_with_truth(const Eigen::VectorXd& estimate, const Eigen::VectorXd& truth);

}  // namespace cardiobo

#include "cardiobo/learning/latent_prior.hpp"

#include <spdlog/spdlog.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <string>
#include <utility>

#include "cardiobo/support/error.hpp"

namespace cardiobo {

namespace {

constexpr double kEpsilon = std::numeric_limits<double>::epsilon();
const double kLog2Pi = std::log(2.0 * 3.14159265358979323846);
/// Below √DBL_MIN ≈ 1.5e-154 a covariance scale is a point mass: its inverse would overflow the
/// squared Mahalanobis terms.
const double kSmallestSafeScale = std::sqrt(std::numeric_limits<double>::min());

std::string shape(const MatrixRM& m) { return std::to_string(m.rows()) + "×" + std::to_string(m.cols()); }

/// The encoder outputs after validation, with σ² = exp(log σ²) formed once.
struct EncoderOutputs {
  const MatrixRM& means;
  const MatrixRM& log_variances;
  MatrixRM variances;
  long count() const { return means.rows(); }
  long dimension() const { return means.cols(); }
};

EncoderOutputs checked_outputs(const std::string& context, const MatrixRM& means, const MatrixRM& log_variances) {
  if (means.rows() != log_variances.rows() || means.cols() != log_variances.cols()) {
    throw InputError(context + ": encoder means are " + shape(means) + " but log-variances are " + shape(log_variances) +
                     " (expected the same n × d)");
  }
  if (means.rows() == 0) throw InputError(context + ": no encoder outputs (n = 0)");
  if (means.cols() == 0) throw InputError(context + ": latent dimension d = 0");
  // exp(log σ²) overflows above log(DBL_MAX) ≈ 709.8; a variance that large is an encoder failure,
  // not a prior. Very negative log σ² is accepted: σ² may underflow to 0, which the KL terms avoid
  // by using log σ² directly, and the covariance floor handles (documented, logged).
  const double largest_log_variance = std::log(std::numeric_limits<double>::max());
  for (long i = 0; i < means.rows(); ++i) {
    for (long j = 0; j < means.cols(); ++j) {
      const std::string where = " of encoder output " + std::to_string(i) + ", latent dimension " + std::to_string(j);
      if (!std::isfinite(means(i, j))) throw InputError(context + ": mean" + where + " is not finite (" + std::to_string(means(i, j)) + ")");
      if (!std::isfinite(log_variances(i, j))) {
        throw InputError(context + ": log-variance" + where + " is not finite (" + std::to_string(log_variances(i, j)) + ")");
      }
      if (log_variances(i, j) > largest_log_variance) {
        throw InputError(context + ": log-variance" + where + " = " + std::to_string(log_variances(i, j)) +
                         " overflows exp() (expected ≤ 709)");
      }
    }
  }
  // std::exp, not Eigen's vectorised exp: the latter clamps its argument near −709, so e^−800
  // would come out as 1e-308 instead of underflowing to 0, and results would depend on SIMD width.
  return EncoderOutputs{means, log_variances, log_variances.unaryExpr([](double v) { return std::exp(v); })};
}

/// Cholesky factor of a covariance, or InputError naming @p what.
Eigen::LLT<Eigen::MatrixXd> positive_definite_factor(const std::string& what, const Eigen::MatrixXd& covariance) {
  if (!covariance.allFinite()) throw InputError(what + " has non-finite entries");
  // Eigen's LLT reads only the lower triangle, so an asymmetric matrix (a transposed or mis-strided
  // copy) would pass unnoticed. Entries computed from a symmetric formula agree to a few ulps.
  const double scale = covariance.cwiseAbs().maxCoeff();
  if ((covariance - covariance.transpose()).cwiseAbs().maxCoeff() > 1e-10 * scale) {
    throw InputError(what + " is not symmetric");
  }
  Eigen::LLT<Eigen::MatrixXd> llt(covariance);
  if (llt.info() != Eigen::Success || !llt.matrixLLT().allFinite()) {
    throw InputError(what + " is not positive-definite (Cholesky factorisation failed)");
  }
  return llt;
}

double log_determinant(const Eigen::LLT<Eigen::MatrixXd>& llt) {
  return 2.0 * llt.matrixLLT().diagonal().array().log().sum();
}

/// Raises eigenvalues that are not resolvable next to the largest one. A covariance whose
/// eigenvalues span more than 1/(d ε) ≈ 10¹⁵ has no correct digit in Σ⁻¹ along its smallest axis
/// (and one built from σ² that underflowed to 0 is singular); those eigenvalues are set to
/// d ε λ_max, which changes no resolvable digit of Σ. When λ_max itself is below √DBL_MIN ≈ 1e-154
/// (point masses at one place; Σ⁻¹ would then overflow the Mahalanobis sums), the scale of the
/// whole data set, @p fallback_scale, is used instead. Returns whether the floor was applied.
bool floor_unresolvable_eigenvalues(Eigen::MatrixXd& covariance, double fallback_scale) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(covariance);
  const Eigen::VectorXd& values = eigen.eigenvalues();  // ascending
  const double scale = values.maxCoeff() > kSmallestSafeScale ? values.maxCoeff() : fallback_scale;
  const double floor = static_cast<double>(covariance.rows()) * kEpsilon * scale;
  if (values.minCoeff() > floor) return false;
  const Eigen::VectorXd raised = values.cwiseMax(floor);
  const Eigen::MatrixXd rebuilt = eigen.eigenvectors() * raised.asDiagonal() * eigen.eigenvectors().transpose();
  covariance = 0.5 * (rebuilt + rebuilt.transpose());
  return true;
}

/// A centroid Gaussian q = N(μ_q, Σ_q) prepared for KL(p_i ‖ q) against many diagonal p_i.
struct Centroid {
  Eigen::VectorXd mean;
  Eigen::MatrixXd covariance;
  Eigen::LLT<Eigen::MatrixXd> cholesky;
  Eigen::VectorXd precision_diagonal;  ///< diag Σ_q⁻¹, for tr(Σ_q⁻¹ diag σ²_i)
  double log_det = 0.0;
  bool floored = false;

  Centroid(Eigen::VectorXd mean_q, Eigen::MatrixXd covariance_q, double fallback_scale)
      : mean(std::move(mean_q)), covariance(std::move(covariance_q)) {
    floored = floor_unresolvable_eigenvalues(covariance, fallback_scale);
    cholesky.compute(covariance);
    if (cholesky.info() != Eigen::Success) {
      // The floor bounds the condition number by 1/(d ε), so this is a broken invariant, not bad input.
      throw Error("latent prior: a centroid covariance is not positive-definite after the eigenvalue floor");
    }
    precision_diagonal = cholesky.solve(Eigen::MatrixXd::Identity(mean.size(), mean.size())).diagonal();
    log_det = log_determinant(cholesky);
  }

  /// KL(N(μ_i, diag σ²_i) ‖ q). log det of p_i is Σ log σ²_i taken from the encoder's own
  /// log-variances, so it stays exact where σ² underflows.
  double divergence_from(const EncoderOutputs& data, long i) const {
    const Eigen::VectorXd difference = mean - data.means.row(i).transpose();
    const double mahalanobis = cholesky.matrixL().solve(difference).squaredNorm();
    const double trace = data.variances.row(i).dot(precision_diagonal);
    const double log_det_p = data.log_variances.row(i).sum();
    return 0.5 * (trace + mahalanobis - static_cast<double>(mean.size()) + log_det - log_det_p);
  }
};

/// KL(p_i ‖ p_j) between two encoder outputs (both diagonal), for the k-means++ start. The ratio
/// σ²_i/σ²_j is exp(log σ²_i − log σ²_j), finite even where either σ² underflows.
double divergence_between_outputs(const EncoderOutputs& data, long i, long j) {
  double sum = 0.0;
  for (long k = 0; k < data.dimension(); ++k) {
    const double log_ratio = data.log_variances(i, k) - data.log_variances(j, k);
    const double difference = data.means(j, k) - data.means(i, k);
    sum += std::exp(log_ratio) + difference * difference * std::exp(-data.log_variances(j, k)) - 1.0 - log_ratio;
  }
  return 0.5 * sum;
}

/// The moment-matched Gaussian of the members' equal-weight mixture:
/// μ = mean μ_i, Σ = mean(diag σ²_i) + mean((μ_i − μ)(μ_i − μ)ᵀ). The centred scatter equals the
/// paper's mean(diag σ²_i + μ_i μ_iᵀ) − μ μᵀ but does not cancel catastrophically when |μ| ≫ σ.
std::pair<Eigen::VectorXd, Eigen::MatrixXd> moment_match(const EncoderOutputs& data, const std::vector<long>& members) {
  const long d = data.dimension();
  const double count = static_cast<double>(members.size());
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(d);
  for (long i : members) mean += data.means.row(i).transpose();
  mean /= count;
  Eigen::VectorXd mean_variance = Eigen::VectorXd::Zero(d);
  Eigen::MatrixXd scatter = Eigen::MatrixXd::Zero(d, d);
  for (long i : members) {
    const Eigen::VectorXd centred = data.means.row(i).transpose() - mean;
    scatter.noalias() += centred * centred.transpose();
    mean_variance += data.variances.row(i).transpose();
  }
  Eigen::MatrixXd covariance = scatter / count;
  covariance.diagonal() += mean_variance / count;
  return {std::move(mean), std::move(covariance)};
}

/// The scale used by the floor when a cluster's covariance is a point mass: the largest eigenvalue
/// of the whole data set's moment-matched covariance @p overall. If that is a point mass too, every
/// output is one and the same point, from which no Gaussian prior can be formed.
double data_scale(const std::string& context, const Eigen::MatrixXd& overall) {
  const double scale = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(overall, Eigen::EigenvaluesOnly).eigenvalues().maxCoeff();
  if (!(scale > kSmallestSafeScale)) {
    throw InputError(context + ": every encoder output has the same mean and a variance below 1e-154 (σ² underflows); "
                               "no Gaussian prior can be formed");
  }
  return scale;
}

std::vector<long> all_outputs(const EncoderOutputs& data) {
  std::vector<long> everyone(static_cast<size_t>(data.count()));
  std::iota(everyone.begin(), everyone.end(), 0L);
  return everyone;
}

void warn_about_floors(const std::string& context, const std::vector<long>& floored) {
  for (long k : floored) {
    spdlog::warn("{}: component {} has eigenvalues below d·ε·λ_max (σ² near or below underflow); they were "
                 "raised to that floor (docs/latent-priors.md)",
                 context, k);
  }
}

/// A uniform double in [0, 1) from the top 53 bits of one mt19937_64 draw. std::uniform_real_
/// distribution's algorithm is left to the library, so it would tie the k-means++ start to one
/// standard library; this keeps it a function of the seed alone.
double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

/// Draws one output with probability ∝ @p weights (all finite, total > 0).
long draw_proportional(const std::vector<double>& weights, double total, std::mt19937_64& rng) {
  const double target = uniform01(rng) * total;
  double cumulative = 0.0;
  long last_positive = -1;
  for (size_t i = 0; i < weights.size(); ++i) {
    if (weights[i] <= 0.0) continue;
    cumulative += weights[i];
    last_positive = static_cast<long>(i);
    if (cumulative > target) return last_positive;
  }
  return last_positive;  // rounding left the cumulative sum a hair below the target
}

/// Greedy k-means++ seeding (Arthur & Vassilvitskii 2007, with the greedy trials of their §6 as in
/// scikit-learn) with D² replaced by the divergence, the Bregman form of Nock, Luosto & Kivinen
/// 2008: the first seed is uniform; for each next one, 2 + ⌊ln K⌋ candidates are drawn with
/// probability ∝ D_i = min over chosen seeds s of KL(p_i ‖ p_s), and the candidate that leaves the
/// least Σ_i D_i is kept. The trials make a second seed inside an already seeded, well-separated
/// group unlikely to the power of the trial count. Outputs at infinite divergence (an underflowed
/// σ²_s) are the limit of that rule and are drawn uniformly among themselves; when every
/// divergence is 0 (fewer distinct outputs than K) the lowest-index unchosen output is taken.
std::vector<long> kmeans_plus_plus_seeds(const EncoderOutputs& data, long count, std::mt19937_64& rng) {
  const long n = data.count();
  const long trials = 2 + static_cast<long>(std::log(static_cast<double>(count)));
  std::vector<long> seeds{static_cast<long>(uniform01(rng) * static_cast<double>(n))};
  std::vector<bool> chosen(static_cast<size_t>(n), false);
  const auto divergences_to = [&](long seed) {
    std::vector<double> to_seed(static_cast<size_t>(n));
    for (long i = 0; i < n; ++i) to_seed[static_cast<size_t>(i)] = chosen[static_cast<size_t>(i)] ? 0.0 : divergence_between_outputs(data, i, seed);
    return to_seed;
  };
  chosen[static_cast<size_t>(seeds.back())] = true;
  std::vector<double> nearest = divergences_to(seeds.back());
  while (static_cast<long>(seeds.size()) < count) {
    std::vector<long> infinite;
    double total = 0.0;
    for (long i = 0; i < n; ++i) {
      if (std::isinf(nearest[static_cast<size_t>(i)])) infinite.push_back(i);
      else total += nearest[static_cast<size_t>(i)];
    }
    long next = -1;
    if (!infinite.empty()) {
      next = infinite[static_cast<size_t>(uniform01(rng) * static_cast<double>(infinite.size()))];
    } else if (total > 0.0) {
      double best_potential = std::numeric_limits<double>::infinity();
      for (long t = 0; t < trials; ++t) {
        const long candidate = draw_proportional(nearest, total, rng);
        const std::vector<double> to_candidate = divergences_to(candidate);
        double potential = 0.0;
        for (long i = 0; i < n; ++i) potential += std::min(nearest[static_cast<size_t>(i)], to_candidate[static_cast<size_t>(i)]);
        if (potential < best_potential) {
          best_potential = potential;
          next = candidate;
        }
      }
    } else {
      for (long i = 0; i < n && next < 0; ++i) {
        if (!chosen[static_cast<size_t>(i)]) next = i;
      }
    }
    seeds.push_back(next);
    chosen[static_cast<size_t>(next)] = true;
    const std::vector<double> to_next = divergences_to(next);
    for (long i = 0; i < n; ++i) nearest[static_cast<size_t>(i)] = std::min(nearest[static_cast<size_t>(i)], to_next[static_cast<size_t>(i)]);
  }
  return seeds;
}

std::vector<Centroid> centroids_of(const EncoderOutputs& data, const std::vector<long>& assignments, long count,
                                   double fallback_scale) {
  std::vector<std::vector<long>> members(static_cast<size_t>(count));
  for (long i = 0; i < data.count(); ++i) members[static_cast<size_t>(assignments[static_cast<size_t>(i)])].push_back(i);
  std::vector<Centroid> centroids;
  centroids.reserve(static_cast<size_t>(count));
  for (const auto& cluster : members) {
    auto [mean, covariance] = moment_match(data, cluster);
    centroids.emplace_back(std::move(mean), std::move(covariance), fallback_scale);
  }
  return centroids;
}

}  // namespace

// ---- GaussianMixtureDensity ---------------------------------------------------------------------

GaussianMixtureDensity::GaussianMixtureDensity(GaussianMixture mixture) : mixture_(std::move(mixture)) {
  const std::string context = "Gaussian mixture";
  const long count = mixture_.components();
  if (count < 1) throw InputError(context + ": no components (K = 0)");
  if (static_cast<long>(mixture_.means.size()) != count || static_cast<long>(mixture_.covariances.size()) != count) {
    throw InputError(context + ": " + std::to_string(count) + " weights but " + std::to_string(mixture_.means.size()) +
                     " means and " + std::to_string(mixture_.covariances.size()) + " covariances");
  }
  const long d = mixture_.dimension();
  if (d < 1) throw InputError(context + ": latent dimension d = 0");
  double weight_sum = 0.0;
  for (long k = 0; k < count; ++k) {
    const std::string component = context + ": component " + std::to_string(k);
    const double w = mixture_.weights[static_cast<size_t>(k)];
    if (!std::isfinite(w) || w < 0.0) throw InputError(component + ": weight " + std::to_string(w) + " is not a finite number ≥ 0");
    weight_sum += w;
    const Eigen::VectorXd& mean = mixture_.means[static_cast<size_t>(k)];
    const Eigen::MatrixXd& covariance = mixture_.covariances[static_cast<size_t>(k)];
    if (mean.size() != d) throw InputError(component + ": mean has " + std::to_string(mean.size()) + " entries, expected d = " + std::to_string(d));
    if (!mean.allFinite()) throw InputError(component + ": mean is not finite");
    if (covariance.rows() != d || covariance.cols() != d) {
      throw InputError(component + ": covariance is " + std::to_string(covariance.rows()) + "×" + std::to_string(covariance.cols()) +
                       ", expected " + std::to_string(d) + "×" + std::to_string(d));
    }
    cholesky_.push_back(positive_definite_factor(component + ": covariance", covariance));
    log_normaliser_.push_back(std::log(w) - 0.5 * (static_cast<double>(d) * kLog2Pi + log_determinant(cholesky_.back())));
  }
  // Normalised weights that were rounded or stored are within a few ulps·K of 1; √ε separates
  // those from weights that were never normalised.
  if (std::abs(weight_sum - 1.0) > std::sqrt(kEpsilon)) {
    throw InputError(context + ": weights sum to " + std::to_string(weight_sum) + ", expected 1");
  }
}

void GaussianMixtureDensity::check_point(const Eigen::VectorXd& z) const {
  if (z.size() != dimension()) {
    throw InputError("Gaussian mixture: point has " + std::to_string(z.size()) + " coordinates, the mixture is " +
                     std::to_string(dimension()) + "-dimensional");
  }
}

double GaussianMixtureDensity::log_density(const Eigen::VectorXd& z) const {
  check_point(z);
  std::vector<double> terms;
  terms.reserve(cholesky_.size());
  for (size_t k = 0; k < cholesky_.size(); ++k) {
    if (mixture_.weights[k] == 0.0) continue;
    const double mahalanobis = cholesky_[k].matrixL().solve(z - mixture_.means[k]).squaredNorm();
    terms.push_back(log_normaliser_[k] - 0.5 * mahalanobis);
  }
  const double largest = *std::max_element(terms.begin(), terms.end());
  double sum = 0.0;
  for (double t : terms) sum += std::exp(t - largest);
  return largest + std::log(sum);
}

double GaussianMixtureDensity::prior_penalty(const Eigen::VectorXd& z) const {
  check_point(z);
  double penalty = 0.0;
  for (size_t k = 0; k < cholesky_.size(); ++k) {
    penalty += mixture_.weights[k] * cholesky_[k].matrixL().solve(z - mixture_.means[k]).squaredNorm();
  }
  return penalty;
}

Eigen::VectorXd GaussianMixtureDensity::prior_penalty_gradient(const Eigen::VectorXd& z) const {
  check_point(z);
  Eigen::VectorXd gradient = Eigen::VectorXd::Zero(z.size());
  for (size_t k = 0; k < cholesky_.size(); ++k) {
    gradient += 2.0 * mixture_.weights[k] * cholesky_[k].solve(z - mixture_.means[k]);
  }
  return gradient;
}

// ---- divergences and priors ---------------------------------------------------------------------

double kl_divergence(const Eigen::VectorXd& mean_p, const Eigen::MatrixXd& covariance_p,
                     const Eigen::VectorXd& mean_q, const Eigen::MatrixXd& covariance_q) {
  const long d = mean_p.size();
  if (d < 1 || mean_q.size() != d || covariance_p.rows() != d || covariance_p.cols() != d || covariance_q.rows() != d ||
      covariance_q.cols() != d) {
    throw InputError("KL divergence: sizes disagree (μ_p " + std::to_string(d) + ", Σ_p " + std::to_string(covariance_p.rows()) +
                     "×" + std::to_string(covariance_p.cols()) + ", μ_q " + std::to_string(mean_q.size()) + ", Σ_q " +
                     std::to_string(covariance_q.rows()) + "×" + std::to_string(covariance_q.cols()) + "; expected d, d×d)");
  }
  if (!mean_p.allFinite() || !mean_q.allFinite()) throw InputError("KL divergence: a mean is not finite");
  const auto llt_p = positive_definite_factor("KL divergence: Σ_p", covariance_p);
  const auto llt_q = positive_definite_factor("KL divergence: Σ_q", covariance_q);
  const double trace = llt_q.solve(covariance_p).trace();
  const double mahalanobis = llt_q.matrixL().solve(mean_q - mean_p).squaredNorm();
  return 0.5 * (trace + mahalanobis - static_cast<double>(d) + log_determinant(llt_q) - log_determinant(llt_p));
}

GaussianMixture isotropic_prior(long dimension) {
  if (dimension < 1) throw InputError("isotropic prior: latent dimension " + std::to_string(dimension) + ", expected ≥ 1");
  return GaussianMixture{{1.0}, {Eigen::VectorXd::Zero(dimension)}, {Eigen::MatrixXd::Identity(dimension, dimension)}};
}

LatentPriorFit post1_prior(const MatrixRM& means, const MatrixRM& log_variances) {
  const std::string context = "Post-1 prior";
  const EncoderOutputs data = checked_outputs(context, means, log_variances);
  auto [mean, covariance] = moment_match(data, all_outputs(data));
  const double scale = data_scale(context, covariance);
  LatentPriorFit fit;
  if (floor_unresolvable_eigenvalues(covariance, scale)) fit.floored_components.push_back(0);
  fit.mixture = GaussianMixture{{1.0}, {std::move(mean)}, {std::move(covariance)}};
  warn_about_floors(context, fit.floored_components);
  return fit;
}

// Bregman k-means on Gaussians (Banerjee, Merugu, Dhillon & Ghosh 2005, "Clustering with Bregman
// divergences", JMLR 6; applied to Gaussians by Davis & Dhillon 2006, "Differential entropic
// clustering of multivariate Gaussians", NIPS; the paper cites Garcia, Nielsen & Nock 2009). For an
// exponential family, KL(p ‖ q) is the Bregman divergence of the dual log-partition between the
// expectation parameters (E[z], E[zzᵀ]) of p and of q. Banerjee et al. (Prop. 1) show the minimiser
// of Σ_i D(x_i, y) over y is the mean of the x_i, so the best centroid q of a cluster is the
// Gaussian whose E[z] and E[zzᵀ] are the members' averages: moment matching. Each assignment step
// and each update step therefore cannot raise Σ_i KL(p_i ‖ q_c(i)).
PostKFit postk_prior(const MatrixRM& means, const MatrixRM& log_variances, long components, std::uint64_t seed,
                     long max_iterations) {
  const std::string context = "Post-K prior";
  if (components < 1) throw InputError(context + ": K = " + std::to_string(components) + " components requested, expected K ≥ 1");
  if (max_iterations < 1) throw InputError(context + ": max_iterations = " + std::to_string(max_iterations) + ", expected ≥ 1");
  const EncoderOutputs data = checked_outputs(context, means, log_variances);
  const double scale = data_scale(context, moment_match(data, all_outputs(data)).second);
  const long n = data.count();
  // K ≥ n: one cluster per output, i.e. the aggregate posterior itself.
  const long count = std::min(components, n);

  std::mt19937_64 rng(seed);
  std::vector<Centroid> centroids;
  for (long s : kmeans_plus_plus_seeds(data, count, rng)) {
    centroids.emplace_back(data.means.row(s).transpose(), Eigen::MatrixXd(data.variances.row(s).asDiagonal()), scale);
  }

  PostKFit fit;
  std::vector<long> assignments(static_cast<size_t>(n), -1);
  std::vector<double> divergence(static_cast<size_t>(n));
  while (fit.iterations < max_iterations) {
    std::vector<long> next(static_cast<size_t>(n));
    for (long i = 0; i < n; ++i) {
      long best = 0;
      double best_divergence = centroids[0].divergence_from(data, i);
      for (long c = 1; c < count; ++c) {
        const double value = centroids[static_cast<size_t>(c)].divergence_from(data, i);
        if (value < best_divergence) {
          best = c;
          best_divergence = value;
        }
      }
      next[static_cast<size_t>(i)] = best;
      divergence[static_cast<size_t>(i)] = best_divergence;
    }
    // Empty clusters: each takes the output farthest (largest KL) from its centroid, among clusters
    // that keep at least one other member (ties: lowest index). That output alone has KL 0 to its
    // new centroid, so the objective still does not increase. With K ≤ n such a donor exists.
    std::vector<long> sizes(static_cast<size_t>(count), 0);
    for (long c : next) ++sizes[static_cast<size_t>(c)];
    for (long c = 0; c < count; ++c) {
      if (sizes[static_cast<size_t>(c)] > 0) continue;
      long farthest = -1;
      for (long i = 0; i < n; ++i) {
        if (sizes[static_cast<size_t>(next[static_cast<size_t>(i)])] < 2) continue;
        if (farthest < 0 || divergence[static_cast<size_t>(i)] > divergence[static_cast<size_t>(farthest)]) farthest = i;
      }
      --sizes[static_cast<size_t>(next[static_cast<size_t>(farthest)])];
      next[static_cast<size_t>(farthest)] = c;
      divergence[static_cast<size_t>(farthest)] = 0.0;
      sizes[static_cast<size_t>(c)] = 1;
      ++fit.reseeded_clusters;
    }
    if (next == assignments) {
      fit.converged = true;
      break;
    }
    assignments = std::move(next);
    centroids = centroids_of(data, assignments, count, scale);
    ++fit.iterations;
    double total = 0.0;
    for (long i = 0; i < n; ++i) total += centroids[static_cast<size_t>(assignments[static_cast<size_t>(i)])].divergence_from(data, i);
    fit.objective.push_back(total / static_cast<double>(n));
  }
  if (!fit.converged) {
    spdlog::warn("{}: assignments still changing after {} iterations; using the last centroids", context, max_iterations);
  }

  std::vector<long> sizes(static_cast<size_t>(count), 0);
  for (long c : assignments) ++sizes[static_cast<size_t>(c)];
  for (long c = 0; c < count; ++c) {
    Centroid& centroid = centroids[static_cast<size_t>(c)];
    fit.mixture.weights.push_back(static_cast<double>(sizes[static_cast<size_t>(c)]) / static_cast<double>(n));
    fit.mixture.means.push_back(centroid.mean);
    fit.mixture.covariances.push_back(centroid.covariance);
    if (centroid.floored) fit.floored_components.push_back(c);
  }
  fit.assignments = std::move(assignments);
  warn_about_floors(context, fit.floored_components);
  return fit;
}

// ---- flat arrays for storage ----------------------------------------------------------------------

GaussianMixtureArrays flatten_mixture(const GaussianMixture& mixture) {
  const long count = mixture.components();
  const long d = mixture.dimension();
  if (static_cast<long>(mixture.means.size()) != count || static_cast<long>(mixture.covariances.size()) != count) {
    throw InputError("flatten Gaussian mixture: " + std::to_string(count) + " weights but " + std::to_string(mixture.means.size()) +
                     " means and " + std::to_string(mixture.covariances.size()) + " covariances");
  }
  GaussianMixtureArrays arrays{count, d, mixture.weights, {}, {}};
  arrays.means.reserve(static_cast<size_t>(count * d));
  arrays.covariances.reserve(static_cast<size_t>(count * d * d));
  for (long k = 0; k < count; ++k) {
    const Eigen::VectorXd& mean = mixture.means[static_cast<size_t>(k)];
    const Eigen::MatrixXd& covariance = mixture.covariances[static_cast<size_t>(k)];
    if (mean.size() != d || covariance.rows() != d || covariance.cols() != d) {
      throw InputError("flatten Gaussian mixture: component " + std::to_string(k) + " has a mean of " + std::to_string(mean.size()) +
                       " and a covariance of " + std::to_string(covariance.rows()) + "×" + std::to_string(covariance.cols()) +
                       ", expected d = " + std::to_string(d));
    }
    arrays.means.insert(arrays.means.end(), mean.data(), mean.data() + d);
    for (long r = 0; r < d; ++r) {
      for (long c = 0; c < d; ++c) arrays.covariances.push_back(covariance(r, c));
    }
  }
  return arrays;
}

GaussianMixture unflatten_mixture(const GaussianMixtureArrays& arrays) {
  const long count = arrays.components;
  const long d = arrays.dimension;
  if (count < 1 || d < 1) {
    throw InputError("unflatten Gaussian mixture: K = " + std::to_string(count) + ", d = " + std::to_string(d) + ", expected both ≥ 1");
  }
  if (static_cast<long>(arrays.weights.size()) != count || static_cast<long>(arrays.means.size()) != count * d ||
      static_cast<long>(arrays.covariances.size()) != count * d * d) {
    throw InputError("unflatten Gaussian mixture: arrays of " + std::to_string(arrays.weights.size()) + ", " +
                     std::to_string(arrays.means.size()) + " and " + std::to_string(arrays.covariances.size()) +
                     " values, expected K = " + std::to_string(count) + ", K·d = " + std::to_string(count * d) +
                     " and K·d·d = " + std::to_string(count * d * d));
  }
  GaussianMixture mixture;
  mixture.weights = arrays.weights;
  for (long k = 0; k < count; ++k) {
    mixture.means.emplace_back(Eigen::Map<const Eigen::VectorXd>(arrays.means.data() + k * d, d));
    mixture.covariances.emplace_back(Eigen::Map<const MatrixRM>(arrays.covariances.data() + k * d * d, d, d));
  }
  return mixture;
}

}  // namespace cardiobo

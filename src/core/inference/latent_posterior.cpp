// The posterior over z and its per-node probability of infarct (latent_posterior.hpp).

#include "cardiobo/inference/latent_posterior.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "cardiobo/support/counter_rng.hpp"
#include "cardiobo/inference/estimate.hpp"
#include "cardiobo/inference/gp.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/inference/metrics.hpp"

namespace cardiobo {

namespace {

/// Geyer's (1992) initial positive sequence: τ = 1 + 2 Σ ρ_k while the pair sums ρ_{2m} + ρ_{2m+1}
/// stay positive; ρ_k of the columns of @p centred (each a zero-mean series), averaged over them.
double integrated_autocorrelation_time(const MatrixRM& centred) {
  const long t = centred.rows();
  const double variance = centred.squaredNorm();
  if (t < 3 || variance <= 0.0) return 1.0;
  const auto rho = [&](long lag) {
    return (centred.topRows(t - lag).array() * centred.bottomRows(t - lag).array()).sum() / variance;
  };
  double tau = 1.0;
  for (long lag = 1; lag + 1 < t; lag += 2) {
    const double pair = rho(lag) + rho(lag + 1);
    if (pair <= 0.0) break;
    tau += 2.0 * pair;
  }
  return std::max(1.0, tau);
}

}  // namespace

double effective_sample_count(const MatrixRM& residual) {
  const long t = residual.rows(), leads = residual.cols();
  if (t < 1 || leads < 1 || !residual.allFinite()) {
    throw InputError("effective sample count: the residual must be a finite T × L matrix with T, L ≥ 1");
  }
  const MatrixRM centred = residual.rowwise() - residual.colwise().mean();
  const double tau = integrated_autocorrelation_time(centred);
  const Eigen::MatrixXd covariance = (centred.transpose() * centred) / static_cast<double>(t);
  const Eigen::VectorXd eigenvalues =
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(covariance, Eigen::EigenvaluesOnly).eigenvalues().cwiseMax(0.0);
  const double sum = eigenvalues.sum(), sum_of_squares = eigenvalues.squaredNorm();
  const double lead_count = sum_of_squares > 0.0 ? sum * sum / sum_of_squares : 1.0;
  return std::max(1.0, static_cast<double>(t) / tau * lead_count);
}

MetropolisChain sample_metropolis(const std::function<double(const Eigen::VectorXd&)>& log_density,
                                  const Eigen::VectorXd& start, const MetropolisOptions& options) {
  if (options.samples < 1 || options.burn_in < 0 || options.thin < 1 || !(options.initial_step > 0.0) ||
      !(options.target_acceptance > 0.0 && options.target_acceptance < 1.0) || start.size() < 1) {
    throw InputError("posterior sampler: samples and thin must be ≥ 1, burn-in ≥ 0, the step > 0 and the target "
                     "acceptance in (0, 1)");
  }
  const long d = start.size();
  Eigen::VectorXd current = start;
  double current_log = log_density(current);
  if (!std::isfinite(current_log)) throw InputError("posterior sampler: the start has a non-finite log density");
  double log_step = std::log(options.initial_step);
  MetropolisChain chain;
  chain.samples.resize(options.samples, d);
  long accepted_after_burn_in = 0;
  const long steps = options.burn_in + options.samples * options.thin;
  for (long step = 0; step < steps; ++step) {
    const auto index = static_cast<std::uint32_t>(step);
    Eigen::VectorXd proposal(d);
    for (long k = 0; k < d; ++k) {
      proposal(k) = current(k) + std::exp(log_step) * counter_normal(options.seed, 0, index, static_cast<std::uint32_t>(k));
    }
    const double proposal_log = log_density(proposal);
    const double log_ratio = proposal_log - current_log;
    const bool accept = std::isfinite(proposal_log) &&
                        (log_ratio >= 0.0 || std::log(counter_uniform(options.seed, 1, index, 0)) < log_ratio);
    if (accept) {
      current = proposal;
      current_log = proposal_log;
    }
    if (step < options.burn_in) {
      // Robbins–Monro with a decaying gain: the step settles, then stays fixed for the kept chain.
      const double gain = 1.0 / std::sqrt(1.0 + static_cast<double>(step));
      log_step += gain * ((accept ? 1.0 : 0.0) - options.target_acceptance);
      continue;
    }
    accepted_after_burn_in += accept ? 1 : 0;
    const long after = step - options.burn_in;
    if ((after + 1) % options.thin == 0) chain.samples.row(after / options.thin) = current.transpose();
  }
  chain.acceptance = static_cast<double>(accepted_after_burn_in) / static_cast<double>(options.samples * options.thin);
  chain.step = std::exp(log_step);
  return chain;
}

Eigen::VectorXd infarct_probability(const MatrixRM& theta_samples) {
  const long nodes = theta_samples.rows(), samples = theta_samples.cols();
  if (nodes < 1 || samples < 1 || !theta_samples.allFinite()) {
    throw InputError("infarct probability: the samples must be a finite N × S matrix with N, S ≥ 1");
  }
  Eigen::VectorXd count = Eigen::VectorXd::Zero(nodes);
  for (long s = 0; s < samples; ++s) {
    const Eigen::VectorXd field = theta_samples.col(s);
    const double threshold = summarise_theta(field).threshold;
    count += (field.array() >= threshold).cast<double>().matrix();
  }
  return count / static_cast<double>(samples);
}

std::vector<ReliabilityBin> reliability_table(const Eigen::VectorXd& probability, const std::vector<bool>& truth,
                                              long bins) {
  if (bins < 1 || probability.size() != static_cast<long>(truth.size())) {
    throw InputError("reliability table: " + std::to_string(probability.size()) + " probabilities for " +
                     std::to_string(truth.size()) + " truth values, " + std::to_string(bins) + " bins");
  }
  std::vector<ReliabilityBin> table(static_cast<size_t>(bins));
  for (long k = 0; k < bins; ++k) {
    table[static_cast<size_t>(k)].low = static_cast<double>(k) / static_cast<double>(bins);
    table[static_cast<size_t>(k)].high = static_cast<double>(k + 1) / static_cast<double>(bins);
  }
  for (long i = 0; i < probability.size(); ++i) {
    const double p = std::clamp(probability(i), 0.0, 1.0);
    const auto k = static_cast<size_t>(std::min(bins - 1, static_cast<long>(p * static_cast<double>(bins))));
    ++table[k].nodes;
    table[k].infarcted += truth[static_cast<size_t>(i)] ? 1 : 0;
    table[k].probability_sum += p;
  }
  return table;
}

void pool_reliability(std::vector<ReliabilityBin>& pooled, const std::vector<ReliabilityBin>& table) {
  if (pooled.empty()) {
    pooled = table;
    return;
  }
  if (pooled.size() != table.size()) {
    throw InputError("reliability: cannot pool a table of " + std::to_string(table.size()) + " bins into one of " +
                     std::to_string(pooled.size()));
  }
  for (size_t k = 0; k < table.size(); ++k) {
    pooled[k].nodes += table[k].nodes;
    pooled[k].infarcted += table[k].infarcted;
    pooled[k].probability_sum += table[k].probability_sum;
  }
}

const ReliabilityBin* miscalibrated_bin(const std::vector<ReliabilityBin>& table, double min_share, double tolerance) {
  long total = 0;
  for (const ReliabilityBin& bin : table) total += bin.nodes;
  for (const ReliabilityBin& bin : table) {
    if (bin.nodes == 0 || static_cast<double>(bin.nodes) < min_share * static_cast<double>(total)) continue;
    if (std::abs(bin.fraction_infarcted() - bin.mean_probability()) > tolerance) return &bin;
  }
  return nullptr;
}

ProbabilityScore score_infarct_probability(const std::vector<Eigen::VectorXd>& probability,
                                           const std::vector<std::vector<bool>>& infarcted) {
  if (probability.empty()) throw InputError("probability score: no cases");
  if (probability.size() != infarcted.size()) throw InputError("probability score: cases of P and of truth differ in number");
  ProbabilityScore score;
  double squared_misses = 0.0;
  for (size_t k = 0; k < probability.size(); ++k) {
    const std::vector<bool>& truth = infarcted[k];
    std::vector<bool> half(truth.size());
    for (size_t i = 0; i < half.size() && i < static_cast<size_t>(probability[k].size()); ++i) {
      half[i] = probability[k](static_cast<long>(i)) >= 0.5;
    }
    squared_misses += brier_score(probability[k], truth) * static_cast<double>(truth.size());
    score.half_dice.push_back(dice_coefficient(half, truth));
    score.nodes += static_cast<long>(truth.size());
    pool_reliability(score.reliability, reliability_table(probability[k], truth));
  }
  score.brier = squared_misses / static_cast<double>(score.nodes);
  return score;
}

double brier_score(const Eigen::VectorXd& probability, const std::vector<bool>& truth) {
  if (probability.size() < 1 || probability.size() != static_cast<long>(truth.size())) {
    throw InputError("Brier score: " + std::to_string(probability.size()) + " probabilities for " +
                     std::to_string(truth.size()) + " truth values");
  }
  double sum = 0.0;
  for (long i = 0; i < probability.size(); ++i) {
    const double miss = probability(i) - (truth[static_cast<size_t>(i)] ? 1.0 : 0.0);
    sum += miss * miss;
  }
  return sum / static_cast<double>(probability.size());
}

LatentUncertainty latent_uncertainty(const MatrixRM& points, const Eigen::VectorXd& values,
                                     const MatrixRM& best_residual,
                                     const std::function<MatrixRM(const MatrixRM&)>& decode,
                                     const LatentUncertaintyOptions& options) {
  const long n = points.rows(), d = points.cols();
  if (!(options.temperature > 0.0) || !std::isfinite(options.temperature)) {
    throw InputError("latent uncertainty: the posterior temperature must be a finite number > 0, not " +
                     std::to_string(options.temperature));
  }
  if (n < 2 || d < 1 || values.size() != n || !points.allFinite() || !values.allFinite()) {
    throw InputError("latent uncertainty: " + std::to_string(values.size()) + " values for " + std::to_string(n) +
                     " finite points (at least two) are needed");
  }
  LatentUncertainty result;
  long best = 0;
  values.maxCoeff(&best);
  result.best_misfit = -values(best);
  if (!(result.best_misfit > 0.0)) throw InputError("latent uncertainty: the best misfit is not positive");
  result.effective_samples = effective_sample_count(best_residual);
  result.temperature = options.temperature;

  const SearchBox box = SearchBox::cube(d, -kLatentBoxHalfWidth, kLatentBoxHalfWidth);
  GpFitOptions fit;
  fit.bounds = default_hyperparameter_bounds(box);
  fit.default_start = default_hyperparameters(box);
  fit.quasi_random_starts = options.hyperparameter_starts;
  fit.seed = options.chain.seed;
  const GaussianProcess surrogate = fit_gaussian_process(points, values, fit).gp;
  const double scale = 0.5 * result.effective_samples / (options.temperature * result.best_misfit);
  const auto log_posterior = [&](const Eigen::VectorXd& z) {
    if ((z.array().abs() > kLatentBoxHalfWidth).any()) return -std::numeric_limits<double>::infinity();
    return scale * surrogate.predict(z).mean - 0.5 * z.squaredNorm();
  };
  const MetropolisChain chain = sample_metropolis(log_posterior, points.row(best).transpose(), options.chain);
  result.acceptance = chain.acceptance;
  result.samples = chain.samples.rows();
  result.infarct_probability = infarct_probability(decode(chain.samples));
  return result;
}

}  // namespace cardiobo

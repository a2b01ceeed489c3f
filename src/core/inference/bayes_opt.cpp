#include "cardiobo/inference/bayes_opt.hpp"

#include <spdlog/spdlog.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <utility>

#include "cardiobo/support/counter_rng.hpp"
#include "cardiobo/support/error.hpp"

namespace cardiobo {

namespace {

/// Purposes for derive_seed: each random choice draws from its own stream of the user's seed.
constexpr std::uint64_t kDesignPurpose = 0xB0'01;
constexpr std::uint64_t kFitPurpose = 0xB0'02;
constexpr std::uint64_t kAcquisitionPurpose = 0xB0'03;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string shape(long rows, long cols) { return std::to_string(rows) + "×" + std::to_string(cols); }

void check_state(const BayesOptState& state, long d, const char* context) {
  const long n = state.values.size();
  if (state.points.rows() != n || (n > 0 && state.points.cols() != d)) {
    throw InputError(std::string(context) + ": the state holds " + shape(state.points.rows(), state.points.cols()) +
                     " points for " + std::to_string(n) + " values (expected n × " + std::to_string(d) + ")");
  }
  if (static_cast<long>(state.point_iteration.size()) != n) {
    throw InputError(std::string(context) + ": the state has " + std::to_string(state.point_iteration.size()) +
                     " point iterations for " + std::to_string(n) + " values");
  }
  if (state.hyperparameters.rows() != state.iterations || (state.iterations > 0 && state.hyperparameters.cols() != d + 2)) {
    throw InputError(std::string(context) + ": the state has " +
                     shape(state.hyperparameters.rows(), state.hyperparameters.cols()) + " hyperparameters for " +
                     std::to_string(state.iterations) + " iterations (expected iterations × " + std::to_string(d + 2) + ")");
  }
}

MatrixRM initial_design(const BayesOptOptions& options) {
  const long d = options.box.dimension();
  const std::uint64_t seed = derive_seed(options.seed, kDesignPurpose);
  MatrixRM design = options.initial_sampler ? options.initial_sampler(options.initial_points, seed)
                                            : scale_to_box(halton_points(options.initial_points, d, seed, 0), options.box);
  if (design.rows() != options.initial_points || design.cols() != d || !design.allFinite()) {
    throw InputError("bayes-opt: the initial-design sampler returned " + shape(design.rows(), design.cols()) +
                     " points (expected " + shape(options.initial_points, d) + ", all finite)");
  }
  return design;
}

}  // namespace

void check_bayes_opt_options(const BayesOptOptions& options, const char* context) {
  check_box(options.box, context);
  const std::string where(context);
  if (options.initial_points < 1) {
    throw InputError(where + ": initial_points = " + std::to_string(options.initial_points) + " (expected ≥ 1)");
  }
  if (options.budget < options.initial_points) {
    throw InputError(where + ": budget = " + std::to_string(options.budget) + " evaluations is smaller than the initial design of " +
                     std::to_string(options.initial_points) + " points (expected budget ≥ initial_points)");
  }
  if (options.batch_size < 1) throw InputError(where + ": batch_size = " + std::to_string(options.batch_size) + " (expected ≥ 1)");
  if (!(options.noise_variance_min > 0.0 && options.noise_variance_min < default_hyperparameter_bounds(options.box).noise_variance_max)) {
    throw InputError(where + ": noise_variance_min = " + std::to_string(options.noise_variance_min) +
                     " (expected in (0, " + std::to_string(default_hyperparameter_bounds(options.box).noise_variance_max) + "))");
  }
  if (options.full_refit_every < 1) {
    throw InputError(where + ": full_refit_every = " + std::to_string(options.full_refit_every) + " (expected ≥ 1)");
  }
  if (options.hyperparameter_random_starts < 0) {
    throw InputError(where + ": hyperparameter_random_starts must be ≥ 0");
  }
  const AcquisitionKind kind = options.acquisition.kind;
  if ((kind == AcquisitionKind::EiPost1 || kind == AcquisitionKind::EiPostK)) {
    if (!options.acquisition.prior) {
      throw InputError(where + ": acquisition " + acquisition_kind_name(kind) + " needs a latent prior and none was given");
    }
    if (options.acquisition.prior->dimension() != options.box.dimension()) {
      throw InputError(where + ": the latent prior has dimension " + std::to_string(options.acquisition.prior->dimension()) +
                       " but the box " + std::to_string(options.box.dimension()));
    }
  }
}

long BayesOptState::best_index() const {
  if (values.size() == 0) return -1;
  long best = 0;
  values.maxCoeff(&best);
  return best;
}

bool same_trace(const BayesOptState& a, const BayesOptState& b) {
  const auto same_bits = [](const double* x, const double* y, long count) {
    return count == 0 || std::memcmp(x, y, static_cast<size_t>(count) * sizeof(double)) == 0;
  };
  return a.iterations == b.iterations && a.point_iteration == b.point_iteration && a.points.rows() == b.points.rows() &&
         a.points.cols() == b.points.cols() && a.values.size() == b.values.size() &&
         a.hyperparameters.rows() == b.hyperparameters.rows() && a.hyperparameters.cols() == b.hyperparameters.cols() &&
         same_bits(a.points.data(), b.points.data(), a.points.size()) &&
         same_bits(a.values.data(), b.values.data(), a.values.size()) &&
         same_bits(a.hyperparameters.data(), b.hyperparameters.data(), a.hyperparameters.size());
}

BayesOptProposal propose(const BayesOptState& state, const BayesOptOptions& options) {
  check_bayes_opt_options(options, "bayes-opt propose");
  const long d = options.box.dimension();
  check_state(state, d, "bayes-opt propose");
  const long n = state.evaluations();
  BayesOptProposal proposal;
  proposal.hyperparameters = Eigen::VectorXd::Constant(d + 2, kNaN);
  if (n >= options.budget) {
    proposal.points.resize(0, d);
    return proposal;
  }
  if (n < options.initial_points) {
    // The design is a function of the seed alone, so a state holding part of it gets the rest.
    proposal.points = initial_design(options).bottomRows(options.initial_points - n);
    proposal.log_acquisition = Eigen::VectorXd::Constant(proposal.points.rows(), kNaN);
    return proposal;
  }

  // Hyperparameters: warm start from the last fit, multi-start on every full_refit_every-th GP round.
  long gp_rounds = 0;
  std::optional<GpHyperparameters> previous;
  for (long r = 0; r < state.hyperparameters.rows(); ++r) {
    const Eigen::VectorXd theta = state.hyperparameters.row(r).transpose();
    if (theta.allFinite()) {
      ++gp_rounds;
      previous = GpHyperparameters::from_vector(theta);
    }
  }
  GpFitOptions fit_options;
  fit_options.bounds = default_hyperparameter_bounds(options.box);
  fit_options.bounds.noise_variance_min = options.noise_variance_min;
  fit_options.previous = previous;
  if (!previous || gp_rounds % options.full_refit_every == 0) {
    fit_options.default_start = default_hyperparameters(options.box);
    fit_options.quasi_random_starts = options.hyperparameter_random_starts;
  } else {
    fit_options.quasi_random_starts = 0;
  }
  fit_options.seed = derive_seed(options.seed, kFitPurpose);
  fit_options.stream = static_cast<std::uint64_t>(state.iterations);
  GpFit fit = fit_gaussian_process(state.points, state.values, fit_options);
  GaussianProcess& gp = fit.gp;
  proposal.hyperparameters = gp.hyperparameters().to_vector();

  const long q = std::min(options.batch_size, options.budget - n);
  proposal.points.resize(q, d);
  proposal.log_acquisition.resize(q);
  MatrixRM avoid = state.points;
  double incumbent = state.values.maxCoeff();
  const std::uint64_t acquisition_seed = derive_seed(options.seed, kAcquisitionPurpose);
  for (long j = 0; j < q; ++j) {
    const ExpectedImprovement acquisition(gp, incumbent, options.acquisition);
    const std::uint64_t stream = (static_cast<std::uint64_t>(state.iterations) << 16) | static_cast<std::uint64_t>(j);
    const AcquisitionMaximum best = maximise_acquisition(acquisition, options.box, avoid, options.acquisition,
                                                         acquisition_seed, stream);
    proposal.points.row(j) = best.point.transpose();
    proposal.log_acquisition(j) = best.log_value;
    if (j + 1 == q) break;
    // Kriging believer (Ginsbourger et al. 2010): pretend the GP mean was observed, so the next
    // choice sees zero variance (up to noise) there and moves elsewhere; θ stays fixed.
    const double fantasy = gp.predict(best.point).mean;
    gp.add_point(best.point, fantasy);
    incumbent = std::max(incumbent, fantasy);
    avoid.conservativeResize(avoid.rows() + 1, d);
    avoid.row(avoid.rows() - 1) = best.point.transpose();
  }
  spdlog::debug("bayes-opt iteration {}: n = {}, f⁺ = {:.6g}, LML = {:.4g} ({} starts, {} evaluations), jitter {:.1e}",
                state.iterations, n, state.values.maxCoeff(), fit.log_marginal_likelihood, fit.starts, fit.evaluations,
                gp.jitter());
  return proposal;
}

void observe(BayesOptState& state, const BayesOptProposal& proposal, const Eigen::VectorXd& values) {
  const long q = proposal.points.rows();
  const long d = proposal.points.cols();
  if (values.size() != q) {
    throw InputError("bayes-opt observe: " + std::to_string(values.size()) + " values for " + std::to_string(q) +
                     " proposed points (expected one value per point)");
  }
  if (proposal.hyperparameters.size() != d + 2) {
    throw InputError("bayes-opt observe: the proposal's hyperparameters have " + std::to_string(proposal.hyperparameters.size()) +
                     " entries, expected d + 2 = " + std::to_string(d + 2));
  }
  check_state(state, d, "bayes-opt observe");
  for (long i = 0; i < q; ++i) {
    if (!std::isfinite(values(i))) {
      throw InputError("bayes-opt observe: the objective value of point " + std::to_string(i) + " of iteration " +
                       std::to_string(state.iterations) + " is not finite (" + std::to_string(values(i)) +
                       "); the GP cannot use NaN or ±inf");
    }
    if (!proposal.points.row(i).allFinite()) {
      throw InputError("bayes-opt observe: point " + std::to_string(i) + " has a non-finite coordinate");
    }
  }
  const long n = state.evaluations();
  state.points.conservativeResize(n + q, d);
  state.points.bottomRows(q) = proposal.points;
  state.values.conservativeResize(n + q);
  state.values.tail(q) = values;
  state.point_iteration.insert(state.point_iteration.end(), static_cast<size_t>(q), state.iterations);
  state.hyperparameters.conservativeResize(state.iterations + 1, d + 2);
  state.hyperparameters.row(state.iterations) = proposal.hyperparameters.transpose();
  ++state.iterations;
}

InitialDesignSampler prior_sampler(const GaussianMixture& prior, const SearchBox& box) {
  check_box(box, "prior_sampler");
  const GaussianMixtureDensity density(prior);  // validates the mixture
  if (density.dimension() != box.dimension()) {
    throw InputError("prior_sampler: the prior has dimension " + std::to_string(density.dimension()) + " but the box " +
                     std::to_string(box.dimension()));
  }
  std::vector<Eigen::MatrixXd> factors;
  for (const Eigen::MatrixXd& covariance : prior.covariances) factors.emplace_back(covariance.llt().matrixL());
  return [prior, box, factors](long count, std::uint64_t seed) {
    constexpr std::uint32_t kAttempts = 100;
    const long d = box.dimension();
    MatrixRM points(count, d);
    for (long i = 0; i < count; ++i) {
      Eigen::VectorXd z(d);
      for (std::uint32_t attempt = 0; attempt < kAttempts; ++attempt) {
        const std::uint32_t a = static_cast<std::uint32_t>(i);
        const std::uint32_t b = attempt * static_cast<std::uint32_t>(d + 1);
        const double u = counter_uniform(seed, 0, a, b);
        size_t k = 0;
        for (double cumulative = prior.weights[0]; k + 1 < prior.weights.size() && u > cumulative;) {
          cumulative += prior.weights[++k];
        }
        Eigen::VectorXd e(d);
        for (long j = 0; j < d; ++j) e(j) = counter_normal(seed, 1, a, b + 1 + static_cast<std::uint32_t>(j));
        z = prior.means[k] + factors[k] * e;
        if ((z.array() >= box.lower.array()).all() && (z.array() <= box.upper.array()).all()) break;
      }
      points.row(i) = z.cwiseMax(box.lower).cwiseMin(box.upper).transpose();
    }
    return points;
  };
}

}  // namespace cardiobo

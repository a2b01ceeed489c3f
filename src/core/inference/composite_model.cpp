// The PCA-GP model of a composite objective and its expected improvement (composite_model.hpp).

#include "cardiobo/inference/composite_model.hpp"

#include <nlopt.hpp>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>

#include "cardiobo/support/counter_rng.hpp"
#include "cardiobo/support/error.hpp"

namespace cardiobo {

namespace {

constexpr std::uint64_t kFitPurpose = 0xC0F17;
constexpr std::uint64_t kNormalsPurpose = 0xC0E1;

/// max(0, f − incumbent) averaged over the rows of @p normals, f = −‖a − μ − s∘ε‖² − r².
double sample_average_improvement(const Eigen::VectorXd& target_scores, double outside, const Eigen::VectorXd& mean,
                                  const Eigen::VectorXd& sd, const MatrixRM& normals, double incumbent) {
  double sum = 0.0;
  for (long s = 0; s < normals.rows(); ++s) {
    const Eigen::VectorXd residual = target_scores - mean - sd.cwiseProduct(normals.row(s).transpose());
    sum += std::max(0.0, -residual.squaredNorm() - outside - incumbent);
  }
  return sum / static_cast<double>(normals.rows());
}

}  // namespace

CompositeModel::CompositeModel(const MatrixRM& points, const MatrixRM& outputs, const Eigen::VectorXd& target,
                               const SearchBox& box, const CompositeModelOptions& options) {
  const long n = points.rows(), m = outputs.cols();
  if (n < 2 || outputs.rows() != n || target.size() != m || points.cols() != box.dimension() || m < 1 ||
      !points.allFinite() || !outputs.allFinite() || !target.allFinite()) {
    throw InputError("composite model: " + std::to_string(n) + " points of dimension " + std::to_string(points.cols()) +
                     " (box " + std::to_string(box.dimension()) + "), outputs " + std::to_string(outputs.rows()) + " × " +
                     std::to_string(m) + ", target " + std::to_string(target.size()) +
                     ": at least two points, matching finite sizes expected");
  }
  if (options.max_components < 1 || options.ei_samples < 1 ||
      !(options.explained_variance > 0.0 && options.explained_variance <= 1.0)) {
    throw InputError("composite model: max_components and ei_samples must be ≥ 1, explained_variance in (0, 1]");
  }
  mean_ = outputs.colwise().mean().transpose();
  const MatrixRM centred = outputs.rowwise() - mean_.transpose();
  // The thin SVD through the n × n Gram matrix: n (evaluations) ≪ m (ECG samples × leads).
  const Eigen::MatrixXd gram = centred * centred.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(gram);
  const Eigen::VectorXd lambda = eigen.eigenvalues().reverse().cwiseMax(0.0);  // σ², descending
  const Eigen::MatrixXd u = eigen.eigenvectors().rowwise().reverse();
  const double total = lambda.sum();
  long k = 0;
  double explained = 0.0;
  while (k < std::min(options.max_components, n) && lambda(k) > 1e-12 * std::max(total, 1e-300) &&
         (k == 0 || explained < options.explained_variance * total)) {
    explained += lambda(k);
    ++k;
  }
  if (k == 0) throw InputError("composite model: the outputs do not vary over the evaluated points");
  basis_.resize(m, k);
  MatrixRM scores(n, k);
  for (long j = 0; j < k; ++j) {
    const double sigma = std::sqrt(lambda(j));
    basis_.col(j) = centred.transpose() * u.col(j) / sigma;
    scores.col(j) = sigma * u.col(j);
  }
  const Eigen::VectorXd offset = target - mean_;
  target_scores_ = basis_.transpose() * offset;
  outside_ = std::max(0.0, offset.squaredNorm() - target_scores_.squaredNorm());

  GpFitOptions fit;
  fit.bounds = default_hyperparameter_bounds(box);
  fit.default_start = default_hyperparameters(box);
  fit.quasi_random_starts = options.hyperparameter_random_starts;
  fit.seed = derive_seed(options.seed, kFitPurpose);
  for (long j = 0; j < k; ++j) {
    fit.stream = static_cast<std::uint64_t>(j);
    gps_.push_back(fit_gaussian_process(points, scores.col(j), fit).gp);
  }
  base_normals_.resize(options.ei_samples, k);
  const std::uint64_t normals_seed = derive_seed(options.seed, kNormalsPurpose);
  for (long s = 0; s < options.ei_samples; ++s) {
    for (long j = 0; j < k; ++j) {
      base_normals_(s, j) = counter_normal(normals_seed, 0, static_cast<std::uint32_t>(s), static_cast<std::uint32_t>(j));
    }
  }
}

void CompositeModel::scores(const Eigen::VectorXd& z, Eigen::VectorXd& mean, Eigen::VectorXd& variance) const {
  const long k = components();
  mean.resize(k);
  variance.resize(k);
  for (long j = 0; j < k; ++j) {
    const GpPrediction p = gps_[static_cast<size_t>(j)].predict(z);
    mean(j) = p.mean;
    variance(j) = p.variance;
  }
}

Eigen::VectorXd CompositeModel::mean_output(const Eigen::VectorXd& z) const {
  Eigen::VectorXd mean, variance;
  scores(z, mean, variance);
  return mean_ + basis_ * mean;
}

double CompositeModel::mean_misfit(const Eigen::VectorXd& z) const {
  Eigen::VectorXd mean, variance;
  scores(z, mean, variance);
  return -((target_scores_ - mean).squaredNorm() + variance.sum()) - outside_;
}

double CompositeModel::expected_improvement(const Eigen::VectorXd& z, double incumbent) const {
  Eigen::VectorXd mean, variance;
  scores(z, mean, variance);
  return sample_average_improvement(target_scores_, outside_, mean, variance.cwiseSqrt(), base_normals_, incumbent);
}

double CompositeModel::expected_improvement_monte_carlo(const Eigen::VectorXd& z, double incumbent, long samples,
                                                        std::uint64_t seed) const {
  Eigen::VectorXd mean, variance;
  scores(z, mean, variance);
  MatrixRM normals(samples, components());
  for (long s = 0; s < samples; ++s) {
    for (long j = 0; j < components(); ++j) {
      normals(s, j) = counter_normal(seed, 1, static_cast<std::uint32_t>(s), static_cast<std::uint32_t>(j));
    }
  }
  return sample_average_improvement(target_scores_, outside_, mean, variance.cwiseSqrt(), normals, incumbent);
}

Eigen::VectorXd maximise_composite_ei(const CompositeModel& model, double incumbent, const SearchBox& box,
                                      const MatrixRM& avoid, long candidates, long local_starts, std::uint64_t seed,
                                      std::uint64_t stream) {
  const long d = box.dimension();
  const Eigen::VectorXd width = box.width();
  const auto duplicate = [&](const Eigen::VectorXd& z) {
    for (long i = 0; i < avoid.rows(); ++i) {
      if (((avoid.row(i).transpose() - z).cwiseQuotient(width)).cwiseAbs().maxCoeff() < 1e-6) return true;
    }
    return false;
  };
  // Where every sample falls below the incumbent EI is 0; the model's mean misfit then ranks the
  // points, so the search still exploits rather than picking an arbitrary candidate.
  const double scale = std::max(std::abs(incumbent), 1e-300);
  const auto score = [&](const Eigen::VectorXd& z) {
    const double shortfall = std::max(0.0, incumbent - model.mean_misfit(z)) / scale;
    return model.expected_improvement(z, incumbent) + 1e-12 * scale / (1.0 + shortfall);
  };
  const MatrixRM grid = scale_to_box(halton_points(candidates, d, seed, stream), box);
  std::vector<std::pair<double, long>> ranked;
  for (long c = 0; c < grid.rows(); ++c) {
    const Eigen::VectorXd z = grid.row(c).transpose();
    if (!duplicate(z)) ranked.push_back({score(z), c});
  }
  if (ranked.empty()) throw Error("composite EI: every candidate is an evaluated point");
  std::sort(ranked.begin(), ranked.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  Eigen::VectorXd best = grid.row(ranked.front().second).transpose();
  double best_score = ranked.front().first;
  for (long s = 0; s < std::min<long>(local_starts, static_cast<long>(ranked.size())); ++s) {
    nlopt::opt opt(nlopt::LN_BOBYQA, static_cast<unsigned>(d));
    opt.set_lower_bounds(std::vector<double>(box.lower.data(), box.lower.data() + d));
    opt.set_upper_bounds(std::vector<double>(box.upper.data(), box.upper.data() + d));
    opt.set_maxeval(60);
    opt.set_xtol_rel(1e-6);
    const auto objective = [](unsigned n, const double* x, double*, void* data) {
      const auto& f = *static_cast<const std::function<double(const Eigen::VectorXd&)>*>(data);
      return f(Eigen::Map<const Eigen::VectorXd>(x, n));
    };
    const std::function<double(const Eigen::VectorXd&)> f = score;
    opt.set_max_objective(objective, const_cast<void*>(static_cast<const void*>(&f)));
    const Eigen::VectorXd start = grid.row(ranked[static_cast<size_t>(s)].second).transpose();
    std::vector<double> x(start.data(), start.data() + d);
    double value = 0.0;
    try {
      opt.optimize(x, value);
    } catch (const std::exception&) {
      continue;  // NLopt's roundoff or a failed start: the candidates still stand
    }
    const Eigen::VectorXd z = Eigen::Map<const Eigen::VectorXd>(x.data(), d);
    if (value > best_score && !duplicate(z)) {
      best = z;
      best_score = value;
    }
  }
  return best;
}

}  // namespace cardiobo

#include "cardiobo/inference/gp.hpp"

#include <spdlog/spdlog.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <nlopt.hpp>
#include <string>
#include <utility>
#include <vector>

#include "cardiobo/support/counter_rng.hpp"
#include "cardiobo/support/error.hpp"

namespace cardiobo {

namespace {

const double kSqrt5 = std::sqrt(5.0);
const double kLog2Pi = std::log(2.0 * 3.14159265358979323846);
/// Relative jitters tried, ×10 apart, when K is not numerically positive-definite (docs/bayes-opt.md,
/// "Numerical care"). 1e-4 of the diagonal is still far below the noise a BO objective would tolerate.
constexpr double kFirstJitter = 1e-10;
constexpr double kLastJitter = 1e-4;
constexpr int kPrimes[32] = {2,  3,  5,  7,  11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53,
                             59, 61, 67, 71, 73, 79, 83, 89, 97, 101, 103, 107, 109, 113, 127, 131};

std::string shape(long rows, long cols) { return std::to_string(rows) + "×" + std::to_string(cols); }

void check_data(const MatrixRM& points, const Eigen::VectorXd& values, long dimension, const char* context) {
  if (points.rows() == 0) throw InputError(std::string(context) + ": no observations (n = 0)");
  if (points.rows() != values.size()) {
    throw InputError(std::string(context) + ": " + std::to_string(points.rows()) + " points but " +
                     std::to_string(values.size()) + " values (expected one value per point)");
  }
  if (points.cols() != dimension) {
    throw InputError(std::string(context) + ": points are " + shape(points.rows(), points.cols()) +
                     " but the hyperparameters have " + std::to_string(dimension) + " length scales");
  }
  if (!points.allFinite()) throw InputError(std::string(context) + ": a point coordinate is not finite");
  if (!values.allFinite()) throw InputError(std::string(context) + ": an observed value is not finite (NaN or ±inf)");
}

void check_hyperparameters(const GpHyperparameters& h, const char* context) {
  if (h.dimension() == 0) throw InputError(std::string(context) + ": hyperparameters have no length scales (d = 0)");
  if (!h.to_vector().allFinite()) throw InputError(std::string(context) + ": a hyperparameter is not finite");
}

/// m(r)/s² for Matérn 5/2 and the factor −(dm/dr)/r = (5/3)(1 + √5 r) e^(−√5 r), which is what
/// both ∂k/∂log ℓ_d and ∂k/∂z_d need; finite at r = 0 (R&W eq. 4.17).
struct MaternTerms {
  double value;
  double slope_over_r;
};

MaternTerms matern_terms(double r2) {
  const double r = std::sqrt(r2);
  const double e = std::exp(-kSqrt5 * r);
  return {(1.0 + kSqrt5 * r + 5.0 * r2 / 3.0) * e, (5.0 / 3.0) * (1.0 + kSqrt5 * r) * e};
}

/// The scaled points Z ∘ 1/ℓ (column-major for the kernel loops).
Eigen::MatrixXd scale_points(const MatrixRM& points, const Eigen::VectorXd& inverse_length_scales) {
  return points * inverse_length_scales.asDiagonal();
}

/// Squared scaled distances between the rows of a (n × d).
Eigen::MatrixXd squared_distances(const Eigen::MatrixXd& a) {
  const Eigen::VectorXd norms = a.rowwise().squaredNorm();
  Eigen::MatrixXd r2 = (-2.0 * a * a.transpose()).colwise() + norms;
  r2.rowwise() += norms.transpose();
  // The expansion ‖a‖² + ‖b‖² − 2aᵀb can go slightly negative by rounding; r = 0 on the diagonal exactly.
  r2 = r2.cwiseMax(0.0);
  r2.diagonal().setZero();
  return r2;
}

/// Cholesky of @p k, escalating a relative diagonal jitter 1e-10 → 1e-4 (×10) if it fails.
std::pair<Eigen::LLT<Eigen::MatrixXd>, double> cholesky_with_jitter(const Eigen::MatrixXd& k, const char* context) {
  Eigen::LLT<Eigen::MatrixXd> llt(k);
  if (llt.info() == Eigen::Success) return {std::move(llt), 0.0};
  const double scale = k.diagonal().mean();
  for (double relative = kFirstJitter; relative <= kLastJitter * 1.000001; relative *= 10.0) {
    const double jitter = relative * scale;
    Eigen::MatrixXd jittered = k;
    jittered.diagonal().array() += jitter;
    llt.compute(jittered);
    if (llt.info() == Eigen::Success) {
      spdlog::debug("{}: Cholesky of the {}×{} kernel matrix needed a jitter of {:.1e} (relative {:.0e})", context,
                    k.rows(), k.rows(), jitter, relative);
      return {std::move(llt), jitter};
    }
  }
  throw Error(std::string(context) + ": the " + shape(k.rows(), k.rows()) +
              " kernel matrix is not positive-definite even with a relative jitter of 1e-4 (duplicate points "
              "with zero noise, or non-finite hyperparameters)");
}

double radical_inverse(int base, std::uint64_t index) {
  double result = 0.0;
  double factor = 1.0 / base;
  while (index > 0) {
    result += factor * static_cast<double>(index % base);
    index /= base;
    factor /= base;
  }
  return result;
}

}  // namespace

SearchBox SearchBox::cube(long dimension, double low, double high) {
  return {Eigen::VectorXd::Constant(dimension, low), Eigen::VectorXd::Constant(dimension, high)};
}

void check_box(const SearchBox& box, const char* context) {
  if (box.lower.size() == 0) throw InputError(std::string(context) + ": the search box has dimension 0");
  if (box.lower.size() != box.upper.size()) {
    throw InputError(std::string(context) + ": the box's lower bound has " + std::to_string(box.lower.size()) +
                     " entries but its upper bound " + std::to_string(box.upper.size()));
  }
  if (!box.lower.allFinite() || !box.upper.allFinite()) throw InputError(std::string(context) + ": a box bound is not finite");
  for (long j = 0; j < box.lower.size(); ++j) {
    if (!(box.lower(j) < box.upper(j))) {
      throw InputError(std::string(context) + ": box dimension " + std::to_string(j) + " has lower " +
                       std::to_string(box.lower(j)) + " ≥ upper " + std::to_string(box.upper(j)));
    }
  }
}

MatrixRM halton_points(long count, long dimension, std::uint64_t seed, std::uint64_t stream) {
  if (dimension < 1 || dimension > 32) {
    throw InputError("halton_points: dimension " + std::to_string(dimension) + " (expected 1 to 32)");
  }
  if (count < 0) throw InputError("halton_points: negative count " + std::to_string(count));
  // A random start index avoids the correlated first points of the high-prime coordinates; the
  // random shift makes every point uniformly distributed while keeping the low discrepancy.
  const std::uint64_t base_seed = derive_seed(seed, 0x4841'4C54ull);  // "HALT"
  const std::uint64_t offset = 1 + (counter_bits64(base_seed, stream, 0xFFFFFFFFu, 0) % (1ull << 20));
  MatrixRM points(count, dimension);
  for (long j = 0; j < dimension; ++j) {
    const double shift = counter_uniform(base_seed, stream, static_cast<std::uint32_t>(j), 1);
    for (long i = 0; i < count; ++i) {
      const double u = radical_inverse(kPrimes[j], offset + static_cast<std::uint64_t>(i)) + shift;
      points(i, j) = u - std::floor(u);
    }
  }
  return points;
}

MatrixRM scale_to_box(const MatrixRM& unit, const SearchBox& box) {
  MatrixRM points = unit * box.width().asDiagonal();
  points.rowwise() += box.lower.transpose();
  return points;
}

double matern52(double r) { return matern_terms(r * r).value; }

Eigen::VectorXd GpHyperparameters::to_vector() const {
  Eigen::VectorXd theta(dimension() + 2);
  theta(0) = log_signal_variance;
  theta.segment(1, dimension()) = log_length_scales;
  theta(dimension() + 1) = log_noise_variance;
  return theta;
}

GpHyperparameters GpHyperparameters::from_vector(const Eigen::VectorXd& theta) {
  if (theta.size() < 3) throw InputError("GpHyperparameters: θ has " + std::to_string(theta.size()) + " entries (expected d + 2 ≥ 3)");
  const long d = theta.size() - 2;
  return {theta(0), theta.segment(1, d), theta(d + 1)};
}

Eigen::VectorXd GpHyperparameterBounds::lower_log() const {
  Eigen::VectorXd lower(length_scale_min.size() + 2);
  lower << std::log(signal_variance_min), length_scale_min.array().log().matrix(), std::log(noise_variance_min);
  return lower;
}

Eigen::VectorXd GpHyperparameterBounds::upper_log() const {
  Eigen::VectorXd upper(length_scale_max.size() + 2);
  upper << std::log(signal_variance_max), length_scale_max.array().log().matrix(), std::log(noise_variance_max);
  return upper;
}

GpHyperparameterBounds default_hyperparameter_bounds(const SearchBox& box) {
  check_box(box, "default_hyperparameter_bounds");
  GpHyperparameterBounds bounds;
  bounds.length_scale_min = 0.01 * box.width();
  bounds.length_scale_max = 10.0 * box.width();
  return bounds;
}

GpHyperparameters default_hyperparameters(const SearchBox& box) {
  check_box(box, "default_hyperparameters");
  GpHyperparameters h;
  h.log_signal_variance = 0.0;
  h.log_length_scales = (0.2 * box.width()).array().log().matrix();
  h.log_noise_variance = std::log(1e-4);
  return h;
}

GpStandardisation GpStandardisation::of(const Eigen::VectorXd& values) {
  GpStandardisation s;
  if (values.size() == 0) return s;
  s.mean = values.mean();
  if (values.size() > 1) {
    const double sd = std::sqrt((values.array() - s.mean).square().sum() / static_cast<double>(values.size() - 1));
    if (sd > 0.0 && std::isfinite(sd)) s.scale = sd;
  }
  return s;
}

GpLogLikelihood gp_log_marginal_likelihood(const MatrixRM& points, const Eigen::VectorXd& values,
                                           const GpHyperparameters& h) {
  check_hyperparameters(h, "gp_log_marginal_likelihood");
  check_data(points, values, h.dimension(), "gp_log_marginal_likelihood");
  const long n = points.rows();
  const long d = points.cols();
  const double s2 = std::exp(h.log_signal_variance);
  const double noise = std::exp(h.log_noise_variance);
  const Eigen::VectorXd inverse_l = (-h.log_length_scales.array()).exp().matrix();
  const Eigen::MatrixXd scaled = scale_points(points, inverse_l);
  const Eigen::MatrixXd r2 = squared_distances(scaled);

  Eigen::MatrixXd k(n, n);
  Eigen::MatrixXd slope(n, n);  // s² (5/3)(1 + √5 r) e^(−√5 r)
  for (long c = 0; c < n; ++c) {
    for (long r = 0; r < n; ++r) {
      const MaternTerms t = matern_terms(r2(r, c));
      k(r, c) = s2 * t.value;
      slope(r, c) = s2 * t.slope_over_r;
    }
  }
  const Eigen::MatrixXd kf = k;
  k.diagonal().array() += noise;
  auto [llt, jitter] = cholesky_with_jitter(k, "gp_log_marginal_likelihood");
  const Eigen::VectorXd alpha = llt.solve(values);
  const double log_det = 2.0 * llt.matrixLLT().diagonal().array().log().sum();

  GpLogLikelihood out;
  out.jitter = jitter;
  out.value = -0.5 * values.dot(alpha) - 0.5 * log_det - 0.5 * static_cast<double>(n) * kLog2Pi;

  // ∂LML/∂θ_j = ½ tr(W ∂K/∂θ_j), W = ααᵀ − K⁻¹ (R&W eq. 5.9); the jitter is a constant.
  Eigen::MatrixXd w = -llt.solve(Eigen::MatrixXd::Identity(n, n));
  w.noalias() += alpha * alpha.transpose();
  out.gradient.resize(d + 2);
  out.gradient(0) = 0.5 * w.cwiseProduct(kf).sum();
  // ∂k_ik/∂log ℓ_j = slope_ik · (x̃_ij − x̃_kj)², so ½ Σ_ik A_ik (a_i − a_k)² with A = W ∘ slope,
  // a = x̃_·j, which for symmetric A is Σ_i a_i² (A1)_i − aᵀ A a.
  const Eigen::MatrixXd a = w.cwiseProduct(slope);
  const Eigen::VectorXd row_sums = a.rowwise().sum();
  const Eigen::MatrixXd a_scaled = a * scaled;
  for (long j = 0; j < d; ++j) {
    const auto x = scaled.col(j);
    out.gradient(1 + j) = x.array().square().matrix().dot(row_sums) - x.dot(a_scaled.col(j));
  }
  out.gradient(d + 1) = 0.5 * noise * w.trace();
  return out;
}

GaussianProcess::GaussianProcess(MatrixRM points, Eigen::VectorXd values, GpHyperparameters hyperparameters)
    : GaussianProcess(points, values, std::move(hyperparameters), GpStandardisation::of(values)) {}

GaussianProcess::GaussianProcess(MatrixRM points, Eigen::VectorXd values, GpHyperparameters hyperparameters,
                                 GpStandardisation standardisation)
    : points_(std::move(points)),
      values_(std::move(values)),
      hyperparameters_(std::move(hyperparameters)),
      standardisation_(standardisation) {
  check_hyperparameters(hyperparameters_, "GaussianProcess");
  check_data(points_, values_, hyperparameters_.dimension(), "GaussianProcess");
  if (!(standardisation_.scale > 0.0) || !std::isfinite(standardisation_.scale) || !std::isfinite(standardisation_.mean)) {
    throw InputError("GaussianProcess: standardisation scale " + std::to_string(standardisation_.scale) +
                     " (expected finite and > 0)");
  }
  signal_variance_ = std::exp(hyperparameters_.log_signal_variance);
  noise_variance_ = std::exp(hyperparameters_.log_noise_variance);
  inverse_length_scales_ = (-hyperparameters_.log_length_scales.array()).exp().matrix();
  scaled_points_ = scale_points(points_, inverse_length_scales_);
  factorise();
}

void GaussianProcess::factorise() {
  const long n = points_.rows();
  const Eigen::MatrixXd r2 = squared_distances(scaled_points_);
  Eigen::MatrixXd k(n, n);
  for (long c = 0; c < n; ++c) {
    for (long r = 0; r < n; ++r) k(r, c) = signal_variance_ * matern_terms(r2(r, c)).value;
  }
  k.diagonal().array() += noise_variance_;
  auto [llt, jitter] = cholesky_with_jitter(k, "GaussianProcess");
  jitter_ = jitter;
  lower_ = llt.matrixL();
  const Eigen::VectorXd y = (values_.array() - standardisation_.mean) / standardisation_.scale;
  alpha_ = llt.solve(y);
}

Eigen::VectorXd GaussianProcess::kernel_vector(const Eigen::VectorXd& scaled_z) const {
  const Eigen::VectorXd r2 = (scaled_points_.rowwise() - scaled_z.transpose()).rowwise().squaredNorm();
  Eigen::VectorXd k(r2.size());
  for (long i = 0; i < r2.size(); ++i) k(i) = signal_variance_ * matern_terms(r2(i)).value;
  return k;
}

double GaussianProcess::log_marginal_likelihood() const {
  const Eigen::VectorXd y = (values_.array() - standardisation_.mean) / standardisation_.scale;
  const double log_det = 2.0 * lower_.diagonal().array().log().sum();
  return -0.5 * y.dot(alpha_) - 0.5 * log_det - 0.5 * static_cast<double>(size()) * kLog2Pi;
}

double GaussianProcess::prior_variance() const {
  return signal_variance_ * standardisation_.scale * standardisation_.scale;
}

GpPrediction GaussianProcess::predict(const Eigen::VectorXd& z) const {
  if (z.size() != dimension()) {
    throw InputError("GaussianProcess::predict: point has " + std::to_string(z.size()) + " coordinates, expected " +
                     std::to_string(dimension()));
  }
  const Eigen::VectorXd k = kernel_vector(z.cwiseProduct(inverse_length_scales_));
  const Eigen::VectorXd v = lower_.triangularView<Eigen::Lower>().solve(k);
  const double scale = standardisation_.scale;
  return {standardisation_.mean + scale * k.dot(alpha_),
          std::max(0.0, signal_variance_ - v.squaredNorm()) * scale * scale};
}

GpPredictionGradient GaussianProcess::predict_with_gradient(const Eigen::VectorXd& z) const {
  if (z.size() != dimension()) {
    throw InputError("GaussianProcess::predict_with_gradient: point has " + std::to_string(z.size()) +
                     " coordinates, expected " + std::to_string(dimension()));
  }
  const long n = size();
  const Eigen::VectorXd scaled_z = z.cwiseProduct(inverse_length_scales_);
  const Eigen::MatrixXd delta = (-scaled_points_).rowwise() + scaled_z.transpose();  // (z − x_i)/ℓ
  Eigen::VectorXd k(n);
  Eigen::VectorXd slope(n);
  for (long i = 0; i < n; ++i) {
    const MaternTerms t = matern_terms(delta.row(i).squaredNorm());
    k(i) = signal_variance_ * t.value;
    slope(i) = signal_variance_ * t.slope_over_r;
  }
  // ∂k_i/∂z = −slope_i (z − x_i)/ℓ²: the rows of J = −diag(slope) Δ diag(1/ℓ).
  const Eigen::MatrixXd jacobian = -(slope.asDiagonal() * delta) * inverse_length_scales_.asDiagonal();
  const Eigen::VectorXd v = lower_.triangularView<Eigen::Lower>().solve(k);
  const Eigen::VectorXd kinv_k = lower_.transpose().triangularView<Eigen::Upper>().solve(v);
  const double scale = standardisation_.scale;
  GpPredictionGradient out;
  out.mean = standardisation_.mean + scale * k.dot(alpha_);
  out.mean_gradient = scale * (jacobian.transpose() * alpha_);
  const double variance = signal_variance_ - v.squaredNorm();
  if (variance > 0.0) {
    out.variance = variance * scale * scale;
    out.variance_gradient = -2.0 * scale * scale * (jacobian.transpose() * kinv_k);
  } else {
    out.variance = 0.0;
    out.variance_gradient = Eigen::VectorXd::Zero(dimension());
  }
  return out;
}

void GaussianProcess::predict_many(const MatrixRM& z, Eigen::VectorXd& mean, Eigen::VectorXd& variance) const {
  if (z.cols() != dimension()) {
    throw InputError("GaussianProcess::predict_many: points are " + shape(z.rows(), z.cols()) + ", expected " +
                     std::to_string(dimension()) + " columns");
  }
  const long n = size();
  const long m = z.rows();
  Eigen::MatrixXd k(n, m);
  for (long c = 0; c < m; ++c) {
    k.col(c) = kernel_vector(z.row(c).transpose().cwiseProduct(inverse_length_scales_));
  }
  const double scale = standardisation_.scale;
  mean = (standardisation_.mean + scale * (k.transpose() * alpha_).array()).matrix();
  lower_.triangularView<Eigen::Lower>().solveInPlace(k);
  variance = ((signal_variance_ - k.colwise().squaredNorm().transpose().array()).max(0.0) * scale * scale).matrix();
}

void GaussianProcess::add_point(const Eigen::VectorXd& z, double value) {
  if (z.size() != dimension()) {
    throw InputError("GaussianProcess::add_point: point has " + std::to_string(z.size()) + " coordinates, expected " +
                     std::to_string(dimension()));
  }
  if (!z.allFinite() || !std::isfinite(value)) throw InputError("GaussianProcess::add_point: non-finite point or value");
  const long n = size();
  const Eigen::VectorXd scaled_z = z.cwiseProduct(inverse_length_scales_);
  const Eigen::VectorXd k = kernel_vector(scaled_z);
  points_.conservativeResize(n + 1, Eigen::NoChange);
  points_.row(n) = z.transpose();
  values_.conservativeResize(n + 1);
  values_(n) = value;
  scaled_points_.conservativeResize(n + 1, Eigen::NoChange);
  scaled_points_.row(n) = scaled_z.transpose();

  // Bordered Cholesky: K' = [K k; kᵀ c] = L'L'ᵀ with L' = [L 0; lᵀ δ], l = L⁻¹k, δ² = c − lᵀl.
  const Eigen::VectorXd l = lower_.triangularView<Eigen::Lower>().solve(k);
  const double pivot = signal_variance_ + noise_variance_ + jitter_ - l.squaredNorm();
  // A pivot at rounding level of the diagonal would make the factor as ill-conditioned as a failed
  // factorisation; refactorise then, so the jitter escalation decides.
  if (!(pivot > 64.0 * std::numeric_limits<double>::epsilon() * (signal_variance_ + noise_variance_))) {
    factorise();
    return;
  }
  lower_.conservativeResize(n + 1, n + 1);
  lower_.col(n).setZero();
  lower_.row(n).head(n) = l.transpose();
  lower_(n, n) = std::sqrt(pivot);
  const Eigen::VectorXd y = (values_.array() - standardisation_.mean) / standardisation_.scale;
  alpha_ = lower_.triangularView<Eigen::Lower>().solve(y);
  lower_.transpose().triangularView<Eigen::Upper>().solveInPlace(alpha_);
}

namespace {

/// The state NLopt's callback sees: the data and the best θ met so far (robust to an L-BFGS stop
/// by round-off, which still leaves a good point behind).
struct FitProblem {
  const MatrixRM& points;
  const Eigen::VectorXd& values;
  long evaluations = 0;
  double best_value = -std::numeric_limits<double>::infinity();
  Eigen::VectorXd best_theta;
};

double fit_objective(unsigned n, const double* x, double* grad, void* data) {
  auto* problem = static_cast<FitProblem*>(data);
  const Eigen::VectorXd theta = Eigen::Map<const Eigen::VectorXd>(x, n);
  const GpLogLikelihood lml =
      gp_log_marginal_likelihood(problem->points, problem->values, GpHyperparameters::from_vector(theta));
  ++problem->evaluations;
  if (grad != nullptr) Eigen::Map<Eigen::VectorXd>(grad, n) = lml.gradient;
  if (lml.value > problem->best_value) {
    problem->best_value = lml.value;
    problem->best_theta = theta;
  }
  return lml.value;
}

}  // namespace

GpFit fit_gaussian_process(const MatrixRM& points, const Eigen::VectorXd& values, const GpFitOptions& options) {
  const GpHyperparameterBounds& b = options.bounds;
  const long d = points.cols();
  if (b.length_scale_min.size() != d || b.length_scale_max.size() != d) {
    throw InputError("fit_gaussian_process: length-scale bounds have " + std::to_string(b.length_scale_min.size()) + " and " +
                     std::to_string(b.length_scale_max.size()) + " entries, expected d = " + std::to_string(d));
  }
  const Eigen::VectorXd lower = b.lower_log();
  const Eigen::VectorXd upper = b.upper_log();
  if (!lower.allFinite() || !upper.allFinite() || !(lower.array() < upper.array()).all()) {
    throw InputError("fit_gaussian_process: hyperparameter bounds must be positive, finite and min < max");
  }
  check_data(points, values, d, "fit_gaussian_process");
  const GpStandardisation standardisation = GpStandardisation::of(values);
  const Eigen::VectorXd y = (values.array() - standardisation.mean) / standardisation.scale;

  std::vector<Eigen::VectorXd> starts;
  for (const auto& start : {options.previous, options.default_start}) {
    if (!start) continue;
    if (start->dimension() != d) {
      throw InputError("fit_gaussian_process: a start has " + std::to_string(start->dimension()) +
                       " length scales, expected d = " + std::to_string(d));
    }
    starts.push_back(start->to_vector().cwiseMax(lower).cwiseMin(upper));
  }
  if (options.quasi_random_starts > 0) {
    const MatrixRM unit = halton_points(options.quasi_random_starts, d + 2, options.seed, options.stream);
    for (long i = 0; i < unit.rows(); ++i) {
      starts.push_back(lower + unit.row(i).transpose().cwiseProduct(upper - lower));
    }
  }
  if (starts.empty()) throw InputError("fit_gaussian_process: no start (give previous, default_start or quasi-random starts)");

  FitProblem problem{points, y, 0, -std::numeric_limits<double>::infinity(), Eigen::VectorXd()};
  std::vector<double> lower_std(lower.data(), lower.data() + lower.size());
  std::vector<double> upper_std(upper.data(), upper.data() + upper.size());
  for (const Eigen::VectorXd& start : starts) {
    nlopt::opt opt(nlopt::LD_LBFGS, static_cast<unsigned>(d + 2));
    opt.set_lower_bounds(lower_std);
    opt.set_upper_bounds(upper_std);
    opt.set_max_objective(fit_objective, &problem);
    // θ is in log units, so an absolute step of 1e-6 is a relative change of 1e-6 in s², ℓ, σ_n².
    opt.set_xtol_abs(1e-6);
    opt.set_ftol_abs(1e-9);
    opt.set_maxeval(static_cast<int>(options.max_evaluations_per_start));
    std::vector<double> x(start.data(), start.data() + start.size());
    double value = 0.0;
    try {
      opt.optimize(x, value);
    } catch (const nlopt::roundoff_limited&) {
      // L-BFGS stopped because the line search hit rounding noise: the best θ met is kept below.
    } catch (const std::runtime_error&) {
      // NLopt's generic failure (e.g. a line search that cannot progress at a bound): same.
    }
  }
  if (problem.best_theta.size() == 0) {
    throw Error("fit_gaussian_process: no start gave a finite log marginal likelihood for " + std::to_string(points.rows()) +
                " points (non-finite data or a kernel matrix that cannot be factorised)");
  }
  const GpHyperparameters best = GpHyperparameters::from_vector(problem.best_theta);
  GaussianProcess gp(points, values, best, standardisation);
  return {std::move(gp), problem.best_value, problem.evaluations, static_cast<long>(starts.size())};
}

}  // namespace cardiobo

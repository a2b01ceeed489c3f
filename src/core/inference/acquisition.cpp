#include "cardiobo/inference/acquisition.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlopt.hpp>
#include <numeric>
#include <string>
#include <vector>

#include "cardiobo/support/error.hpp"

namespace cardiobo {

namespace {

const double kHalfLog2Pi = 0.5 * std::log(2.0 * 3.14159265358979323846);
const double kInvSqrt2 = 1.0 / std::sqrt(2.0);
/// Below u = −10 the direct h(u) = φ(u) + uΦ(u) would lose too much to cancellation: h ≈ φ/u², so
/// φ's relative error ε·u²/2 (from rounding its argument) is amplified by u², ε·u⁴/2 ≈ 6e-13 at
/// u = −10, and it underflows below u ≈ −38. The asymptotic series is accurate there.
constexpr double kAsymptoticBelow = -10.0;
/// Terms of the series: at x = 10 the 23rd, 45!!/x⁴⁶, is below 1e-17 relative.
constexpr int kSeriesTerms = 22;

double normal_pdf(double u) { return std::exp(-0.5 * u * u - kHalfLog2Pi); }
double normal_cdf(double u) { return 0.5 * std::erfc(-u * kInvSqrt2); }

/// x² g(x), g(x) = 1 − x M(x) with M the Mills ratio (1 − Φ(x))/φ(x): the asymptotic series
/// 1 − 3t + 15t² − 105t³ + … (t = 1/x²; Abramowitz & Stegun 26.2.12), in Horner form. The series
/// diverges, but its terms shrink until k ≈ x²/2, far beyond kSeriesTerms for x ≥ 10.
double scaled_mills_complement(double x) {
  const double t = 1.0 / (x * x);
  double s = 1.0;
  for (int k = 2 * kSeriesTerms - 1; k >= 3; k -= 2) s = 1.0 - k * t * s;
  return s;
}

bool is_duplicate(const Eigen::VectorXd& z, const MatrixRM& avoid, const Eigen::VectorXd& inverse_width, double tolerance) {
  for (long i = 0; i < avoid.rows(); ++i) {
    if (((z - avoid.row(i).transpose()).cwiseProduct(inverse_width)).cwiseAbs().maxCoeff() < tolerance) return true;
  }
  return false;
}

struct LocalProblem {
  const ExpectedImprovement& acquisition;
  long evaluations = 0;
};

double local_objective(unsigned n, const double* x, double* grad, void* data) {
  auto* problem = static_cast<LocalProblem*>(data);
  const Eigen::VectorXd z = Eigen::Map<const Eigen::VectorXd>(x, n);
  ++problem->evaluations;
  if (grad == nullptr) return problem->acquisition.log_value(z);
  Eigen::VectorXd gradient;
  const double value = problem->acquisition.log_value(z, gradient);
  Eigen::Map<Eigen::VectorXd>(grad, n) = gradient;
  return value;
}

}  // namespace

AcquisitionKind parse_acquisition_kind(const std::string& name) {
  if (name == "ei") return AcquisitionKind::Ei;
  if (name == "ei-iso") return AcquisitionKind::EiIsotropic;
  if (name == "ei-post1") return AcquisitionKind::EiPost1;
  if (name == "ei-postK") return AcquisitionKind::EiPostK;
  throw InputError("acquisition: unknown kind '" + name + "' (expected ei, ei-iso, ei-post1 or ei-postK)");
}

std::string acquisition_kind_name(AcquisitionKind kind) {
  switch (kind) {
    case AcquisitionKind::Ei: return "ei";
    case AcquisitionKind::EiIsotropic: return "ei-iso";
    case AcquisitionKind::EiPost1: return "ei-post1";
    case AcquisitionKind::EiPostK: return "ei-postK";
  }
  return "unknown";
}

double expected_improvement(double mean, double sd, double target) {
  const double u = (mean - target) / sd;
  return (mean - target) * normal_cdf(u) + sd * normal_pdf(u);
}

double log_h(double u) {
  if (u > kAsymptoticBelow) return std::log(normal_pdf(u) + u * normal_cdf(u));
  // h(u) = φ(u) g(−u) for u < 0, and φ(u) g(x) = φ(x) x⁻² (x² g(x)).
  const double x = -u;
  return -0.5 * u * u - kHalfLog2Pi - 2.0 * std::log(x) + std::log(scaled_mills_complement(x));
}

double log_h_derivative(double u) {
  if (u > kAsymptoticBelow) return normal_cdf(u) / (normal_pdf(u) + u * normal_cdf(u));
  // Φ(u)/h(u) = M(x)/g(x) with M = (1 − g)/x, x = −u.
  const double x = -u;
  const double g = scaled_mills_complement(x) / (x * x);
  return (1.0 - g) / (x * g);
}

double log_expected_improvement(double mean, double sd, double target) {
  return std::log(sd) + log_h((mean - target) / sd);
}

ExpectedImprovement::ExpectedImprovement(const GaussianProcess& gp, double incumbent, const AcquisitionOptions& options)
    : gp_(gp), incumbent_(incumbent), kind_(options.kind), xi_(options.xi), prior_(options.prior) {
  if (!std::isfinite(incumbent)) throw InputError("ExpectedImprovement: the incumbent f⁺ is not finite");
  if (!std::isfinite(xi_) || xi_ < 0.0) throw InputError("ExpectedImprovement: ξ = " + std::to_string(xi_) + " (expected ≥ 0)");
  switch (kind_) {
    case AcquisitionKind::Ei:
      prior_.reset();
      break;
    case AcquisitionKind::EiIsotropic:
      prior_ = std::make_shared<const GaussianMixtureDensity>(isotropic_prior(gp.dimension()));
      break;
    case AcquisitionKind::EiPost1:
    case AcquisitionKind::EiPostK:
      if (!prior_) {
        throw InputError("ExpectedImprovement: acquisition " + acquisition_kind_name(kind_) +
                         " needs a latent prior (Post-1 or Post-K mixture) and none was given");
      }
      if (prior_->dimension() != gp.dimension()) {
        throw InputError("ExpectedImprovement: the prior has dimension " + std::to_string(prior_->dimension()) +
                         " but the GP's inputs have " + std::to_string(gp.dimension()));
      }
      break;
  }
}

double ExpectedImprovement::penalty(const Eigen::VectorXd& z) const { return prior_->prior_penalty(z); }

Eigen::VectorXd ExpectedImprovement::penalty_gradient(const Eigen::VectorXd& z) const {
  return prior_->prior_penalty_gradient(z);
}

double ExpectedImprovement::target(const Eigen::VectorXd& z) const {
  // `ei`: ε = ξ|f⁺| raises the bar for any sign of f⁺ and equals the authors' τ = f⁺(1 − ξ) for the
  // misfit objective f ≤ 0. Prior kinds: ε(z) = −f⁺ Σ_i w_i (z − μ_i)ᵀΣ_i⁻¹(z − μ_i) (paper §3.2).
  if (!prior_) return incumbent_ + xi_ * std::abs(incumbent_);
  return incumbent_ - incumbent_ * penalty(z);
}

Eigen::VectorXd ExpectedImprovement::target_gradient(const Eigen::VectorXd& z) const {
  if (!prior_) return Eigen::VectorXd::Zero(z.size());
  return -incumbent_ * penalty_gradient(z);
}

double ExpectedImprovement::variance_floor() const { return 1e-12 * gp_.prior_variance(); }

double ExpectedImprovement::log_value(const Eigen::VectorXd& z) const {
  const GpPrediction p = gp_.predict(z);
  return log_expected_improvement(p.mean, std::sqrt(std::max(p.variance, variance_floor())), target(z));
}

double ExpectedImprovement::log_value(const Eigen::VectorXd& z, Eigen::VectorXd& gradient) const {
  const GpPredictionGradient p = gp_.predict_with_gradient(z);
  Eigen::VectorXd variance_gradient = p.variance_gradient;
  double variance = p.variance;
  if (variance < variance_floor()) {
    variance = variance_floor();
    variance_gradient.setZero();
  }
  const double sd = std::sqrt(variance);
  const double tau = target(z);
  const double u = (p.mean - tau) / sd;
  // log EI = log σ + log h(u): ∇ = ∇σ/σ + (log h)'(u) ∇u, ∇u = (∇μ − ∇τ)/σ − u ∇σ/σ, ∇σ = ∇σ²/(2σ).
  const Eigen::VectorXd sd_gradient_over_sd = variance_gradient / (2.0 * variance);
  const Eigen::VectorXd u_gradient = (p.mean_gradient - target_gradient(z)) / sd - u * sd_gradient_over_sd;
  gradient = sd_gradient_over_sd + log_h_derivative(u) * u_gradient;
  return std::log(sd) + log_h(u);
}

Eigen::VectorXd ExpectedImprovement::log_values(const MatrixRM& z) const {
  Eigen::VectorXd mean, variance;
  gp_.predict_many(z, mean, variance);
  Eigen::VectorXd out(z.rows());
  for (long i = 0; i < z.rows(); ++i) {
    const Eigen::VectorXd point = z.row(i).transpose();
    out(i) = log_expected_improvement(mean(i), std::sqrt(std::max(variance(i), variance_floor())), target(point));
  }
  return out;
}

AcquisitionMaximum maximise_acquisition(const ExpectedImprovement& acquisition, const SearchBox& box,
                                        const MatrixRM& avoid, const AcquisitionOptions& options, std::uint64_t seed,
                                        std::uint64_t stream) {
  check_box(box, "maximise_acquisition");
  const long d = box.dimension();
  if (d != acquisition.gp().dimension()) {
    throw InputError("maximise_acquisition: the box has dimension " + std::to_string(d) + " but the GP " +
                     std::to_string(acquisition.gp().dimension()));
  }
  if (avoid.rows() > 0 && avoid.cols() != d) {
    throw InputError("maximise_acquisition: the points to avoid have " + std::to_string(avoid.cols()) +
                     " columns, expected " + std::to_string(d));
  }
  if (options.candidates < 1 || options.local_starts < 0 || options.max_local_evaluations < 1) {
    throw InputError("maximise_acquisition: need candidates ≥ 1, local_starts ≥ 0 and max_local_evaluations ≥ 1");
  }
  const Eigen::VectorXd inverse_width = box.width().cwiseInverse();
  const MatrixRM candidates = scale_to_box(halton_points(options.candidates, d, seed, stream), box);
  const Eigen::VectorXd values = acquisition.log_values(candidates);
  AcquisitionMaximum best;
  best.log_value = -std::numeric_limits<double>::infinity();
  best.evaluations = candidates.rows();

  std::vector<long> order(static_cast<size_t>(candidates.rows()));
  std::iota(order.begin(), order.end(), 0L);
  std::stable_sort(order.begin(), order.end(), [&](long a, long b) { return values(a) > values(b); });
  std::vector<Eigen::VectorXd> starts;
  for (long index : order) {
    if (static_cast<long>(starts.size()) >= std::max(1L, options.local_starts)) break;
    const Eigen::VectorXd z = candidates.row(index).transpose();
    if (is_duplicate(z, avoid, inverse_width, options.duplicate_tolerance)) continue;
    if (best.point.size() == 0) {
      best.point = z;
      best.log_value = values(index);
    }
    starts.push_back(z);
  }
  if (starts.empty()) {
    throw Error("maximise_acquisition: all " + std::to_string(candidates.rows()) +
                " candidates duplicate an evaluated or pending point (box too small for the tolerance?)");
  }
  if (options.local_starts == 0) return best;

  std::vector<double> lower(box.lower.data(), box.lower.data() + d);
  std::vector<double> upper(box.upper.data(), box.upper.data() + d);
  std::vector<double> xtol(static_cast<size_t>(d));
  for (long j = 0; j < d; ++j) xtol[static_cast<size_t>(j)] = 1e-9 * (box.upper(j) - box.lower(j));
  for (const Eigen::VectorXd& start : starts) {
    LocalProblem problem{acquisition};
    nlopt::opt opt(nlopt::LD_LBFGS, static_cast<unsigned>(d));
    opt.set_lower_bounds(lower);
    opt.set_upper_bounds(upper);
    opt.set_max_objective(local_objective, &problem);
    opt.set_xtol_abs(xtol);
    opt.set_ftol_abs(1e-12);
    opt.set_maxeval(static_cast<int>(options.max_local_evaluations));
    std::vector<double> x(start.data(), start.data() + d);
    double value = -std::numeric_limits<double>::infinity();
    try {
      opt.optimize(x, value);
    } catch (const nlopt::roundoff_limited&) {
      // NLopt leaves the last point in x; it is re-evaluated below.
    } catch (const std::runtime_error&) {
      // NLopt's generic failure: same.
    }
    best.evaluations += problem.evaluations;
    Eigen::VectorXd z = Eigen::Map<const Eigen::VectorXd>(x.data(), d);
    z = z.cwiseMax(box.lower).cwiseMin(box.upper);
    const double refined = acquisition.log_value(z);
    if (refined > best.log_value && !is_duplicate(z, avoid, inverse_width, options.duplicate_tolerance)) {
      best.point = z;
      best.log_value = refined;
      best.refined = true;
    }
  }
  return best;
}

}  // namespace cardiobo

// The composite objective's PCA-GP model (include/cardiobo/inference/composite_model.hpp) on a hand-made
// problem whose output is linear in z, so every answer is known.

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "cardiobo/inference/composite_model.hpp"
#include "cardiobo/support/error.hpp"

namespace cardiobo {
namespace {

struct LinearProblem {
  MatrixRM a;           ///< m × 2
  Eigen::VectorXd b;    ///< m
  Eigen::Vector2d best;  ///< z*, where h(z*) = y*
  Eigen::VectorXd output(const Eigen::VectorXd& z) const { return a * z + b; }
  Eigen::VectorXd target() const { return output(best); }
  double misfit(const Eigen::VectorXd& z) const { return -(target() - output(z)).squaredNorm(); }
};

LinearProblem linear_problem() {
  std::mt19937_64 rng(2019);
  std::normal_distribution<double> normal;
  LinearProblem p;
  p.a.resize(40, 2);
  p.b.resize(40);
  for (long i = 0; i < 40; ++i) {
    p.a(i, 0) = normal(rng);
    p.a(i, 1) = 0.5 * normal(rng);
    p.b(i) = normal(rng);
  }
  p.best = Eigen::Vector2d(1.0, -0.5);
  return p;
}

struct Fitted {
  LinearProblem problem;
  SearchBox box = SearchBox::cube(2, -4.0, 4.0);
  MatrixRM points;
  Eigen::VectorXd values;
};

Fitted evaluated(long n) {
  Fitted f;
  f.problem = linear_problem();
  f.points = scale_to_box(halton_points(n, 2, 7, 0), f.box);
  f.values.resize(n);
  return f;
}

MatrixRM outputs_of(const Fitted& f) {
  MatrixRM outputs(f.points.rows(), f.problem.b.size());
  for (long i = 0; i < f.points.rows(); ++i) outputs.row(i) = f.problem.output(f.points.row(i).transpose()).transpose();
  return outputs;
}

TEST(CompositeModel, RecoversAnOutputLinearInZ) {
  const Fitted f = evaluated(25);
  CompositeModelOptions options;
  const CompositeModel model(f.points, outputs_of(f), f.problem.target(), f.box, options);
  // Centred, a linear map of a 2-D z spans two directions.
  EXPECT_EQ(model.components(), 2);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> inside(-3.5, 3.5);
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::Vector2d z(inside(rng), inside(rng));
    const Eigen::VectorXd truth = f.problem.output(z);
    EXPECT_LT((model.mean_output(z) - truth).norm(), 1e-2 * truth.norm()) << z.transpose();
  }
  // At an evaluated point the GPs interpolate, so E[f] is the misfit there.
  const Eigen::VectorXd z0 = f.points.row(3).transpose();
  EXPECT_NEAR(model.mean_misfit(z0), f.problem.misfit(z0), 1e-4 * std::abs(f.problem.misfit(z0)));
}

TEST(CompositeModel, SampleAverageEiMatchesAMonteCarloEstimate) {
  // Few points, so the GPs are uncertain and EI is not a point mass.
  const Fitted f = evaluated(6);
  CompositeModelOptions options;
  options.ei_samples = 4096;
  const CompositeModel model(f.points, outputs_of(f), f.problem.target(), f.box, options);
  double incumbent = -INFINITY;
  for (long i = 0; i < f.points.rows(); ++i) incumbent = std::max(incumbent, f.problem.misfit(f.points.row(i).transpose()));
  long positive = 0;
  for (const Eigen::Vector2d& z : {Eigen::Vector2d(0.8, -0.3), Eigen::Vector2d(-2.0, 2.5), Eigen::Vector2d(3.0, 1.0)}) {
    const double average = model.expected_improvement(z, incumbent);
    const double monte_carlo = model.expected_improvement_monte_carlo(z, incumbent, 200000, 99);
    // Two estimates of one expectation: 4096 and 200 000 samples.
    EXPECT_NEAR(average, monte_carlo, 0.06 * monte_carlo + 1e-9 * std::abs(incumbent)) << z.transpose();
    positive += average > 0.0 ? 1 : 0;
  }
  EXPECT_GT(positive, 0);
}

TEST(CompositeModel, ItsEiLeadsToTheTargetAndAvoidsEvaluatedPoints) {
  const Fitted f = evaluated(25);
  const CompositeModel model(f.points, outputs_of(f), f.problem.target(), f.box, CompositeModelOptions{});
  double incumbent = -INFINITY;
  for (long i = 0; i < f.points.rows(); ++i) incumbent = std::max(incumbent, f.problem.misfit(f.points.row(i).transpose()));
  const Eigen::VectorXd z = maximise_composite_ei(model, incumbent, f.box, f.points, 500, 5, 3, 0);
  EXPECT_LT((z - f.problem.best).norm(), 0.1) << z.transpose();
  for (long i = 0; i < f.points.rows(); ++i) EXPECT_GT((f.points.row(i).transpose() - z).norm(), 1e-6);
}

TEST(CompositeModel, RefusesBadInput) {
  const Fitted f = evaluated(5);
  const MatrixRM outputs = outputs_of(f);
  EXPECT_THROW(CompositeModel(f.points.topRows(1), outputs.topRows(1), f.problem.target(), f.box, {}), InputError);
  EXPECT_THROW(CompositeModel(f.points, outputs, Eigen::VectorXd::Zero(3), f.box, {}), InputError);
  const MatrixRM constant = MatrixRM::Ones(5, 40);
  EXPECT_THROW(CompositeModel(f.points, constant, f.problem.target(), f.box, {}), InputError);
}

}  // namespace
}  // namespace cardiobo

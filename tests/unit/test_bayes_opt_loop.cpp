// Tests of the loop mechanics of include/cardiobo/inference/bayes_opt.hpp (the optimisation quality is in
// tests/regression/test_bayes_opt.cpp): the order initial design → GP rounds, batch sizes at the
// end of the budget, determinism per seed, resuming from a saved state (bit-identical trace, as
// docs/bayes-opt.md requires), the prior sampler (moments against the mixture), and refusal of bad
// input with messages that name the problem. The loop is tests/support's bayes_opt_loop.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "bayes_opt_functions.hpp"
#include "test_support.hpp"
#include "cardiobo/inference/bayes_opt.hpp"
#include "cardiobo/inference/estimate.hpp"
#include "cardiobo/support/error.hpp"

namespace cardiobo {
namespace {

Eigen::VectorXd negative_branin(const MatrixRM& points) {
  Eigen::VectorXd f(points.rows());
  for (long i = 0; i < points.rows(); ++i) f(i) = -test::branin(points.row(i).transpose());
  return f;
}

BayesOptOptions branin_options(long budget, long batch_size, std::uint64_t seed) {
  BayesOptOptions options;
  options.box = {Eigen::Vector2d(-5.0, 0.0), Eigen::Vector2d(10.0, 15.0)};
  options.initial_points = 5;
  options.budget = budget;
  options.batch_size = batch_size;
  options.seed = seed;
  std::printf("[ seed     ] %llu\n", static_cast<unsigned long long>(seed));
  return options;
}

TEST(BayesOptLoop, ProposesTheDesignThenBatchesThatFitTheBudget) {
  const BayesOptOptions options = branin_options(12, 3, 21);
  BayesOptState state;
  std::vector<long> batches;
  for (BayesOptProposal p = propose(state, options); p.points.rows() > 0; p = propose(state, options)) {
    batches.push_back(p.points.rows());
    EXPECT_EQ(std::isnan(p.hyperparameters(0)), state.iterations == 0);
    for (long i = 0; i < p.points.rows(); ++i) {
      EXPECT_TRUE((p.points.row(i).transpose().array() >= options.box.lower.array()).all());
      EXPECT_TRUE((p.points.row(i).transpose().array() <= options.box.upper.array()).all());
    }
    observe(state, p, negative_branin(p.points));
  }
  EXPECT_EQ(batches, (std::vector<long>{5, 3, 3, 1}));
  EXPECT_EQ(state.evaluations(), 12);
  EXPECT_EQ(state.iterations, 4);
  EXPECT_EQ(state.point_iteration, (std::vector<long>{0, 0, 0, 0, 0, 1, 1, 1, 2, 2, 2, 3}));
  EXPECT_EQ(state.hyperparameters.rows(), 4);
  EXPECT_EQ(state.hyperparameters.cols(), 4);
  // No two evaluated points coincide (the Kriging believer spreads a batch; duplicates are rejected).
  for (long i = 0; i < state.evaluations(); ++i) {
    for (long j = 0; j < i; ++j) EXPECT_GT((state.points.row(i) - state.points.row(j)).norm(), 1e-6) << i << ", " << j;
  }
}

TEST(BayesOptLoop, IsDeterministicAndResumesBitForBit) {
  const BayesOptOptions options = branin_options(21, 2, 7);
  BayesOptState checkpoint;
  const BayesOptState full = test::bayes_opt_loop(negative_branin, options, {}, [&](const BayesOptState& s) {
    if (s.iterations == 4) checkpoint = s;
  });
  EXPECT_TRUE(same_trace(full, test::bayes_opt_loop(negative_branin, options)));
  ASSERT_EQ(checkpoint.iterations, 4);
  EXPECT_TRUE(same_trace(full, test::bayes_opt_loop(negative_branin, options, checkpoint)));
  // Another seed gives another trace.
  EXPECT_FALSE(same_trace(full, test::bayes_opt_loop(negative_branin, branin_options(21, 2, 8))));
}

TEST(BayesOptLoop, ARunsStateAndItsReportHoldTheSameRun) {
  // estimate's checkpoint holds the BO state, its replay the estimator's report: each rebuilt from
  // the other is the same run, bit for bit (initial design and GP rounds, a short last batch).
  const BayesOptState state = test::bayes_opt_loop(negative_branin, branin_options(12, 3, 21));
  const EstimatorReport report = bayes_opt_report_of(state, 12);
  ASSERT_EQ(report.evaluations(), 12);
  EXPECT_EQ(report.stage, state.point_iteration);
  EXPECT_TRUE(same_trace(bayes_opt_state_of(report, 2), state));
  EstimatorReport short_record = report;
  short_record.proposal_hyperparameters.pop_back();
  EXPECT_THROW(bayes_opt_state_of(short_record, 2), InputError);
}

TEST(BayesOptLoop, GpFitSettingsReachTheFit) {
  // A noise floor of 1e-2 (standardised units) holds in every fit; with the default floor of 1e-6
  // the deterministic Branin drives σ_n² below 1e-2 at least once.
  const auto noise_of = [](const BayesOptOptions& options) {
    const BayesOptState state = test::bayes_opt_loop(negative_branin, options);
    return Eigen::VectorXd(state.hyperparameters.col(state.hyperparameters.cols() - 1).array().exp());
  };
  BayesOptOptions floored = branin_options(20, 1, 5);
  floored.noise_variance_min = 1e-2;
  floored.full_refit_every = 1;
  floored.hyperparameter_random_starts = 8;
  const Eigen::VectorXd with_floor = noise_of(floored).tail(15);
  EXPECT_GE(with_floor.minCoeff(), 1e-2 * (1.0 - 1e-9));
  const Eigen::VectorXd without = noise_of(branin_options(20, 1, 5)).tail(15);
  EXPECT_LT(without.minCoeff(), 1e-2);
  // Settings change the fits, hence the trace.
  EXPECT_FALSE(same_trace(test::bayes_opt_loop(negative_branin, floored),
                          test::bayes_opt_loop(negative_branin, branin_options(20, 1, 5))));
}

TEST(BayesOptLoop, PriorSamplerMatchesTheMixtureMomentsAndStaysInTheBox) {
  GaussianMixture mixture;
  mixture.weights = {0.25, 0.75};
  mixture.means = {Eigen::Vector2d(-1.0, 0.5), Eigen::Vector2d(1.0, -0.5)};
  Eigen::Matrix2d a, b;
  a << 0.2, 0.05, 0.05, 0.1;
  b << 0.3, -0.1, -0.1, 0.25;
  mixture.covariances = {a, b};
  const SearchBox box = SearchBox::cube(2, -4.0, 4.0);  // > 6σ from every mean: no clamping in practice
  const InitialDesignSampler sampler = prior_sampler(mixture, box);
  const long n = 20000;
  const MatrixRM z = sampler(n, 17);
  EXPECT_EQ(z, sampler(n, 17));
  const Eigen::Vector2d mean = z.colwise().mean().transpose();
  const Eigen::Vector2d expected = 0.25 * mixture.means[0] + 0.75 * mixture.means[1];
  // Mixture variance per coordinate ≤ 1.05 (within-component + between-means): 5 standard errors.
  EXPECT_LE((mean - expected).cwiseAbs().maxCoeff(), 5.0 * std::sqrt(1.05 / n));
  // A narrow box forces the redraw-then-clamp path; every point stays inside.
  const MatrixRM clamped = prior_sampler(mixture, SearchBox::cube(2, 3.0, 3.5))(50, 1);
  EXPECT_GE(clamped.minCoeff(), 3.0);
  EXPECT_LE(clamped.maxCoeff(), 3.5);
}

TEST(BayesOptInput, RefusesBadInputWithClearMessages) {
  BayesOptOptions options = branin_options(4, 1, 0);
  EXPECT_NE(test::message_of<InputError>([&] { test::bayes_opt_loop(negative_branin, options); }).find("smaller than the initial design"), std::string::npos);
  options.budget = 10;
  // NaN from the objective.
  const std::string nan = test::message_of<InputError>([&] {
    test::bayes_opt_loop([](const MatrixRM& p) { return Eigen::VectorXd::Constant(p.rows(), std::nan("")); }, options);
  });
  EXPECT_NE(nan.find("not finite"), std::string::npos) << nan;
  // Wrong number of values.
  const std::string count = test::message_of<InputError>([&] {
    test::bayes_opt_loop([](const MatrixRM& p) { return Eigen::VectorXd::Zero(p.rows() + 1).eval(); }, options);
  });
  EXPECT_NE(count.find("values for"), std::string::npos) << count;
  // A sampler of the wrong dimension.
  BayesOptOptions sampler_options = options;
  sampler_options.initial_sampler = [](long count, std::uint64_t) { return MatrixRM::Zero(count, 3).eval(); };
  EXPECT_NE(test::message_of<InputError>([&] { test::bayes_opt_loop(negative_branin, sampler_options); }).find("initial-design sampler"), std::string::npos);
  // A state of another dimension.
  BayesOptState state;
  state.points = MatrixRM::Zero(6, 3);
  state.values = Eigen::VectorXd::Zero(6);
  state.point_iteration.assign(6, 0);
  state.hyperparameters = MatrixRM::Zero(1, 5);
  state.iterations = 1;
  EXPECT_NE(test::message_of<InputError>([&] { propose(state, options); }).find("points for"), std::string::npos);
  // A prior-informed acquisition without its prior, or with a prior of another dimension.
  BayesOptOptions post1 = options;
  post1.acquisition.kind = AcquisitionKind::EiPost1;
  EXPECT_NE(test::message_of<InputError>([&] { test::bayes_opt_loop(negative_branin, post1); }).find("needs a latent prior"), std::string::npos);
  post1.acquisition.prior = std::make_shared<const GaussianMixtureDensity>(isotropic_prior(3));
  EXPECT_NE(test::message_of<InputError>([&] { test::bayes_opt_loop(negative_branin, post1); }).find("dimension"), std::string::npos);
  options.batch_size = 0;
  EXPECT_THROW(test::bayes_opt_loop(negative_branin, options), InputError);
}

TEST(BayesOptLoop, RunsEveryPriorInformedVariant) {
  // The cardiac objective f = −misfit ≤ 0 in a [−4, 4]² latent box, for each acquisition.
  const auto misfit = [](const MatrixRM& p) {
    Eigen::VectorXd f(p.rows());
    for (long i = 0; i < p.rows(); ++i) f(i) = -((p.row(i).array() - 0.7).square().sum() + 0.1);
    return f;
  };
  for (const char* kind : {"ei", "ei-iso", "ei-post1", "ei-postK"}) {
    BayesOptOptions options;
    options.box = SearchBox::cube(2, -4.0, 4.0);
    options.budget = 20;
    options.seed = 2;
    options.acquisition.kind = parse_acquisition_kind(kind);
    options.acquisition.prior = std::make_shared<const GaussianMixtureDensity>(isotropic_prior(2));
    options.initial_sampler = prior_sampler(isotropic_prior(2), options.box);
    const BayesOptState state = test::bayes_opt_loop(misfit, options);
    const double best = state.values.maxCoeff();
    std::printf("[ %-8s ] best misfit %.5f after %ld evaluations\n", kind, -best, state.evaluations());
    // The bowl's minimum 0.1 is found to within 0.05 in 20 evaluations by every variant.
    EXPECT_LT(-best, 0.15) << kind;
  }
}

}  // namespace
}  // namespace cardiobo

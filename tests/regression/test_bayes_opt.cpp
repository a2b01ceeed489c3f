// Optimisation quality of the Bayesian-optimisation loop (include/cardiobo/inference/bayes_opt.hpp) on the
// standard test functions (docs/bayes-opt.md): Branin–Hoo (minimum 0.397887) and Hartmann-6
// (minimum −3.32237), medians over 10 seeds, q = 1 and q = 4 (Kriging believer). The figures
// these tests print are recorded in docs/bayes-opt.md ("Measured quality").

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <vector>

#include "bayes_opt_functions.hpp"
#include "cardiobo/inference/bayes_opt.hpp"
#include "cardiobo/study/stats.hpp"

namespace cardiobo {
namespace {

constexpr int kSeeds = 10;

struct RunSummary {
  double best = 0.0;               ///< best g (the minimised function) after the budget
  long evaluations_to_target = 0;  ///< first evaluation (1-based) with g < target; budget + 1 if never
};

struct Study {
  std::vector<RunSummary> runs;
  double seconds = 0.0;
};

/// Runs 10 seeds within @p budget; with @p stop_at_target a run ends at its first value below
/// @p target (the test drives propose/observe itself), which is all the batch check needs.
Study study(const std::function<double(const Eigen::VectorXd&)>& g, const SearchBox& box, long initial_points,
            long budget, long batch_size, double target, bool stop_at_target) {
  Study out;
  const auto start = std::chrono::steady_clock::now();
  for (int seed = 0; seed < kSeeds; ++seed) {
    BayesOptOptions options;
    options.box = box;
    options.initial_points = initial_points;
    options.budget = budget;
    options.batch_size = batch_size;
    options.seed = static_cast<std::uint64_t>(seed);
    RunSummary summary{std::numeric_limits<double>::infinity(), budget + 1};
    BayesOptState state;
    while (state.evaluations() < budget && !(stop_at_target && summary.best < target)) {
      const BayesOptProposal proposal = propose(state, options);
      Eigen::VectorXd f(proposal.points.rows());
      for (long i = 0; i < f.size(); ++i) {
        const double value = g(proposal.points.row(i).transpose());
        f(i) = -value;  // BO maximises f = −g
        if (value < target && summary.evaluations_to_target > budget) summary.evaluations_to_target = state.evaluations() + i + 1;
        summary.best = std::min(summary.best, value);
      }
      observe(state, proposal, f);
    }
    out.runs.push_back(summary);
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

/// The median of 10 values: the mean of the 5th and 6th smallest.
template <typename Get>
double median(const Study& s, Get get) {
  std::vector<double> v;
  for (const RunSummary& r : s.runs) v.push_back(static_cast<double>(get(r)));
  std::sort(v.begin(), v.end());
  return 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

void report(const char* name, long batch_size, long budget, const Study& s) {
  std::printf("[ %-8s ] q = %ld, budget %ld: median best %.6f, median evaluations to target %.1f, %.1f s for %d seeds; "
              "evaluations to target:",
              name, batch_size, budget, median(s, [](const RunSummary& r) { return r.best; }),
              median(s, [](const RunSummary& r) { return r.evaluations_to_target; }), s.seconds, kSeeds);
  for (const RunSummary& r : s.runs) std::printf(" %ld", r.evaluations_to_target);
  std::printf("\n");
}

/// Runs q = 1 within @p budget, then q = 4 (until each run reaches @p target, at most 1.5·budget),
/// and checks that q = 4 does not need more than 1.5× the evaluations q = 1 needs. The runs are
/// chaotic in the last bits (an -O2 or a sanitizer build takes other paths), so a comparison of
/// two medians of ten moves with the build; the claim is tested on the ten seeds as pairs
/// instead: Wilcoxon's signed-rank test of needs(q = 4) against 1.5 · needs(q = 1), failing when
/// q = 4 is worse at p < 0.05 (docs/bayes-opt.md).
void check_quality(const char* name, const std::function<double(const Eigen::VectorXd&)>& g, const SearchBox& box,
                   long initial_points, long budget, double target) {
  const auto needs = [](const RunSummary& r) { return r.evaluations_to_target; };
  const auto best = [](const RunSummary& r) { return r.best; };
  const Study sequential = study(g, box, initial_points, budget, 1, target, false);
  report(name, 1, budget, sequential);
  EXPECT_LT(median(sequential, best), target);
  const double sequential_needs = median(sequential, needs);
  ASSERT_LE(sequential_needs, static_cast<double>(budget)) << "q = 1 does not reach the target within the budget";
  const Study batch = study(g, box, initial_points, budget * 3 / 2, 4, target, true);
  report(name, 4, budget * 3 / 2, batch);
  std::vector<double> batch_needs, allowed;
  for (int seed = 0; seed < kSeeds; ++seed) {
    batch_needs.push_back(static_cast<double>(batch.runs[static_cast<size_t>(seed)].evaluations_to_target));
    allowed.push_back(1.5 * static_cast<double>(sequential.runs[static_cast<size_t>(seed)].evaluations_to_target));
  }
  const PairedTest worse = wilcoxon_signed_rank(batch_needs, allowed);
  const double max_rank_sum = 0.5 * static_cast<double>(worse.pairs * (worse.pairs + 1));
  std::printf("[ %-8s ] q = 4 against 1.5 × q = 1, paired by seed: W+ = %.1f of %.0f, p = %.3f (median ratio %.2f)\n",
              name, worse.statistic, max_rank_sum, worse.p_value, median(batch, needs) / sequential_needs);
  EXPECT_FALSE(worse.p_value < 0.05 && worse.statistic > 0.5 * max_rank_sum)
      << "q = 4 needs more than 1.5× the evaluations of q = 1 (W+ = " << worse.statistic << ", p = " << worse.p_value << ")";
}

TEST(BayesOptQuality, BraninReachesBelow0p41Within40Evaluations) {
  check_quality("branin", test::branin, {Eigen::Vector2d(-5.0, 0.0), Eigen::Vector2d(10.0, 15.0)}, 5, 40, 0.41);
}

TEST(BayesOptQuality, Hartmann6ReachesBelowMinus3Within120Evaluations) {
  check_quality("hartmann", test::hartmann6, SearchBox::cube(6, 0.0, 1.0), 10, 120, -3.0);
}

TEST(BayesOptFunctions, HaveTheirPublishedMinima) {
  // The published minimisers, given to 5–6 digits, reproduce the minima to that accuracy.
  const double pi = 3.14159265358979323846;
  for (const Eigen::Vector2d& x : {Eigen::Vector2d(-pi, 12.275), Eigen::Vector2d(pi, 2.275), Eigen::Vector2d(9.42478, 2.475)}) {
    EXPECT_NEAR(test::branin(x), test::kBraninMinimum, 1e-6);
  }
  Eigen::VectorXd x(6);
  x << 0.20169, 0.150011, 0.476874, 0.275332, 0.311652, 0.6573;
  EXPECT_NEAR(test::hartmann6(x), test::kHartmann6Minimum, 1e-5);
}

}  // namespace
}  // namespace cardiobo

// Isotonic recalibration of P(infarct) (include/cardiobo/inference/recalibration.hpp) against the
// min–max formula of isotonic regression and against data that are calibrated already.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <random>

#include "cardiobo/inference/latent_posterior.hpp"
#include "cardiobo/inference/recalibration.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/io/recalibration_file.hpp"
#include "cardiobo/support/error.hpp"

namespace cardiobo {
namespace {

/// The isotonic regression at the i-th of the distinct levels x_1 < … < x_m with rates r_j and
/// weights w_j, by the min–max formula (Barlow et al. 1972, Theorem 1.4), independent of PAV:
/// g_i = max_{a ≤ i} min_{b ≥ i} Σ_{a..b} w r / Σ_{a..b} w.
std::vector<double> min_max_isotonic(const std::vector<double>& rate, const std::vector<double>& weight) {
  const size_t m = rate.size();
  std::vector<double> g(m);
  for (size_t i = 0; i < m; ++i) {
    double best = -std::numeric_limits<double>::infinity();
    for (size_t a = 0; a <= i; ++a) {
      double lowest = std::numeric_limits<double>::infinity();
      for (size_t b = i; b < m; ++b) {
        double sum = 0.0, total = 0.0;
        for (size_t j = a; j <= b; ++j) {
          sum += weight[j] * rate[j];
          total += weight[j];
        }
        lowest = std::min(lowest, sum / total);
      }
      best = std::max(best, lowest);
    }
    g[i] = best;
  }
  return g;
}

TEST(IsotonicRecalibration, MatchesTheMinMaxFormulaAtEveryLevelWithTies) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 40; ++trial) {
    // P on a coarse grid so that ties are common, as P of S posterior samples is k / S.
    std::uniform_int_distribution<int> level(0, 12);
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    const int n = 5 + trial;
    std::vector<double> p(static_cast<size_t>(n));
    std::vector<bool> y(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
      p[static_cast<size_t>(i)] = level(rng) / 12.0;
      y[static_cast<size_t>(i)] = uniform(rng) < 0.2 + 0.6 * p[static_cast<size_t>(i)] * p[static_cast<size_t>(i)];
    }
    std::map<double, std::pair<double, double>> levels;
    for (int i = 0; i < n; ++i) {
      levels[p[static_cast<size_t>(i)]].first += y[static_cast<size_t>(i)] ? 1.0 : 0.0;
      levels[p[static_cast<size_t>(i)]].second += 1.0;
    }
    std::vector<double> xs, rates, weights;
    for (const auto& [x, level_counts] : levels) {
      xs.push_back(x);
      rates.push_back(level_counts.first / level_counts.second);
      weights.push_back(level_counts.second);
    }
    const std::vector<double> expected = min_max_isotonic(rates, weights);
    const RecalibrationMap map = fit_isotonic_recalibration(p, y);
    EXPECT_NO_THROW(check_recalibration_map(map, "fit"));
    for (size_t i = 0; i < xs.size(); ++i) {
      EXPECT_NEAR(map(xs[i]), expected[i], 1e-12) << "trial " << trial << ", P " << xs[i];
    }
  }
}

TEST(IsotonicRecalibration, KeepsTheInfarctedCountAndLeavesAnIncreasingRateAsItIs) {
  // Isotonic regression preserves the weighted sum of the data; with rates already increasing
  // no block merges.
  const std::vector<double> p = {0.0, 0.0, 0.3, 0.3, 0.3, 0.6, 1.0, 1.0};
  const std::vector<bool> y = {false, false, false, true, false, true, true, true};
  const RecalibrationMap map = fit_isotonic_recalibration(p, y);
  double sum = 0.0;
  for (double x : p) sum += map(x);
  EXPECT_NEAR(sum, 4.0, 1e-12);
  EXPECT_DOUBLE_EQ(map(0.0), 0.0);
  EXPECT_NEAR(map(0.3), 1.0 / 3.0, 1e-15);
  EXPECT_DOUBLE_EQ(map(0.6), 1.0);
  EXPECT_DOUBLE_EQ(map(1.0), 1.0);
}

TEST(IsotonicRecalibration, PoolsAViolationAndInterpolatesBetweenBlocks) {
  // Rates 0.5 at P = 0.2 and 0 at P = 0.4 violate the order: pooled to 0.25 over [0.2, 0.4];
  // 1 at P = 0.8. Between 0.4 and 0.8 linear, outside the ends constant.
  const std::vector<double> p = {0.2, 0.2, 0.4, 0.4, 0.8};
  const std::vector<bool> y = {true, false, false, false, true};
  const RecalibrationMap map = fit_isotonic_recalibration(p, y);
  EXPECT_DOUBLE_EQ(map(0.0), 0.25);
  EXPECT_DOUBLE_EQ(map(0.3), 0.25);
  EXPECT_DOUBLE_EQ(map(0.4), 0.25);
  EXPECT_NEAR(map(0.6), 0.625, 1e-15);
  EXPECT_DOUBLE_EQ(map(0.9), 1.0);
}

TEST(IsotonicRecalibration, LeavesCalibratedProbabilitiesNearlyUnchanged) {
  // Outcomes drawn with the probabilities they are given: the fitted map stays within sampling
  // error of the identity (200 000 nodes on 21 levels: ~9 500 per level, sd ≤ 0.005).
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<int> level(0, 20);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::vector<double> p;
  std::vector<bool> y;
  for (int i = 0; i < 200000; ++i) {
    p.push_back(level(rng) / 20.0);
    y.push_back(uniform(rng) < p.back());
  }
  const RecalibrationMap map = fit_isotonic_recalibration(p, y);
  for (int k = 0; k <= 20; ++k) EXPECT_NEAR(map(k / 20.0), k / 20.0, 0.03) << "P " << k / 20.0;
}

TEST(IsotonicRecalibration, MakesOverconfidentProbabilitiesPassTheReliabilityRule) {
  // P = 0.95 nodes infarcted at 60 %, P = 0.05 nodes at 10 %: the raw table fails issue 34's rule,
  // the recalibrated one (fitted on other draws from the same source) passes.
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const auto draw = [&](std::vector<double>& p, std::vector<bool>& y) {
    for (int i = 0; i < 20000; ++i) {
      const bool confident = uniform(rng) < 0.3;
      p.push_back(confident ? 0.95 : 0.05);
      y.push_back(uniform(rng) < (confident ? 0.6 : 0.1));
    }
  };
  std::vector<double> fit_p, test_p;
  std::vector<bool> fit_y, test_y;
  draw(fit_p, fit_y);
  draw(test_p, test_y);
  const Eigen::VectorXd raw = Eigen::Map<const Eigen::VectorXd>(test_p.data(), static_cast<long>(test_p.size()));
  EXPECT_NE(miscalibrated_bin(reliability_table(raw, test_y)), nullptr);
  const Eigen::VectorXd recalibrated = fit_isotonic_recalibration(fit_p, fit_y).apply(raw);
  EXPECT_EQ(miscalibrated_bin(reliability_table(recalibrated, test_y)), nullptr);
  EXPECT_LT(brier_score(recalibrated, test_y), brier_score(raw, test_y));
}

TEST(IsotonicRecalibration, LeavingOneCaseOutUsesOnlyTheOtherCases) {
  const Eigen::VectorXd levels = Eigen::Vector2d(0.1, 0.9);
  const std::vector<Eigen::VectorXd> p = {levels, levels, levels};
  const std::vector<std::vector<bool>> y = {{false, true}, {true, true}, {false, false}};
  const std::vector<Eigen::VectorXd> out = leave_one_case_out_recalibration(p, y);
  ASSERT_EQ(out.size(), 3u);
  for (size_t k = 0; k < 3; ++k) {
    std::vector<double> others_p;
    std::vector<bool> others_y;
    for (size_t j = 0; j < 3; ++j) {
      if (j == k) continue;
      others_p.insert(others_p.end(), {0.1, 0.9});
      others_y.insert(others_y.end(), y[j].begin(), y[j].end());
    }
    const RecalibrationMap map = fit_isotonic_recalibration(others_p, others_y);
    EXPECT_DOUBLE_EQ(out[k](0), map(0.1));
    EXPECT_DOUBLE_EQ(out[k](1), map(0.9));
  }
  // Case 0 held out: the others say 0.5 at both levels.
  EXPECT_DOUBLE_EQ(out[0](0), 0.5);
  EXPECT_DOUBLE_EQ(out[0](1), 0.5);
  EXPECT_THROW(leave_one_case_out_recalibration({p[0]}, {y[0]}), InputError);
  EXPECT_THROW(leave_one_case_out_recalibration(p, {y[0], y[1], {true}}), InputError);
}

TEST(IsotonicRecalibration, RefusesBadInputAndBadMaps) {
  EXPECT_THROW(fit_isotonic_recalibration({}, {}), InputError);
  EXPECT_THROW(fit_isotonic_recalibration({0.5}, {true, false}), InputError);
  EXPECT_THROW(fit_isotonic_recalibration({std::nan("")}, {true}), InputError);
  EXPECT_THROW(fit_isotonic_recalibration({1.5}, {true}), InputError);
  EXPECT_THROW(check_recalibration_map({}, "m.h5"), InputError);
  EXPECT_THROW(check_recalibration_map({{0.1, 0.5}, {0.2}}, "m.h5"), InputError);
  EXPECT_THROW(check_recalibration_map({{0.5, 0.1}, {0.2, 0.3}}, "m.h5"), InputError);
  EXPECT_THROW(check_recalibration_map({{0.5, 0.5}, {0.2, 0.3}}, "m.h5"), InputError) << "a knot twice";
  EXPECT_TRUE(std::isnan(RecalibrationMap{{0.2, 0.8}, {0.1, 0.7}}(std::nan(""))));
  EXPECT_THROW(check_recalibration_map({{0.1, 0.5}, {0.3, 0.2}}, "m.h5"), InputError);
  EXPECT_THROW(check_recalibration_map({{0.1, 0.5}, {0.3, 1.2}}, "m.h5"), InputError);
  try {
    check_recalibration_map({{0.1, 0.5}, {0.3, 0.2}}, "m.h5");
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("m.h5: calibrated:"), std::string::npos) << e.what();
  }
}

TEST(RecalibrationFile, ReadsBackWhatWasWrittenAndRefusesADamagedMap) {
  const std::filesystem::path dir = std::filesystem::path(testing::TempDir()) / "recalibration_file";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "map.h5").string();
  RecalibrationFile written;
  written.map = fit_isotonic_recalibration({0.0, 0.0, 0.5, 1.0, 1.0}, {false, true, false, true, true});
  written.method = "bo-binary";
  written.method_options = "kind=bo-vae budget=105";
  written.studies = {"out/blobs27", "out/territory27"};
  written.cases = 54;
  written.nodes = 1234;
  write_recalibration(path, written);
  const RecalibrationFile read = read_recalibration(path);
  EXPECT_EQ(read.map.probability, written.map.probability);
  EXPECT_EQ(read.map.calibrated, written.map.calibrated);
  EXPECT_EQ(read.method, written.method);
  EXPECT_EQ(read.method_options, written.method_options);
  EXPECT_EQ(read.studies, written.studies);
  EXPECT_EQ(read.cases, 54);
  EXPECT_EQ(read.nodes, 1234);
  {
    h5::File file = h5::File::open_write(path);
    file.remove("/recalibration/calibrated");
    file.write("/recalibration/calibrated", std::vector<double>{0.5});
  }
  try {
    read_recalibration(path);
    ADD_FAILURE() << "a map with fewer values than knots was read";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find(path + ": /recalibration: calibrated:"), std::string::npos) << e.what();
  }
  EXPECT_THROW(write_recalibration(path, RecalibrationFile{}), InputError);
}

}  // namespace
}  // namespace cardiobo

// EstimateQuality: the end-to-end check of what `cardiobo estimate` achieves, through the
// CLI on the shared 600-node heart. A VAE is trained here (30 000 region-growing masks, 30 epochs,
// hidden 256, d = 2), five planted infarcts of 5–27 % of the heart at different places are
// synthesised at 20 dB (150 ms), and each is estimated with the default ei-post1 and 105
// evaluations. The reference is the planted θ; asserted: median Dice ≥ 0.5, the guard (its
// goal, 0.7, is not reached: docs/results.md). Every seed is fixed (dataset 2, training 3, noise 4,
// estimate 1), so a build gives the same figures each run; they were a median of 0.534, and a
// change that moves one of the middle cases can cross the guard. Printed per case, to tell what
// limits a result: Dice and RMSE, the Dice of the truth's own encode → decode (the VAE's capacity)
// and the misfit of that encoding against the best found (a best better than the truth's encoding
// means the search did its job and the misfit, not the optimiser, led it away from the truth).
// The Dice, RMSE, encoding and misfit columns of docs/results.md are this test's output. About
// 130 s on one core (dataset and training 41 s, each estimate ~15 s).

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "cardiobo/inference/estimate.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/io/measurement_file.hpp"
#include "cardiobo/io/simulation_file.hpp"
#include "cardiobo/forward/measurement.hpp"
#include "estimate_fixture.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

using test::run_cardiobo;

// The estimate suites' 150 ms (estimate_fixture.hpp): the full 450 ms did not estimate these cases
// better (docs/results.md) and takes three times as long.
using test::kShort;

/// Sizes 5–27 % of the heart: anterolateral base, anteroseptal mid wall, the right ventricle,
/// inferior base and mid wall, the apical cap.
const std::vector<std::string> kInfarcts = {"segments=6", "segments=7,8", "segments=18", "segments=3,4,9,10",
                                            "segments=13,14,15,16,17"};

struct CaseResult {
  std::string infarct;
  double fraction = 0, dice = 0, rmse = 0, encoding_dice = 0, encoding_misfit = 0, best_misfit = 0, truth_misfit = 0,
         seconds = 0;
  long evaluations = 0;
};


class EstimateQuality : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto& shared = test::shared_prepared_heart();
    ASSERT_TRUE(shared.ok) << shared.log;
    heart = shared.prepared;
    dir = test::scratch_dir();
  }
  /// Runs `cardiobo <arguments>`; a failure fails the test with the command's output.
  static void cardiobo(const std::string& arguments) {
    const auto run = run_cardiobo(arguments);
    EXPECT_EQ(run.exit_code, 0) << arguments << "\n" << run.output;
  }
  /// −‖Y_meas − Y(θ)‖²_F, the objective `estimate` maximises, for the θ file @p theta (one field).
  double misfit(const Measurement& measured, const std::string& theta) const {
    const std::string simulation = theta + ".sim.h5";
    cardiobo("simulate -q " + heart + " --theta " + theta + " -o " + simulation + kShort);
    const MatrixRM ecg = h5::File::open_read(simulation)
                             .read_matrix<float>("/fields/0/ecg", measured.ecg.rows(), measured.ecg.cols())
                             .cast<double>();
    return -(measured.ecg - ecg).squaredNorm();
  }
  CaseResult estimate_case(const std::string& vae, const std::string& infarct, int index) const;
  std::string heart, dir;
};

CaseResult EstimateQuality::estimate_case(const std::string& vae, const std::string& infarct, int index) const {
  CaseResult result;
  result.infarct = infarct;
  const std::string base = dir + "/case" + std::to_string(index);
  cardiobo("synth -q " + heart + " --infarct \"" + infarct + " theta=0.5\" --seed 4 -o " + base + "_ecg.h5" + kShort);
  const auto start = std::chrono::steady_clock::now();
  cardiobo("estimate -q " + heart + " " + vae + " --ecg " + base + "_ecg.h5 -o " + base + "_est.h5" + kShort);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  {
    const h5::File file = h5::File::open_read(base + "_est.h5");
    result.dice = file.attribute_double("/metrics", "dice");
    result.rmse = file.attribute_double("/metrics", "rmse");
    result.fraction = file.attribute_double("/metrics", "truth_infarct_fraction");
    result.best_misfit = file.attribute_double("/metrics", "best_value");
    result.evaluations = file.attribute_int("/metrics", "evaluations");
  }

  // The truth's own encoding: encoder mean → decoder → θ, and the misfit of its noiseless ECG; the
  // truth's misfit is the noise, what a perfect estimate would score.
  const Measurement measured = read_measurement(base + "_ecg.h5");
  write_theta(base + "_truth.h5", MatrixRM(*measured.truth_theta), "", 0);
  result.truth_misfit = misfit(measured, base + "_truth.h5");
  cardiobo("encode -q " + vae + " --theta " + base + "_truth.h5 -o " + base + "_codes.h5");
  const h5::File codes = h5::File::open_read(base + "_codes.h5");
  const auto code = codes.read_matrix<float>("/codes/mean", 1, static_cast<long>(codes.shape("/codes/mean").at(1)));
  std::ostringstream z;
  z.precision(9);
  for (long k = 0; k < code.cols(); ++k) z << (k ? "," : "") << code(0, k);
  cardiobo("decode -q " + heart + " " + vae + " --z=" + z.str() + " -o " + base + "_encoded.h5");
  const Eigen::VectorXd encoded = read_theta(base + "_encoded.h5", measured.heart).col(0);
  result.encoding_dice = compare_with_truth(encoded, *measured.truth_theta).dice;
  result.encoding_misfit = misfit(measured, base + "_encoded.h5");
  return result;
}

TEST_F(EstimateQuality, FivePlantedInfarctsReachMedianDiceOfHalf) {
  const auto start = std::chrono::steady_clock::now();
  const std::string data = dir + "/train.h5", vae = dir + "/vae.h5";
  cardiobo("dataset -q " + heart + " -o " + data + " --samples 30000 --seed 2");
  cardiobo("train -q " + heart + " " + data + " -o " + vae + " --epochs 30 --hidden 256 --seed 3");
  ASSERT_FALSE(HasFailure());
  const double training = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  std::vector<CaseResult> cases;
  for (size_t i = 0; i < kInfarcts.size(); ++i) {
    cases.push_back(estimate_case(vae, kInfarcts[i], static_cast<int>(i)));
    ASSERT_FALSE(HasFailure());
  }
  std::printf("| infarct | fraction | Dice | RMSE | enc Dice | f enc | f best | f truth | evaluations | wall (s) |\n");
  for (const CaseResult& c : cases) {
    std::printf("| %s | %.3f | %.3f | %.4f | %.3f | %.1f | %.1f | %.1f | %ld | %.1f |\n", c.infarct.c_str(), c.fraction,
                c.dice, c.rmse, c.encoding_dice, c.encoding_misfit, c.best_misfit, c.truth_misfit, c.evaluations,
                c.seconds);
    EXPECT_EQ(c.evaluations, 105);
    EXPECT_GE(c.fraction, 0.05);
    EXPECT_LE(c.fraction, 0.30);
  }
  std::vector<double> dice, rmse;
  for (const CaseResult& c : cases) dice.push_back(c.dice), rmse.push_back(c.rmse);
  std::nth_element(dice.begin(), dice.begin() + 2, dice.end());
  std::nth_element(rmse.begin(), rmse.begin() + 2, rmse.end());
  std::printf("median Dice %.3f (goal 0.7, guard 0.5), median RMSE %.4f; dataset + training %.0f s, all %.0f s\n",
              dice[2], rmse[2], training,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  EXPECT_GE(dice[2], 0.5);
}

}  // namespace
}  // namespace cardiobo

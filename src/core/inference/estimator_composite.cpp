// BO-VAE with a composite objective as an ask/tell estimator (estimator.hpp): the scalar BO-VAE's
// initial design (the same points, so the two are paired from the start), then one point per
// iteration from the EI of the misfit under a PCA-GP model of the simulated ECGs
// (composite_model.hpp). It keeps every ECG it was told, in float (the simulator's precision).

#include <limits>

#include "cardiobo/support/counter_rng.hpp"
#include "cardiobo/support/error.hpp"
#include "core/inference/bayes_opt_estimator.hpp"

namespace cardiobo {

namespace {

class CompositeLatentEstimator final : public BayesOptEstimator {
 public:
  CompositeLatentEstimator(VaeEngine& decoder, const VaeNormalisation& normalisation, const BayesOptOptions& bo,
                           const MatrixRM& measured, const CompositeModelOptions& model)
      : decoder_(decoder), normalisation_(normalisation), model_options_(model) {
    check_bayes_opt_options(bo, "bo-vae composite");
    if (bo.batch_size != 1) throw InputError("bo-vae composite: one proposal per iteration (batch 1) only");
    bo_ = bo;
    target_ = Eigen::Map<const Eigen::VectorXd>(measured.data(), measured.size());
    report_.method = "bo-vae-composite";
    report_.budget = bo_.budget;
  }

  bool wants_outputs() const override { return true; }

  void tell_outputs(const std::vector<MatrixRM>& ecgs) override {
    if (static_cast<long>(ecgs.size()) != asked().fields()) {
      throw InputError("bo-vae composite: told " + std::to_string(ecgs.size()) + " ECGs for " +
                       std::to_string(asked().fields()) + " fields");
    }
    for (const MatrixRM& ecg : ecgs) {
      if (ecg.size() != target_.size()) {
        throw InputError("bo-vae composite: an ECG of " + std::to_string(ecg.size()) + " values, the target has " +
                         std::to_string(target_.size()));
      }
      outputs_.conservativeResize(outputs_.rows() + 1, target_.size());
      outputs_.row(outputs_.rows() - 1) = Eigen::Map<const Eigen::VectorXd>(ecg.data(), ecg.size()).cast<float>().transpose();
    }
    told_outputs_ = true;
  }

  void tell(const Eigen::VectorXd& values) override {
    if (!told_outputs_) throw Error("bo-vae composite: told values without the ECGs");
    told_outputs_ = false;
    BayesOptEstimator::tell(values);
  }

 private:
  MatrixRM fields_of(const MatrixRM& points) override { return decode_theta(decoder_, normalisation_, points); }
  long stage() const override { return state_.iterations; }
  void budget_spent() override { stop("budget"); }

  BayesOptProposal next_proposal() override {
    const long n = state_.evaluations();
    if (n < bo_.initial_points || n >= bo_.budget) return propose(state_, bo_);
    CompositeModelOptions options = model_options_;
    options.seed = derive_seed(bo_.seed, static_cast<std::uint64_t>(n));
    const CompositeModel model(state_.points, outputs_.cast<double>(), target_, bo_.box, options);
    BayesOptProposal proposal;
    proposal.points = maximise_composite_ei(model, state_.values.maxCoeff(), bo_.box, state_.points,
                                            bo_.acquisition.candidates, bo_.acquisition.local_starts,
                                            derive_seed(bo_.seed, 0xE1), static_cast<std::uint64_t>(n))
                          .transpose();
    // No scalar GP proposed it: its hyperparameters row is NaN, as the initial design's is.
    proposal.hyperparameters = Eigen::VectorXd::Constant(bo_.box.dimension() + 2, std::numeric_limits<double>::quiet_NaN());
    proposal.log_acquisition = Eigen::VectorXd::Constant(1, std::numeric_limits<double>::quiet_NaN());
    return proposal;
  }

  VaeEngine& decoder_;
  VaeNormalisation normalisation_;
  CompositeModelOptions model_options_;
  Eigen::VectorXd target_;  ///< the measured ECG, flattened as the outputs are
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> outputs_;
  bool told_outputs_ = false;
};

}  // namespace

std::unique_ptr<Estimator> make_composite_latent_estimator(VaeEngine& decoder, const VaeNormalisation& normalisation,
                                                           const BayesOptOptions& bo, const MatrixRM& measured,
                                                           const CompositeModelOptions& model) {
  return std::make_unique<CompositeLatentEstimator>(decoder, normalisation, bo, measured, model);
}

}  // namespace cardiobo

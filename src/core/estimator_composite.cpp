// BO-VAE with a composite objective as an ask/tell estimator (estimator.hpp): the initial design
// of the scalar BO-VAE, then one point per iteration from the EI of the misfit under a PCA-GP model
// of the simulated ECGs (composite_model.hpp). It keeps every ECG it was told, in float (the
// simulator's precision).

#include "cardiobo/counter_rng.hpp"
#include "cardiobo/error.hpp"
#include "cardiobo/estimator.hpp"

namespace cardiobo {

namespace {

class CompositeLatentEstimator final : public Estimator {
 public:
  CompositeLatentEstimator(VaeEngine& decoder, const VaeNormalisation& normalisation, const BayesOptOptions& bo,
                           const MatrixRM& measured, const CompositeModelOptions& model)
      : decoder_(decoder), normalisation_(normalisation), bo_(bo), model_options_(model) {
    check_bayes_opt_options(bo_, "bo-vae composite");
    if (bo_.batch_size != 1) throw InputError("bo-vae composite: one proposal per iteration (batch 1) only");
    target_ = Eigen::Map<const Eigen::VectorXd>(measured.data(), measured.size());
    report_.method = "bo-vae-composite";
    report_.budget = bo_.budget;
  }

  bool wants_outputs() const override { return true; }

  void prepare_ask() override {
    if (finished_ || prepared_) return;
    const long n = points_.rows();
    if (n >= bo_.budget) {
      proposal_.resize(0, bo_.box.dimension());
    } else if (n < bo_.initial_points) {
      const MatrixRM design = bo_.initial_sampler ? bo_.initial_sampler(bo_.initial_points, bo_.seed)
                                                  : scale_to_box(halton_points(bo_.initial_points, bo_.box.dimension(), bo_.seed, 0), bo_.box);
      proposal_ = design.middleRows(n, bo_.initial_points - n);
    } else {
      CompositeModelOptions options = model_options_;
      options.seed = derive_seed(bo_.seed, static_cast<std::uint64_t>(n));
      const CompositeModel model(points_, outputs_.cast<double>(), target_, bo_.box, options);
      proposal_ = maximise_composite_ei(model, values_.maxCoeff(), bo_.box, points_, bo_.acquisition.candidates,
                                        bo_.acquisition.local_starts, derive_seed(bo_.seed, 0xE1), static_cast<std::uint64_t>(n))
                      .transpose();
    }
    prepared_ = true;
  }

  EstimatorRequest ask() override {
    EstimatorRequest request;
    if (finished_) return request;
    prepare_ask();
    prepared_ = false;
    if (proposal_.rows() == 0) {
      finished_ = true;
      report_.stop_reason = "budget";
      return request;
    }
    request.parameters = proposal_;
    request.theta = decode_theta(decoder_, normalisation_, proposal_);
    request.stage = points_.rows() < bo_.initial_points ? 0 : points_.rows() - bo_.initial_points + 1;
    asked_ = request;
    return request;
  }

  void tell_outputs(const std::vector<MatrixRM>& ecgs) override {
    if (static_cast<long>(ecgs.size()) != asked_.fields()) {
      throw InputError("bo-vae composite: told " + std::to_string(ecgs.size()) + " ECGs for " +
                       std::to_string(asked_.fields()) + " fields");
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
    record(report_, asked_, values);
    const long n = points_.rows();
    points_.conservativeResize(n + asked_.fields(), bo_.box.dimension());
    points_.bottomRows(asked_.fields()) = asked_.parameters;
    values_.conservativeResize(n + values.size());
    values_.tail(values.size()) = values;
    if (points_.rows() >= bo_.budget) {
      finished_ = true;
      report_.stop_reason = "budget";
    }
  }

  const EstimatorReport& report() const override { return report_; }

 private:
  VaeEngine& decoder_;
  VaeNormalisation normalisation_;
  BayesOptOptions bo_;
  CompositeModelOptions model_options_;
  Eigen::VectorXd target_;  ///< the measured ECG, flattened as the outputs are
  MatrixRM points_;
  Eigen::VectorXd values_;
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> outputs_;
  MatrixRM proposal_;
  bool prepared_ = false, told_outputs_ = false;
  EstimatorRequest asked_;
  EstimatorReport report_;
};

}  // namespace

std::unique_ptr<Estimator> make_composite_latent_estimator(VaeEngine& decoder, const VaeNormalisation& normalisation,
                                                           const BayesOptOptions& bo, const MatrixRM& measured,
                                                           const CompositeModelOptions& model) {
  return std::make_unique<CompositeLatentEstimator>(decoder, normalisation, bo, measured, model);
}

}  // namespace cardiobo

// BO-VAE as an ask/tell estimator (estimator.hpp): the BO loop of bayes_opt.hpp in the latent space,
// each proposal decoded as one batch (the decoder's float32 GEMMs round differently for another
// number of rows, so θ(z) is fixed by the estimator's own batch, never by what else runs with it).

#include "cardiobo/estimator.hpp"

namespace cardiobo {

namespace {

class LatentBoEstimator final : public Estimator {
 public:
  LatentBoEstimator(VaeEngine& decoder, const VaeNormalisation& normalisation, const BayesOptOptions& bo)
      : decoder_(decoder), normalisation_(normalisation), bo_(bo) {
    check_bayes_opt_options(bo_, "bo-vae");
    report_.method = "bo-vae";
    report_.budget = bo_.budget;
  }

  EstimatorRequest ask() override {
    EstimatorRequest request;
    if (finished_) return request;
    proposal_ = propose(state_, bo_);
    if (proposal_.points.rows() == 0) {
      finish();
      return request;
    }
    request.parameters = proposal_.points;
    request.theta = decode_theta(decoder_, normalisation_, proposal_.points);
    request.stage = state_.iterations;
    asked_ = request;
    return request;
  }

  void tell(const Eigen::VectorXd& values) override {
    record(report_, asked_, values);
    observe(state_, proposal_, values);
    if (state_.evaluations() >= bo_.budget) finish();
  }

  const EstimatorReport& report() const override { return report_; }

 private:
  void finish() {
    finished_ = true;
    report_.stop_reason = "budget";
  }

  VaeEngine& decoder_;
  VaeNormalisation normalisation_;
  BayesOptOptions bo_;
  BayesOptState state_;
  BayesOptProposal proposal_;
  EstimatorRequest asked_;
  EstimatorReport report_;
};

}  // namespace

std::unique_ptr<Estimator> make_latent_bo_estimator(VaeEngine& decoder, const VaeNormalisation& normalisation,
                                                    const BayesOptOptions& bo) {
  return std::make_unique<LatentBoEstimator>(decoder, normalisation, bo);
}

}  // namespace cardiobo

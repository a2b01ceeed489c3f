// Two estimators in sequence as one (estimator.hpp): BO-VAE's latent search, then a refinement of θ
// itself anchored on its best (a second stage past the decoder). The second is built only
// when the first has finished, from what the first found, so the pair stays a deterministic function
// of the values it is told and resumes by replay like any other estimator.

#include <algorithm>

#include "cardiobo/support/error.hpp"
#include "cardiobo/inference/estimator.hpp"

namespace cardiobo {

namespace {

class TwoStageEstimator final : public Estimator {
 public:
  TwoStageEstimator(std::unique_ptr<Estimator> first, long second_budget,
                    std::function<std::unique_ptr<Estimator>(const EstimatorReport&)> make_second)
      : first_(std::move(first)), make_second_(std::move(make_second)) {
    if (!first_ || !make_second_) throw Error("two-stage estimator: both stages are needed");
    report_.method = first_->report().method;
    report_.budget = first_->report().budget + second_budget;
  }

  EstimatorRequest ask() override {
    if (!second_) {
      EstimatorRequest request = first_->finished() ? EstimatorRequest{} : first_->ask();
      if (request.fields() > 0) {
        first_stages_ = std::max(first_stages_, request.stage + 1);
        return asked(std::move(request));
      }
      second_ = make_second_(first_->report());
      report_.method = first_->report().method + "+" + second_->report().method;
    }
    EstimatorRequest request = second_->finished() ? EstimatorRequest{} : second_->ask();
    if (request.fields() == 0) {
      finished_ = true;
      report_.stop_reason = first_->report().stop_reason + "; then " + second_->report().stop_reason;
      return request;
    }
    request.stage += first_stages_;
    return asked(std::move(request));
  }

  void prepare_ask() override { (second_ ? second_ : first_)->prepare_ask(); }

  void tell(const Eigen::VectorXd& values) override {
    record(report_, asked_, values);
    (second_ ? second_ : first_)->tell(values);
    if (!second_) {
      // The first stage's proposals lead the report, as its evaluations do, so a resumed pair hands
      // the whole record to its first stage.
      report_.proposal_iteration = first_->report().proposal_iteration;
      report_.proposal_hyperparameters = first_->report().proposal_hyperparameters;
    }
  }

  void resume_from(const EstimatorReport& record) override { first_->resume_from(record); }

  const EstimatorReport& report() const override { return report_; }

 private:
  EstimatorRequest asked(EstimatorRequest request) {
    asked_ = request;
    return request;
  }

  std::unique_ptr<Estimator> first_, second_;
  std::function<std::unique_ptr<Estimator>(const EstimatorReport&)> make_second_;
  long first_stages_ = 0;  ///< the first stage's stages are 0 … first_stages_ − 1
  EstimatorRequest asked_;
  EstimatorReport report_;
};

}  // namespace

std::unique_ptr<Estimator> make_two_stage_estimator(
    std::unique_ptr<Estimator> first, long second_budget,
    std::function<std::unique_ptr<Estimator>(const EstimatorReport&)> make_second) {
  return std::make_unique<TwoStageEstimator>(std::move(first), second_budget, std::move(make_second));
}

}  // namespace cardiobo

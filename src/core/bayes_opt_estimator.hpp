#pragma once
// What the BO-VAE estimators (scalar and composite) and FH share (estimator.hpp): one BO run
// (bayes_opt.hpp) driven by ask/tell — propose a batch, map its points to θ fields, observe the
// values — with the point-to-θ map, what happens when a run's budget is spent and, for a model
// other than the scalar GP, the proposal left to each.

#include "cardiobo/estimator.hpp"

namespace cardiobo {

class BayesOptEstimator : public Estimator {
 public:
  void prepare_ask() override {
    if (finished_ || prepared_) return;
    proposal_ = next_proposal();
    prepared_ = true;
  }

  EstimatorRequest ask() override {
    EstimatorRequest request;
    if (finished_) return request;
    prepare_ask();
    prepared_ = false;
    if (proposal_.points.rows() == 0) {
      budget_spent();
      return finished_ ? request : ask();
    }
    request.parameters = proposal_.points;
    request.theta = fields_of(proposal_.points);
    request.stage = stage();
    asked_ = request;
    return request;
  }

  void tell(const Eigen::VectorXd& values) override {
    record(report_, asked_, values);
    observe(state_, proposal_, values);
    if (state_.evaluations() >= bo_.budget) budget_spent();
  }

  const EstimatorReport& report() const override { return report_; }

 protected:
  /// The θ fields (N × q) of the q points (rows) of a proposal.
  virtual MatrixRM fields_of(const MatrixRM& points) = 0;
  /// The stage recorded with each evaluation.
  virtual long stage() const = 0;
  /// Called when the current BO run has spent its budget: finish, or start another run (bo_, state_).
  virtual void budget_spent() = 0;
  /// The next batch for state_ (empty when the budget is spent); bayes_opt.hpp's GP and EI by default.
  virtual BayesOptProposal next_proposal() { return propose(state_, bo_); }

  /// The request of the last ask, the one the next tell answers.
  const EstimatorRequest& asked() const { return asked_; }

  void stop(const std::string& reason) {
    finished_ = true;
    report_.stop_reason = reason;
  }

  BayesOptOptions bo_;
  BayesOptState state_;
  EstimatorReport report_;

 private:
  BayesOptProposal proposal_;
  bool prepared_ = false;  ///< proposal_ is the next ask's
  EstimatorRequest asked_;
};

}  // namespace cardiobo

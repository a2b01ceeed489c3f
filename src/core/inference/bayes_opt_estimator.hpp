#pragma once
// What the BO-VAE estimators (scalar and composite) and FH share (estimator.hpp): one BO run
// (bayes_opt.hpp) driven by ask/tell — propose a batch, map its points to θ fields, observe the
// values — with the point-to-θ map, what happens when a run's budget is spent and, for a model
// other than the scalar GP, the proposal left to each. A resumed run takes its recorded proposals.

#include <limits>
#include <optional>

#include "cardiobo/inference/estimator.hpp"

namespace cardiobo {

class BayesOptEstimator : public Estimator {
 public:
  void prepare_ask() override {
    if (finished_ || prepared_) return;
    std::optional<BayesOptProposal> recorded = recorded_proposal();
    proposal_ = recorded ? std::move(*recorded) : next_proposal();
    prepared_ = true;
  }

  void resume_from(const EstimatorReport& record) override { record_ = &record; }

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
    for (long i = 0; i < values.size(); ++i) {
      report_.proposal_iteration.push_back(state_.iterations);
      const Eigen::VectorXd& h = proposal_.hyperparameters;
      report_.proposal_hyperparameters.insert(report_.proposal_hyperparameters.end(), h.data(), h.data() + h.size());
    }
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
  /// The next proposal as the record of resume_from holds it, when the record reaches this far and
  /// was made at this stage and iteration: observe() then builds the state the interrupted run had,
  /// bit for bit, since propose() is a pure function of that state.
  std::optional<BayesOptProposal> recorded_proposal() const {
    if (!record_) return std::nullopt;
    const EstimatorReport& r = *record_;
    const size_t n = static_cast<size_t>(report_.evaluations());
    if (n >= r.proposal_iteration.size() || n >= r.stage.size() || r.stage[n] != stage() ||
        r.proposal_iteration[n] != state_.iterations || r.parameter_count[n] != bo_.box.dimension()) {
      return std::nullopt;
    }
    size_t q = 1;
    while (n + q < r.proposal_iteration.size() && r.stage[n + q] == r.stage[n] &&
           r.proposal_iteration[n + q] == r.proposal_iteration[n]) {
      ++q;
    }
    const long p = r.parameter_count[n];
    // Both records are the same trajectory, so this run's lengths are the offsets into the earlier one's.
    const size_t at_parameter = report_.parameters.size(), at_hyperparameter = report_.proposal_hyperparameters.size();
    if (at_parameter + q * static_cast<size_t>(p) > r.parameters.size() ||
        at_hyperparameter + static_cast<size_t>(p + 2) > r.proposal_hyperparameters.size()) {
      return std::nullopt;
    }
    BayesOptProposal proposal;
    proposal.points = Eigen::Map<const MatrixRM>(r.parameters.data() + at_parameter, static_cast<long>(q), p);
    proposal.hyperparameters = Eigen::Map<const Eigen::VectorXd>(r.proposal_hyperparameters.data() + at_hyperparameter, p + 2);
    proposal.log_acquisition = Eigen::VectorXd::Constant(static_cast<long>(q), std::numeric_limits<double>::quiet_NaN());
    return proposal;
  }

  const EstimatorReport* record_ = nullptr;
  BayesOptProposal proposal_;
  bool prepared_ = false;  ///< proposal_ is the next ask's
  EstimatorRequest asked_;
};

}  // namespace cardiobo

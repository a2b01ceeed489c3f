// The estimation driver (estimate.hpp): the BO loop of BO-VAE with its checkpoint cadence, timing
// and result assembly, shared by `cardiobo estimate` and every caller that runs an estimation.

#include <spdlog/spdlog.h>

#include <chrono>

#include "cardiobo/support/error.hpp"
#include "cardiobo/inference/estimate.hpp"
#include "cardiobo/support/progress.hpp"

namespace cardiobo {

BatchEvaluator distributed_evaluator(DistributedObjective& distributed, LatentObjective& local) {
  return [&distributed, &local](const MatrixRM& points) {
    const double decode_before = local.times().decode_s;
    EvaluatedBatch batch;
    batch.evaluations = distributed.evaluate(points);
    batch.theta = local.last_batch_theta();
    batch.decode_s = local.times().decode_s - decode_before;
    return batch;
  };
}

EstimateResult run_estimation(const EstimationPlan& plan, const BatchEvaluator& evaluate,
                              const std::optional<EstimateCheckpoint>& resume, const CheckpointSink& checkpoint) {
  const auto start = std::chrono::steady_clock::now();
  const EstimateOptions& options = plan.options;
  EstimateCheckpoint progress_state;
  progress_state.options = options;
  progress_state.inputs = plan.inputs;
  if (resume) {
    progress_state.state = resume->state;
    progress_state.summaries = resume->summaries;
    progress_state.best_theta = resume->best_theta;
    progress_state.times = resume->times;
  }
  BayesOptState& state = progress_state.state;
  EstimateTimes& times = progress_state.times;
  const double earlier_total_s = times.total_s;

  Progress progress("estimate", options.budget, "evaluations");
  progress.advance(state.evaluations());
  while (state.evaluations() < options.budget) {
    auto mark = std::chrono::steady_clock::now();
    const BayesOptProposal proposal = propose(state, plan.bo);
    times.propose_s += seconds_since(mark);
    mark = std::chrono::steady_clock::now();
    const EvaluatedBatch batch = evaluate(proposal.points);
    times.decode_s += batch.decode_s;
    times.simulation_s += seconds_since(mark) - batch.decode_s;
    const long rows = proposal.points.rows();
    if (static_cast<long>(batch.evaluations.size()) != rows || batch.theta.cols() != rows) {
      throw Error("estimate: a batch of " + std::to_string(rows) + " points came back with " +
                  std::to_string(batch.evaluations.size()) + " values and " + std::to_string(batch.theta.cols()) +
                  " θ fields");
    }
    Eigen::VectorXd values(rows);
    for (long i = 0; i < rows; ++i) {
      values(i) = batch.evaluations[static_cast<size_t>(i)].value;
      progress_state.summaries.push_back(batch.evaluations[static_cast<size_t>(i)].theta);
    }
    const long before = state.evaluations();
    observe(state, proposal, values);
    const long best = state.best_index();
    if (best >= before) progress_state.best_theta = batch.theta.col(best - before);

    mark = std::chrono::steady_clock::now();
    progress_state.times.total_s = earlier_total_s + seconds_since(start);
    if (checkpoint) checkpoint(progress_state);
    times.io_s += seconds_since(mark);
    progress.advance(rows);
    spdlog::debug("iteration {}: {} evaluations, best f = {:.6g}", state.iterations - 1, state.evaluations(),
                  state.values(best));
  }
  progress.finish();

  EstimateResult result;
  result.options = options;
  result.initial_points = plan.bo.initial_points;
  result.inputs = plan.inputs;
  result.state = state;
  result.summaries = progress_state.summaries;
  const long best = state.best_index();
  result.best_z = state.points.row(best).transpose();
  result.best_value = state.values(best);
  result.best_theta = progress_state.best_theta;
  result.truth = plan.truth;
  if (plan.truth) result.metrics = compare_with_truth(result.best_theta, *plan.truth);
  result.times = times;
  result.times.total_s = earlier_total_s + seconds_since(start);
  return result;
}

}  // namespace cardiobo

// `cardiobo estimate`'s run (estimate.hpp): BO-VAE as the one task of the estimation driver,
// resumed by replay, checkpointed after every simulated batch, and its result assembled; and the
// two views of one BO-VAE run, its report and its BO state, each from the other.

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <limits>

#include "cardiobo/inference/estimate.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/support/progress.hpp"

namespace cardiobo {

BayesOptState bayes_opt_state_of(const EstimatorReport& report, long dimension) {
  const long n = report.evaluations();
  const long width = dimension + 2;
  if (static_cast<long>(report.parameters.size()) != n * dimension ||
      static_cast<long>(report.proposal_iteration.size()) != n ||
      static_cast<long>(report.proposal_hyperparameters.size()) != n * width) {
    throw InputError(report.method + ": the record of " + std::to_string(n) +
                     " evaluations is not that of a BO run in d = " + std::to_string(dimension));
  }
  BayesOptState state;
  state.points = Eigen::Map<const MatrixRM>(report.parameters.data(), n, dimension);
  state.values = report.values;
  state.point_iteration = report.proposal_iteration;
  state.iterations = n == 0 ? 0 : report.proposal_iteration.back() + 1;
  state.hyperparameters = MatrixRM::Constant(state.iterations, width, std::numeric_limits<double>::quiet_NaN());
  for (long i = 0; i < n; ++i) {
    // Every point of an iteration was proposed by the same GP.
    state.hyperparameters.row(report.proposal_iteration[static_cast<size_t>(i)]) =
        Eigen::Map<const Eigen::RowVectorXd>(report.proposal_hyperparameters.data() + i * width, width);
  }
  return state;
}

EstimatorReport bayes_opt_report_of(const BayesOptState& state, long budget) {
  EstimatorReport report;
  report.method = "bo-vae";
  report.budget = budget;
  report.values = state.values;
  const long d = state.points.cols();
  for (long i = 0; i < state.evaluations(); ++i) {
    const long iteration = state.point_iteration[static_cast<size_t>(i)];
    // A BO-VAE run's stage is the iteration that asked (estimator_latent.cpp).
    report.stage.push_back(iteration);
    report.parameter_count.push_back(d);
    for (long k = 0; k < d; ++k) report.parameters.push_back(state.points(i, k));
    report.proposal_iteration.push_back(iteration);
    for (long k = 0; k < d + 2; ++k) report.proposal_hyperparameters.push_back(state.hyperparameters(iteration, k));
  }
  return report;
}

EstimateResult run_estimation(const EstimationPlan& plan, VaeEngine& decoder, const VaeNormalisation& normalisation,
                              EnsembleSimulator& simulator, const MatrixRM& measured,
                              const std::optional<EstimateCheckpoint>& resume, const CheckpointSink& checkpoint) {
  const auto start = std::chrono::steady_clock::now();
  const long d = plan.bo.box.dimension();
  const std::unique_ptr<Estimator> estimator = make_latent_bo_estimator(decoder, normalisation, plan.bo, plan.options.decoding);
  EstimateCheckpoint progress_state;
  progress_state.options = plan.options;
  progress_state.inputs = plan.inputs;
  std::vector<EstimationTask> tasks(1);
  EstimationTask& task = tasks[0];
  task.estimator = estimator.get();
  task.simulator = &simulator;
  task.measured = &measured;
  if (resume) {
    progress_state.summaries = resume->summaries;
    progress_state.times = resume->times;
    task.replay = bayes_opt_report_of(resume->state, plan.options.budget);
  }
  const EstimateTimes earlier = progress_state.times;
  // The checkpoint after each simulated batch: the replayed evaluations' summaries are the
  // checkpoint's, each new one's is of the θ just simulated.
  const auto save = [&](long, const EstimatorRequest& request) {
    const auto mark = std::chrono::steady_clock::now();
    for (long i = 0; i < request.fields(); ++i) progress_state.summaries.push_back(summarise_theta(request.theta.col(i)));
    const EstimatorReport& report = estimator->report();
    progress_state.state = bayes_opt_state_of(report, d);
    progress_state.best_theta = report.best_theta;
    EstimateTimes& times = progress_state.times;
    times.propose_s = earlier.propose_s + task.propose_s + task.tell_s;
    times.decode_s = earlier.decode_s + task.ask_s;
    times.simulation_s = earlier.simulation_s + task.simulation_s;
    times.total_s = earlier.total_s + seconds_since(start);
    if (checkpoint) checkpoint(progress_state);
    times.io_s += seconds_since(mark);
    spdlog::debug("iteration {}: {} evaluations, best f = {:.6g}", request.stage, report.evaluations(), report.best_value);
  };
  run_estimations(tasks, {}, save);

  const EstimatorReport& report = estimator->report();
  EstimateResult result;
  result.options = plan.options;
  result.initial_points = plan.bo.initial_points;
  result.inputs = plan.inputs;
  result.state = bayes_opt_state_of(report, d);
  result.summaries = progress_state.summaries;
  if (static_cast<long>(result.summaries.size()) != report.evaluations()) {
    throw Error("estimate: " + std::to_string(result.summaries.size()) + " θ summaries for " +
                std::to_string(report.evaluations()) + " evaluations");
  }
  result.best_z = result.state.points.row(report.best_index).transpose();
  result.best_value = report.best_value;
  result.best_theta = report.best_theta;
  result.truth = plan.truth;
  if (plan.truth) result.metrics = compare_with_truth(result.best_theta, *plan.truth);
  EstimateTimes& times = result.times;
  times.propose_s = earlier.propose_s + task.propose_s + task.tell_s;
  times.decode_s = earlier.decode_s + task.ask_s;
  times.simulation_s = earlier.simulation_s + task.simulation_s;
  times.io_s = progress_state.times.io_s;
  times.total_s = earlier.total_s + seconds_since(start);
  return result;
}

}  // namespace cardiobo

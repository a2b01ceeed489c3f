// The ask/tell estimators' shared pieces (estimator.hpp): the record of evaluations, θ(z), the ECG
// misfit, and the driver that runs many estimations and simulates their fields together.

#include "cardiobo/inference/estimator.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
#include <algorithm>
#include <map>
#include <sstream>

#include "cardiobo/support/error.hpp"
#include "cardiobo/support/progress.hpp"

namespace cardiobo {

void Estimator::record(EstimatorReport& report, const EstimatorRequest& request, const Eigen::VectorXd& values) {
  const long q = request.fields();
  if (values.size() != q) {
    throw InputError(report.method + ": told " + std::to_string(values.size()) + " values for " + std::to_string(q) +
                     " fields");
  }
  for (long i = 0; i < q; ++i) {
    if (!std::isfinite(values(i))) {
      throw InputError(report.method + ": evaluation " + std::to_string(report.evaluations() + i) + " has f = " +
                       std::to_string(values(i)));
    }
  }
  const long before = report.evaluations();
  report.values.conservativeResize(before + q);
  report.values.tail(q) = values;
  for (long i = 0; i < q; ++i) {
    report.stage.push_back(request.stage);
    report.parameter_count.push_back(request.parameters.cols());
    for (long j = 0; j < request.parameters.cols(); ++j) report.parameters.push_back(request.parameters(i, j));
    if (report.best_index < 0 || values(i) > report.best_value) {
      report.best_index = before + i;
      report.best_value = values(i);
      report.best_theta = request.theta.col(i);
    }
  }
}

std::string to_string(const ThetaDecoding& decoding) {
  if (!decoding.binary) return "mean";
  // The shortest text that reads back as the same double, so that the record is the threshold used.
  for (int digits = 6;; ++digits) {
    std::ostringstream text;
    text.precision(digits);
    text << decoding.threshold;
    if (digits >= 17 || std::stod(text.str()) == decoding.threshold) return "binary@" + text.str();
  }
}

ThetaDecoding parse_theta_decoding(const std::string& text) {
  if (text == "mean") return {};
  const std::string prefix = "binary@";
  if (text.rfind(prefix, 0) == 0) {
    const std::string number = text.substr(prefix.size());
    size_t used = 0;
    double threshold = 0.0;
    try {
      threshold = std::stod(number, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used > 0 && used == number.size() && threshold > 0.0 && threshold < 1.0) return {true, threshold};
  }
  throw InputError("\"" + text + "\" is neither mean nor binary@<x̂ in (0, 1)>");
}

MatrixRM decode_theta(VaeEngine& decoder, const VaeNormalisation& normalisation, const MatrixRM& z,
                      const ThetaDecoding& decoding) {
  const FloatMatrixRM x = decoder.decode(z.cast<float>());
  if (decoding.binary) {
    const auto threshold = static_cast<float>(decoding.threshold);
    const double healthy = normalisation.theta_healthy, infarct = normalisation.theta_infarct;
    return x.unaryExpr([&](float v) { return v >= threshold ? infarct : healthy; }).transpose().cwiseMax(0.0).cwiseMin(1.0);
  }
  // θ(z) = decoder mean mapped back (docs/estimate.md). A Bernoulli decoder's x̂ ∈ (0, 1) gives θ
  // between the two tissue levels already; the clamp keeps a Gaussian decoder's overshoot inside
  // the range the simulator accepts.
  const MatrixRM theta = normalisation.to_theta(x).transpose();
  return theta.cwiseMax(0.0).cwiseMin(1.0);
}

double ecg_misfit(const MatrixRM& measured, const SimulationResult& result, long field) {
  const long samples = result.samples(), leads = result.leads;
  if (samples != measured.rows() || leads != measured.cols()) {
    throw InputError("estimate: the simulation gave " + std::to_string(samples) + " × " + std::to_string(leads) +
                     " ECG samples, the measurement has " + std::to_string(measured.rows()) + " × " +
                     std::to_string(measured.cols()));
  }
  const float* y = result.ecg.data() + static_cast<size_t>(field * samples * leads);
  double sum = 0.0;
  for (long s = 0; s < samples; ++s) {
    for (long l = 0; l < leads; ++l) {
      const double r = measured(s, l) - static_cast<double>(y[s * leads + l]);
      sum += r * r;
    }
  }
  return -sum;
}

namespace {

/// Where a task's replay stands.
struct ReplayCursor {
  size_t value = 0, parameter = 0;
};

/// True when @p request can be answered from the task's replay; throws when it diverges from it.
bool answer_from_replay(const EstimationTask& task, ReplayCursor& cursor, const EstimatorRequest& request,
                        Eigen::VectorXd& values, long task_index) {
  const long q = request.fields();
  const EstimatorReport& replay = task.replay;
  if (cursor.value + static_cast<size_t>(q) > static_cast<size_t>(replay.values.size())) return false;
  const size_t width = static_cast<size_t>(request.parameters.cols());
  for (long i = 0; i < q; ++i) {
    for (size_t j = 0; j < width; ++j) {
      const size_t k = cursor.parameter + static_cast<size_t>(i) * width + j;
      const double asked = request.parameters(i, static_cast<long>(j));
      if (k >= replay.parameters.size() || std::memcmp(&asked, &replay.parameters[k], sizeof(double)) != 0) {
        throw Error("estimation " + std::to_string(task_index) + ": evaluation " + std::to_string(cursor.value + i) +
                    " asks for other parameters than its checkpoint recorded (options or inputs changed?)");
      }
    }
  }
  values = replay.values.segment(static_cast<long>(cursor.value), q);
  cursor.value += static_cast<size_t>(q);
  cursor.parameter += static_cast<size_t>(q) * width;
  return true;
}

/// Every unfinished estimator's proposal (GP fit, acquisition) at once on the OpenMP threads; the
/// wall time shared evenly among them, since they ran side by side.
void prepare_proposals(std::vector<EstimationTask>& tasks) {
  std::vector<std::exception_ptr> failures(tasks.size());
  const auto start = std::chrono::steady_clock::now();
#pragma omp parallel for schedule(dynamic)
  for (long t = 0; t < static_cast<long>(tasks.size()); ++t) {
    try {
      Estimator& estimator = *tasks[static_cast<size_t>(t)].estimator;
      if (!estimator.finished()) estimator.prepare_ask();
    } catch (...) {
      failures[static_cast<size_t>(t)] = std::current_exception();
    }
  }
  for (const std::exception_ptr& failure : failures) {
    if (failure) std::rethrow_exception(failure);
  }
  long preparing = 0;
  for (const EstimationTask& task : tasks) preparing += task.estimator->finished() ? 0 : 1;
  const double share_s = seconds_since(start) / static_cast<double>(std::max(1L, preparing));
  for (EstimationTask& task : tasks) {
    if (task.estimator->finished()) continue;
    task.seconds += share_s;
    task.propose_s += share_s;
  }
}

/// The requests of @p members (task indices) simulated as one ensemble run, each task told its values.
void simulate_together(std::vector<EstimationTask>& tasks, const std::vector<EstimatorRequest>& requests,
                       const std::vector<long>& members, EnsembleSimulator& simulator,
                       const TaskObserver& after_tell, Progress& progress) {
  long fields = 0;
  for (long t : members) fields += requests[static_cast<size_t>(t)].fields();
  MatrixRM theta(requests[static_cast<size_t>(members.front())].theta.rows(), fields);
  long column = 0;
  for (long t : members) {
    const MatrixRM& block = requests[static_cast<size_t>(t)].theta;
    theta.middleCols(column, block.cols()) = block;
    column += block.cols();
  }
  const auto start = std::chrono::steady_clock::now();
  const SimulationResult result = simulator.run(theta);
  const double per_field_s = seconds_since(start) / static_cast<double>(fields);
  column = 0;
  for (long t : members) {
    EstimationTask& task = tasks[static_cast<size_t>(t)];
    const long q = requests[static_cast<size_t>(t)].fields();
    const auto misfits = std::chrono::steady_clock::now();
    Eigen::VectorXd values(q);
    for (long i = 0; i < q; ++i) values(i) = ecg_misfit(*task.measured, result, column + i);
    const double simulation_s = per_field_s * static_cast<double>(q) + seconds_since(misfits);
    const auto told = std::chrono::steady_clock::now();
    if (task.estimator->wants_outputs()) {
      std::vector<MatrixRM> ecgs;
      for (long i = 0; i < q; ++i) ecgs.push_back(result.ecg_of(column + i));
      task.estimator->tell_outputs(ecgs);
    }
    column += q;
    task.estimator->tell(values);
    const double tell_s = seconds_since(told);
    task.seconds += tell_s + simulation_s;
    task.tell_s += tell_s;
    task.simulation_s += simulation_s;
    if (after_tell) after_tell(t, requests[static_cast<size_t>(t)]);
    progress.advance(q);
  }
  spdlog::debug("estimations: one ensemble run of {} fields for {} estimations", fields, members.size());
}

}  // namespace

void run_estimations(std::vector<EstimationTask>& tasks, const EstimationRunOptions& options,
                     const TaskObserver& after_tell) {
  long total = 0, done = 0;
  for (const EstimationTask& task : tasks) {
    total += task.estimator->report().budget;
    done += task.estimator->report().evaluations();
  }
  Progress progress("estimations", total, "evaluations");
  progress.advance(done);
  for (EstimationTask& task : tasks) {
    // An estimator that wants the ECGs simulates its points again, so it computes its proposals too.
    if (task.replay.evaluations() > 0 && !task.estimator->wants_outputs()) task.estimator->resume_from(task.replay);
  }
  std::vector<ReplayCursor> cursors(tasks.size());
  std::vector<EstimatorRequest> requests(tasks.size());
  for (;;) {
    prepare_proposals(tasks);
    // Ask everyone; replayed answers are told at once, so a resumed task catches up before any
    // simulation and its next request joins this round's ensemble.
    std::map<EnsembleSimulator*, std::vector<long>> pending;
    for (size_t t = 0; t < tasks.size(); ++t) {
      EstimationTask& task = tasks[t];
      while (!task.estimator->finished()) {
        auto mark = std::chrono::steady_clock::now();
        requests[t] = task.estimator->ask();
        const double ask_s = seconds_since(mark);
        task.seconds += ask_s;
        task.ask_s += ask_s;
        if (requests[t].fields() == 0) break;
        Eigen::VectorXd values;
        if (task.estimator->wants_outputs() ||
            !answer_from_replay(task, cursors[t], requests[t], values, static_cast<long>(t))) {
          pending[task.simulator].push_back(static_cast<long>(t));
          break;
        }
        mark = std::chrono::steady_clock::now();
        task.estimator->tell(values);
        const double tell_s = seconds_since(mark);
        task.seconds += tell_s;
        task.tell_s += tell_s;
        progress.advance(values.size());
      }
    }
    if (pending.empty()) break;
    // Ensemble runs of at most max_fields_per_run fields, whole requests each.
    for (auto& [simulator, waiting] : pending) {
      std::vector<long> members;
      long fields = 0;
      for (long t : waiting) {
        const long q = requests[static_cast<size_t>(t)].fields();
        if (!members.empty() && options.max_fields_per_run > 0 && fields + q > options.max_fields_per_run) {
          simulate_together(tasks, requests, members, *simulator, after_tell, progress);
          members.clear();
          fields = 0;
        }
        members.push_back(t);
        fields += q;
      }
      simulate_together(tasks, requests, members, *simulator, after_tell, progress);
    }
  }
  progress.finish();
}

}  // namespace cardiobo

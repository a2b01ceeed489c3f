// The simulation problem's rules that every backend shares (backend.hpp): its step counts and
// checks, the stimulus windows in steps, θ's range, and the names of the CUDA step paths.

#include "cardiobo/forward/backend.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "cardiobo/support/error.hpp"

namespace cardiobo {

long SimulationProblem::steps() const { return std::lround(duration / dt); }

long SimulationProblem::steps_per_sample() const { return std::max(1L, std::lround(sample_interval / dt)); }

void SimulationProblem::validate() const {
  const auto n = static_cast<size_t>(nodes());
  if (stimulus.onset.size() != n || stimulus.end.size() != n || stimulus.amplitude.size() != n) {
    throw InputError("simulate: the stimulus schedule does not cover every node");
  }
  if (reaction_substeps < 1 || reaction_substeps > 64) {
    throw InputError("simulate: time.reaction_substeps: " + std::to_string(reaction_substeps) + " is not in [1, 64]");
  }
  if (leads() > 0 && transfer.cols() != nodes()) {
    throw InputError("simulate: the ECG transfer matrix has " + std::to_string(transfer.cols()) + " columns for " +
                     std::to_string(nodes()) + " nodes");
  }
}

int first_step_at_or_after(double time, double dt) {
  if (!(time < std::numeric_limits<int>::max() * dt)) return std::numeric_limits<int>::max();
  long step = std::max(0L, static_cast<long>(std::ceil(time / dt)) - 1);
  while (static_cast<double>(step) * dt < time) ++step;
  while (step > 0 && static_cast<double>(step - 1) * dt >= time) --step;
  return static_cast<int>(step);
}

std::vector<int> first_steps_at_or_after(const std::vector<double>& times, double dt) {
  std::vector<int> steps(times.size());
  for (size_t i = 0; i < times.size(); ++i) steps[i] = first_step_at_or_after(times[i], dt);
  return steps;
}

void validate_theta(const MatrixRM& theta, long nodes, const std::string& source) {
  if (theta.rows() != nodes) {
    throw InputError(source + ": θ has " + std::to_string(theta.rows()) + " values per field, the heart has " +
                     std::to_string(nodes) + " nodes");
  }
  if (theta.cols() < 1) throw InputError(source + ": no θ field given");
  for (long i = 0; i < theta.rows(); ++i) {
    for (long b = 0; b < theta.cols(); ++b) {
      const double value = theta(i, b);
      if (!std::isfinite(value)) {
        throw InputError(source + ": θ of field " + std::to_string(b) + " at node " + std::to_string(i) + " is not finite");
      }
      if (value < 0.0 || value > 1.0) {
        throw InputError(source + ": θ of field " + std::to_string(b) + " at node " + std::to_string(i) + " = " +
                         std::to_string(value) + " is outside [0, 1]");
      }
    }
  }
}

std::string step_path_name(StepPath path) {
  switch (path) {
    case StepPath::Automatic: return "auto";
    case StepPath::PerStep: return "per-step";
    case StepPath::Resident: return "resident";
    case StepPath::DenseTiles: return "dense-tiles";
    case StepPath::Gather: return "gather";
  }
  return "auto";
}

StepPath parse_step_path(const std::string& text, const std::string& flag) {
  for (StepPath path : {StepPath::Automatic, StepPath::PerStep, StepPath::Resident, StepPath::DenseTiles, StepPath::Gather}) {
    if (text == step_path_name(path)) return path;
  }
  throw InputError(flag + " " + text + ": expected auto, per-step, resident, dense-tiles or gather");
}

}  // namespace cardiobo

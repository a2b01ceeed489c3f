// The CUDA ensemble simulator: the CPU backend's model (forward Euler, diffusion and reaction
// fused in one sweep, cardiobo/aliev_panfilov_math.hpp) on a GPU.
//
// Layout (ensemble_views.cuh). Nodes are reordered so that every 32 consecutive nodes form a
// compact cluster (a "slice", cardiobo/sliced_operator.hpp); the state is node-major N × B' (B' =
// B padded to a multiple of the fields F one thread block handles). A block owns one slice and F
// fields: it first stages the state of the slice's halo — the distinct stencil columns of its 32
// rows, about a tenth of its 32 × nnz gathers — into shared memory, then every thread computes P
// fields of one row from there, with the operator streamed in SELL-32 order (coalesced, 16-bit
// halo indices). So each non-zero costs one shared-memory load per P fields instead of an L2
// gather per field (step_per_step.cu).
//
// Time. One kernel per step; the steps of a sampling period, the cuBLAS ECG product Y = H u and
// its copy into the record are captured once in a CUDA graph and replayed, so a step costs a
// graph node rather than a host launch. The kernels find the step number in a device counter
// that the graph advances, which is what lets one graph serve every period.
//
// Small hearts with few fields are bound by latency, not bandwidth: there a "resident" plan runs
// a whole sampling period in one kernel on a thread-block cluster that keeps the state in shared
// memory (step_resident.cu); a model of both paths' step times picks one (step_plan.cu).
// Launches too small to fill the SMs split each row over several threads, and halos too wide to
// stage (large hearts, many fields) are read through L1 instead (step_gather.cu); the rules are
// in step_rules.hpp. Many fields at once can instead take each slice's operator as a dense tile
// on the tensor cores (step_dense_tiles.cu, 3×TF32), reached through StepPath::DenseTiles. The
// run loop's small kernels (ECG record, reordering, blow-up search) are in
// ensemble_run_kernels.cu.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "cardiobo/forward/backend.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/support/log.hpp"
#include "cardiobo/support/progress.hpp"
#include "cardiobo/forward/sliced_operator.hpp"
#include "cuda/cuda_check.hpp"
#include "cuda/device_buffer.hpp"
#include "cuda/device_query.hpp"
#include "cardiobo/backend/seam.hpp"
#include "cuda/ensemble_run_kernels.cuh"
#include "cuda/ensemble_views.cuh"
#include "cuda/step_dense_tiles.cuh"
#include "cuda/step_gather.cuh"
#include "cuda/step_per_step.cuh"
#include "cuda/step_plan.cuh"
#include "cuda/step_resident.cuh"

namespace cardiobo::cuda {

namespace {

using namespace detail;

/// Wall time of a run's phases, logged at debug level (--verbose): what a run costs beyond its
/// steps (docs/performance.md). Each mark waits for the stream, so it is active only when the
/// message will be shown.
class RunPhases {
 public:
  RunPhases(cudaStream_t stream, bool active) : stream_(stream), active_(active), last_(std::chrono::steady_clock::now()) {}
  /// Ends the phase @p name here.
  void mark(const std::string& name) {
    if (!active_) return;
    CARDIOBO_CUDA_CHECK(cudaStreamSynchronize(stream_));
    const auto now = std::chrono::steady_clock::now();
    char part[96];
    std::snprintf(part, sizeof part, "%s%s %.2f ms", summary_.empty() ? "" : ", ", name.c_str(),
                  std::chrono::duration<double, std::milli>(now - last_).count());
    summary_ += part;
    last_ = now;
  }
  void log(const std::string& label) const {
    if (active_) log_debug(label + ": " + summary_);
  }

 private:
  cudaStream_t stream_;
  bool active_;
  std::chrono::steady_clock::time_point last_;
  std::string summary_;
};

/// The stimulus windows (backend.hpp's rule) of the nodes in slice order.
std::vector<int> step_windows(const std::vector<double>& times, const std::vector<long>& order, double dt) {
  std::vector<int> out(order.size());
  for (size_t k = 0; k < order.size(); ++k) out[k] = first_step_at_or_after(times[static_cast<size_t>(order[k])], dt);
  return out;
}

std::vector<float> permuted(const std::vector<double>& values, const std::vector<long>& order) {
  std::vector<float> out(order.size());
  for (size_t k = 0; k < order.size(); ++k) out[k] = static_cast<float>(values[static_cast<size_t>(order[k])]);
  return out;
}

class CudaEnsembleSimulator final : public EnsembleSimulator {
 public:
  CudaEnsembleSimulator(const SimulationProblem& problem, int ordinal, StepPath kernel)
      : problem_(problem), ordinal_(ordinal), kernel_(kernel) {
    CARDIOBO_CUDA_CHECK(cudaSetDevice(ordinal_));
    const long n = problem.nodes();
    std::vector<long> order(static_cast<size_t>(n));
    for (long k = 0; k < n; ++k) order[static_cast<size_t>(k)] = k;
    if (problem.coordinates.rows() == n) order = locality_order(problem.coordinates, kSliceRows);
    sliced_ = std::make_unique<DeviceOperator>(slice_operator(problem.diffusion, order, kSliceRows));
    original_node_ = DeviceBuffer<std::int32_t>(std::vector<std::int32_t>(order.begin(), order.end()));
    first_bad_.grow_to(2);
    stimulus_first_ = DeviceBuffer<int>(step_windows(problem.stimulus.onset, order, problem.dt));
    stimulus_last_ = DeviceBuffer<int>(step_windows(problem.stimulus.end, order, problem.dt));
    amplitude_ = DeviceBuffer<float>(permuted(problem.stimulus.amplitude, order));
    if (problem.leads() > 0) {
      std::vector<float> h(static_cast<size_t>(problem.leads() * n));
      for (long l = 0; l < problem.leads(); ++l) {
        for (long k = 0; k < n; ++k) h[static_cast<size_t>(l * n + k)] = static_cast<float>(problem.transfer(l, order[static_cast<size_t>(k)]));
      }
      transfer_ = DeviceBuffer<float>(h);
    }
    // cuBLAS inside a captured graph must not allocate: it gets its own workspace.
    blas_workspace_ = DeviceBuffer<unsigned char>(4u << 20);
    CARDIOBO_CUBLAS_CHECK(cublasSetStream(blas_.get(), stream_.get()));
    CARDIOBO_CUBLAS_CHECK(cublasSetWorkspace(blas_.get(), blas_workspace_.data(), blas_workspace_.size()));
    allow_large_halos();
    cudaDeviceProp properties{};
    CARDIOBO_CUDA_CHECK(cudaGetDeviceProperties(&properties, ordinal_));
    name_ = properties.name;
    operator_streamed_ = sliced_->host.padded_entries() * kSliceEntryBytes > static_cast<long>(properties.l2CacheSize);
    planner_ = std::make_unique<StepPlanner>(
        problem_, *sliced_,
        PlanDevice{name_, static_cast<long>(properties.sharedMemPerBlockOptin), properties.multiProcessorCount,
                   compute_capability(ordinal_), operator_streamed_});
    plan_.description = "no run yet";
  }

  std::string description() const override {
    return "cuda:" + std::to_string(ordinal_) + " (" + name_ + ", float32, " + plan_.description + ")";
  }

  NodeStepCost cost_per_node_step(long fields) const override {
    const double per_row = static_cast<double>(sliced_->host.nonzeros) / static_cast<double>(sliced_->host.nodes);
    const double reaction = kReactionFlopsPerNodeStep * static_cast<double>(problem_.reaction_substeps);
    const double flops = 2.0 * per_row + reaction;
    // The operator (4-byte value + 2-byte halo index per non-zero) is read once per launch and
    // shared by the fields; per node-field: u, v read and written, θ, activation, repolarisation read.
    const double per_launch = per_row * kSliceEntryBytes / static_cast<double>(fields) + 7.0 * sizeof(float);
    if (plan_.dense_fields > 0) {
      // The tile (4 bytes per entry of 32 × K per slice) once per step for all fields.
      const double tile_per_row =
          4.0 * static_cast<double>(planner_->dense_tiles().host.values.size()) / static_cast<double>(problem_.nodes());
      return {tile_per_row / static_cast<double>(fields) + 7.0 * sizeof(float), 2.0 * tile_per_row / 4.0 + reaction,
              "dense slice tiles (float, 32 × halo) once per step for all fields; u, v read and written, θ, activation, "
              "repolarisation read"};
    }
    if (plan_.resident.cluster > 0) {
      return {per_launch / static_cast<double>(problem_.steps_per_sample()), flops,
              "resident: operator and state read, state written once per sampling period (" +
                  std::to_string(problem_.steps_per_sample()) + " steps), on chip in between"};
    }
    return {per_launch, flops,
            "sliced operator (float value + 16-bit halo index) once per step for all fields; u, v read and written, θ, "
            "activation, repolarisation read"};
  }

  SimulationResult run(const MatrixRM& theta_in) override;

 private:
  /// y (B × L column-major) = (H u)ᵀ for the state buffer @p u.
  void ecg_product(const float* u, long fields, long padded_fields, float* y);
  /// ecg_product of @p u into the record's sample at step *counter + @p local_step (store_sample).
  void record_sample(const float* u, long fields, long padded_fields, float* scratch, float* ecg, long samples,
                     long local_step);

  SimulationProblem problem_;
  int ordinal_;
  StepPath kernel_;
  std::string name_;
  /// Steps [@p local_step, @p local_step + @p count) of the current launch series.
  void advance(const StateView& state, long local_step, long count);

  std::unique_ptr<DeviceOperator> sliced_;  ///< 32-row slices, the per-step kernel's
  bool operator_streamed_ = false;          ///< the sliced operator exceeds L2, so each step reads it from DRAM
  std::unique_ptr<StepPlanner> planner_;    ///< with the resident plans' operators and the dense tiles it built
  StepPlan plan_;                           ///< the last run's
  CudaStream stream_;
  CublasHandle blas_;
  DeviceBuffer<unsigned char> blas_workspace_;
  DeviceBuffer<int> stimulus_first_, stimulus_last_;
  DeviceBuffer<float> amplitude_, transfer_;
  DeviceBuffer<std::int32_t> original_node_;  ///< the problem's index of each node in slice order
  ModelConstants constants_{};
  DeviceBuffer<long> step_counter_{1};
  /// A run's device arrays, kept for the next run (grow_to).
  struct RunArrays {
    DeviceBuffer<float> theta, u_even, u_odd, v, activation, repolarisation;
    DeviceBuffer<float> problem_order;  ///< node-fields on their way in or out, N × B in the problem's order
    DeviceBuffer<float> ecg;      ///< B × T × L
    DeviceBuffer<float> scratch;  ///< one sample's ECG, B × L column-major
    DeviceBuffer<unsigned long long> first_bad{2};
  } run_;
  PinnedBuffer<float> staging_;  ///< θ on the way in; ECG, activation, repolarisation and snapshots on the way out
  PinnedBuffer<unsigned long long> first_bad_;
};

void CudaEnsembleSimulator::ecg_product(const float* u, long fields, long padded_fields, float* y) {
  if (problem_.leads() == 0) return;
  // Row-major Y (L×B) = H (L×N) · U (N×B') restricted to the B real fields is, in cuBLAS's
  // column-major terms, Yᵀ (B×L) = Uᵀ (B×N, leading dimension B') · Hᵀ (N×L).
  const float one = 1.0f, zero = 0.0f;
  CARDIOBO_CUBLAS_CHECK(cublasSgemm(blas_.get(), CUBLAS_OP_N, CUBLAS_OP_N, static_cast<int>(fields),
                                    static_cast<int>(problem_.leads()), static_cast<int>(problem_.nodes()), &one, u,
                                    static_cast<int>(padded_fields), transfer_.data(), static_cast<int>(problem_.nodes()),
                                    &zero, y, static_cast<int>(fields)));
}

void CudaEnsembleSimulator::record_sample(const float* u, long fields, long padded_fields, float* scratch, float* ecg,
                                          long samples, long local_step) {
  ecg_product(u, fields, padded_fields, scratch);
  launch_store_sample(scratch, ecg, static_cast<int>(fields), static_cast<int>(problem_.leads()), samples, step_counter_.data(),
                      static_cast<int>(local_step), static_cast<int>(problem_.steps_per_sample()), stream_.get());
}

void CudaEnsembleSimulator::advance(const StateView& state, long local_step, long count) {
  const auto dt = static_cast<float>(problem_.dt);
  if (plan_.dense_fields > 0) {
    const DeviceDenseTiles& tiles = planner_->dense_tiles();
    for (long k = local_step; k < local_step + count; ++k) {
      launch_dense_step(plan_.dense_fields, sliced_->view(), tiles.view(), state,
                        Clock{step_counter_.data(), static_cast<int>(k), dt}, constants_, tiles.host.max_steps(),
                        stream_.get());
    }
    return;
  }
  if (plan_.resident.cluster > 0) {
    const DeviceOperator& op = planner_->resident_operator(plan_.resident.rows);
    launch_resident(plan_.resident, op.view(), state, Clock{step_counter_.data(), static_cast<int>(local_step), dt}, constants_,
                    static_cast<int>(count), stream_.get());
    return;
  }
  if (plan_.gather) {
    for (long k = local_step; k < local_step + count; ++k) {
      launch_gathered_step(plan_.fields_per_block, sliced_->view(), state, Clock{step_counter_.data(), static_cast<int>(k), dt},
                           constants_, stream_.get());
    }
    return;
  }
  for (long k = local_step; k < local_step + count; ++k) {
    launch_step(StepShape{plan_.fields_per_block, plan_.row_split, operator_streamed_}, sliced_->view(), state,
                Clock{step_counter_.data(), static_cast<int>(k), dt}, constants_, sliced_->host.max_halo(), stream_.get());
  }
}

SimulationResult CudaEnsembleSimulator::run(const MatrixRM& theta_in) {
  CARDIOBO_CUDA_CHECK(cudaSetDevice(ordinal_));
  const long n = problem_.nodes();
  validate_theta(theta_in, n, "simulate");
  const long fields = theta_in.cols();
  RunPhases phases(stream_.get(), debug_logging());
  plan_ = planner_->plan(kernel_, fields);
  const long per_block = plan_.fields_per_block;
  const long padded = (fields + per_block - 1) / per_block * per_block;
  const long total = n * padded;
  const long leads = problem_.leads();
  const long steps = problem_.steps(), per_sample = problem_.steps_per_sample();
  const long samples = steps / per_sample + 1;
  const long ecg_values = fields * samples * leads;
  // The run's arrays outlive it, so that a simulator run many times (an optimiser's batches)
  // allocates once; host transfers go through one page-locked buffer (fresh pageable arrays every
  // run would cost more than the rest of a run's fixed part: docs/performance.md).
  for (DeviceBuffer<float>* buffer : {&run_.theta, &run_.u_even, &run_.u_odd, &run_.v, &run_.activation, &run_.repolarisation}) {
    grow_to(*buffer, static_cast<size_t>(total));
  }
  grow_to(run_.ecg, static_cast<size_t>(std::max<long>(1, ecg_values)));
  grow_to(run_.scratch, static_cast<size_t>(std::max<long>(1, fields * leads)));
  const long node_fields = n * fields;
  grow_to(run_.problem_order, static_cast<size_t>(2 * node_fields));
  staging_.grow_to(static_cast<size_t>(ecg_values + 2 * node_fields));
  // θ goes up in the problem's order and into slice order on the device (to_slice_order).
  float* theta = staging_.data();
  std::copy(theta_in.data(), theta_in.data() + node_fields, theta);
  CARDIOBO_CUDA_CHECK(cudaMemcpyAsync(run_.problem_order.data(), theta, node_fields * sizeof(float), cudaMemcpyHostToDevice,
                                      stream_.get()));
  const int fill_blocks = static_cast<int>(std::min(1024L, (total + 255) / 256));
  launch_to_slice_order(run_.problem_order.data(), run_.theta.data(), original_node_.data(), n, static_cast<int>(fields),
                        static_cast<int>(padded), fill_blocks, stream_.get());
  CARDIOBO_CUDA_CHECK(cudaMemsetAsync(run_.u_even.data(), 0, total * sizeof(float), stream_.get()));
  CARDIOBO_CUDA_CHECK(cudaMemsetAsync(run_.v.data(), 0, total * sizeof(float), stream_.get()));
  launch_fill_values(run_.activation.data(), total, std::numeric_limits<float>::quiet_NaN(), fill_blocks, stream_.get());
  launch_fill_values(run_.repolarisation.data(), total, std::numeric_limits<float>::quiet_NaN(), fill_blocks, stream_.get());
  phases.mark("state upload");
  const auto& p = problem_.model;
  constants_ = reaction_constants<float>(p, problem_.reaction_substeps);
  float* const u_even = run_.u_even.data();
  float* const u_odd = run_.u_odd.data();
  float* const scratch = run_.scratch.data();
  float* const ecg = run_.ecg.data();
  const StateView state{u_even, u_odd, run_.v.data(), run_.theta.data(), run_.activation.data(), run_.repolarisation.data(),
                        stimulus_first_.data(), stimulus_last_.data(), amplitude_.data(), static_cast<int>(padded)};

  SimulationResult result;
  result.fields = fields;
  result.nodes = n;
  result.leads = leads;
  const long per_snapshot =
      problem_.snapshot_interval > 0.0 ? std::max(1L, std::lround(problem_.snapshot_interval / problem_.dt)) : 0;
  for (long s = 0; s < samples; ++s) result.sample_times.push_back(s * per_sample * problem_.dt);
  CARDIOBO_CUDA_CHECK(cudaMemsetAsync(step_counter_.data(), 0, sizeof(long), stream_.get()));
  record_sample(u_even, fields, padded, scratch, ecg, samples, 0);

  // A graph covers one sampling period, two when the period is odd so that every replay starts
  // from the even buffer. Snapshots are taken between replays, so they need to fall on them.
  const long graph_steps = per_sample % 2 == 0 ? per_sample : 2 * per_sample;
  const bool use_graph = per_snapshot == 0 || per_snapshot % graph_steps == 0;
  const long replays = use_graph ? steps / graph_steps : 0;
  // Node-fields go back in the problem's node order, N × B, without the padding fields.
  auto to_problem_order_at = [&](const float* sliced, float* original) {
    launch_to_problem_order(sliced, original, original_node_.data(), n, static_cast<int>(fields), static_cast<int>(padded),
                            fill_blocks, stream_.get());
  };
  auto take_snapshot = [&](long step) {
    result.snapshot_times.push_back(step * problem_.dt);
    to_problem_order_at((step & 1) ? u_odd : u_even, run_.problem_order.data());
    CARDIOBO_CUDA_CHECK(cudaMemcpyAsync(staging_.data(), run_.problem_order.data(), node_fields * sizeof(float),
                                        cudaMemcpyDeviceToHost, stream_.get()));
    CARDIOBO_CUDA_CHECK(cudaStreamSynchronize(stream_.get()));
    result.snapshots.insert(result.snapshots.end(), staging_.data(), staging_.data() + node_fields);
  };
  if (per_snapshot > 0) take_snapshot(0);
  phases.mark("first sample");
  Progress progress("simulating " + std::to_string(fields) + " field(s) on the GPU", steps, "steps");
  if (replays > 0) {
    CARDIOBO_CUDA_CHECK(cudaStreamBeginCapture(stream_.get(), cudaStreamCaptureModeThreadLocal));
    for (long local = 0; local < graph_steps; local += per_sample) {
      advance(state, local, per_sample);
      record_sample(((local + per_sample) & 1) ? u_odd : u_even, fields, padded, scratch, ecg, samples, local + per_sample);
    }
    launch_advance_counter(step_counter_.data(), static_cast<int>(graph_steps), stream_.get());
    const CudaGraphExec graph = CudaGraphExec::end_capture(stream_.get());
    phases.mark("graph capture");
    for (long replay = 0; replay < replays; ++replay) {
      graph.launch(stream_.get());
      const long done = (replay + 1) * graph_steps;
      if (per_snapshot > 0 && done % per_snapshot == 0) take_snapshot(done);
      progress.advance(graph_steps);
    }
  }
  // The steps no whole replay covers (all of them when snapshots do not fall between replays) run
  // by direct launches up to the next sample or snapshot; the counter holds the steps the replays did.
  const long first = replays * graph_steps;
  for (long step = first; step < steps;) {
    long next = std::min(steps, (step / per_sample + 1) * per_sample);
    if (per_snapshot > 0) next = std::min(next, (step / per_snapshot + 1) * per_snapshot);
    advance(state, step - first, next - step);
    if (next % per_sample == 0) {
      record_sample((next & 1) ? u_odd : u_even, fields, padded, scratch, ecg, samples, next - first);
    }
    if (per_snapshot > 0 && next % per_snapshot == 0) take_snapshot(next);
    progress.advance(next - step);
    step = next;
  }
  CARDIOBO_CUDA_CHECK(cudaStreamSynchronize(stream_.get()));
  phases.mark(std::to_string(steps) + " steps");
  progress.finish();

  // A blow-up is found on the device, so that a run copies back only what it returns: the earliest
  // non-finite ECG sample (and its first field), then — for what no sample saw — the final state's
  // first non-finite node-field in the problem's order.
  CARDIOBO_CUDA_CHECK(cudaMemsetAsync(run_.first_bad.data(), 0xff, 2 * sizeof(unsigned long long), stream_.get()));
  const float* final_u = (steps & 1) ? u_odd : u_even;
  launch_find_non_finite(ecg, ecg_values, static_cast<int>(leads), samples, final_u, n, static_cast<int>(padded),
                         static_cast<int>(fields), original_node_.data(), run_.first_bad.data(), fill_blocks, stream_.get());
  CARDIOBO_CUDA_CHECK(cudaMemcpyAsync(first_bad_.data(), run_.first_bad.data(), 2 * sizeof(unsigned long long),
                                      cudaMemcpyDeviceToHost, stream_.get()));
  CARDIOBO_CUDA_CHECK(cudaStreamSynchronize(stream_.get()));
  const unsigned long long* first_bad = first_bad_.data();
  if (first_bad[0] != kNoFailure) {
    const long s = static_cast<long>(first_bad[0]) / fields, b = static_cast<long>(first_bad[0]) % fields;
    throw NumericalError("simulate: the state became non-finite by step " + std::to_string(s * per_sample) +
                         " (t = " + std::to_string(s * per_sample * problem_.dt * p.ms_per_unit) + " ms), field " +
                         std::to_string(b) + "; reduce the time step");
  }
  if (first_bad[1] != kNoFailure) {
    const long k = static_cast<long>(first_bad[1]);
    throw NumericalError("simulate: the state became non-finite at node " + std::to_string(k / fields) + ", field " +
                         std::to_string(k % fields) + "; reduce the time step");
  }
  phases.mark("finiteness check");

  // The ECG is already in the CPU backend's layout, B × T × L (store_sample).
  float* const staged_ecg = staging_.data();
  float* const staged_activation = staged_ecg + ecg_values;
  float* const staged_repolarisation = staged_activation + node_fields;
  to_problem_order_at(run_.activation.data(), run_.problem_order.data());
  to_problem_order_at(run_.repolarisation.data(), run_.problem_order.data() + node_fields);
  CARDIOBO_CUDA_CHECK(cudaMemcpyAsync(staged_ecg, ecg, ecg_values * sizeof(float), cudaMemcpyDeviceToHost, stream_.get()));
  CARDIOBO_CUDA_CHECK(cudaMemcpyAsync(staged_activation, run_.problem_order.data(), 2 * node_fields * sizeof(float),
                                      cudaMemcpyDeviceToHost, stream_.get()));
  CARDIOBO_CUDA_CHECK(cudaStreamSynchronize(stream_.get()));
  result.ecg.assign(staged_ecg, staged_ecg + ecg_values);
  result.activation.assign(staged_activation, staged_activation + node_fields);
  result.repolarisation.assign(staged_repolarisation, staged_repolarisation + node_fields);
  phases.mark("read-back");
  phases.log("cuda simulate " + std::to_string(n) + " nodes × " + std::to_string(fields) + " fields (" + plan_.description + ")");
  return result;
}

}  // namespace

std::unique_ptr<EnsembleSimulator> make_ensemble_simulator(const SimulationProblem& problem, Precision precision,
                                                           int ordinal, StepPath kernel) {
  if (precision != Precision::Float32) throw DeviceError("--device cuda: the CUDA simulator computes in float32");
  return std::make_unique<CudaEnsembleSimulator>(problem, ordinal, kernel);
}

}  // namespace cardiobo::cuda

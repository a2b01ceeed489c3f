// The CUDA ensemble simulator: the CPU backend's model (forward Euler, diffusion and reaction
// fused in one sweep) on a GPU.
//
// Layout. Nodes are reordered so that every 32 consecutive nodes form a compact cluster (a
// "slice", cardiobo/sliced_operator.hpp); the state is node-major N × B' (B' = B padded to a
// multiple of the fields F one thread block handles). A block owns one slice and F fields: it
// first stages the state of the slice's halo — the distinct stencil columns of its 32 rows, about
// a tenth of its 32 × nnz gathers — into shared memory, then every thread computes P fields of one
// row from there, with the operator streamed in SELL-32 order (coalesced, 16-bit halo indices).
// So each non-zero costs one shared-memory load per P fields instead of an L2 gather per field.
//
// Time. One kernel per step; the steps of a sampling period, the cuBLAS ECG product Y = H u and
// its copy into the ECG record are captured once in a CUDA graph and replayed, so a step costs a
// graph node rather than a host launch. The kernels find the step number in a device counter
// that the graph advances, which is what lets one graph serve every period.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "cardiobo/backend.hpp"
#include "cardiobo/error.hpp"
#include "cardiobo/progress.hpp"
#include "cardiobo/sliced_operator.hpp"
#include "cuda/cuda_check.hpp"
#include "cuda/device_buffer.hpp"
#include "cuda/ensemble_cuda.hpp"

namespace cardiobo::cuda {

namespace {

constexpr int kSliceRows = 32;
/// Shared memory a block may use for its halo: two blocks per SM still fit in H100's 228 KB.
constexpr long kMaxHaloBytes = 100 * 1024;

struct ModelConstants {
  float k, epsilon0, mu1, mu2, epsilon_constant;
  int constant_epsilon;
};

struct OperatorView {
  const std::int32_t* halo_start;
  const std::int32_t* halo_nodes;
  const std::int64_t* entry_start;
  const float* values;
  const std::uint16_t* local_columns;
  const std::int32_t* row_nonzeros;
  int nodes;
};

struct StateView {
  float* u_even;        ///< the state at even steps
  float* u_odd;         ///< the state at odd steps
  float* v;
  const float* theta;
  float* activation;
  float* repolarisation;
  const int* stimulus_first;  ///< first step with stimulus current
  const int* stimulus_last;   ///< first step without it again
  const float* amplitude;
  int padded_fields;
};

struct Clock {
  const long* step_counter;  ///< steps completed before this graph replay (or direct launch series)
  int local_step;            ///< offset of this launch within it
  float dt;
};

template <int P>
__device__ __forceinline__ void load_fields(const float* p, float (&x)[P]) {
  if constexpr (P == 4) {
    const float4 q = *reinterpret_cast<const float4*>(p);
    x[0] = q.x, x[1] = q.y, x[2] = q.z, x[3] = q.w;
  } else if constexpr (P == 2) {
    const float2 q = *reinterpret_cast<const float2*>(p);
    x[0] = q.x, x[1] = q.y;
  } else {
    x[0] = *p;
  }
}

template <int P>
__device__ __forceinline__ void store_fields(float* p, const float (&x)[P]) {
  if constexpr (P == 4) {
    *reinterpret_cast<float4*>(p) = make_float4(x[0], x[1], x[2], x[3]);
  } else if constexpr (P == 2) {
    *reinterpret_cast<float2*>(p) = make_float2(x[0], x[1]);
  } else {
    *p = x[0];
  }
}

/// One forward-Euler step of F = P·T fields of one slice: block = 32 rows × T threads, each
/// thread P consecutive fields of one row.
template <int P, int T>
__global__ void __launch_bounds__(kSliceRows * T)
    sliced_euler_step(OperatorView op, StateView s, Clock clock, ModelConstants m) {
  extern __shared__ float halo_state[];  // halo × F
  constexpr int F = P * T;
  const long step = *clock.step_counter + clock.local_step;
  const float* __restrict__ u = (step & 1) ? s.u_odd : s.u_even;
  float* __restrict__ u_next = (step & 1) ? s.u_even : s.u_odd;
  const int slice = blockIdx.x;
  const int field0 = blockIdx.y * F;
  const int halo0 = op.halo_start[slice];
  const int halo = op.halo_start[slice + 1] - halo0;
  // Eight independent gathers in flight per thread: one at a time, the staging is a chain of
  // L2 round trips and costs more than the products that follow.
  constexpr int kInFlight = 8;
  for (int base = threadIdx.x; base < halo * T; base += kInFlight * blockDim.x) {
    int node[kInFlight];
#pragma unroll
    for (int j = 0; j < kInFlight; ++j) {
      const int index = base + j * blockDim.x;
      node[j] = index < halo * T ? op.halo_nodes[halo0 + index / T] : -1;
    }
    float x[kInFlight][P];
#pragma unroll
    for (int j = 0; j < kInFlight; ++j) {
      const int lane = (base + j * blockDim.x) % T;
      if (node[j] >= 0) load_fields<P>(u + static_cast<long>(node[j]) * s.padded_fields + field0 + lane * P, x[j]);
    }
#pragma unroll
    for (int j = 0; j < kInFlight; ++j) {
      const int index = base + j * blockDim.x;
      if (node[j] >= 0) store_fields<P>(halo_state + (index / T) * F + (index % T) * P, x[j]);
    }
  }
  __syncthreads();

  const int r = threadIdx.x / T, lane = threadIdx.x - r * T;
  const int row = slice * kSliceRows + r;
  if (row >= op.nodes) return;
  // Four consecutive non-zeros of the row per iteration: one 16-byte load of values, one 8-byte
  // load of halo indices (sliced_operator.hpp), and each row stops at its own length.
  const long first = op.entry_start[slice];
  const int groups = op.row_nonzeros[row] / 4;
  const float4* __restrict__ values = reinterpret_cast<const float4*>(op.values + first) + r;
  const uint2* __restrict__ columns = reinterpret_cast<const uint2*>(op.local_columns + first) + r;
  float diffusion[P] = {};
  auto accumulate = [&](float a, unsigned column) {
    float x[P];
    load_fields<P>(halo_state + column * F + lane * P, x);
#pragma unroll
    for (int p = 0; p < P; ++p) diffusion[p] = fmaf(a, x[p], diffusion[p]);
  };
#pragma unroll 4
  for (int g = 0; g < groups; ++g) {
    const float4 a = values[g * kSliceRows];
    const uint2 c = columns[g * kSliceRows];
    accumulate(a.x, c.x & 0xffffu);
    accumulate(a.y, c.x >> 16);
    accumulate(a.z, c.y & 0xffffu);
    accumulate(a.w, c.y >> 16);
  }

  const long index = static_cast<long>(row) * s.padded_fields + field0 + lane * P;
  const float t = static_cast<float>(step) * clock.dt;
  const float current = (step >= s.stimulus_first[row] && step < s.stimulus_last[row]) ? s.amplitude[row] : 0.0f;
  float ui[P], vi[P], th[P], un[P], vn[P], act[P], rep[P];
  load_fields<P>(u + index, ui);
  load_fields<P>(s.v + index, vi);
  load_fields<P>(s.theta + index, th);
  load_fields<P>(s.activation + index, act);
  load_fields<P>(s.repolarisation + index, rep);
  bool crossed = false;
#pragma unroll
  for (int p = 0; p < P; ++p) {
    // Aliev & Panfilov 1996 (cardiobo/aliev_panfilov.hpp, the same formula as the CPU backend).
    const float du = -m.k * ui[p] * (ui[p] - th[p]) * (ui[p] - 1.0f) - ui[p] * vi[p] + current;
    const float epsilon = m.constant_epsilon ? m.epsilon_constant : m.epsilon0 + m.mu1 * vi[p] / (ui[p] + m.mu2);
    const float dv = epsilon * (-vi[p] - m.k * ui[p] * (ui[p] - th[p] - 1.0f));
    un[p] = ui[p] + clock.dt * (diffusion[p] + du);
    vn[p] = vi[p] + clock.dt * dv;
    if (ui[p] < 0.5f && un[p] >= 0.5f && isnan(act[p])) {
      act[p] = t + clock.dt * (0.5f - ui[p]) / (un[p] - ui[p]);
      crossed = true;
    } else if (ui[p] >= 0.5f && un[p] < 0.5f && !isnan(act[p]) && isnan(rep[p])) {
      rep[p] = t + clock.dt * (ui[p] - 0.5f) / (ui[p] - un[p]);
      crossed = true;
    }
  }
  store_fields<P>(u_next + index, un);
  store_fields<P>(s.v + index, vn);
  if (crossed) {
    store_fields<P>(s.activation + index, act);
    store_fields<P>(s.repolarisation + index, rep);
  }
}

/// Copies the ECG of the sample just computed (scratch, B × L column-major) into the record.
__global__ void store_sample(const float* scratch, float* ecg, long values, const long* step_counter, int local_step,
                             int steps_per_sample) {
  const long sample = (*step_counter + local_step) / steps_per_sample;
  for (long k = blockIdx.x * static_cast<long>(blockDim.x) + threadIdx.x; k < values; k += gridDim.x * static_cast<long>(blockDim.x)) {
    ecg[sample * values + k] = scratch[k];
  }
}

__global__ void advance_counter(long* step_counter, int steps) { *step_counter += steps; }

/// Fields per block F: the least estimated cost padded(B) · (1 + 2/F) — padding B to a multiple of
/// F computes dead fields, while each non-zero's operator load (6 B, plus the loop) is shared by
/// the F fields and costs about two 4-byte state loads from shared memory — among the F whose
/// halo fits kMaxHaloBytes.
int fields_per_block(long fields, long max_halo) {
  int best = 1;
  double best_cost = 3.0 * static_cast<double>(fields);
  for (int f : {2, 4, 8, 16, 32}) {
    if (max_halo * f * static_cast<long>(sizeof(float)) > kMaxHaloBytes) break;
    const double cost = static_cast<double>((fields + f - 1) / f * f) * (1.0 + 2.0 / f);
    if (cost < best_cost) best = f, best_cost = cost;
  }
  return best;
}

template <int P, int T>
void launch_step(const OperatorView& op, const StateView& s, const Clock& clock, const ModelConstants& m, long halo_bytes,
                 cudaStream_t stream) {
  static_assert(P * T <= 32, "a block handles at most 32 fields");
  const dim3 grid(static_cast<unsigned>((op.nodes + kSliceRows - 1) / kSliceRows),
                  static_cast<unsigned>(s.padded_fields / (P * T)));
  sliced_euler_step<P, T><<<grid, kSliceRows * T, halo_bytes, stream>>>(op, s, clock, m);
  CARDIOBO_CUDA_CHECK_LAUNCH();
}

/// Lets every kernel variant use up to kMaxHaloBytes of dynamic shared memory (above the 48 KB
/// default); once per simulator, outside any graph capture.
void allow_large_halos() {
  auto allow = [](auto kernel) {
    CARDIOBO_CUDA_CHECK(cudaFuncSetAttribute(kernel, cudaFuncAttributeMaxDynamicSharedMemorySize, static_cast<int>(kMaxHaloBytes)));
  };
  allow(sliced_euler_step<1, 1>);
  allow(sliced_euler_step<2, 1>);
  allow(sliced_euler_step<4, 1>);
  allow(sliced_euler_step<4, 2>);
  allow(sliced_euler_step<4, 4>);
  allow(sliced_euler_step<4, 8>);
}

void launch_step(int fields_per_block, const OperatorView& op, const StateView& s, const Clock& clock,
                 const ModelConstants& m, long max_halo, cudaStream_t stream) {
  const long halo_bytes = max_halo * fields_per_block * static_cast<long>(sizeof(float));
  switch (fields_per_block) {
    case 1: return launch_step<1, 1>(op, s, clock, m, halo_bytes, stream);
    case 2: return launch_step<2, 1>(op, s, clock, m, halo_bytes, stream);
    case 4: return launch_step<4, 1>(op, s, clock, m, halo_bytes, stream);
    case 8: return launch_step<4, 2>(op, s, clock, m, halo_bytes, stream);
    case 16: return launch_step<4, 4>(op, s, clock, m, halo_bytes, stream);
    case 32: return launch_step<4, 8>(op, s, clock, m, halo_bytes, stream);
    default: throw DeviceError("cuda simulator: no kernel for " + std::to_string(fields_per_block) + " fields per block");
  }
}

/// The first step s whose time s·dt is at or after @p time, by the CPU backend's own test (the
/// double product s·dt against the double time), so that both backends switch the stimulus on and
/// off at the same step; INT_MAX for a stimulus that never comes.
int first_step_at_or_after(double time, double dt) {
  if (!(time < std::numeric_limits<int>::max() * dt)) return std::numeric_limits<int>::max();
  long step = std::max(0L, static_cast<long>(std::ceil(time / dt)) - 1);
  while (static_cast<double>(step) * dt < time) ++step;
  while (step > 0 && static_cast<double>(step - 1) * dt >= time) --step;
  return static_cast<int>(step);
}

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
  CudaEnsembleSimulator(const SimulationProblem& problem, int ordinal) : problem_(problem), ordinal_(ordinal) {
    CARDIOBO_CUDA_CHECK(cudaSetDevice(ordinal_));
    const long n = problem.nodes();
    std::vector<long> order(static_cast<size_t>(n));
    for (long k = 0; k < n; ++k) order[static_cast<size_t>(k)] = k;
    if (problem.coordinates.rows() == n) order = locality_order(problem.coordinates, kSliceRows);
    sliced_ = slice_operator(problem.diffusion, order, kSliceRows);
    halo_start_ = DeviceBuffer<std::int32_t>(sliced_.halo_start);
    halo_nodes_ = DeviceBuffer<std::int32_t>(sliced_.halo_nodes);
    entry_start_ = DeviceBuffer<std::int64_t>(sliced_.entry_start);
    values_ = DeviceBuffer<float>(sliced_.values);
    local_columns_ = DeviceBuffer<std::uint16_t>(sliced_.local_columns);
    row_nonzeros_ = DeviceBuffer<std::int32_t>(sliced_.row_nonzeros);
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
    if (cublasSetStream(blas_.get(), stream_.get()) != CUBLAS_STATUS_SUCCESS ||
        cublasSetWorkspace(blas_.get(), blas_workspace_.data(), blas_workspace_.size()) != CUBLAS_STATUS_SUCCESS) {
      throw DeviceError("cuBLAS: could not bind the simulator's stream and workspace");
    }
    allow_large_halos();
    cudaDeviceProp properties{};
    CARDIOBO_CUDA_CHECK(cudaGetDeviceProperties(&properties, ordinal_));
    name_ = properties.name;
  }

  std::string description() const override { return "cuda:" + std::to_string(ordinal_) + " (" + name_ + ", float32)"; }

  NodeStepCost cost_per_node_step(long fields) const override {
    const double per_row = static_cast<double>(sliced_.nonzeros) / static_cast<double>(sliced_.nodes);
    // The operator (4-byte value + 2-byte halo index per non-zero) is read once per step and
    // shared by the fields; per node-field: u, v read and written, θ, activation, repolarisation read.
    return {per_row * 6.0 / static_cast<double>(fields) + 7.0 * sizeof(float), 2.0 * per_row + kReactionFlopsPerNodeStep,
            "sliced operator (float value + 16-bit halo index) once per step for all fields; u, v read and written, θ, "
            "activation, repolarisation read"};
  }

  SimulationResult run(const MatrixRM& theta_in) override;

 private:
  /// y (B × L column-major) = (H u)ᵀ for the state buffer @p u.
  void ecg_product(const float* u, long fields, long padded_fields, float* y);

  SimulationProblem problem_;
  int ordinal_;
  std::string name_;
  SlicedOperator sliced_;
  CudaStream stream_;
  CublasHandle blas_;
  DeviceBuffer<unsigned char> blas_workspace_;
  DeviceBuffer<std::int32_t> halo_start_, halo_nodes_;
  DeviceBuffer<std::int64_t> entry_start_;
  DeviceBuffer<float> values_;
  DeviceBuffer<std::uint16_t> local_columns_;
  DeviceBuffer<std::int32_t> row_nonzeros_;
  DeviceBuffer<int> stimulus_first_, stimulus_last_;
  DeviceBuffer<float> amplitude_, transfer_;
  ModelConstants constants_{};
  int fields_per_block_ = 1;
  DeviceBuffer<long> step_counter_{1};
};

void CudaEnsembleSimulator::ecg_product(const float* u, long fields, long padded_fields, float* y) {
  if (problem_.leads() == 0) return;
  // Row-major Y (L×B) = H (L×N) · U (N×B') restricted to the B real fields is, in cuBLAS's
  // column-major terms, Yᵀ (B×L) = Uᵀ (B×N, leading dimension B') · Hᵀ (N×L).
  const float one = 1.0f, zero = 0.0f;
  if (cublasSgemm(blas_.get(), CUBLAS_OP_N, CUBLAS_OP_N, static_cast<int>(fields), static_cast<int>(problem_.leads()),
                  static_cast<int>(problem_.nodes()), &one, u, static_cast<int>(padded_fields), transfer_.data(),
                  static_cast<int>(problem_.nodes()), &zero, y, static_cast<int>(fields)) != CUBLAS_STATUS_SUCCESS) {
    throw DeviceError("cuBLAS: cublasSgemm failed recording the ECG");
  }
}

SimulationResult CudaEnsembleSimulator::run(const MatrixRM& theta_in) {
  CARDIOBO_CUDA_CHECK(cudaSetDevice(ordinal_));
  const long n = problem_.nodes();
  validate_theta(theta_in, n, "simulate");
  const long fields = theta_in.cols();
  fields_per_block_ = fields_per_block(fields, sliced_.max_halo());
  const long padded = (fields + fields_per_block_ - 1) / fields_per_block_ * fields_per_block_;
  const long total = n * padded;
  const std::vector<long>& order = sliced_.order;
  // Padding fields repeat the last real one: valid θ, computed and never read back.
  std::vector<float> theta(static_cast<size_t>(total));
  for (long k = 0; k < n; ++k) {
    for (long b = 0; b < padded; ++b) {
      theta[static_cast<size_t>(k * padded + b)] = static_cast<float>(theta_in(order[static_cast<size_t>(k)], std::min(b, fields - 1)));
    }
  }
  DeviceBuffer<float> d_theta(theta), u_even(static_cast<size_t>(total)), u_odd(static_cast<size_t>(total)),
      v(static_cast<size_t>(total));
  CARDIOBO_CUDA_CHECK(cudaMemsetAsync(u_even.data(), 0, total * sizeof(float), stream_.get()));
  CARDIOBO_CUDA_CHECK(cudaMemsetAsync(v.data(), 0, total * sizeof(float), stream_.get()));
  const std::vector<float> not_yet(static_cast<size_t>(total), std::numeric_limits<float>::quiet_NaN());
  DeviceBuffer<float> activation(not_yet), repolarisation(not_yet);
  const auto& p = problem_.model;
  constants_ = ModelConstants{static_cast<float>(p.k), static_cast<float>(p.epsilon0), static_cast<float>(p.mu1),
                              static_cast<float>(p.mu2), static_cast<float>(p.epsilon_constant), p.constant_epsilon ? 1 : 0};
  const StateView state{u_even.data(), u_odd.data(), v.data(), d_theta.data(), activation.data(), repolarisation.data(),
                        stimulus_first_.data(), stimulus_last_.data(), amplitude_.data(), static_cast<int>(padded)};

  SimulationResult result;
  result.fields = fields;
  result.nodes = n;
  result.leads = problem_.leads();
  const long steps = problem_.steps(), per_sample = problem_.steps_per_sample();
  const long per_snapshot =
      problem_.snapshot_interval > 0.0 ? std::max(1L, std::lround(problem_.snapshot_interval / problem_.dt)) : 0;
  const long samples = steps / per_sample + 1;
  for (long s = 0; s < samples; ++s) result.sample_times.push_back(s * per_sample * problem_.dt);
  const long sample_values = fields * result.leads;
  DeviceBuffer<float> ecg(static_cast<size_t>(std::max<long>(1, samples * sample_values)));
  DeviceBuffer<float> scratch(static_cast<size_t>(std::max<long>(1, sample_values)));
  ecg_product(u_even.data(), fields, padded, ecg.data());

  // A graph covers one sampling period, two when the period is odd so that every replay starts
  // from the even buffer. Snapshots are taken between replays, so they need to fall on them.
  const long graph_steps = per_sample % 2 == 0 ? per_sample : 2 * per_sample;
  const bool use_graph = per_snapshot == 0 || per_snapshot % graph_steps == 0;
  const long replays = use_graph ? steps / graph_steps : 0;
  auto take_snapshot = [&](long step) {
    result.snapshot_times.push_back(step * problem_.dt);
    CARDIOBO_CUDA_CHECK(cudaStreamSynchronize(stream_.get()));
    const std::vector<float> raw = (step & 1) ? u_odd.download() : u_even.download();
    const size_t base = result.snapshots.size();
    result.snapshots.resize(base + static_cast<size_t>(n * fields));
    for (long k = 0; k < n; ++k) {
      for (long b = 0; b < fields; ++b) {
        result.snapshots[base + static_cast<size_t>(order[static_cast<size_t>(k)] * fields + b)] = raw[static_cast<size_t>(k * padded + b)];
      }
    }
  };
  if (per_snapshot > 0) take_snapshot(0);
  CARDIOBO_CUDA_CHECK(cudaMemsetAsync(step_counter_.data(), 0, sizeof(long), stream_.get()));
  Progress progress("simulating " + std::to_string(fields) + " field(s) on the GPU", steps, "steps");
  const OperatorView op{halo_start_.data(), halo_nodes_.data(), entry_start_.data(), values_.data(),
                        local_columns_.data(), row_nonzeros_.data(), static_cast<int>(n)};
  if (replays > 0) {
    CARDIOBO_CUDA_CHECK(cudaStreamBeginCapture(stream_.get(), cudaStreamCaptureModeThreadLocal));
    for (long local = 0; local < graph_steps; ++local) {
      launch_step(fields_per_block_, op, state, Clock{step_counter_.data(), static_cast<int>(local), static_cast<float>(problem_.dt)},
                  constants_, sliced_.max_halo(), stream_.get());
      if ((local + 1) % per_sample == 0) {
        ecg_product(((local + 1) & 1) ? u_odd.data() : u_even.data(), fields, padded, scratch.data());
        store_sample<<<std::max(1L, std::min(64L, (sample_values + 255) / 256)), 256, 0, stream_.get()>>>(
            scratch.data(), ecg.data(), sample_values, step_counter_.data(), static_cast<int>(local + 1),
            static_cast<int>(per_sample));
        CARDIOBO_CUDA_CHECK_LAUNCH();
      }
    }
    advance_counter<<<1, 1, 0, stream_.get()>>>(step_counter_.data(), static_cast<int>(graph_steps));
    CARDIOBO_CUDA_CHECK_LAUNCH();
    const CudaGraphExec graph = CudaGraphExec::end_capture(stream_.get());
    for (long replay = 0; replay < replays; ++replay) {
      graph.launch(stream_.get());
      const long done = (replay + 1) * graph_steps;
      if (per_snapshot > 0 && done % per_snapshot == 0) take_snapshot(done);
      progress.advance(graph_steps);
    }
  }
  // The steps no whole replay covers (all of them when snapshots do not fall between replays) run
  // by direct launches; the counter holds the steps the replays did.
  const long first = replays * graph_steps;
  for (long step = first; step < steps; ++step) {
    launch_step(fields_per_block_, op, state, Clock{step_counter_.data(), static_cast<int>(step - first), static_cast<float>(problem_.dt)},
                constants_, sliced_.max_halo(), stream_.get());
    if ((step + 1) % per_sample == 0) {
      ecg_product(((step + 1) & 1) ? u_odd.data() : u_even.data(), fields, padded, ecg.data() + (step + 1) / per_sample * sample_values);
    }
    if (per_snapshot > 0 && (step + 1) % per_snapshot == 0) take_snapshot(step + 1);
    progress.advance();
  }
  CARDIOBO_CUDA_CHECK(cudaStreamSynchronize(stream_.get()));
  progress.finish();

  // Back to the CPU backend's layout and node order: ECG B × T × L, node-fields N × B.
  const std::vector<float> y = ecg.download();
  result.ecg.resize(static_cast<size_t>(fields * samples * result.leads));
  for (long s = 0; s < samples; ++s) {
    for (long l = 0; l < result.leads; ++l) {
      for (long b = 0; b < fields; ++b) {
        const float value = y[static_cast<size_t>(s * sample_values + l * fields + b)];
        if (!std::isfinite(value)) {
          throw InputError("simulate: the state became non-finite by step " + std::to_string(s * per_sample) +
                           " (t = " + std::to_string(s * per_sample * problem_.dt * p.ms_per_unit) + " ms), field " +
                           std::to_string(b) + "; reduce the time step");
        }
        result.ecg[static_cast<size_t>((b * samples + s) * result.leads + l)] = value;
      }
    }
  }
  auto to_original = [&](const std::vector<float>& raw) {
    std::vector<float> out(static_cast<size_t>(n * fields));
    for (long k = 0; k < n; ++k) {
      for (long b = 0; b < fields; ++b) out[static_cast<size_t>(order[static_cast<size_t>(k)] * fields + b)] = raw[static_cast<size_t>(k * padded + b)];
    }
    return out;
  };
  const std::vector<float> final_state = to_original((steps & 1) ? u_odd.download() : u_even.download());
  for (long k = 0; k < n * fields; ++k) {
    if (!std::isfinite(final_state[static_cast<size_t>(k)])) {
      throw InputError("simulate: the state became non-finite at node " + std::to_string(k / fields) + ", field " +
                       std::to_string(k % fields) + "; reduce the time step");
    }
  }
  result.activation = to_original(activation.download());
  result.repolarisation = to_original(repolarisation.download());
  return result;
}

__global__ void fma_peak_kernel(float* out, int iterations) {
  // Eight independent chains per thread keep every FMA pipe busy; the result is stored so the
  // compiler cannot drop the work.
  float a[8];
#pragma unroll
  for (int j = 0; j < 8; ++j) a[j] = threadIdx.x * 1e-7f + j;
  for (int i = 0; i < iterations; ++i) {
#pragma unroll
    for (int j = 0; j < 8; ++j) a[j] = fmaf(a[j], 0.999999f, 1e-7f);
  }
  float sum = 0.0f;
#pragma unroll
  for (int j = 0; j < 8; ++j) sum += a[j];
  out[blockIdx.x * blockDim.x + threadIdx.x] = sum;
}

}  // namespace

std::unique_ptr<EnsembleSimulator> make_ensemble_simulator(const SimulationProblem& problem, Precision precision,
                                                           int ordinal) {
  if (precision != Precision::Float32) throw DeviceError("--device cuda: the CUDA simulator computes in float32");
  return std::make_unique<CudaEnsembleSimulator>(problem, ordinal);
}

DevicePeaks measure_device_peaks(int ordinal) {
  CARDIOBO_CUDA_CHECK(cudaSetDevice(ordinal));
  DevicePeaks peaks;
  CudaEvent start, stop;
  {
    const size_t bytes = size_t(1) << 30;
    DeviceBuffer<unsigned char> from(bytes), to(bytes);
    CARDIOBO_CUDA_CHECK(cudaMemcpy(to.data(), from.data(), bytes, cudaMemcpyDeviceToDevice));  // warm-up
    constexpr int repeats = 10;
    CARDIOBO_CUDA_CHECK(cudaEventRecord(start.get()));
    for (int r = 0; r < repeats; ++r) CARDIOBO_CUDA_CHECK(cudaMemcpyAsync(to.data(), from.data(), bytes, cudaMemcpyDeviceToDevice));
    CARDIOBO_CUDA_CHECK(cudaEventRecord(stop.get()));
    peaks.bandwidth = 2.0 * repeats * static_cast<double>(bytes) / (1e-3 * stop.since(start));
  }
  {
    int sms = 0;
    CARDIOBO_CUDA_CHECK(cudaDeviceGetAttribute(&sms, cudaDevAttrMultiProcessorCount, ordinal));
    const int blocks = sms * 8, threads = 256, iterations = 1 << 16;
    DeviceBuffer<float> out(static_cast<size_t>(blocks) * threads);
    fma_peak_kernel<<<blocks, threads>>>(out.data(), 16);
    CARDIOBO_CUDA_CHECK_LAUNCH();
    CARDIOBO_CUDA_CHECK(cudaEventRecord(start.get()));
    fma_peak_kernel<<<blocks, threads>>>(out.data(), iterations);
    CARDIOBO_CUDA_CHECK_LAUNCH();
    CARDIOBO_CUDA_CHECK(cudaEventRecord(stop.get()));
    peaks.flops = 2.0 * 8.0 * iterations * static_cast<double>(blocks) * threads / (1e-3 * stop.since(start));
  }
  return peaks;
}

}  // namespace cardiobo::cuda

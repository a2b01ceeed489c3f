// The CUDA ensemble simulator: the CPU backend's model and layout (state N×B node-major, forward
// Euler, diffusion and reaction fused in one sweep) with one thread per (node, field), so that the
// threads of a warp read one stencil row's state for consecutive fields (coalesced), the operator in
// CSR, and the ECG Y = H u by cuBLAS at the sampling instants. Only ECG, activation and
// requested snapshots come back to the host.

#include <cmath>
#include <limits>

#include "cardiobo/backend.hpp"
#include "cardiobo/error.hpp"
#include "cardiobo/progress.hpp"
#include "cuda/cuda_check.hpp"
#include "cuda/device_buffer.hpp"
#include "cuda/ensemble_cuda.hpp"

namespace cardiobo::cuda {

namespace {

struct ModelConstants {
  float k, epsilon0, mu1, mu2, epsilon_constant;
  int constant_epsilon;
};

__global__ void euler_step(long total, int fields, const int* __restrict__ row_start, const int* __restrict__ column,
                           const float* __restrict__ value, const float* __restrict__ u, float* __restrict__ u_next,
                           float* __restrict__ v, const float* __restrict__ theta, const float* __restrict__ onset,
                           const float* __restrict__ end, const float* __restrict__ amplitude, float t, float dt,
                           ModelConstants m, float* __restrict__ activation, float* __restrict__ repolarisation) {
  const long index = static_cast<long>(blockIdx.x) * blockDim.x + threadIdx.x;
  if (index >= total) return;
  const long i = index / fields;
  const int b = static_cast<int>(index - i * fields);
  float diffusion = 0.0f;
  for (int k = row_start[i]; k < row_start[i + 1]; ++k) diffusion += value[k] * u[static_cast<long>(column[k]) * fields + b];
  const float ui = u[index], vi = v[index], th = theta[index];
  const float current = (t >= onset[i] && t < end[i]) ? amplitude[i] : 0.0f;
  // Aliev & Panfilov 1996 (cardiobo/aliev_panfilov.hpp, the same formula as the CPU backend).
  const float du = -m.k * ui * (ui - th) * (ui - 1.0f) - ui * vi + current;
  const float epsilon = m.constant_epsilon ? m.epsilon_constant : m.epsilon0 + m.mu1 * vi / (ui + m.mu2);
  const float dv = epsilon * (-vi - m.k * ui * (ui - th - 1.0f));
  const float un = ui + dt * (diffusion + du);
  u_next[index] = un;
  v[index] = vi + dt * dv;
  if (ui < 0.5f && un >= 0.5f && isnan(activation[index])) {
    activation[index] = t + dt * (0.5f - ui) / (un - ui);
  } else if (ui >= 0.5f && un < 0.5f && !isnan(activation[index]) && isnan(repolarisation[index])) {
    repolarisation[index] = t + dt * (ui - 0.5f) / (ui - un);
  }
}

class CudaEnsembleSimulator final : public EnsembleSimulator {
 public:
  CudaEnsembleSimulator(const SimulationProblem& problem, int ordinal) : problem_(problem), ordinal_(ordinal) {
    CARDIOBO_CUDA_CHECK(cudaSetDevice(ordinal_));
    const auto& a = problem.diffusion;
    row_start_ = DeviceBuffer<int>(std::vector<int>(a.outerIndexPtr(), a.outerIndexPtr() + a.rows() + 1));
    column_ = DeviceBuffer<int>(std::vector<int>(a.innerIndexPtr(), a.innerIndexPtr() + a.nonZeros()));
    std::vector<float> values(a.valuePtr(), a.valuePtr() + a.nonZeros());
    value_ = DeviceBuffer<float>(values);
    const long n = problem.nodes();
    std::vector<float> onset(static_cast<size_t>(n)), end(static_cast<size_t>(n)), amplitude(static_cast<size_t>(n));
    for (long i = 0; i < n; ++i) {
      onset[static_cast<size_t>(i)] = static_cast<float>(problem.stimulus.onset[static_cast<size_t>(i)]);
      end[static_cast<size_t>(i)] = static_cast<float>(problem.stimulus.end[static_cast<size_t>(i)]);
      amplitude[static_cast<size_t>(i)] = static_cast<float>(problem.stimulus.amplitude[static_cast<size_t>(i)]);
    }
    onset_ = DeviceBuffer<float>(onset);
    end_ = DeviceBuffer<float>(end);
    amplitude_ = DeviceBuffer<float>(amplitude);
    if (problem.leads() > 0) {
      std::vector<float> h(problem.transfer.data(), problem.transfer.data() + problem.transfer.size());
      transfer_ = DeviceBuffer<float>(h);
    }
    cudaDeviceProp properties{};
    CARDIOBO_CUDA_CHECK(cudaGetDeviceProperties(&properties, ordinal_));
    name_ = properties.name;
  }

  std::string description() const override { return "cuda:" + std::to_string(ordinal_) + " (" + name_ + ", float32)"; }

  SimulationResult run(const MatrixRM& theta_in) override {
    CARDIOBO_CUDA_CHECK(cudaSetDevice(ordinal_));
    const long n = problem_.nodes();
    validate_theta(theta_in, n, "simulate");
    const long fields = theta_in.cols();
    const long total = n * fields;
    std::vector<float> theta(static_cast<size_t>(total));
    for (long i = 0; i < n; ++i) {
      for (long b = 0; b < fields; ++b) theta[static_cast<size_t>(i * fields + b)] = static_cast<float>(theta_in(i, b));
    }
    DeviceBuffer<float> d_theta(theta), u(static_cast<size_t>(total)), u_next(static_cast<size_t>(total)),
        v(static_cast<size_t>(total));
    CARDIOBO_CUDA_CHECK(cudaMemset(u.data(), 0, total * sizeof(float)));
    CARDIOBO_CUDA_CHECK(cudaMemset(v.data(), 0, total * sizeof(float)));
    const std::vector<float> not_yet(static_cast<size_t>(total), std::numeric_limits<float>::quiet_NaN());
    DeviceBuffer<float> activation(not_yet), repolarisation(not_yet);

    SimulationResult result;
    result.fields = fields;
    result.nodes = n;
    result.leads = problem_.leads();
    const long steps = problem_.steps(), per_sample = problem_.steps_per_sample();
    const long per_snapshot =
        problem_.snapshot_interval > 0.0 ? std::max(1L, std::lround(problem_.snapshot_interval / problem_.dt)) : 0;
    const long samples = steps / per_sample + 1;
    DeviceBuffer<float> ecg(static_cast<size_t>(std::max<long>(1, samples * result.leads * fields)));
    const auto& p = problem_.model;
    const ModelConstants constants{static_cast<float>(p.k), static_cast<float>(p.epsilon0), static_cast<float>(p.mu1),
                                   static_cast<float>(p.mu2), static_cast<float>(p.epsilon_constant),
                                   p.constant_epsilon ? 1 : 0};
    auto record = [&](long step) {
      if (step % per_sample == 0) {
        result.sample_times.push_back(step * problem_.dt);
        if (result.leads > 0) {
          // Row-major Y (L×B) = H (L×N) · U (N×B) is, in cuBLAS's column-major terms,
          // Yᵀ (B×L) = Uᵀ (B×N) · Hᵀ (N×L).
          const float one = 1.0f, zero = 0.0f;
          float* y = ecg.data() + (step / per_sample) * result.leads * fields;
          if (cublasSgemm(blas_.get(), CUBLAS_OP_N, CUBLAS_OP_N, static_cast<int>(fields), static_cast<int>(result.leads),
                          static_cast<int>(n), &one, u.data(), static_cast<int>(fields), transfer_.data(), static_cast<int>(n),
                          &zero, y, static_cast<int>(fields)) != CUBLAS_STATUS_SUCCESS) {
            throw DeviceError("cuBLAS: cublasSgemm failed recording the ECG");
          }
        }
      }
      if (per_snapshot > 0 && step % per_snapshot == 0) {
        result.snapshot_times.push_back(step * problem_.dt);
        const std::vector<float> state = u.download();
        result.snapshots.insert(result.snapshots.end(), state.begin(), state.end());
      }
    };
    const int threads = 256;
    const auto blocks = static_cast<unsigned>((total + threads - 1) / threads);
    record(0);
    Progress progress("simulating " + std::to_string(fields) + " field(s) on the GPU", steps, "steps");
    for (long step = 0; step < steps; ++step) {
      euler_step<<<blocks, threads>>>(total, static_cast<int>(fields), row_start_.data(), column_.data(), value_.data(),
                                      u.data(), u_next.data(), v.data(), d_theta.data(), onset_.data(), end_.data(),
                                      amplitude_.data(), static_cast<float>(step * problem_.dt),
                                      static_cast<float>(problem_.dt), constants, activation.data(), repolarisation.data());
      CARDIOBO_CUDA_CHECK_LAUNCH();
      std::swap(u, u_next);
      record(step + 1);
      progress.advance();
    }
    progress.finish();
    CARDIOBO_CUDA_CHECK(cudaDeviceSynchronize());

    // Back to the CPU backend's layout: ECG B × T × L.
    const std::vector<float> y = ecg.download();
    result.ecg.resize(static_cast<size_t>(fields * samples * result.leads));
    for (long s = 0; s < samples; ++s) {
      for (long l = 0; l < result.leads; ++l) {
        for (long b = 0; b < fields; ++b) {
          const float value = y[static_cast<size_t>((s * result.leads + l) * fields + b)];
          if (!std::isfinite(value)) {
            throw InputError("simulate: the state became non-finite by step " + std::to_string(s * per_sample) +
                             " (t = " + std::to_string(s * per_sample * problem_.dt * p.ms_per_unit) + " ms), field " +
                             std::to_string(b) + "; reduce the time step");
          }
          result.ecg[static_cast<size_t>((b * samples + s) * result.leads + l)] = value;
        }
      }
    }
    const std::vector<float> final_state = u.download();
    for (long k = 0; k < total; ++k) {
      if (!std::isfinite(final_state[static_cast<size_t>(k)])) {
        throw InputError("simulate: the state became non-finite at node " + std::to_string(k / fields) + ", field " +
                         std::to_string(k % fields) + "; reduce the time step");
      }
    }
    result.activation = activation.download();
    result.repolarisation = repolarisation.download();
    return result;
  }

 private:
  SimulationProblem problem_;
  int ordinal_;
  std::string name_;
  CublasHandle blas_;
  DeviceBuffer<int> row_start_, column_;
  DeviceBuffer<float> value_, onset_, end_, amplitude_, transfer_;
};

}  // namespace

std::unique_ptr<EnsembleSimulator> make_ensemble_simulator(const SimulationProblem& problem, Precision precision,
                                                           int ordinal) {
  if (precision != Precision::Float32) throw DeviceError("--device cuda: the CUDA simulator computes in float32");
  return std::make_unique<CudaEnsembleSimulator>(problem, ordinal);
}

}  // namespace cardiobo::cuda

// The measured peaks of a device, for the roofline ratios of `cardiobo bench` (DevicePeaks,
// cardiobo/forward/backend.hpp): device-to-device copy bandwidth and the float32 FMA rate.

#include "cardiobo/backend/seam.hpp"
#include "cuda/cuda_check.hpp"
#include "cuda/device_buffer.hpp"

namespace cardiobo::cuda {

namespace {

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

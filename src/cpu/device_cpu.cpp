// The CPU backend's device entry points (backend/seam.hpp): one device, every precision, one way
// to step, and the machine's peaks measured as the CUDA backend measures a card's: a large copy
// (bytes read + written) and a float32 FMA loop free of dependent chains, on every OpenMP thread;
// and, since a CPU step of a heart of a few thousand nodes runs from the caches, the copy bandwidth
// of the L2 and L3 caches too.

#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include "cardiobo/backend/seam.hpp"
#include "cardiobo/support/error.hpp"

namespace cardiobo::cpu {

int device_count() { return 1; }

std::string device_name(int) { return std::to_string(omp_get_max_threads()) + " OpenMP threads"; }

BackendCapabilities capabilities(int) {
  BackendCapabilities can;
  can.simulator_precisions = {Precision::Float32, Precision::Float64};
  can.vae_precisions = {Precision::Float32, Precision::Float64};
  can.step_paths = {StepPath::Automatic};
  can.measures_peaks = true;
  return can;
}

namespace {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// acc ← acc · a + b over 64 independent accumulators per thread: 8 AVX2 (4 AVX-512) registers,
/// enough chains to cover the FMA latency on both pipes. Returns flop/s, the best of three.
double fma_peak() {
  constexpr long kAccumulators = 64, kIterations = 4000000;
  double best = 0.0;
  for (int trial = 0; trial < 3; ++trial) {
    double checksum = 0.0;
    const auto start = std::chrono::steady_clock::now();
#pragma omp parallel reduction(+ : checksum)
    {
      float acc[kAccumulators];
      for (long j = 0; j < kAccumulators; ++j) acc[j] = 1.0f + 1e-3f * static_cast<float>(j + omp_get_thread_num());
      const float a = 0.999999f, b = 1e-7f;
      for (long i = 0; i < kIterations; ++i) {
#pragma omp simd
        for (long j = 0; j < kAccumulators; ++j) acc[j] = std::fma(acc[j], a, b);
      }
      for (long j = 0; j < kAccumulators; ++j) checksum += acc[j];  // keeps the loop from being removed
    }
    const double seconds = seconds_since(start);
    if (std::isfinite(checksum)) {
      best = std::max(best, 2.0 * kAccumulators * kIterations * omp_get_max_threads() / seconds);
    }
  }
  return best;
}

/// A copy of @p bytes (from and to together), split over the threads, each thread's part first
/// touched by that thread and copied @p repeats times a trial; bytes read + written per second, the
/// best of five.
double copy_bandwidth(long bytes, int repeats) {
  const long count = bytes / static_cast<long>(2 * sizeof(float));
  std::vector<float> from(static_cast<size_t>(count)), to(static_cast<size_t>(count));
#pragma omp parallel for schedule(static)
  for (long i = 0; i < count; ++i) {
    from[static_cast<size_t>(i)] = static_cast<float>(i & 1023);
    to[static_cast<size_t>(i)] = 0.0f;
  }
  double best = 0.0;
  for (int trial = 0; trial < 5; ++trial) {
    const auto start = std::chrono::steady_clock::now();
#pragma omp parallel
    for (int repeat = 0; repeat < repeats; ++repeat) {
#pragma omp for schedule(static) nowait
      for (long i = 0; i < count; ++i) to[static_cast<size_t>(i)] = from[static_cast<size_t>(i)] + static_cast<float>(repeat);
    }
    const double seconds = seconds_since(start);
    if (to[static_cast<size_t>(count - 1)] == from[static_cast<size_t>(count - 1)] + static_cast<float>(repeats - 1)) {
      best = std::max(best, 2.0 * static_cast<double>(count) * sizeof(float) * repeats / seconds);
    }
  }
  return best;
}

/// A cache level of @p size_name's size (sysconf; 0 where the system does not say), measured with a
/// copy of half what the level holds so that it stays there; none where the size is unknown.
std::vector<DevicePeaks::CacheLevel> cache_levels() {
  std::vector<DevicePeaks::CacheLevel> levels;
  const double threads = omp_get_max_threads();
  // L2 is private to a core: the threads' L2s together hold their parts of the copy.
  const long l2 = sysconf(_SC_LEVEL2_CACHE_SIZE);
  if (l2 > 0) {
    const double bytes = static_cast<double>(l2) * threads;
    levels.push_back({"L2", bytes, copy_bandwidth(static_cast<long>(bytes / 2), 2000)});
  }
  // L3 is shared, and a virtual machine may report the host's whole L3 (hundreds of MiB): measured
  // and used up to 8 MiB, which every L3 of 16 MiB or more holds.
  const long l3 = sysconf(_SC_LEVEL3_CACHE_SIZE);
  if (l3 >= (16L << 20)) levels.push_back({"L3", 8.0 * (1 << 20), copy_bandwidth(4L << 20, 200)});
  return levels;
}

}  // namespace

DevicePeaks measure_device_peaks(int) {
  DevicePeaks peaks;
  // 256 MiB, far past the last-level cache.
  peaks.bandwidth = copy_bandwidth(512L << 20, 1);
  peaks.flops = fma_peak();
  peaks.caches = cache_levels();
  return peaks;
}

}  // namespace cardiobo::cpu

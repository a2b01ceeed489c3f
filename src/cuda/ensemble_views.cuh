#pragma once
// What the CUDA simulator's kernels share (ensemble_cuda.cu has the overview): the slice height,
// the kernel-argument views of the sliced operator, the dense tiles, the state and the step clock,
// and the device copies those views point into.
//
// Layout. Nodes are reordered so that every kSliceRows consecutive nodes form a compact cluster
// (a "slice", cardiobo/sliced_operator.hpp); the state is node-major N × B' (B' = B padded to a
// multiple of the fields one thread block handles), double-buffered in u: step s reads u_even
// when s is even and writes u_odd, and the other way round.

#include <cstdint>
#include <utility>

#include "cardiobo/forward/aliev_panfilov_math.hpp"
#include "cardiobo/forward/sliced_operator.hpp"
#include "cuda/device_buffer.hpp"

namespace cardiobo::cuda::detail {

constexpr int kSliceRows = 32;
/// Shared memory a block may use for its halo: two blocks per SM still fit in H100's 228 KB.
constexpr long kMaxHaloBytes = 100 * 1024;
/// Bytes of the sliced operator per stored entry: a float value and a 16-bit halo index.
constexpr long kSliceEntryBytes = sizeof(float) + sizeof(std::uint16_t);

/// The Aliev–Panfilov constants in float, as every kernel applies them (aliev_panfilov_math.hpp).
using ModelConstants = aliev_panfilov_math::ReactionConstants<float>;

struct OperatorView {
  const std::int32_t* halo_start;
  const std::int32_t* halo_nodes;
  const std::int64_t* entry_start;
  const float* values;
  const std::uint16_t* local_columns;
  const std::int32_t* row_nonzeros;
  int nodes;
};

struct DenseTileView {
  const std::int64_t* tile_start;
  const std::int32_t* steps;
  const float* values;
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

/// A sliced operator and its copy on the device.
struct DeviceOperator {
  SlicedOperator host;
  DeviceBuffer<std::int32_t> halo_start, halo_nodes;
  DeviceBuffer<std::int64_t> entry_start;
  DeviceBuffer<float> values;
  DeviceBuffer<std::uint16_t> local_columns;
  DeviceBuffer<std::int32_t> row_nonzeros;

  explicit DeviceOperator(SlicedOperator sliced)
      : host(std::move(sliced)), halo_start(host.halo_start), halo_nodes(host.halo_nodes), entry_start(host.entry_start),
        values(host.values), local_columns(host.local_columns), row_nonzeros(host.row_nonzeros) {}
  OperatorView view() const {
    return {halo_start.data(), halo_nodes.data(), entry_start.data(), values.data(), local_columns.data(),
            row_nonzeros.data(), static_cast<int>(host.nodes)};
  }
};

/// The dense tiles of the 32-row slices and their copy on the device.
struct DeviceDenseTiles {
  DenseSliceTiles host;
  DeviceBuffer<std::int64_t> tile_start;
  DeviceBuffer<std::int32_t> steps;
  DeviceBuffer<float> values;

  explicit DeviceDenseTiles(DenseSliceTiles tiles)
      : host(std::move(tiles)), tile_start(host.tile_start), steps(host.steps), values(host.values) {}
  DenseTileView view() const { return {tile_start.data(), steps.data(), values.data()}; }
};

}  // namespace cardiobo::cuda::detail

// The CUDA simulator's planning (step_plan.cuh): the per-step kernel's fields per block, the
// models of a resident and of a per-step step, and the choice of path for a run.

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "cardiobo/support/error.hpp"
#include "cardiobo/forward/sliced_operator.hpp"
#include "cuda/device_query.hpp"
#include "cuda/step_dense_tiles.cuh"
#include "cuda/step_per_step.cuh"
#include "cuda/step_plan.cuh"
#include "cuda/step_rules.hpp"

namespace cardiobo::cuda::detail {

namespace {

// The model of one resident step, in µs, fitted to the sweeps of docs/performance.md (1.2 k
// nodes, 129 non-zeros a row, H200 and H100). Latency: a block costs a fixed 3.5 µs (halo
// gather, barriers, reaction) plus its chain of ⌈groups/S⌉ operator loads at 0.15 + 0.035·P µs
// each, once per wave of clusters. Throughput: once several blocks share an SM they contend, and
// a step costs at least the fixed part plus 0.6 ns per (group of four non-zeros × field) on each
// SM, whatever the plan's shape.
constexpr double kResidentFixedMicroseconds = 3.5, kResidentPerLoadMicroseconds = 0.15,
                 kResidentPerLoadPerFieldMicroseconds = 0.035, kResidentPerGroupFieldMicroseconds = 6e-4;

// The per-step kernel's step in µs, fitted to the same sweeps: an 11 µs floor (launch, the
// halo's and the operator's L2 round trips) up to about 5·10⁴ node-fields, then 6.6 µs plus
// 7.6·10⁻⁵ µs per node-field.
constexpr double kPerStepFloorMicroseconds = 11.0, kPerStepFixedMicroseconds = 6.6,
                 kPerStepPerNodeFieldMicroseconds = 7.6e-5;

}  // namespace

/// The least estimated cost padded(B) · (1 + 2/F): padding B to a multiple of F computes dead
/// fields, while each non-zero's operator load (6 B, plus the loop) is shared by the F fields and
/// costs about two 4-byte state loads from shared memory.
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

double per_step_microseconds(long nodes, long fields) {
  return std::max(kPerStepFloorMicroseconds,
                  kPerStepFixedMicroseconds + kPerStepPerNodeFieldMicroseconds * static_cast<double>(nodes * fields));
}

ResidentPlan StepPlanner::choose_resident_plan(long fields) {
  // An estimation runs the same batch size a hundred times: plan it once.
  if (const auto known = resident_plans_.find(fields); known != resident_plans_.end()) return known->second;
  if (device_.compute_capability < kClusterComputeCapability) return resident_plans_[fields] = ResidentPlan{};
  const long n = problem_.nodes();
  const double groups = static_cast<double>(sliced_.host.padded_entries()) / static_cast<double>(n) / kSliceEntryGroup;
  ResidentPlan best;
  double best_cost = std::numeric_limits<double>::infinity(), best_latency = best_cost;
  // Resident plans give each thread one row's P ≤ 4 fields: with more fields per block the
  // per-step kernel, which streams each operator load to 32 fields, is the faster one (measured).
  for (int cluster : {1, 2, 4, 8, 16}) {
    const int rows = static_cast<int>((n + cluster - 1) / cluster);
    for (int f : {1, 2, 4}) {
      for (int split : {1, 2, 4, 8}) {
        ResidentPlan plan{cluster, rows, f, split, 0};
        if (plan.threads() > resident_thread_limit(f)) continue;
        auto& op = resident_ops_[rows];
        if (!op) op = std::make_unique<DeviceOperator>(slice_operator(problem_.diffusion, sliced_.host.order, rows));
        const long halo = op->host.max_halo();
        plan.shared_bytes = ((2L * rows + halo) * f + halo) * static_cast<long>(sizeof(float));
        if (plan.shared_bytes > device_.shared_limit) continue;
        const long padded = (fields + f - 1) / f * f;
        const int capacity = resident_capacity(plan, padded, device_.shared_limit);
        if (capacity == 0) continue;
        const double waves = std::ceil(static_cast<double>(padded / f) / capacity);
        const double latency = waves * (kResidentFixedMicroseconds + std::ceil(groups / split) * (kResidentPerLoadMicroseconds +
                                                                                                  kResidentPerLoadPerFieldMicroseconds * f));
        const double throughput = kResidentFixedMicroseconds + kResidentPerGroupFieldMicroseconds * groups *
                                                                   static_cast<double>(n * padded) / device_.multiprocessors;
        const double cost = std::max(latency, throughput);
        // Among plans the throughput term ties, the one of shortest latency.
        if (cost < best_cost || (cost == best_cost && latency < best_latency)) {
          best = plan, best_cost = cost, best_latency = latency;
        }
      }
    }
  }
  best.step_microseconds = best_cost;
  resident_plans_[fields] = best;
  return best;
}

int StepPlanner::choose_dense_fields(long fields) {
  if (!dense_tiles_) dense_tiles_ = std::make_unique<DeviceDenseTiles>(dense_slice_tiles(sliced_.host));
  const long max_steps = dense_tiles_->host.max_steps();
  // As fields_per_block: padding B to a multiple of F against sharing each tile load by F fields.
  int best = 0;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int f : {16, 32, 64}) {
    const long bytes = dense_tile_shared_bytes(f, max_steps);
    if (bytes > device_.shared_limit) break;
    allow_dense_tile_shared_memory(f, bytes);
    const double cost = static_cast<double>((fields + f - 1) / f * f) * (1.0 + 16.0 / f);
    if (cost < best_cost) best = f, best_cost = cost;
  }
  if (best == 0) {
    throw DeviceError("cuda simulator: the dense-tile kernel's halo (" + std::to_string(8 * max_steps) +
                      " columns) does not fit this device's shared memory");
  }
  return best;
}

StepPlan StepPlanner::plan(StepPath path, long fields) {
  const long n = problem_.nodes();
  StepPlan plan;
  // Automatic takes whichever path's modelled step is shorter: resident plans for few fields of a
  // small heart, the per-step kernel otherwise, reading the halo through L1 where staging it
  // leaves a full card latency-bound (prefer_gather; docs/simulation.md).
  plan.dense_fields = path == StepPath::DenseTiles ? choose_dense_fields(fields) : 0;
  const bool forced_per_step = path == StepPath::PerStep || path == StepPath::DenseTiles || path == StepPath::Gather;
  plan.resident = forced_per_step ? ResidentPlan{} : choose_resident_plan(fields);
  if (path == StepPath::Automatic && plan.resident.cluster > 0 &&
      plan.resident.step_microseconds >= per_step_microseconds(n, fields)) {
    plan.resident = ResidentPlan{};
  }
  const int cc = device_.compute_capability;
  if (path == StepPath::Resident && cc < kClusterComputeCapability) {
    throw DeviceError("cuda simulator: resident plans need thread-block clusters (compute capability 9.0); " + device_.name +
                      " has " + std::to_string(cc / 10) + "." + std::to_string(cc % 10));
  }
  if (path == StepPath::Resident && plan.resident.cluster == 0) {
    throw DeviceError("cuda simulator: no resident plan fits " + std::to_string(n) + " nodes × " + std::to_string(fields) +
                      " fields on this device");
  }
  const long slices = (n + kSliceRows - 1) / kSliceRows;
  const long max_halo = sliced_.host.max_halo();
  auto step_blocks = [&](int per_block) { return slices * ((fields + per_block - 1) / per_block); };
  auto halo_bytes = [&](int per_block) { return max_halo * per_block * static_cast<long>(sizeof(float)); };
  const bool per_step = plan.dense_fields == 0 && plan.resident.cluster == 0;
  plan.gather = path == StepPath::Gather;
  if (path == StepPath::Automatic && per_step) {
    const int staged = fields_per_block(fields, max_halo);
    const StepOccupancy staged_occupancy = step_occupancy(StepShape{staged, 1, device_.operator_streamed}, halo_bytes(staged));
    plan.gather = prefer_gather(staged, step_blocks(staged), staged_occupancy, device_.multiprocessors);
  }
  plan.fields_per_block = plan.dense_fields > 0       ? plan.dense_fields
                          : plan.resident.cluster > 0 ? plan.resident.fields
                                                      : fields_per_block(fields, plan.gather ? 0 : max_halo);
  const int per_block = plan.fields_per_block;
  if (plan.dense_fields > 0) {
    plan.description = "one kernel per step, dense tiles on the tensor cores (3×TF32), " + std::to_string(plan.dense_fields) +
                       " fields per block";
  } else if (plan.resident.cluster > 0) {
    const ResidentPlan& r = plan.resident;
    plan.description = "resident: clusters of " + std::to_string(r.cluster) + " blocks × " + std::to_string(r.rows) + " rows, " +
                       std::to_string(r.fields) + " fields, " + std::to_string(r.split) + " threads per row";
  } else if (plan.gather) {
    plan.description = "one kernel per step, halo through L1, " + std::to_string(per_block) + " fields per block";
  } else {
    const double groups = static_cast<double>(sliced_.host.padded_entries()) / static_cast<double>(n) / kSliceEntryGroup;
    plan.row_split = choose_row_split(per_block, step_blocks(per_block), groups, device_.multiprocessors, [&](int split) {
      return step_occupancy(StepShape{per_block, split, device_.operator_streamed}, halo_bytes(per_block));
    });
    plan.description = "one kernel per step, " + std::to_string(per_block) + " fields per block, " +
                       std::to_string(plan.row_split) + " threads per row";
    if (device_.operator_streamed) plan.description += ", operator streamed";
  }
  return plan;
}

}  // namespace cardiobo::cuda::detail

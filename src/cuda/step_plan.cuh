#pragma once
// How the CUDA simulator steps a run (step_plan.cu): which path — the per-step kernel, its L1
// gather, a cluster-resident plan or the dense tiles — and in which shape, from models of the
// paths' step times and the occupancy rules of step_rules.hpp (docs/simulation.md describes the
// paths, docs/performance.md has the measurements the models are fitted to).

#include <map>
#include <memory>
#include <string>
#include <utility>

#include "cardiobo/forward/backend.hpp"
#include "cuda/ensemble_views.cuh"
#include "cuda/step_resident.cuh"

namespace cardiobo::cuda::detail {

/// Fields per block F of the staged per-step kernel for @p fields fields, among those whose halo
/// of @p max_halo nodes fits kMaxHaloBytes (0: no staging, any F).
int fields_per_block(long fields, long max_halo);

/// The per-step kernel's modelled step in µs for @p nodes nodes × @p fields fields.
double per_step_microseconds(long nodes, long fields);

/// What a run launches: the dense tiles where dense_fields > 0, else a resident plan where
/// resident.cluster > 0, else the per-step kernel, staged or (gather) through L1.
struct StepPlan {
  int dense_fields = 0;      ///< fields per dense-tile block; 0: not used
  ResidentPlan resident;     ///< cluster 0: one kernel per step
  int fields_per_block = 1;  ///< of the path taken
  int row_split = 1;         ///< threads per row of the staged per-step kernel
  bool gather = false;       ///< the per-step kernel reads the halo through L1 (gathered_euler_step)
  std::string description;   ///< for the simulator's description and the run's log
};

/// The device facts a plan depends on.
struct PlanDevice {
  std::string name;
  long shared_limit = 0;           ///< shared memory a block may opt in to, bytes
  int multiprocessors = 1;
  int compute_capability = 0;      ///< 10·major + minor; resident plans need thread-block clusters (90)
  bool operator_streamed = false;  ///< the sliced operator exceeds L2, so each step reads it from DRAM
};

/// The plans of one simulator's runs. It keeps what planning builds for later runs: the operator
/// sliced again for each resident plan's block rows, the dense tiles, and the resident plan chosen
/// for each field count.
class StepPlanner {
 public:
  /// Plans for @p problem, whose operator @p sliced holds in 32-row slices, on @p device; both
  /// must outlive the planner.
  StepPlanner(const SimulationProblem& problem, const DeviceOperator& sliced, PlanDevice device)
      : problem_(problem), sliced_(sliced), device_(std::move(device)) {}

  /// The plan of a run of @p fields fields on @p path; DeviceError where @p path cannot run it.
  StepPlan plan(StepPath path, long fields);

  /// The operator sliced with @p rows rows, as a resident plan of that many rows uses it.
  const DeviceOperator& resident_operator(int rows) const { return *resident_ops_.at(rows); }
  /// The dense tiles (built by the first plan that takes them).
  const DeviceDenseTiles& dense_tiles() const { return *dense_tiles_; }

 private:
  /// The best resident plan for @p fields fields (cluster 0 when none fits), building the
  /// operator sliced for its block rows on first use.
  ResidentPlan choose_resident_plan(long fields);
  /// Fields per block of the dense-tile kernel for @p fields fields (building the tiles on first
  /// use); DeviceError when its shared memory does not fit.
  int choose_dense_fields(long fields);

  const SimulationProblem& problem_;
  const DeviceOperator& sliced_;
  PlanDevice device_;
  std::unique_ptr<DeviceDenseTiles> dense_tiles_;
  std::map<int, std::unique_ptr<DeviceOperator>> resident_ops_;  ///< by block rows
  std::map<long, ResidentPlan> resident_plans_;                  ///< by fields, as chosen
};

}  // namespace cardiobo::cuda::detail

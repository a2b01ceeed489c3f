#pragma once
/// @file forward/backend.hpp
/// @brief What the compute backends provide, stated once: the ensemble simulator
///        advances B excitability fields of the Aliev–Panfilov model together and records ECG and
///        activation. src/cpu says how on the CPU; src/cuda says how on a GPU.

#include <memory>
#include <string>
#include <vector>

#include "cardiobo/forward/aliev_panfilov.hpp"
#include "cardiobo/support/device.hpp"
#include "cardiobo/forward/meshfree.hpp"
#include "cardiobo/support/types.hpp"

namespace cardiobo {

/// @brief Applied current per node: amplitude during [onset, end) in dimensionless time; nodes
///        without stimulus have onset = +∞.
struct StimulusSchedule {
  std::vector<double> onset, end, amplitude;
};

/// @brief The first step s whose time s·dt (a double product) is at or after @p time: a node is
///        stimulated at step s when first_step_at_or_after(onset) ≤ s < first_step_at_or_after(end),
///        which is t = s·dt in [onset, end). Every backend switches the stimulus by this rule, so all
///        switch it at the same step; INT_MAX for a time that never comes.
int first_step_at_or_after(double time, double dt);
/// @brief first_step_at_or_after of each of @p times.
std::vector<int> first_steps_at_or_after(const std::vector<double>& times, double dt);

/// @brief Everything an ensemble run needs besides θ. Times are dimensionless (AP units).
struct SimulationProblem {
  SparseMatrixRM diffusion;       ///< A = −M⁻¹K, N×N
  MatrixRM transfer;              ///< H, L×N (ECG = H u); 0 rows: no ECG
  StimulusSchedule stimulus;
  Points coordinates;             ///< node positions (mm), for backends that order nodes for locality; may be empty
  AlievPanfilovParameters model;
  double dt = 0.0025;             ///< time step; divides sample_interval
  long reaction_substeps = 1;     ///< 1: forward Euler; M > 1: splitting, the reaction in M steps of dt/M (aliev_panfilov_math.hpp)
  double duration = 31.0;         ///< simulated time
  double sample_interval = 0.0775;  ///< ECG sampling (1 ms at 12.9 ms per unit)
  double snapshot_interval = 0.0;   ///< u snapshots every this much (0: none)
  long nodes() const { return diffusion.rows(); }
  long leads() const { return transfer.rows(); }
  long steps() const;             ///< round(duration / dt)
  long steps_per_sample() const;  ///< round(sample_interval / dt)
  /// @brief InputError unless the stimulus covers every node, the sub-steps are in [1, 64] and the
  ///        transfer has a column per node; make_ensemble_simulator checks it for every backend.
  void validate() const;
};

/// @brief Outputs of one ensemble run of B fields.
struct SimulationResult {
  long fields = 0, nodes = 0, leads = 0;
  std::vector<double> sample_times;     ///< T instants (dimensionless), the first at t = 0
  std::vector<float> ecg;               ///< B × T × L, row-major
  std::vector<float> activation;        ///< N × B: first upward crossing of u = 0.5 (NaN: never)
  std::vector<float> repolarisation;    ///< N × B: first downward crossing after activation (NaN: never)
  std::vector<double> snapshot_times;   ///< S instants
  std::vector<float> snapshots;         ///< S × N × B
  long samples() const { return static_cast<long>(sample_times.size()); }
  /// @brief The T × L ECG of field @p field, in double.
  MatrixRM ecg_of(long field) const {
    return Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
               ecg.data() + field * samples() * leads, samples(), leads)
        .cast<double>();
  }
};

/// @brief What one node-step (one node of one field advanced by one step) must move to and from
///        main memory and compute, in the implementation's own data layout: the roofline model a
///        benchmark divides measured throughput by.
struct NodeStepCost {
  double dram_bytes = 0.0;  ///< compulsory traffic: operator streamed once per step (shared by the B fields) + state
  double flops = 0.0;       ///< 2 per stencil non-zero + the reaction update
  std::string layout;       ///< what the bytes assume, for the benchmark's legend
};

/// @brief Flops of one reaction evaluation and its update, per node-step and reaction sub-step,
///        counted in aliev_panfilov_rates (du 8, ε 4, dv 6) and the update u += h (D + du),
///        v += h dv (5).
inline constexpr double kReactionFlopsPerNodeStep = 23.0;

/// @brief Advances B fields θ (N×B) from rest and records ECG and activation.
class EnsembleSimulator {
 public:
  virtual ~EnsembleSimulator() = default;
  /// @brief One run; InputError when θ has the wrong row count, values outside [0, 1] or NaN;
  ///        NumericalError naming the step and node when the state becomes non-finite.
  virtual SimulationResult run(const MatrixRM& theta) = 0;
  /// @brief "cpu (float32)", "cuda:0 (float32)", ...
  virtual std::string description() const = 0;
  /// @brief The roofline model of a run of @p fields fields.
  virtual NodeStepCost cost_per_node_step(long fields) const = 0;
};

/// @brief A device's measured limits, for roofline ratios.
struct DevicePeaks {
  double bandwidth = 0.0;  ///< bytes/s, device-to-device copy (read + write counted)
  double flops = 0.0;      ///< float32 flop/s of a dependent-chain-free FMA kernel
  /// A cache level's copy bandwidth, measured on a copy that the level holds.
  struct CacheLevel {
    std::string name;    ///< "L2", "L3"
    double bytes = 0.0;  ///< the most data (over every thread) a step may touch to run from this level
    double bandwidth = 0.0;
  };
  /// Smallest first; empty where not measured (CUDA: the roofline is DRAM's). A working set that
  /// fits a level is bound by its bandwidth rather than DRAM's.
  std::vector<CacheLevel> caches;
};

/// @brief Measures @p device's memory bandwidth and float32 FMA peak (CUDA devices; DeviceError for
///        the CPU, whose benchmark compares against a reference run instead).
DevicePeaks measure_device_peaks(const Device& device);

/// @brief How the CUDA simulator advances the state (docs/simulation.md): `Automatic` (the path
///        of shorter modelled step), one kernel per step, a cluster-resident plan, one kernel
///        per step on dense tiles with the tensor cores, or one kernel per step that reads the
///        halo through L1 instead of staging it. The CPU backend has one path.
enum class StepPath { Automatic, PerStep, Resident, DenseTiles, Gather };

/// @brief "auto", "per-step", "resident", "dense-tiles" or "gather"; InputError naming @p flag
///        otherwise.
StepPath parse_step_path(const std::string& text, const std::string& flag);

/// @brief What a backend's device can do, asked before a factory is called so that one policy
///        (backend.cpp) decides between running there, falling back to the CPU under
///        `--device auto`, and a DeviceError.
struct BackendCapabilities {
  std::vector<Precision> simulator_precisions;  ///< the ensemble simulator's state arithmetic
  std::vector<Precision> vae_precisions;        ///< the VAE engine's arithmetic
  std::vector<StepPath> step_paths;             ///< the paths a caller may name (Automatic always)
  bool measures_peaks = false;                  ///< measure_device_peaks gives a roofline
};

/// @brief The capabilities of @p device's backend (backend/seam.hpp), e.g. for a command that
///        checks its options before any work.
BackendCapabilities capabilities_of(const Device& device);

/// @brief "auto", "per-step", "resident", "dense-tiles" or "gather".
std::string step_path_name(StepPath path);

/// @brief The simulator on @p device's backend (the seam: backend/seam.hpp). When that backend
///        cannot serve @p precision or @p path, a device chosen by `--device auto` falls back to
///        the CPU (logged); otherwise it is a DeviceError naming what the device lacks. The same
///        policy holds for make_vae_engine and measure_device_peaks.
std::unique_ptr<EnsembleSimulator> make_ensemble_simulator(const Device& device, const SimulationProblem& problem,
                                                           Precision precision = Precision::Float32,
                                                           StepPath path = StepPath::Automatic);

/// @brief Float64 where @p device's simulator offers it, else float32: for work that prefers
///        accuracy to speed but must run wherever the user put it (the calibration slabs).
Precision best_simulator_precision(const Device& device);

/// @brief Checks θ (N×B): size, finiteness, range [0, 1]; InputError naming @p source otherwise.
void validate_theta(const MatrixRM& theta, long nodes, const std::string& source);

}  // namespace cardiobo

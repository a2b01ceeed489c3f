// The CPU ensemble simulator: state N×B node-major (the B fields of a node side by side), so that
// one sweep over the CSR rows applies the diffusion operator to every field with unit-stride,
// vectorisable inner loops, and the reaction, vectorised across the fields (across the nodes for
// one field), is fused into the same sweep (cardiobo/aliev_panfilov_math.hpp, the formulas the CUDA
// kernels apply too).

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "cardiobo/backend/seam.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/support/progress.hpp"
#include "cpu/row_blocks.hpp"

namespace cardiobo::cpu {

namespace {

/// Whether a step's sweep runs on the OpenMP threads. On idle cores the threads pay from tens of
/// µs a step; but when another process holds a core, a threaded step waits for the preempted
/// thread's time slice (milliseconds): a small run's steps become hundreds of times slower, and a
/// large one's several times (1.2 k nodes × 64 fields beside two one-thread trainings: 3.8–7.5 × 10⁷
/// node-steps/s on two threads against 1.7 × 10⁸ on one). So every run times a stretch of steps on
/// one thread, then on all, takes the faster, and asks again every kRecheckSteps (the choice carries
/// over from one run to the next); a threaded trial step slower than twice the serial step ends its
/// trial at once, except the first, which may wake the threads. Either way every node's arithmetic
/// is the same, so the result does not depend on the choice.
class ThreadingChoice {
 public:
  /// A run of @p fields fields on @p threads threads. The choice so far is kept when the run is
  /// like the last.
  void reset(int threads, long fields) {
    if (threads == threads_ && fields == fields_) return;
    threads_ = threads;
    fields_ = fields;
    fixed_ = threads < 2;
    start(Phase::SerialTrial, false);
  }

  bool threaded() const { return threaded_; }

  /// Records the wall time of the step that just ran (with threaded()) and sets the next one's.
  void measured(double seconds) {
    if (fixed_) return;
    ++steps_;
    switch (phase_) {
      case Phase::SerialTrial:
        serial_ += seconds;
        if (steps_ == kTrialSteps) start(Phase::ThreadedTrial, true);
        break;
      case Phase::ThreadedTrial:
        if (steps_ == 1) break;  // the threads' wake-up, not their pace
        threaded_time_ += seconds;
        if (seconds > 2.0 * serial_ / kTrialSteps) {
          start(Phase::Chosen, false);
        } else if (steps_ == kTrialSteps + 1) {
          start(Phase::Chosen, threaded_time_ < 0.9 * serial_);
        }
        break;
      case Phase::Chosen:
        if (threaded_) {
          // Another process can take a core after the trial: threaded stretches slower than the
          // serial pace go back to one thread until the next trial.
          watched_ += seconds;
          if (steps_ % kWatchSteps == 0) {
            if (watched_ > kWatchSteps * serial_ / kTrialSteps) threaded_ = false;
            watched_ = 0.0;
          }
        }
        if (steps_ == kRecheckSteps) start(Phase::SerialTrial, false);
        break;
    }
  }

 private:
  enum class Phase { SerialTrial, ThreadedTrial, Chosen };
  static constexpr long kTrialSteps = 32, kWatchSteps = 256, kRecheckSteps = 8192;

  void start(Phase phase, bool threaded) {
    if (phase == Phase::SerialTrial) serial_ = 0.0;
    if (phase == Phase::ThreadedTrial) threaded_time_ = 0.0;
    phase_ = phase;
    threaded_ = threaded;
    steps_ = 0;
    watched_ = 0.0;
  }

  int threads_ = 0;
  long fields_ = 0;
  bool fixed_ = true;
  bool threaded_ = false;
  Phase phase_ = Phase::SerialTrial;
  long steps_ = 0;
  double serial_ = 0.0, threaded_time_ = 0.0, watched_ = 0.0;
};

/// An AVX2 register of Scalars (GCC and Clang vector extension): element-wise arithmetic on it is
/// the scalar arithmetic lane by lane, so results are those of the scalar loops bit for bit. Read
/// and written through pointers to it at the Scalar's alignment (unaligned vector moves).
template <class Scalar>
using Vec [[gnu::vector_size(32), gnu::aligned(alignof(Scalar)), gnu::may_alias]] = Scalar;
/// Scalars per AVX2 register.
template <class Scalar>
constexpr long kLanes = 32 / static_cast<long>(sizeof(Scalar));
constexpr long kRowsAtOnce = 4;

/// @p x in every lane (a broadcast; 0 + x would turn −0 into +0).
template <class Scalar>
inline Vec<Scalar> splat(Scalar x) {
  if constexpr (kLanes<Scalar> == 8) {
    return Vec<Scalar>{x, x, x, x, x, x, x, x};
  } else {
    static_assert(kLanes<Scalar> == 4);
    return Vec<Scalar>{x, x, x, x};
  }
}

/// Rows of A times a block of V registers of fields, R rows at once: the R × V accumulators stay
/// in registers across the rows' non-zeros, each non-zero costing one broadcast and V multiplies
/// and adds. Each field's row is summed over its non-zeros in ascending order whatever V and R
/// are, so a field's result does not depend on how many fields share its run. R rows in flight
/// keep the adders busy: one row's additions form a chain of 3-cycle latencies, which R × V ≥ 4
/// independent chains hide (a lone row of two registers waits on its chain two cycles in three).
/// Writes out[r · out_stride + b] for the @p rows ≤ R rows from @p i.
template <class Scalar, long V, long R>
inline void rows_times_registers(const std::int32_t* row_start, const std::int32_t* column, const Scalar* value,
                                 long i, long rows, const Scalar* u, long stride, long b0, Scalar* out,
                                 long out_stride) {
  using Reg = Vec<Scalar>;
  constexpr long L = kLanes<Scalar>;
  Reg acc[R][V];
#pragma GCC unroll 8
  for (long r = 0; r < R; ++r) {
#pragma GCC unroll 8
    for (long v = 0; v < V; ++v) acc[r][v] = Reg{};
  }
  // Missing rows (the last group of a block) repeat the first one, so the common stretch is the
  // shortest of the rows that are there; their sums are not stored.
  std::int32_t k[R], end[R];
  std::int32_t common = std::numeric_limits<std::int32_t>::max();
  for (long r = 0; r < R; ++r) {
    const long row = i + (r < rows ? r : 0);
    k[r] = row_start[row];
    end[r] = row_start[row + 1];
    common = std::min(common, end[r] - k[r]);
  }
  for (std::int32_t j = 0; j < common; ++j) {
#pragma GCC unroll 8
    for (long r = 0; r < R; ++r) {
      const Reg a = splat(value[k[r] + j]);
      const Scalar* u_j = u + static_cast<long>(column[k[r] + j]) * stride + b0;
#pragma GCC unroll 8
      for (long v = 0; v < V; ++v) acc[r][v] += a * *reinterpret_cast<const Reg*>(u_j + v * L);
    }
  }
#pragma GCC unroll 8
  for (long r = 0; r < R; ++r) {
    if (r >= rows) break;
    for (std::int32_t kk = k[r] + common; kk < end[r]; ++kk) {
      const Reg a = splat(value[kk]);
      const Scalar* u_j = u + static_cast<long>(column[kk]) * stride + b0;
#pragma GCC unroll 8
      for (long v = 0; v < V; ++v) acc[r][v] += a * *reinterpret_cast<const Reg*>(u_j + v * L);
    }
#pragma GCC unroll 8
    for (long v = 0; v < V; ++v) *reinterpret_cast<Reg*>(out + r * out_stride + v * L) = acc[r][v];
  }
}

/// One row of A times a block of W < lanes fields in one pass: the W accumulators stay in
/// registers across the row's non-zeros; the same sums in the same order as rows_times_registers.
/// One pass for all W, because each narrower register block would read the rows' values and
/// columns again.
template <class Scalar, long W>
inline void row_times_chunk(const std::int32_t* column, const Scalar* value, std::int32_t k0, std::int32_t k1,
                            const Scalar* u, long stride, long b0, Scalar* out) {
  Scalar acc[W] = {};
  for (std::int32_t k = k0; k < k1; ++k) {
    const Scalar a = value[k];
    const Scalar* u_j = u + static_cast<long>(column[k]) * stride + b0;
#pragma omp simd
    for (long b = 0; b < W; ++b) acc[b] += a * u_j[b];
  }
  for (long b = 0; b < W; ++b) out[b] = acc[b];
}

/// row_times_chunk for a block of @p width < lanes fields, dispatched to the width's own
/// instantiation so that its accumulators stay in registers too: accumulating into memory instead,
/// which the compiler must assume may alias the state, runs B = 2…7 several times slower per field
/// than B = 1 or 8.
template <class Scalar, long W = kLanes<Scalar> - 1>
inline void row_times_narrow(long width, const std::int32_t* column, const Scalar* value, std::int32_t k0,
                             std::int32_t k1, const Scalar* u, long stride, long b0, Scalar* out) {
  if constexpr (W >= 1) {
    if (width == W) return row_times_chunk<Scalar, W>(column, value, k0, k1, u, stride, b0, out);
    row_times_narrow<Scalar, W - 1>(width, column, value, k0, k1, u, stride, b0, out);
  }
}

/// The diffusion of every field of @p rows rows from @p i into out (rows × fields): the fields in
/// blocks of 8, 4, 2 and 1 AVX2 registers, each over the rows in groups (1, 2, 4, 4 rows) that give
/// it at least four accumulator chains, then the fields left (fewer than a register) row by row.
template <class Scalar>
void rows_times_fields(const std::int32_t* row_start, const std::int32_t* column, const Scalar* value, long i,
                       long rows, const Scalar* u, long fields, Scalar* out) {
  long b0 = 0;
  const auto blocks_of = [&](auto registers, auto rows_at_once) {
    constexpr long V = decltype(registers)::value, R = decltype(rows_at_once)::value;
    for (; b0 + V * kLanes<Scalar> <= fields; b0 += V * kLanes<Scalar>) {
      for (long r = 0; r < rows; r += R) {
        rows_times_registers<Scalar, V, R>(row_start, column, value, i + r, std::min(R, rows - r), u, fields, b0,
                                           out + r * fields + b0, fields);
      }
    }
  };
  using std::integral_constant;
  blocks_of(integral_constant<long, 8>{}, integral_constant<long, 1>{});
  blocks_of(integral_constant<long, 4>{}, integral_constant<long, 2>{});
  blocks_of(integral_constant<long, 2>{}, integral_constant<long, kRowsAtOnce>{});
  blocks_of(integral_constant<long, 1>{}, integral_constant<long, kRowsAtOnce>{});
  if (b0 == fields) return;
  for (long r = 0; r < rows; ++r) {
    row_times_narrow<Scalar>(fields - b0, column, value, row_start[i + r], row_start[i + r + 1], u, fields, b0,
                             out + r * fields + b0);
  }
}

/// The diffusion of @p fields ≤ RowBlocks::kMaxFields fields of rows i0 … i1 − 1 from the row
/// blocks into out (rows × fields), dispatched to the field count's own instantiation so that the
/// accumulators stay in registers.
template <class Scalar, long F = RowBlocks<Scalar>::kMaxFields>
void multiply_row_blocks(const RowBlocks<Scalar>& blocks, long fields, const Scalar* u, long i0, long i1,
                         Scalar* out) {
  if constexpr (F >= 1) {
    if (fields == F) return blocks.template multiply<F>(u, F, i0, i1, out, F);
    multiply_row_blocks<Scalar, F - 1>(blocks, fields, u, i0, i1, out);
  }
}

/// node_step (aliev_panfilov_math.hpp) of @p count consecutive node-fields, written so that the
/// loop over them vectorises: the sub-step loop sits outside it (node_step's inner loop inside a
/// loop over fields keeps GCC from vectorising), each sub-step the same operations in the same order
/// as node_step's, @p current the applied current of each.
template <class Scalar>
inline void node_steps(long count, const Scalar* __restrict u, Scalar* __restrict v, const Scalar* __restrict theta,
                       const Scalar* __restrict current, const Scalar* __restrict diffusion,
                       const aliev_panfilov_math::ReactionConstants<Scalar>& constants, Scalar dt,
                       Scalar* __restrict u_next) {
  // A copy the stores below cannot alias, so that the choice of ε is made once, not per element
  // (a branch in the loop keeps it from vectorising).
  const aliev_panfilov_math::ReactionConstants<Scalar> c = constants;
  const Scalar h = c.reaction_substeps <= 1 ? dt : dt / Scalar(c.reaction_substeps);
  const int substeps = std::max(1, c.reaction_substeps);
#pragma omp simd
  for (long e = 0; e < count; ++e) u_next[e] = u[e];
  for (int s = 0; s < substeps; ++s) {
#pragma omp simd
    for (long e = 0; e < count; ++e) {
      Scalar du, dv;
      aliev_panfilov_math::reaction_rates(u_next[e], v[e], theta[e], current[e], c, du, dv);
      v[e] = v[e] + h * dv;
      u_next[e] = u_next[e] + h * (diffusion[e] + du);
    }
  }
}

/// track_crossings for @p count node-fields that share the step start @p t: only those whose u
/// crossed 0.5 during the step can record anything, a few in a thousand, so the vectorised test
/// comes first.
template <class Scalar>
inline void track_steps(long count, const Scalar* u, const Scalar* u_next, Scalar t, Scalar dt, Scalar* activation,
                        Scalar* repolarisation) {
  for (long e = 0; e < count; ++e) {
    if ((u[e] < Scalar(0.5)) != (u_next[e] < Scalar(0.5))) {
      aliev_panfilov_math::track_crossings(u[e], u_next[e], t, dt, activation[e], repolarisation[e]);
    }
  }
}

/// y = T u for the ECG, L × B from T (N × L, transposed) and u (N × B), each y(l, b) summed over
/// the nodes in ascending order whatever B is, so that a field's ECG does not depend on the other
/// fields of its run (an estimation's result must not depend on what it was simulated with; docs/study.md).
template <class Scalar, class State>
void transfer_fields(const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>& transfer_t,
                     const State& u, std::vector<Scalar>& y) {
  const long nodes = transfer_t.rows(), leads = transfer_t.cols(), fields = u.cols();
  y.assign(static_cast<size_t>(leads * fields), Scalar(0));
  if (fields < kLanes<float>) {
    // Few fields: each field's leads summed in its own row, vectorised over the leads (a loop over
    // two or three fields inside the loop over leads cost a third of a B = 2 run), then interleaved.
    std::vector<Scalar> by_field(static_cast<size_t>(leads * fields), Scalar(0));
    for (long i = 0; i < nodes; ++i) {
      const Scalar* t_i = transfer_t.data() + i * leads;
      const Scalar* u_i = u.data() + i * fields;
      for (long b = 0; b < fields; ++b) {
        Scalar* out_b = by_field.data() + b * leads;
        const Scalar u_ib = u_i[b];
#pragma omp simd
        for (long l = 0; l < leads; ++l) out_b[l] += t_i[l] * u_ib;
      }
    }
    for (long b = 0; b < fields; ++b) {
      for (long l = 0; l < leads; ++l) y[static_cast<size_t>(l * fields + b)] = by_field[static_cast<size_t>(b * leads + l)];
    }
    return;
  }
  Scalar* out = y.data();
  for (long i = 0; i < nodes; ++i) {
    const Scalar* t_i = transfer_t.data() + i * leads;
    const Scalar* u_i = u.data() + i * fields;
    for (long l = 0; l < leads; ++l) {
      const Scalar a = t_i[l];
      Scalar* out_l = out + l * fields;
#pragma omp simd
      for (long b = 0; b < fields; ++b) out_l[b] += a * u_i[b];
    }
  }
}

template <class Scalar>
class CpuEnsembleSimulator final : public EnsembleSimulator {
 public:
  explicit CpuEnsembleSimulator(const SimulationProblem& problem) : problem_(problem) {
    const auto& a = problem.diffusion;
    row_start_.assign(a.outerIndexPtr(), a.outerIndexPtr() + a.rows() + 1);
    column_.assign(a.innerIndexPtr(), a.innerIndexPtr() + a.nonZeros());
    value_.resize(static_cast<size_t>(a.nonZeros()));
    for (long k = 0; k < a.nonZeros(); ++k) value_[static_cast<size_t>(k)] = static_cast<Scalar>(a.valuePtr()[k]);
    blocks_ = RowBlocks<Scalar>(a.rows(), row_start_.data(), column_.data(), value_.data());
    transfer_t_ = problem.transfer.transpose().template cast<Scalar>();
    stimulus_first_ = first_steps_at_or_after(problem.stimulus.onset, problem.dt);
    stimulus_last_ = first_steps_at_or_after(problem.stimulus.end, problem.dt);
  }

  std::string description() const override {
    return std::string("cpu (") + (sizeof(Scalar) == 4 ? "float32" : "float64") + ", " +
           std::to_string(omp_get_max_threads()) + " threads)";
  }

  SimulationResult run(const MatrixRM& theta) override;

  NodeStepCost cost_per_node_step(long fields) const override {
    const double nodes = static_cast<double>(problem_.nodes());
    const double per_row = static_cast<double>(value_.size()) / nodes;
    const double operator_bytes =
        fields == 1 ? blocks_.bytes() / nodes : per_row * (sizeof(Scalar) + sizeof(std::int32_t)) / static_cast<double>(fields);
    return {operator_bytes + 7.0 * sizeof(Scalar),
            2.0 * per_row + kReactionFlopsPerNodeStep * static_cast<double>(problem_.reaction_substeps),
            fields == 1 ? "the rows in dense blocks of 8 over their columns (values, 32-bit columns) once per step; u, v read "
                          "and written, θ, activation, repolarisation read"
                        : "CSR (value + 32-bit column) once per step for all fields; u, v read and written, θ, "
                          "activation, repolarisation read"};
  }

 private:
  SimulationProblem problem_;
  std::vector<std::int32_t> row_start_, column_;
  std::vector<Scalar> value_;
  RowBlocks<Scalar> blocks_;  ///< the same operator for one field (row_blocks.hpp)
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> transfer_t_;  ///< N × L
  std::vector<int> stimulus_first_, stimulus_last_;  ///< per node: first step with the current, first without it again
  ThreadingChoice threading_;
};

template <class Scalar>
SimulationResult CpuEnsembleSimulator<Scalar>::run(const MatrixRM& theta_in) {
  const long n = problem_.nodes();
  validate_theta(theta_in, n, "simulate");
  const long fields = theta_in.cols();
  using State = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const State theta = theta_in.template cast<Scalar>();
  State u = State::Zero(n, fields), u_next = State::Zero(n, fields), v = State::Zero(n, fields);
  constexpr Scalar kNaN = std::numeric_limits<Scalar>::quiet_NaN();
  State activation = State::Constant(n, fields, kNaN), repolarisation = State::Constant(n, fields, kNaN);

  SimulationResult result;
  result.fields = fields;
  result.nodes = n;
  result.leads = problem_.leads();
  const long steps = problem_.steps();
  const long per_sample = problem_.steps_per_sample();
  const long per_snapshot =
      problem_.snapshot_interval > 0.0 ? std::max(1L, std::lround(problem_.snapshot_interval / problem_.dt)) : 0;
  const Scalar dt = static_cast<Scalar>(problem_.dt);
  const AlievPanfilovParameters& model = problem_.model;
  const auto constants = reaction_constants<Scalar>(model, problem_.reaction_substeps);
  const auto& stimulus = problem_.stimulus;
  std::vector<std::vector<Scalar>> ecg_samples;  // per sample: L × B

  auto record = [&](long step) {
    const double t = step * problem_.dt;
    if (step % per_sample == 0) {
      for (long i = 0; i < n; ++i) {
        for (long b = 0; b < fields; ++b) {
          if (!std::isfinite(static_cast<double>(u(i, b)))) {
            throw NumericalError("simulate: the state became non-finite at step " + std::to_string(step) +
                                 " (t = " + std::to_string(t * model.ms_per_unit) + " ms), node " + std::to_string(i) +
                                 ", field " + std::to_string(b) + "; reduce the time step");
          }
        }
      }
      result.sample_times.push_back(t);
      if (result.leads > 0) {
        ecg_samples.emplace_back();
        transfer_fields(transfer_t_, u, ecg_samples.back());
      }
    }
    if (per_snapshot > 0 && step % per_snapshot == 0) {
      result.snapshot_times.push_back(t);
      for (long i = 0; i < n; ++i) {
        for (long b = 0; b < fields; ++b) result.snapshots.push_back(static_cast<float>(u(i, b)));
      }
    }
  };

  record(0);
  Progress progress("simulating " + std::to_string(fields) + " field(s)", steps, "steps");
  const std::int32_t* row_start = row_start_.data();
  const std::int32_t* column = column_.data();
  const Scalar* value = value_.data();
  // B = 1: per block of nodes, their diffusion, then their reaction vectorised over the nodes.
  // B > 1: per block of nodes, the diffusion of their B fields each, then the reaction vectorised
  // over the block's node-fields, which lie side by side in the state.
  std::vector<Scalar> single_diffusion(fields == 1 ? static_cast<size_t>(n) : 0);
  std::vector<Scalar> single_current(fields == 1 ? static_cast<size_t>(n) : 0);
  ThreadingChoice& threading = threading_;
  threading.reset(omp_get_max_threads(), fields);
  for (long step = 0; step < steps; ++step) {
    const auto step_start = std::chrono::steady_clock::now();
    const double t = step * problem_.dt;
    const Scalar t_scalar = static_cast<Scalar>(t);
    const Scalar* u_data = u.data();
    const bool threaded = threading.threaded();
    const auto current_at = [&](long i) {
      const auto node = static_cast<size_t>(i);
      const bool stimulated = step >= stimulus_first_[node] && step < stimulus_last_[node];
      return stimulated ? static_cast<Scalar>(stimulus.amplitude[node]) : Scalar(0);
    };
    // The reaction and the crossings of the node-fields first…first + count − 1, whose diffusion
    // terms and applied currents are given.
    const auto react = [&](long first, long count, const Scalar* current, const Scalar* diffusion) {
      node_steps<Scalar>(count, u_data + first, v.data() + first, theta.data() + first, current, diffusion, constants,
                         dt, u_next.data() + first);
      track_steps(count, u_data + first, u_next.data() + first, t_scalar, dt, activation.data() + first,
                  repolarisation.data() + first);
    };
    if (fields == 1) {
      // A block's reaction needs only the block's own diffusion: one pass, no barrier between.
      constexpr long kBlock = 128;  // nodes per block (whole row blocks): the block's arrays stay in L1
      static_assert(kBlock % RowBlocks<Scalar>::kRows == 0);
      const long blocks = (n + kBlock - 1) / kBlock;
#pragma omp parallel for schedule(static) if (threaded)
      for (long block = 0; block < blocks; ++block) {
        const long i0 = block * kBlock, count = std::min(kBlock, n - i0);
        blocks_.template multiply<1>(u_data, 1, i0, i0 + count, single_diffusion.data() + i0, 1);
        for (long i = i0; i < i0 + count; ++i) single_current[static_cast<size_t>(i)] = current_at(i);
        react(i0, count, single_current.data() + i0, single_diffusion.data() + i0);
      }
    } else {
      // Rows in blocks of at least kReactionWidth node-fields, so that the reaction's vector loop is
      // long enough for narrow batches too (B = 2…7 per node was slower than the scalar loop), and
      // of at least the rows a register block takes at once.
      // Up to RowBlocks::kMaxFields fields, the diffusion from the row blocks, whose rows come in
      // whole blocks; wider batches from the CSR rows in register blocks of fields.
      constexpr long kReactionWidth = 64, kBlockRows = RowBlocks<Scalar>::kRows;
      const bool by_row_blocks = fields <= RowBlocks<Scalar>::kMaxFields;
      const long block_rows = by_row_blocks ? (kReactionWidth / fields + kBlockRows - 1) / kBlockRows * kBlockRows
                                            : std::max(kRowsAtOnce, kReactionWidth / fields);
      const long blocks = (n + block_rows - 1) / block_rows;
#pragma omp parallel if (threaded)
      {
        std::vector<Scalar> diffusion(static_cast<size_t>(block_rows * fields)), current(diffusion.size());
#pragma omp for schedule(static)
        for (long block = 0; block < blocks; ++block) {
          const long i0 = block * block_rows, rows = std::min(block_rows, n - i0);
          if (by_row_blocks) {
            multiply_row_blocks(blocks_, fields, u_data, i0, i0 + rows, diffusion.data());
          } else {
            rows_times_fields(row_start, column, value, i0, rows, u_data, fields, diffusion.data());
          }
          for (long r = 0; r < rows; ++r) std::fill_n(current.data() + r * fields, fields, current_at(i0 + r));
          react(i0 * fields, rows * fields, current.data(), diffusion.data());
        }
      }
    }
    u.swap(u_next);
    threading.measured(std::chrono::duration<double>(std::chrono::steady_clock::now() - step_start).count());
    record(step + 1);
    progress.advance();
  }
  progress.finish();

  const long samples = result.samples();
  result.ecg.resize(static_cast<size_t>(fields * samples * result.leads));
  for (long s = 0; s < static_cast<long>(ecg_samples.size()); ++s) {
    for (long l = 0; l < result.leads; ++l) {
      for (long b = 0; b < fields; ++b) {
        result.ecg[static_cast<size_t>((b * samples + s) * result.leads + l)] =
            static_cast<float>(ecg_samples[static_cast<size_t>(s)][static_cast<size_t>(l * fields + b)]);
      }
    }
  }
  result.activation.assign(activation.data(), activation.data() + activation.size());
  result.repolarisation.assign(repolarisation.data(), repolarisation.data() + repolarisation.size());
  return result;
}

}  // namespace

std::unique_ptr<EnsembleSimulator> make_ensemble_simulator(const SimulationProblem& problem, Precision precision, int,
                                                           StepPath) {
  if (precision == Precision::Float64) return std::make_unique<CpuEnsembleSimulator<double>>(problem);
  return std::make_unique<CpuEnsembleSimulator<float>>(problem);
}

}  // namespace cardiobo::cpu

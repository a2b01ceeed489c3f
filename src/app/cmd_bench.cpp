// cardiobo bench: throughput benchmarks that print a figure and its ratio to a reference run.

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>

#include "app/app.hpp"
#include "cardiobo/forward/backend.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/forward/forward_model.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/geometry/infarct.hpp"
#include "cardiobo/io/forward_config.hpp"
#include "cardiobo/io/simulation_file.hpp"
#include "cardiobo/support/progress.hpp"

namespace cardiobo::app {

namespace {

struct BenchOptions {
  CommonOptions common;
  std::vector<std::string> cases{"1200x1", "1200x8", "1200x64", "50000x1"};
  double simulated_ms = 50.0;
  bool no_reference = false;
  std::string export_folder;
  std::string step_kernel = "auto";
};

/// What a user would otherwise write with Eigen: a sparse × dense product per step, then the
/// reaction update (its sub-steps under the held diffusion term, aliev_panfilov_math.hpp) in a
/// second pass over the state (two sweeps instead of one fused sweep).
double reference_seconds(const SimulationProblem& problem, const MatrixRM& theta, long steps) {
  using State = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const Eigen::SparseMatrix<float, Eigen::RowMajor> a = problem.diffusion.cast<float>();
  const State th = theta.cast<float>();
  State u = State::Zero(theta.rows(), theta.cols()), v = u, diffusion = u;
  const float dt = static_cast<float>(problem.dt);
  const float h = dt / static_cast<float>(problem.reaction_substeps);
  const auto start = std::chrono::steady_clock::now();
  for (long step = 0; step < steps; ++step) {
    const double t = step * problem.dt;
    diffusion.noalias() = a * u;
#pragma omp parallel for schedule(static)
    for (long i = 0; i < u.rows(); ++i) {
      const bool on = t >= problem.stimulus.onset[static_cast<size_t>(i)] && t < problem.stimulus.end[static_cast<size_t>(i)];
      const float current = on ? static_cast<float>(problem.stimulus.amplitude[static_cast<size_t>(i)]) : 0.0f;
      for (long b = 0; b < u.cols(); ++b) {
        for (long s = 0; s < problem.reaction_substeps; ++s) {
          float du, dv;
          aliev_panfilov_rates(u(i, b), v(i, b), th(i, b), current, problem.model, du, dv);
          v(i, b) += h * dv;
          u(i, b) += h * (diffusion(i, b) + du);
        }
      }
    }
    if (step % problem.steps_per_sample() == 0) {
      const State y = problem.transfer.cast<float>() * u;
      if (!std::isfinite(y(0, 0))) spdlog::warn("reference run diverged");
    }
  }
  return seconds_since(start);
}

int run_bench_simulate(const BenchOptions& options, const Device& device) {
  const StepPath path = parse_step_path(options.step_kernel, "--step-kernel");
  const std::vector<StepPath> offered = capabilities_of(device).step_paths;
  if (std::find(offered.begin(), offered.end(), path) == offered.end()) {
    throw DeviceError("--step-kernel " + options.step_kernel + ": not offered by " + device.description +
                      (device.kind == DeviceKind::Cpu ? " (kernels are chosen on --device cuda only)" : ""));
  }
  const ForwardConfig config =
      read_forward_config(load_config(options.common, overrides_of(options.common), DefaultConfig::Simulation));
  GeometryConfig heart_config;
  std::printf("cardiobo bench simulate on %s, %.0f ms simulated per case, float32\n", device.description.c_str(),
              options.simulated_ms);
  const DevicePeaks peaks = measure_device_peaks(device);
  if (device.kind == DeviceKind::Cuda) {
    std::printf("measured peaks: %.2f TB/s device copy (read + write), %.1f TFLOP/s float32 FMA\n", peaks.bandwidth / 1e12,
                peaks.flops / 1e12);
  } else {
    std::printf("measured peaks: %.1f GB/s memory copy (read + write, 256 MiB), %.1f GFLOP/s float32 FMA",
                peaks.bandwidth / 1e9, peaks.flops / 1e9);
    for (const auto& level : peaks.caches) {
      std::printf("; %s copy %.1f GB/s (steps touching ≤ %.1f MiB)", level.name.c_str(), level.bandwidth / 1e9,
                  level.bytes / (1 << 20));
    }
    std::printf("\n");
  }
  std::FILE* results = nullptr;
  if (!options.export_folder.empty()) {
    std::filesystem::create_directories(options.export_folder);
    const std::string path = options.export_folder + "/cardiobo_results.tsv";
    results = std::fopen(path.c_str(), "w");
    if (!results) throw FileError(path + ": cannot be written");
    std::fprintf(results, "case\tnodes\tfields\tnnz_per_row\tsteps\tseconds\tnode_steps_per_s\tdevice\n");
  }
  std::printf("%8s %6s %7s %6s %9s %12s %8s %7s %12s %6s %7s %12s %7s\n", "nodes", "fields", "nnz/row", "steps", "seconds",
              "node-steps/s", "B/n-s", "flop/n-s", "roofline/s", "bound", "of roof", "eigen ref/s", "ratio");
  NodeStepCost last_cost;
  long cached_nodes = -1;
  Heart heart;
  PreparedHeart prepared;
  for (const std::string& spec : options.cases) {
    const auto x = spec.find('x');
    if (x == std::string::npos) throw InputError("bench: case '" + spec + "' is not NODESxFIELDS (e.g. 1200x64)");
    const long nodes = std::stol(spec.substr(0, x)), fields = std::stol(spec.substr(x + 1));
    // Cases of one heart size share its heart and operator (at 250 k nodes the assembly takes
    // minutes); the simulator is built per case, as a user's run would.
    if (nodes != cached_nodes) {
      heart_config.heart.target_nodes = nodes;
      heart = generate_heart(heart_config.heart, config.seed);
      prepared = prepare_diffusion(heart.nodes, heart.fibres, heart.spacing_mm,
                                   node_cloud_domain(heart.nodes, config.meshfree.domain_radius_factor * heart.spacing_mm),
                                   config);
      // The ECG transfer of a real heart needs the BEM; for throughput any dense 120×N matrix does.
      std::mt19937_64 rng(config.seed);
      std::normal_distribution<double> normal(0.0, 1e-3);
      prepared.transfer.resize(120, heart.size());
      for (long k = 0; k < prepared.transfer.size(); ++k) prepared.transfer.data()[k] = normal(rng);
      cached_nodes = nodes;
    }
    ForwardConfig run_config = config;
    run_config.time.duration_ms = options.simulated_ms;
    const SimulationProblem problem = make_problem(heart, prepared, run_config);
    MatrixRM theta = MatrixRM::Constant(heart.size(), fields, kHealthyTheta);
    const auto simulator = make_ensemble_simulator(device, problem, Precision::Float32, path);
    simulator->run(theta);  // warm-up: page in the operator, start the threads, load the kernels of this B
    const auto start = std::chrono::steady_clock::now();
    simulator->run(theta);
    const double seconds = seconds_since(start);
    const double node_steps = static_cast<double>(heart.size()) * problem.steps() * fields;
    const double speed = node_steps / seconds;
    std::printf("%8ld %6ld %7.1f %6ld %9.4f %12.3g", heart.size(), fields, prepared.nonzeros_per_row(), problem.steps(),
                seconds, speed);
    last_cost = simulator->cost_per_node_step(fields);
    if (peaks.bandwidth > 0.0) {
      // The bytes a step touches decide where they come from: the smallest cache level that holds
      // them, else DRAM.
      const double step_bytes = last_cost.dram_bytes * static_cast<double>(heart.size() * fields);
      std::string memory = "DRAM";
      double bandwidth = peaks.bandwidth;
      for (const auto& level : peaks.caches) {
        if (step_bytes <= level.bytes) {
          memory = level.name;
          bandwidth = level.bandwidth;
          break;
        }
      }
      const double memory_bound = bandwidth / last_cost.dram_bytes, flop_bound = peaks.flops / last_cost.flops;
      const double roof = std::min(memory_bound, flop_bound);
      std::printf(" %8.1f %7.0f %12.3g %6s %6.1f%%", last_cost.dram_bytes, last_cost.flops, roof,
                  memory_bound < flop_bound ? memory.c_str() : "FLOP", 100.0 * speed / roof);
    } else {
      std::printf(" %8.1f %7.0f %12s %6s %7s", last_cost.dram_bytes, last_cost.flops, "-", "-", "-");
    }
    if (options.no_reference) {
      std::printf(" %12s %7s\n", "-", "-");
    } else {
      const double reference = reference_seconds(problem, theta, problem.steps());
      std::printf(" %12.3g %7.2f\n", node_steps / reference, reference / seconds);
    }
    std::fflush(stdout);
    if (results) {
      write_problem(options.export_folder + "/case_" + spec + ".h5", problem, fields, kHealthyTheta, "", config.seed);
      std::fprintf(results, "%s\t%ld\t%ld\t%.2f\t%ld\t%.6f\t%.6g\t%s\n", spec.c_str(), heart.size(), fields,
                   prepared.nonzeros_per_row(), problem.steps(), seconds, speed, simulator->description().c_str());
      std::fflush(results);
    }
  }
  if (results) std::fclose(results);
  std::printf("node-steps/s = nodes × steps × fields / wall time (one run after a warm-up).\n");
  std::printf("B/n-s, flop/n-s: memory bytes and flops per node-step: %s; 2 flops per non-zero + %.0f for the reaction "
              "(times its sub-steps).\n",
              last_cost.layout.c_str(), kReactionFlopsPerNodeStep);
  std::printf("roofline = min(bandwidth / B per n-s, FMA peak / flop per n-s), the bandwidth of the smallest measured level "
              "(cache or DRAM) that holds a step's bytes; ratio = cardiobo speed / Eigen reference speed.\n");
  return 0;
}

}  // namespace

Runner register_bench(CLI::App& app) {
  auto options = std::make_shared<BenchOptions>();
  CLI::App* bench = app.add_subcommand("bench", "Throughput benchmarks (figures and ratios to a reference)");
  bench->require_subcommand(1);
  CLI::App* simulate = bench->add_subcommand("simulate", "Ensemble simulation: node-steps per second per heart size and field count");
  add_forward_model_options(*simulate, options->common);
  simulate->add_option("--cases", options->cases, "NODESxFIELDS cases")->capture_default_str();
  simulate->add_option("--simulated-ms", options->simulated_ms, "Simulated time per case in ms")->capture_default_str();
  simulate->add_flag("--no-reference", options->no_reference, "Skip the Eigen CPU reference run (slow for large hearts)");
  simulate->add_option("--step-kernel", options->step_kernel,
                       "CUDA only: auto (the path of shorter modelled step), per-step, resident, dense-tiles or gather "
                       "(docs/simulation.md), to time one path against another")
      ->capture_default_str();
  simulate->add_option("--export", options->export_folder,
                       "Write each case's problem (case_NxB.h5) and cardiobo's figures (cardiobo_results.tsv) here, "
                       "for tools/reference/ap_torch.py");
  return add_bench_integrator(
      *bench, add_bench_train(*bench, [options](const Device& device) { return run_bench_simulate(*options, device); }));
}

}  // namespace cardiobo::app

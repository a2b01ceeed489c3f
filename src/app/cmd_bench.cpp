// cardiobo bench: throughput benchmarks that print a figure and its ratio to a reference run.

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <random>

#include "app/app.hpp"
#include "cardiobo/backend.hpp"
#include "cardiobo/error.hpp"
#include "cardiobo/forward_model.hpp"
#include "cardiobo/geometry.hpp"

namespace cardiobo::app {

namespace {

struct BenchOptions {
  CommonOptions common;
  std::vector<std::string> cases{"1200x1", "1200x8", "1200x64", "50000x1"};
  double simulated_ms = 50.0;
};

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// What a user would otherwise write with Eigen: a sparse × dense product per step, then the
/// reaction update in a second pass over the state (two sweeps instead of one fused sweep).
double reference_seconds(const SimulationProblem& problem, const MatrixRM& theta, long steps) {
  using State = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const Eigen::SparseMatrix<float, Eigen::RowMajor> a = problem.diffusion.cast<float>();
  const State th = theta.cast<float>();
  State u = State::Zero(theta.rows(), theta.cols()), v = u, diffusion = u;
  const float dt = static_cast<float>(problem.dt);
  const auto start = std::chrono::steady_clock::now();
  for (long step = 0; step < steps; ++step) {
    const double t = step * problem.dt;
    diffusion.noalias() = a * u;
#pragma omp parallel for schedule(static)
    for (long i = 0; i < u.rows(); ++i) {
      const bool on = t >= problem.stimulus.onset[static_cast<size_t>(i)] && t < problem.stimulus.end[static_cast<size_t>(i)];
      const float current = on ? static_cast<float>(problem.stimulus.amplitude[static_cast<size_t>(i)]) : 0.0f;
      for (long b = 0; b < u.cols(); ++b) {
        float du, dv;
        aliev_panfilov_rates(u(i, b), v(i, b), th(i, b), current, problem.model, du, dv);
        u(i, b) += dt * (diffusion(i, b) + du);
        v(i, b) += dt * dv;
      }
    }
    if (step % problem.steps_per_sample() == 0) {
      const State y = problem.transfer.cast<float>() * u;
      if (!std::isfinite(y(0, 0))) spdlog::warn("reference run diverged");
    }
  }
  return seconds_since(start);
}

int run_bench_simulate(const BenchOptions& options) {
  const Device device = resolve_device(options.common.device);
  const ForwardConfig config =
      read_forward_config(load_config(options.common, overrides_of(options.common), DefaultConfig::Simulation));
  GeometryConfig heart_config;
  std::printf("cardiobo bench simulate on %s, %.0f ms simulated per case, float32\n", device.description.c_str(),
              options.simulated_ms);
  std::printf("%8s %6s %8s %8s %10s %14s %14s %8s\n", "nodes", "fields", "nnz/row", "steps", "seconds", "node-steps/s",
              "eigen ref/s", "ratio");
  for (const std::string& spec : options.cases) {
    const auto x = spec.find('x');
    if (x == std::string::npos) throw InputError("bench: case '" + spec + "' is not NODESxFIELDS (e.g. 1200x64)");
    const long nodes = std::stol(spec.substr(0, x)), fields = std::stol(spec.substr(x + 1));
    heart_config.heart.target_nodes = nodes;
    Geometry geometry;
    geometry.heart = generate_heart(heart_config.heart, config.seed);
    const Heart& heart = geometry.heart;
    // The ECG transfer of a real heart needs the BEM; for throughput any dense 120×N matrix does.
    PreparedHeart prepared = prepare_diffusion(
        heart.nodes, heart.fibres, heart.spacing_mm,
        node_cloud_domain(heart.nodes, config.meshfree.domain_radius_factor * heart.spacing_mm), config);
    {
      std::mt19937_64 rng(config.seed);
      std::normal_distribution<double> normal(0.0, 1e-3);
      prepared.transfer.resize(120, heart.size());
      for (long k = 0; k < prepared.transfer.size(); ++k) prepared.transfer.data()[k] = normal(rng);
    }
    ForwardConfig run_config = config;
    run_config.time.duration_ms = options.simulated_ms;
    const SimulationProblem problem = make_problem(heart, prepared, run_config);
    MatrixRM theta = MatrixRM::Constant(heart.size(), fields, 0.15);
    const auto simulator = make_ensemble_simulator(device, problem, Precision::Float32);
    simulator->run(theta.leftCols(1));  // warm-up: page in the operator, start the threads
    const auto start = std::chrono::steady_clock::now();
    simulator->run(theta);
    const double seconds = seconds_since(start);
    const double node_steps = static_cast<double>(heart.size()) * problem.steps() * fields;
    const double reference = reference_seconds(problem, theta, problem.steps());
    std::printf("%8ld %6ld %8.1f %8ld %10.3f %14.3g %14.3g %8.2f\n", heart.size(), fields, prepared.nonzeros_per_row(),
                problem.steps(), seconds, node_steps / seconds, node_steps / reference, reference / seconds);
    std::fflush(stdout);
  }
  std::printf("node-steps/s = nodes × steps × fields / wall time; ratio = cardiobo speed / Eigen reference speed\n");
  return 0;
}

}  // namespace

Runner register_bench(CLI::App& app) {
  auto options = std::make_shared<BenchOptions>();
  CLI::App* bench = app.add_subcommand("bench", "Throughput benchmarks (figures and ratios to a reference)");
  bench->require_subcommand(1);
  CLI::App* simulate = bench->add_subcommand("simulate", "Ensemble simulation: node-steps per second per heart size and field count");
  add_common_options(*simulate, options->common, "Forward-model config (default: the embedded configs/simulation.yaml)");
  simulate->add_option("--cases", options->cases, "NODESxFIELDS cases")->capture_default_str();
  simulate->add_option("--simulated-ms", options->simulated_ms, "Simulated time per case in ms")->capture_default_str();
  return [options] { return run_bench_simulate(*options); };
}

}  // namespace cardiobo::app

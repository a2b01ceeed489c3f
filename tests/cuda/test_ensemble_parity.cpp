// CPU/CUDA parity of the ensemble simulator (ctest label cuda; skipped without a device).
// Reference: the CPU backend in float32 on the same problem and θ fields.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <tuple>
#include <random>

#include "cardiobo/forward/backend.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/forward/forward_model.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/io/config_reader.hpp"
#include "cardiobo/io/forward_config.hpp"
#include "cardiobo/io/geometry_config.hpp"
#include "chain_problem.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

struct ParityCase {
  Heart heart;
  PreparedHeart prepared;
  SimulationProblem problem;
};

const ParityCase& parity_case() {
  static const ParityCase c = [] {
    ParityCase p;
    GeometryConfig geometry = read_geometry_config(ConfigNode::load(test::source_path("configs/hearts/patient1.yaml")), "");
    geometry.heart.target_nodes = 1200;
    p.heart = generate_heart(geometry.heart, 1);
    ForwardConfig config = read_forward_config(ConfigNode::load(test::source_path("configs/simulation.yaml")));
    config.time.duration_ms = 200.0;
    PreparedHeart prepared = prepare_diffusion(
        p.heart.nodes, p.heart.fibres, p.heart.spacing_mm,
        node_cloud_domain(p.heart.nodes, config.meshfree.domain_radius_factor * p.heart.spacing_mm), config);
    std::mt19937_64 rng(20261212);  // printed seed
    std::normal_distribution<double> normal(0.0, 1e-2);
    prepared.transfer.resize(120, p.heart.size());
    for (long k = 0; k < prepared.transfer.size(); ++k) prepared.transfer.data()[k] = normal(rng);
    p.problem = make_problem(p.heart, prepared, config);
    p.prepared = std::move(prepared);
    return p;
  }();
  return c;
}

const PreparedHeart& parity_prepared() { return parity_case().prepared; }

MatrixRM random_infarcts(const Heart& heart, long fields, std::uint64_t seed) {
  // Healthy tissue with a random ball of infarct (θ = 0.5) and random jitter, per field.
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<long> pick(0, heart.size() - 1);
  std::uniform_real_distribution<double> radius(5.0, 25.0), jitter(-0.02, 0.02);
  MatrixRM theta(heart.size(), fields);
  for (long b = 0; b < fields; ++b) {
    const Eigen::Vector3d centre = heart.nodes.row(pick(rng)).transpose();
    const double r = radius(rng);
    for (long i = 0; i < heart.size(); ++i) {
      const bool infarct = (heart.nodes.row(i).transpose() - centre).norm() < r;
      theta(i, b) = (infarct ? 0.5 : 0.15) + jitter(rng);
    }
  }
  return theta;
}

std::unique_ptr<EnsembleSimulator> gpu_simulator(const SimulationProblem& problem, StepPath kernel) {
  return make_ensemble_simulator(resolve_device("cuda"), problem, Precision::Float32, kernel);
}

/// Resident plans need thread-block clusters: on an A100 their cases have nothing to compare.
bool path_unavailable(StepPath kernel) {
  const std::vector<StepPath> offered = capabilities_of(resolve_device("cuda")).step_paths;
  return std::find(offered.begin(), offered.end(), kernel) == offered.end();
}

std::string kernel_name(StepPath kernel) {
  switch (kernel) {
    case StepPath::Resident: return "Resident";
    case StepPath::DenseTiles: return "DenseTiles";
    case StepPath::Gather: return "Gather";
    default: return "PerStep";
  }
}

class CudaParity : public ::testing::TestWithParam<std::tuple<long, StepPath, long>> {};

TEST_P(CudaParity, EcgAndActivationMatchTheCpuBackend) {
  if (cuda_device_count() == 0) GTEST_SKIP() << "no CUDA device visible";
  const auto [fields, kernel, substeps] = GetParam();
  if (path_unavailable(kernel)) GTEST_SKIP() << "no thread-block clusters on this device";
  // Both time integrators (docs/simulation.md, "Time integration"): forward Euler, and the
  // reaction in sub-steps at the step the config then chooses.
  ForwardConfig config = read_forward_config(ConfigNode::load(test::source_path("configs/simulation.yaml")));
  config.time.reaction_substeps = substeps;
  ParityCase c = parity_case();
  c.problem.reaction_substeps = substeps;
  c.problem.dt = choose_time_step(parity_prepared(), config);
  const MatrixRM theta = random_infarcts(c.heart, fields, 1000 + fields);
  const SimulationResult cpu_result = make_ensemble_simulator(cpu_device(), c.problem, Precision::Float32)->run(theta);
  const auto simulator = gpu_simulator(c.problem, kernel);
  const SimulationResult gpu_result = simulator->run(theta);
  std::printf("B = %ld, %ld reaction sub-step(s), dt %.4g on %s\n", fields, substeps, c.problem.dt,
              simulator->description().c_str());
  ASSERT_EQ(cpu_result.ecg.size(), gpu_result.ecg.size());
  ASSERT_EQ(cpu_result.samples(), gpu_result.samples());
  for (long b = 0; b < fields; ++b) {
    double difference = 0.0, reference = 0.0;
    const long block = cpu_result.samples() * cpu_result.leads;
    for (long k = b * block; k < (b + 1) * block; ++k) {
      const double d = double(gpu_result.ecg[size_t(k)]) - cpu_result.ecg[size_t(k)];
      difference += d * d;
      reference += double(cpu_result.ecg[size_t(k)]) * cpu_result.ecg[size_t(k)];
    }
    EXPECT_LT(std::sqrt(difference / reference), 1e-3) << "field " << b;
  }
  const double sampling = c.problem.sample_interval;
  long both_nan = 0;
  for (size_t k = 0; k < cpu_result.activation.size(); ++k) {
    const float a = cpu_result.activation[k], g = gpu_result.activation[k];
    if (std::isnan(a) || std::isnan(g)) {
      ASSERT_TRUE(std::isnan(a) && std::isnan(g)) << "node-field " << k << ": cpu " << a << ", cuda " << g;
      ++both_nan;
      continue;
    }
    ASSERT_NEAR(a, g, sampling) << "node-field " << k;
  }
  std::printf("B = %ld: %ld node-fields never activate on either backend\n", fields, both_nan);
}

// For the per-step kernel 1, 2, 3, 7, 105 and 64 fields select the variants of 1, 2, 4, 8, 16 and
// 32 fields per block; the resident plans of these sizes are printed.
INSTANTIATE_TEST_SUITE_P(Fields, CudaParity,
                         ::testing::Combine(::testing::Values(1L, 2L, 3L, 7L, 64L, 105L),
                                            ::testing::Values(StepPath::PerStep, StepPath::Resident, StepPath::DenseTiles, StepPath::Gather),
                                            ::testing::Values(1L, 4L)),
                         [](const auto& info) {
                           return std::to_string(std::get<0>(info.param)) + "_" + kernel_name(std::get<1>(info.param)) +
                                  "_substeps" + std::to_string(std::get<2>(info.param));
                         });

// Snapshots at multiples of the graph's period are taken between graph replays; any other
// interval runs by direct launches up to each sample or snapshot. Both must give the CPU backend's potentials.
class CudaSnapshotParity : public ::testing::TestWithParam<std::tuple<double, StepPath>> {};

TEST_P(CudaSnapshotParity, SnapshotsMatchTheCpuBackend) {
  if (cuda_device_count() == 0) GTEST_SKIP() << "no CUDA device visible";
  const ParityCase& c = parity_case();
  SimulationProblem problem = c.problem;
  problem.duration = 40.0 / problem.model.ms_per_unit;
  const long per_sample = problem.steps_per_sample();
  const long graph_steps = per_sample % 2 == 0 ? per_sample : 2 * per_sample;
  const auto [periods, kernel] = GetParam();
  if (path_unavailable(kernel)) GTEST_SKIP() << "no thread-block clusters on this device";
  problem.snapshot_interval = periods * graph_steps * problem.dt;
  const MatrixRM theta = random_infarcts(c.heart, 5, 77);
  const SimulationResult cpu_result = make_ensemble_simulator(cpu_device(), problem, Precision::Float32)->run(theta);
  const SimulationResult gpu_result = gpu_simulator(problem, kernel)->run(theta);
  ASSERT_EQ(cpu_result.snapshot_times, gpu_result.snapshot_times);
  ASSERT_EQ(cpu_result.snapshots.size(), gpu_result.snapshots.size());
  ASSERT_GT(cpu_result.snapshot_times.size(), 2u);
  double difference = 0.0, reference = 0.0;
  for (size_t k = 0; k < cpu_result.snapshots.size(); ++k) {
    const double d = double(gpu_result.snapshots[k]) - cpu_result.snapshots[k];
    difference += d * d;
    reference += double(cpu_result.snapshots[k]) * cpu_result.snapshots[k];
  }
  // The ECG's criterion, applied to the potentials themselves (node order restored, padding dropped).
  EXPECT_LT(std::sqrt(difference / reference), 1e-3);
}

INSTANTIATE_TEST_SUITE_P(Intervals, CudaSnapshotParity,
                         ::testing::Combine(::testing::Values(2.0, 1.5),
                                            ::testing::Values(StepPath::PerStep, StepPath::Resident, StepPath::DenseTiles, StepPath::Gather)),
                         [](const auto& info) {
                           return (std::get<0>(info.param) == 2.0 ? std::string("TwoPeriods") : std::string("OneAndAHalf")) +
                                  "_" + kernel_name(std::get<1>(info.param));
                         });

// The simulator keeps its device arrays from one run to the next: a run after one of more fields
// must not see what that one left behind.
TEST(CudaReuse, ARunDoesNotDependOnTheRunsBeforeIt) {
  if (cuda_device_count() == 0) GTEST_SKIP() << "no CUDA device visible";
  const ParityCase& c = parity_case();
  SimulationProblem shorter = c.problem;
  shorter.duration = 60.0 / shorter.model.ms_per_unit;
  const MatrixRM theta = random_infarcts(c.heart, 7, 31);
  const SimulationResult fresh = gpu_simulator(shorter, StepPath::Automatic)->run(theta);
  const auto simulator = gpu_simulator(shorter, StepPath::Automatic);
  simulator->run(random_infarcts(c.heart, 64, 32));
  const SimulationResult after = simulator->run(theta);
  EXPECT_EQ(fresh.ecg, after.ecg);
  ASSERT_EQ(fresh.activation.size(), after.activation.size());
  for (size_t k = 0; k < fresh.activation.size(); ++k) {
    const bool same = (std::isnan(fresh.activation[k]) && std::isnan(after.activation[k])) || fresh.activation[k] == after.activation[k];
    ASSERT_TRUE(same) << "node-field " << k << ": " << fresh.activation[k] << " fresh, " << after.activation[k] << " after";
  }
}

/// test::chain_problem with D = 30 (h = 1), explicit Euler unstable at dt = 0.05 (2/ρ = 2/(4·30)
/// ≈ 0.017), after @p quiet nodes at rest; positions reversed, so that the GPU's locality order
/// is not the identity.
SimulationProblem unstable_problem(long quiet, long nodes, long leads) {
  SimulationProblem problem = test::chain_problem(nodes, 30.0, 1.0, quiet, leads);
  const long n = quiet + nodes;
  problem.coordinates.resize(n, 3);
  for (long i = 0; i < n; ++i) problem.coordinates.row(i) << -static_cast<double>(i), 0.0, 0.0;
  problem.dt = 0.05;
  problem.sample_interval = 0.1;
  return problem;
}

std::string error_of(EnsembleSimulator& simulator, const MatrixRM& theta) {
  try {
    simulator.run(theta);
  } catch (const NumericalError& e) {
    return e.what();
  }
  return "";
}

long number_after(const std::string& text, const std::string& key) {
  const size_t at = text.find(key);
  return at == std::string::npos ? -1 : std::stol(text.substr(at + key.size()));
}

// The blow-up is found on the device; the CPU backend, which checks the state at every sample,
// names the step it is first seen. The ECG sees it at the same sample (every lead weighs every node).
TEST(CudaBlowUp, IsReportedAtTheSampleTheCpuBackendReports) {
  if (cuda_device_count() == 0) GTEST_SKIP() << "no CUDA device visible";
  const SimulationProblem problem = unstable_problem(0, 20, 3);
  const MatrixRM theta = MatrixRM::Constant(20, 3, 0.15);
  const std::string cpu = error_of(*make_ensemble_simulator(cpu_device(), problem, Precision::Float32), theta);
  const std::string gpu = error_of(*gpu_simulator(problem, StepPath::Automatic), theta);
  ASSERT_NE(number_after(cpu, "non-finite at step "), -1) << cpu;
  ASSERT_NE(number_after(gpu, "non-finite by step "), -1) << gpu;
  EXPECT_EQ(number_after(gpu, "non-finite by step "), number_after(cpu, "non-finite at step ")) << cpu << "\n" << gpu;
  EXPECT_NE(gpu.find("field 0;"), std::string::npos) << gpu;
}

// Without leads no ECG sample sees the blow-up: the final state does. The first non-finite
// node-field in the problem's order is the first node of the unstable chain, past the quiet ones.
TEST(CudaBlowUp, WithoutAnEcgIsFoundInTheFinalState) {
  if (cuda_device_count() == 0) GTEST_SKIP() << "no CUDA device visible";
  const SimulationProblem problem = unstable_problem(10, 10, 0);
  const std::string gpu = error_of(*gpu_simulator(problem, StepPath::Automatic), MatrixRM::Constant(20, 2, 0.15));
  EXPECT_NE(gpu.find("non-finite at node 10, field 0;"), std::string::npos) << gpu;
}

}  // namespace
}  // namespace cardiobo

// The forward model as a whole (docs/simulation.md): conduction velocity under refinement on a
// slab, and on a small heart: full activation, an infarct's ECG signature against the 20 dB noise
// level, and continuity of the ECG in θ. References: the Nagumo continuum speed and the
// √(d_l/d_t) anisotropy law; the healthy run for the infarct; the convergence of differences.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "cardiobo/forward/calibration.hpp"
#include "cardiobo/forward/forward_model.hpp"
#include "cardiobo/geometry/infarct.hpp"
#include "cardiobo/io/config_reader.hpp"
#include "cardiobo/io/forward_config.hpp"
#include "cardiobo/io/geometry_config.hpp"
#include "cardiobo/io/simulation_file.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

ForwardConfig default_forward_config() {
  return read_forward_config(ConfigNode::load(test::source_path("configs/simulation.yaml")));
}

TEST(ForwardPhysics, SlabConductionVelocityConvergesUnderRefinement) {
  ForwardConfig config = default_forward_config();
  config.conductivity.calibrate = false;  // fixed D: the discretisation alone changes the speed
  SlabSpec slab;
  slab.length_mm = 40.0;
  slab.width_mm = 10.0;
  std::printf("%8s %8s %10s %12s %12s %8s\n", "h (mm)", "dt (ms)", "nodes", "v_l (m/s)", "v_t (m/s)", "v_l/v_t");
  std::vector<double> longitudinal, transverse;
  for (double h : {4.0, 2.0, 1.0}) {
    slab.spacing_mm = h;
    slab.fibres_along_x = true;
    const SlabMeasurement along = measure_slab_velocity(slab, config, cpu_device());
    slab.fibres_along_x = false;
    const SlabMeasurement across = measure_slab_velocity(slab, config, cpu_device());
    std::printf("%8.2f %8.4f %10ld %12.4f %12.4f %8.3f\n", h, along.dt_ms, along.nodes, along.velocity_m_per_s,
                across.velocity_m_per_s, along.velocity_m_per_s / across.velocity_m_per_s);
    longitudinal.push_back(along.velocity_m_per_s);
    transverse.push_back(across.velocity_m_per_s);
  }
  // Halving dt at h = 2 mm: the time discretisation is already converged at the default step.
  ForwardConfig fine_time = config;
  fine_time.time.dt_ms = 0.5 * config.time.max_dt_ms;
  slab.spacing_mm = 2.0;
  slab.fibres_along_x = true;
  const SlabMeasurement half_step = measure_slab_velocity(slab, fine_time, cpu_device());
  std::printf("%8.2f %8.4f %10ld %12.4f %12s\n", 2.0, half_step.dt_ms, half_step.nodes, half_step.velocity_m_per_s, "");
  for (size_t k = 0; k < 3; ++k) {
    ASSERT_GT(longitudinal[k], 0.0);
    ASSERT_GT(transverse[k], 0.0);
  }
  // Successive differences shrink: the discrete speeds converge.
  EXPECT_LT(std::abs(longitudinal[2] - longitudinal[1]), std::abs(longitudinal[1] - longitudinal[0]));
  EXPECT_LT(std::abs(transverse[2] - transverse[1]), std::abs(transverse[1] - transverse[0]));
  EXPECT_NEAR(half_step.velocity_m_per_s / longitudinal[1], 1.0, 0.01);
  // The continuum front speed of the upstroke, Nagumo's √(kD/2)(1 − 2θ), converted to m/s.
  const double d_units = config.conductivity.diffusion_longitudinal_mm2_per_ms * config.model.ms_per_unit;
  const double nagumo = std::sqrt(config.model.k * d_units / 2.0) * (1.0 - 2.0 * 0.15) / config.model.ms_per_unit;
  std::printf("Nagumo estimate along fibres: %.4f m/s\n", nagumo);
  EXPECT_NEAR(longitudinal[2] / nagumo, 1.0, 0.15);
  // Anisotropy: v_l / v_t → √(d_l / d_t) = 2 as the transverse front is resolved.
  const double ratio = longitudinal[2] / transverse[2];
  EXPECT_NEAR(ratio, std::sqrt(config.conductivity.diffusion_longitudinal_mm2_per_ms /
                               config.conductivity.diffusion_transverse_mm2_per_ms), 0.35);
  EXPECT_LT(std::abs(ratio - 2.0), std::abs(longitudinal[1] / transverse[1] - 2.0));
}

/// A small calibrated heart shared by the tests below (built once: prepare takes seconds).
struct SmallHeart {
  Geometry geometry;
  PreparedHeart prepared;
  ForwardConfig config;
  SimulationProblem problem;
};

const SmallHeart& small_heart() {
  static const SmallHeart heart = [] {
    SmallHeart h;
    GeometryConfig geometry_config = read_geometry_config(ConfigNode::load(test::source_path("configs/hearts/patient1.yaml")), "");
    geometry_config.heart.target_nodes = 900;
    h.geometry = build_geometry(geometry_config);
    h.config = default_forward_config();
    h.prepared = prepare_heart(h.geometry, h.config, cpu_device());
    h.problem = make_problem(h.geometry.heart, h.prepared, h.config);
    return h;
  }();
  return heart;
}

double squared_norm(const std::vector<float>& ecg, long field, long samples, long leads) {
  double sum = 0.0;
  for (long k = field * samples * leads; k < (field + 1) * samples * leads; ++k) sum += double(ecg[size_t(k)]) * ecg[size_t(k)];
  return sum;
}

double squared_distance(const std::vector<float>& ecg, long a, long b, long samples, long leads) {
  double sum = 0.0;
  for (long k = 0; k < samples * leads; ++k) {
    const double d = double(ecg[size_t(a * samples * leads + k)]) - ecg[size_t(b * samples * leads + k)];
    sum += d * d;
  }
  return sum;
}

TEST(ForwardPhysics, HealthyHeartActivatesAndRepolarisesEverywhere) {
  const SmallHeart& h = small_heart();
  const long n = h.geometry.heart.size();
  const SimulationResult result =
      make_ensemble_simulator(resolve_device("cpu"), h.problem)->run(MatrixRM::Constant(n, 1, kHealthyTheta));
  double latest = 0.0;
  for (long i = 0; i < n; ++i) {
    ASSERT_TRUE(std::isfinite(result.activation[size_t(i)])) << "node " << i << " never activated";
    ASSERT_TRUE(std::isfinite(result.repolarisation[size_t(i)])) << "node " << i << " never repolarised";
    latest = std::max(latest, double(result.activation[size_t(i)]));
  }
  const double total_ms = latest * h.config.model.ms_per_unit;
  std::printf("healthy activation completes in %.1f ms\n", total_ms);
  // A human QRS lasts 80–120 ms; this idealised heart, stimulated as configured, within 60–200.
  EXPECT_GT(total_ms, 60.0);
  EXPECT_LT(total_ms, 200.0);
}

TEST(ForwardPhysics, InfarctChangesTheEcgFarBeyondTheNoiseAndTheEcgIsContinuousInTheta) {
  const SmallHeart& h = small_heart();
  const long n = h.geometry.heart.size();
  const Eigen::VectorXd healthy = Eigen::VectorXd::Constant(n, kHealthyTheta);
  const Eigen::VectorXd infarct = infarct_theta(h.geometry.heart, "segments=7,8,13 theta=0.5");
  // Fields: healthy, infarct, and blends (1 − α) healthy + α infarct near α = 0.5.
  const std::vector<double> alphas{0.5, 0.5 + 0.04, 0.5 + 0.02, 0.5 + 0.01, 0.5 + 0.005};
  MatrixRM theta(n, 2 + static_cast<long>(alphas.size()));
  theta.col(0) = healthy;
  theta.col(1) = infarct;
  for (size_t k = 0; k < alphas.size(); ++k) theta.col(2 + long(k)) = (1.0 - alphas[k]) * healthy + alphas[k] * infarct;
  const SimulationResult result = make_ensemble_simulator(resolve_device("cpu"), h.problem)->run(theta);
  const long samples = result.samples(), leads = result.leads;
  // 20 dB SNR: noise variance mean(Y²)/100 per sample and lead.
  const double noise_energy = squared_norm(result.ecg, 0, samples, leads) / 100.0;
  const double change = squared_distance(result.ecg, 0, 1, samples, leads);
  std::printf("infarct ECG change / 20 dB noise energy = %.1f\n", change / noise_energy);
  EXPECT_GT(change, 10.0 * noise_energy);
  // Continuity: the ECG difference to α = 0.5 shrinks with the θ step (roughly in proportion).
  std::vector<double> distance;
  for (size_t k = 1; k < alphas.size(); ++k) distance.push_back(std::sqrt(squared_distance(result.ecg, 2, 2 + long(k), samples, leads)));
  for (size_t k = 0; k < distance.size(); ++k) std::printf("  Δα = %.3f: ‖ΔY‖ = %.4g\n", alphas[k + 1] - 0.5, distance[k]);
  for (size_t k = 1; k < distance.size(); ++k) EXPECT_LT(distance[k], distance[k - 1]);
  EXPECT_LT(distance.back(), 0.25 * distance.front());
}

}  // namespace
}  // namespace cardiobo

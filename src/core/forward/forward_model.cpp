// The forward model's assembly (docs/simulation.md).

#include "cardiobo/forward/forward_model.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include <spdlog/spdlog.h>

#include "cardiobo/forward/bem.hpp"
#include "cardiobo/forward/calibration.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/geometry/kdtree.hpp"
#include "cardiobo/support/progress.hpp"

namespace cardiobo {

namespace {
constexpr double kPi = 3.14159265358979323846;
}

double spectral_radius(const SparseMatrixRM& stiffness, const Eigen::VectorXd& lumped_mass, std::uint64_t seed) {
  const long n = stiffness.rows();
  const Eigen::VectorXd scale = lumped_mass.cwiseSqrt().cwiseInverse();
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::VectorXd x(n);
  for (long i = 0; i < n; ++i) x[i] = normal(rng);
  x.normalize();
  double lambda = 0.0;
  for (int iteration = 0; iteration < 5000; ++iteration) {
    const Eigen::VectorXd y = scale.asDiagonal() * (stiffness * (scale.asDiagonal() * x));
    const double next = x.dot(y);  // Rayleigh quotient of a symmetric PSD matrix
    const double norm = y.norm();
    if (norm == 0.0) return 0.0;
    x = y / norm;
    if (iteration > 10 && std::abs(next - lambda) <= 1e-6 * std::abs(next)) return next;
    lambda = next;
  }
  return lambda;
}

PreparedHeart prepare_diffusion(const Points& nodes, const Points& fibres, double spacing_mm,
                                const std::function<bool(const Eigen::Vector3d&)>& inside, const ForwardConfig& config,
                                MeshfreeOperators* operators_out) {
  // The phases' times go to the debug log (--verbose): at 250 k nodes this takes minutes.
  auto mark = std::chrono::steady_clock::now();
  auto lap = [&mark] {
    const auto now = std::chrono::steady_clock::now();
    const double seconds = std::chrono::duration<double>(now - mark).count();
    mark = now;
    return seconds;
  };
  PreparedHeart prepared;
  prepared.conductivity = config.conductivity;
  prepared.ms_per_unit = config.model.ms_per_unit;
  prepared.support_radius_mm = config.meshfree.support_factor * spacing_mm;
  const MlsBasis basis(nodes, prepared.support_radius_mm);
  const Quadrature quadrature = background_quadrature(nodes, config.meshfree.cell_factor * spacing_mm,
                                                      config.meshfree.quadrature_points, inside);
  prepared.quadrature_points = static_cast<long>(quadrature.weights.size());
  const double basis_s = lap();
  // Diffusion in model time: D[mm²/unit] = D[mm²/ms] · ms per unit.
  const Conductivity diffusion{config.conductivity.diffusion_longitudinal_mm2_per_ms * config.model.ms_per_unit,
                               config.conductivity.diffusion_transverse_mm2_per_ms * config.model.ms_per_unit};
  MeshfreeOperators operators = assemble_meshfree(nodes, fibres, diffusion, basis, quadrature, operators_out != nullptr);
  const double assembly_s = lap();
  prepared.stiffness = operators.stiffness;
  prepared.lumped_mass = operators.lumped_mass;
  prepared.diffusion = diffusion_operator(operators);
  const double diffusion_s = lap();
  prepared.spectral_radius = spectral_radius(prepared.stiffness, prepared.lumped_mass, config.seed);
  spdlog::debug("meshfree: {} nodes, {} quadrature points; basis and quadrature {:.2f} s, assembly {:.2f} s, "
                "diffusion operator {:.2f} s, spectral radius {:.2f} s",
                nodes.rows(), prepared.quadrature_points, basis_s, assembly_s, diffusion_s, lap());
  if (operators_out) *operators_out = std::move(operators);
  return prepared;
}

PreparedHeart prepare_heart(const Geometry& geometry, const ForwardConfig& given, const Device& device) {
  const Heart& heart = geometry.heart;
  const double h = heart.spacing_mm;
  ForwardConfig config = given;
  if (config.conductivity.calibrate) {
    config.conductivity = calibrate_diffusion(h, config, config.conductivity.target_velocity_longitudinal_m_per_s,
                                              config.conductivity.target_velocity_transverse_m_per_s, device);
    spdlog::info("calibrated at h = {:.2f} mm: D = {:.4g} mm²/ms along fibres ({} m/s), {:.4g} across ({} m/s)", h,
                 config.conductivity.diffusion_longitudinal_mm2_per_ms, config.conductivity.target_velocity_longitudinal_m_per_s,
                 config.conductivity.diffusion_transverse_mm2_per_ms, config.conductivity.target_velocity_transverse_m_per_s);
  }
  MeshfreeOperators operators;
  PreparedHeart prepared = prepare_diffusion(heart.nodes, heart.fibres, h,
                                             node_cloud_domain(heart.nodes, config.meshfree.domain_radius_factor * h),
                                             config, &operators);
  const Quadrature& quadrature = operators.quadrature;
  spdlog::info("meshfree: {} nodes, {} quadrature points, support {:.2f} mm, {:.1f} non-zeros per row, ρ(A) = {:.4g}",
               heart.size(), prepared.quadrature_points, prepared.support_radius_mm, prepared.nonzeros_per_row(),
               prepared.spectral_radius);

  // Source: φ∞(x) = (1/4πσ_t) Σ_q w_q J_q·(x − x_q)/|x − x_q|³ with J = −σ_i ∇V and V = 100 u − 80 mV
  // (docs/simulation.md, "ECG"), so each torso vertex's row of the source operator S is
  // −(100/4πσ_t) Σ_q w_q (x − x_q)ᵀ σ_i(x_q) G_q / |x − x_q|³.
  const TriangleMesh& torso = geometry.torso;
  const long vertices = torso.vertices.rows(), n = heart.size();
  const long q_count = prepared.quadrature_points;
  const auto& cond = config.conductivity;
  std::vector<Eigen::Matrix3d> sigma(static_cast<size_t>(q_count));
  for (long q = 0; q < q_count; ++q) {
    const Eigen::Vector3d f = operators.quadrature_fibres.row(q).transpose();
    sigma[static_cast<size_t>(q)] = cond.intracellular_transverse_S_per_m * Eigen::Matrix3d::Identity() +
                                    (cond.intracellular_longitudinal_S_per_m - cond.intracellular_transverse_S_per_m) * f * f.transpose();
  }
  const double factor = -100.0 / (4.0 * kPi * cond.torso_S_per_m);
  Eigen::MatrixXd source = Eigen::MatrixXd::Zero(vertices, n);
  const auto& gradient = operators.gradient;
  Progress progress("ECG source operator", vertices, "torso vertices");
#pragma omp parallel for schedule(dynamic, 16)
  for (long v = 0; v < vertices; ++v) {
    const Eigen::Vector3d x = torso.vertices.row(v).transpose();
    for (long q = 0; q < q_count; ++q) {
      const Eigen::Vector3d r = x - quadrature.points.row(q).transpose();
      const double distance = r.norm();
      const Eigen::Vector3d c = factor * quadrature.weights[static_cast<size_t>(q)] *
                                (sigma[static_cast<size_t>(q)] * r) / (distance * distance * distance);
      for (int d = 0; d < 3; ++d) {
        for (SparseMatrixRM::InnerIterator it(gradient, 3 * q + d); it; ++it) source(v, it.col()) += c[d] * it.value();
      }
    }
    progress.advance();
  }
  progress.finish();

  const BemSolver bem(torso, "torso");
  const Eigen::MatrixXd surface = bem.solve(source);  // V × N
  const Electrodes& electrodes = geometry.electrodes;
  const long leads = electrodes.size();
  prepared.transfer = MatrixRM::Zero(leads, n);
  for (long e = 0; e < leads; ++e) {
    for (int c = 0; c < 3; ++c) {
      const long vertex = torso.triangles(electrodes.triangle[static_cast<size_t>(e)], c);
      prepared.transfer.row(e) += electrodes.barycentric(e, c) * surface.row(vertex);
    }
  }
  // Average reference over the electrodes: what a 120-lead system referenced to its mean records.
  prepared.transfer.rowwise() -= prepared.transfer.colwise().mean();
  return prepared;
}

StimulusSchedule make_stimulus(const Heart& heart, const StimulusConfig& config, const AlievPanfilovParameters& model) {
  const long n = heart.size();
  StimulusSchedule schedule;
  schedule.onset.assign(static_cast<size_t>(n), INFINITY);
  schedule.end.assign(static_cast<size_t>(n), INFINITY);
  schedule.amplitude.assign(static_cast<size_t>(n), 0.0);
  const double duration = config.duration_ms / model.ms_per_unit;
  for (size_t s = 0; s < config.sites.size(); ++s) {
    const StimulusSite& site = config.sites[s];
    std::vector<long> selected;
    if (!site.nodes.empty()) {
      for (long id : site.nodes) {
        if (id < 0 || id >= n) {
          throw InputError("stimulus.sites[" + std::to_string(s) + "].nodes: node " + std::to_string(id) +
                           " does not exist (the heart has " + std::to_string(n) + " nodes)");
        }
        selected.push_back(id);
      }
    } else {
      for (long i = 0; i < n; ++i) {
        const int segment = heart.segment[static_cast<size_t>(i)];
        if (std::find(site.segments.begin(), site.segments.end(), segment) == site.segments.end()) continue;
        const double depth = heart.depth[static_cast<size_t>(i)];
        if ((site.layer == "endo" && depth >= 0.25) || (site.layer == "epi" && depth <= 0.75)) continue;
        selected.push_back(i);
      }
      if (site.radius_mm > 0.0 && !selected.empty()) {
        Eigen::Vector3d centre = Eigen::Vector3d::Zero();
        for (long i : selected) centre += heart.nodes.row(i).transpose();
        centre /= static_cast<double>(selected.size());
        std::vector<long> near;
        for (long i : selected) {
          if ((heart.nodes.row(i).transpose() - centre).norm() <= site.radius_mm) near.push_back(i);
        }
        selected = near;
      }
    }
    if (selected.empty()) {
      throw InputError("stimulus.sites[" + std::to_string(s) + "]: selects no node of the heart (segments, layer '" +
                       site.layer + "', radius " + std::to_string(site.radius_mm) + " mm)");
    }
    const double onset = site.onset_ms / model.ms_per_unit;
    for (long i : selected) {
      // A node in two sites is stimulated from the earlier onset.
      if (onset < schedule.onset[static_cast<size_t>(i)]) {
        schedule.onset[static_cast<size_t>(i)] = onset;
        schedule.end[static_cast<size_t>(i)] = onset + duration;
        schedule.amplitude[static_cast<size_t>(i)] = config.amplitude;
      }
    }
  }
  return schedule;
}

double choose_time_step(const PreparedHeart& prepared, const ForwardConfig& config) {
  const double to_units = 1.0 / config.model.ms_per_unit;
  // Forward Euler on du/dt = A u is stable for dt ≤ 2/ρ(A).
  const double stable = prepared.spectral_radius > 0.0 ? 2.0 / prepared.spectral_radius : INFINITY;
  const double sample = config.time.sample_interval_ms * to_units;
  double dt = 0.0;
  if (config.time.dt_ms > 0.0) {
    dt = config.time.dt_ms * to_units;
    if (dt > stable) {
      throw InputError("time.dt_ms: " + std::to_string(config.time.dt_ms) + " ms is above the explicit stability limit " +
                       std::to_string(stable * config.model.ms_per_unit) + " ms of this heart's diffusion operator");
    }
  } else {
    // The reaction's accuracy limit applies to its sub-step dt / M; with sub-steps the step itself
    // is also held by its own accuracy limit (docs/simulation.md).
    double accurate = static_cast<double>(config.time.reaction_substeps) * config.time.max_dt_ms * to_units;
    if (config.time.reaction_substeps > 1) accurate = std::min(accurate, config.time.max_diffusion_dt_ms * to_units);
    dt = std::min(config.time.safety * stable, accurate);
  }
  const double per_sample = std::ceil(sample / dt - 1e-9);
  return sample / per_sample;
}

SimulationProblem make_problem(const Heart& heart, const PreparedHeart& prepared, const ForwardConfig& config) {
  if (std::abs(prepared.ms_per_unit - config.model.ms_per_unit) > 1e-12 * prepared.ms_per_unit) {
    throw InputError("model.ms_per_unit: " + std::to_string(config.model.ms_per_unit) +
                     " differs from the " + std::to_string(prepared.ms_per_unit) +
                     " the heart file was prepared with; run cardiobo prepare again");
  }
  SimulationProblem problem;
  problem.diffusion = prepared.diffusion;
  problem.transfer = prepared.transfer;
  problem.coordinates = heart.nodes;
  problem.model = config.model;
  problem.stimulus = make_stimulus(heart, config.stimulus, config.model);
  problem.dt = choose_time_step(prepared, config);
  problem.reaction_substeps = config.time.reaction_substeps;
  problem.duration = config.time.duration_ms / config.model.ms_per_unit;
  problem.sample_interval = config.time.sample_interval_ms / config.model.ms_per_unit;
  problem.snapshot_interval = config.time.snapshot_interval_ms / config.model.ms_per_unit;
  return problem;
}

std::vector<double> recorded_times_ms(const SimulationProblem& problem) {
  std::vector<double> times;
  for (long step = 0; step <= problem.steps(); step += problem.steps_per_sample()) {
    times.push_back(static_cast<double>(step) * problem.dt * problem.model.ms_per_unit);
  }
  return times;
}

}  // namespace cardiobo

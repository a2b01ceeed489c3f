#include "cardiobo/forward/calibration.hpp"

#include <cmath>
#include <random>

#include <spdlog/spdlog.h>

#include "cardiobo/forward/backend.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/forward/forward_model.hpp"
#include "cardiobo/forward/meshfree.hpp"

namespace cardiobo {

SlabMeasurement measure_slab_velocity(const SlabSpec& slab, const ForwardConfig& config, const Device& device) {
  const double h = slab.spacing_mm;
  const long nx = std::lround(slab.length_mm / h), ny = std::lround(slab.width_mm / h);
  std::mt19937_64 rng(slab.seed);
  std::uniform_real_distribution<double> jitter(-slab.jitter * h, slab.jitter * h);
  Points nodes(nx * ny * ny, 3);
  long count = 0;
  for (long i = 0; i < nx; ++i) {
    for (long j = 0; j < ny; ++j) {
      for (long k = 0; k < ny; ++k) {
        nodes.row(count++) = Eigen::RowVector3d((i + 0.5) * h + jitter(rng), (j + 0.5) * h + jitter(rng),
                                                (k + 0.5) * h + jitter(rng));
      }
    }
  }
  const double length = nx * h, width = ny * h;
  Points fibres(count, 3);
  fibres.rowwise() = slab.fibres_along_x ? Eigen::RowVector3d(1, 0, 0) : Eigen::RowVector3d(0, 1, 0);
  const PreparedHeart prepared = prepare_diffusion(nodes, fibres, h, [&](const Eigen::Vector3d& x) {
    return x.x() >= 0.0 && x.x() <= length && x.y() >= 0.0 && x.y() <= width && x.z() >= 0.0 && x.z() <= width;
  }, config);

  SimulationProblem problem;
  problem.diffusion = prepared.diffusion;
  problem.model = config.model;
  problem.dt = choose_time_step(prepared, config);
  // Long enough for a front at 0.2 m/s to cross; slower ones are reported as no propagation.
  problem.duration = (length / 0.2) / config.model.ms_per_unit;
  problem.sample_interval = config.time.sample_interval_ms / config.model.ms_per_unit;
  problem.stimulus.onset.assign(static_cast<size_t>(count), INFINITY);
  problem.stimulus.end.assign(static_cast<size_t>(count), INFINITY);
  problem.stimulus.amplitude.assign(static_cast<size_t>(count), 0.0);
  // A stimulated layer at least 3 mm thick: a thinner one cannot depolarise against the
  // electrotonic load of a fine, well-coupled mesh (source–sink mismatch).
  const double stimulated_depth = std::max(1.5 * h, 3.0);
  for (long n = 0; n < count; ++n) {
    if (nodes(n, 0) < stimulated_depth) {
      problem.stimulus.onset[static_cast<size_t>(n)] = 0.0;
      problem.stimulus.end[static_cast<size_t>(n)] = config.stimulus.duration_ms / config.model.ms_per_unit;
      problem.stimulus.amplitude[static_cast<size_t>(n)] = config.stimulus.amplitude;
    }
  }
  const SimulationResult result =
      make_ensemble_simulator(device, problem, best_simulator_precision(device))->run(MatrixRM::Constant(count, 1, 0.15));

  // Least-squares slope of activation time against x over the middle of the slab.
  double sx = 0, st = 0, sxx = 0, sxt = 0;
  long used = 0;
  for (long n = 0; n < count; ++n) {
    const double x = nodes(n, 0), y = nodes(n, 1), z = nodes(n, 2);
    if (x < length / 3.0 || x > 2.0 * length / 3.0) continue;
    if (std::abs(y - width / 2) > width / 4 || std::abs(z - width / 2) > width / 4) continue;
    const double t = result.activation[static_cast<size_t>(n)] * config.model.ms_per_unit;
    if (!std::isfinite(t)) return SlabMeasurement{0.0, count, problem.dt * config.model.ms_per_unit, prepared.nonzeros_per_row()};
    sx += x, st += t, sxx += x * x, sxt += x * t;
    ++used;
  }
  SlabMeasurement measurement{0.0, count, problem.dt * config.model.ms_per_unit, prepared.nonzeros_per_row()};
  if (used < 3) throw InputError("calibration: the slab is too small to measure a velocity (" + std::to_string(used) + " nodes in the window)");
  const double slope = (used * sxt - sx * st) / (used * sxx - sx * sx);  // ms per mm
  measurement.velocity_m_per_s = slope > 0.0 ? 1.0 / slope : 0.0;     // mm/ms = m/s
  return measurement;
}

ConductivityConfig calibrate_diffusion(double spacing_mm, const ForwardConfig& config, double target_longitudinal,
                                       double target_transverse, const Device& device) {
  ConductivityConfig calibrated = config.conductivity;
  // The slab: 6 spacings wide (its centre then lies a support radius from the sides at α ≤ 2.5)
  // and 20 long, so the front settles before the measuring window (the middle third).
  SlabSpec slab;
  slab.spacing_mm = spacing_mm;
  slab.width_mm = 6.0 * spacing_mm;
  slab.length_mm = 20.0 * spacing_mm;
  slab.seed = config.seed;
  for (bool along : {true, false}) {
    const double target = along ? target_longitudinal : target_transverse;
    double& d = along ? calibrated.diffusion_longitudinal_mm2_per_ms : calibrated.diffusion_transverse_mm2_per_ms;
    slab.fibres_along_x = along;
    auto misfit = [&](double log_d) {  // log(v / target); −∞ → a large negative number when v = 0
      ForwardConfig trial = config;
      trial.conductivity = calibrated;
      (along ? trial.conductivity.diffusion_longitudinal_mm2_per_ms : trial.conductivity.diffusion_transverse_mm2_per_ms) =
          std::exp(log_d);
      const double velocity = measure_slab_velocity(slab, trial, device).velocity_m_per_s;
      spdlog::debug("calibration {}: D = {:.4g} mm²/ms gives {:.4f} m/s (target {:.3f})", along ? "longitudinal" : "transverse",
                    std::exp(log_d), velocity, target);
      return velocity > 0.0 ? std::log(velocity / target) : -10.0;
    };
    // Bracket the target (speed grows with D), then the Illinois variant of regula falsi on
    // log v against log D, where the continuum law v ∝ √D is a straight line: a few steps.
    double a = std::log(d), fa = misfit(a);
    double b = a + (fa < 0.0 ? std::log(2.0) : -std::log(2.0)), fb = misfit(b);
    for (int expand = 0; fa * fb > 0.0; ++expand) {
      if (expand == 12) {
        throw InputError("conductivity: no diffusion coefficient within a factor 4096 of the first guess gives " +
                         std::to_string(target) + " m/s at h = " + std::to_string(spacing_mm) + " mm");
      }
      a = b, fa = fb;
      b = a + (fa < 0.0 ? std::log(2.0) : -std::log(2.0));
      fb = misfit(b);
    }
    int side = 0;
    bool reached = std::abs(fb) < std::log(1.01);
    double c = b;
    for (int iteration = 0; iteration < 30 && !reached; ++iteration) {
      c = (a * fb - b * fa) / (fb - fa);
      const double fc = misfit(c);
      reached = std::abs(fc) < std::log(1.01);
      if (fc * fb > 0.0) {
        b = c, fb = fc;
        if (side == -1) fa *= 0.5;  // Illinois: halve the stale end's weight
        side = -1;
      } else {
        a = b, fa = fb;
        b = c, fb = fc;
        side = 1;
      }
    }
    if (!reached) {
      throw InputError("conductivity: calibration to " + std::to_string(target) + " m/s did not converge at h = " +
                       std::to_string(spacing_mm) + " mm");
    }
    d = std::exp(c);
  }
  return calibrated;
}

}  // namespace cardiobo

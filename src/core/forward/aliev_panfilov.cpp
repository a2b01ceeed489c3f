#include "cardiobo/forward/aliev_panfilov.hpp"

#include <algorithm>

namespace cardiobo {

namespace {

double current_at(const Pulse& pulse, double t) {
  return t >= pulse.onset && t < pulse.onset + pulse.duration ? pulse.amplitude : 0.0;
}

}  // namespace

CellTrace simulate_cell(const AlievPanfilovParameters& parameters, double theta, const Pulse& pulse, double dt,
                        double end, Integrator integrator, long record_every) {
  CellTrace trace;
  double u = 0.0, v = 0.0, t = 0.0;
  auto rates = [&](double uu, double vv, double tt, double& du, double& dv) {
    aliev_panfilov_rates(uu, vv, theta, current_at(pulse, tt), parameters, du, dv);
  };
  const long steps = static_cast<long>(std::ceil(end / dt - 1e-9));
  for (long n = 0; n <= steps; ++n) {
    if (n % record_every == 0) {
      trace.time.push_back(t);
      trace.u.push_back(u);
      trace.v.push_back(v);
    }
    if (n == steps) break;
    double du1, dv1;
    rates(u, v, t, du1, dv1);
    switch (integrator) {
      case Integrator::ForwardEuler:
        u += dt * du1;
        v += dt * dv1;
        break;
      case Integrator::Heun: {
        double du2, dv2;
        rates(u + dt * du1, v + dt * dv1, t + dt, du2, dv2);
        u += 0.5 * dt * (du1 + du2);
        v += 0.5 * dt * (dv1 + dv2);
        break;
      }
      case Integrator::RungeKutta4: {
        // The pulse is sampled at the step's start for every stage, so that the applied charge is
        // exactly amplitude × duration whatever the step (a step never straddles the pulse edges
        // when dt divides them; elsewhere the error is one step of current).
        const double current = current_at(pulse, t);
        auto f = [&](double uu, double vv, double& du, double& dv) {
          aliev_panfilov_rates(uu, vv, theta, current, parameters, du, dv);
        };
        double du2, dv2, du3, dv3, du4, dv4;
        f(u, v, du1, dv1);
        f(u + 0.5 * dt * du1, v + 0.5 * dt * dv1, du2, dv2);
        f(u + 0.5 * dt * du2, v + 0.5 * dt * dv2, du3, dv3);
        f(u + dt * du3, v + dt * dv3, du4, dv4);
        u += dt / 6.0 * (du1 + 2.0 * du2 + 2.0 * du3 + du4);
        v += dt / 6.0 * (dv1 + 2.0 * dv2 + 2.0 * dv3 + dv4);
        break;
      }
    }
    t = static_cast<double>(n + 1) * dt;
  }
  return trace;
}

ActionPotential action_potential_features(const CellTrace& trace) {
  ActionPotential ap;
  const size_t n = trace.u.size();
  for (size_t i = 1; i < n; ++i) {
    const double a = trace.u[i - 1], b = trace.u[i];
    if (std::isnan(ap.upstroke) && a < 0.5 && b >= 0.5) {
      ap.upstroke = trace.time[i - 1] + (0.5 - a) / (b - a) * (trace.time[i] - trace.time[i - 1]);
    } else if (!std::isnan(ap.upstroke) && std::isnan(ap.repolarised) && a >= 0.5 && b < 0.5) {
      ap.repolarised = trace.time[i - 1] + (a - 0.5) / (a - b) * (trace.time[i] - trace.time[i - 1]);
    }
  }
  if (n > 0) ap.peak = *std::max_element(trace.u.begin(), trace.u.end());
  for (size_t i = 1; i < n; ++i) {
    const double slope = (trace.u[i] - trace.u[i - 1]) / (trace.time[i] - trace.time[i - 1]);
    if (std::isnan(ap.upstroke_velocity) || slope > ap.upstroke_velocity) ap.upstroke_velocity = slope;
  }
  return ap;
}

}  // namespace cardiobo

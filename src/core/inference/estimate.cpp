// The settings of `cardiobo estimate` (estimate.hpp): n0 by dimension, the BO settings from the
// VAE's priors, and the check of a measurement against the simulation's sampling.

#include "cardiobo/inference/estimate.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "cardiobo/support/error.hpp"
#include "cardiobo/inference/estimator.hpp"

namespace cardiobo {

long default_initial_points(long dimension) { return dimension <= 2 ? 5 : 10; }

BayesOptOptions make_estimate_bayes_opt_options(const EstimateOptions& options, const VaePriors& priors,
                                                long dimension) {
  for (const auto& [name, mixture] : {std::pair<const char*, const GaussianMixture*>{"isotropic", &priors.isotropic},
                                      {"post1", &priors.post1},
                                      {"postk", &priors.postk}}) {
    if (mixture->dimension() != dimension) {
      throw InputError(std::string("estimate: the VAE's ") + name + " prior has dimension " +
                       std::to_string(mixture->dimension()) + ", its latent space " + std::to_string(dimension));
    }
  }
  BayesOptOptions bo;
  bo.box = SearchBox::cube(dimension, -kLatentBoxHalfWidth, kLatentBoxHalfWidth);
  bo.initial_points = options.initial_points > 0 ? options.initial_points : default_initial_points(dimension);
  // The paper draws the initial design from the prior; Post-1 is where the training codes lie
  // (docs/estimate.md, "Initial design"), for every acquisition so that the variants start alike.
  bo.initial_sampler = prior_sampler(priors.post1, bo.box);
  bo.budget = options.budget;
  bo.batch_size = options.batch_size;
  bo.seed = options.seed;
  bo.full_refit_every = options.gp_refit_every;
  bo.hyperparameter_random_starts = options.gp_random_starts;
  bo.noise_variance_min = options.gp_noise_min;
  bo.acquisition.kind = options.acquisition;
  if (options.acquisition == AcquisitionKind::EiPost1) {
    bo.acquisition.prior = std::make_shared<const GaussianMixtureDensity>(priors.post1);
  } else if (options.acquisition == AcquisitionKind::EiPostK) {
    bo.acquisition.prior = std::make_shared<const GaussianMixtureDensity>(priors.postk);
  }
  check_bayes_opt_options(bo, "estimate");
  return bo;
}

void check_measurement_sampling(const Measurement& measurement, const std::string& path, long leads,
                                const std::vector<double>& sample_times_ms) {
  if (measurement.ecg.cols() != leads) {
    throw InputError(path + ": /ecg: " + std::to_string(measurement.ecg.cols()) + " leads, the heart's torso has " +
                     std::to_string(leads) + " electrodes");
  }
  const long samples = static_cast<long>(sample_times_ms.size());
  if (measurement.ecg.rows() != samples) {
    throw InputError(path + ": /times_ms: " + std::to_string(measurement.ecg.rows()) +
                     " samples, the simulation records " + std::to_string(samples) + " (" +
                     std::to_string(sample_times_ms.empty() ? 0.0 : sample_times_ms.back()) +
                     " ms); set time.duration_ms and time.sample_interval_ms to the measurement's");
  }
  // 1e-6 ms is far below any sampling interval and far above the rounding of t·ms_per_unit.
  for (long s = 0; s < samples; ++s) {
    if (std::abs(measurement.times_ms[static_cast<size_t>(s)] - sample_times_ms[static_cast<size_t>(s)]) > 1e-6) {
      throw InputError(path + ": /times_ms: sample " + std::to_string(s) + " is at " +
                       std::to_string(measurement.times_ms[static_cast<size_t>(s)]) + " ms, the simulation's at " +
                       std::to_string(sample_times_ms[static_cast<size_t>(s)]) +
                       " ms; the measurement's sampling must equal the simulation's");
    }
  }
}

}  // namespace cardiobo

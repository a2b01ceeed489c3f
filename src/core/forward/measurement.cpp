#include "cardiobo/forward/measurement.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include "cardiobo/support/error.hpp"

namespace cardiobo {

double add_measurement_noise(MatrixRM& ecg, double snr_db, std::uint64_t seed) {
  if (!std::isfinite(snr_db)) throw InputError("--snr-db: must be a finite number of dB");
  const double power = ecg.squaredNorm() / static_cast<double>(std::max<long>(1, ecg.size()));
  const double sigma = std::sqrt(power / std::pow(10.0, snr_db / 10.0));
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, sigma);
  for (long k = 0; k < ecg.size(); ++k) ecg.data()[k] += normal(rng);
  return sigma;
}

}  // namespace cardiobo

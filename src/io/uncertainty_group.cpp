// The P(infarct) group (uncertainty_group.hpp).

#include "io/uncertainty_group.hpp"

#include <cstdint>
#include <vector>

namespace cardiobo {

void write_uncertainty_group(h5::File& file, const std::string& group, const LatentUncertainty& u) {
  file.create_group(group);
  file.write(group + "/infarct_probability",
             std::vector<double>(u.infarct_probability.data(), u.infarct_probability.data() + u.infarct_probability.size()));
  file.set_attribute(group + "/infarct_probability", "definition",
                     std::string("P(theta >= its Otsu threshold) over posterior samples of z, per node"));
  file.set_attribute(group, "effective_samples", u.effective_samples);
  file.set_attribute(group, "best_misfit", u.best_misfit);
  file.set_attribute(group, "temperature", u.temperature);
  file.set_attribute(group, "acceptance", u.acceptance);
  file.set_attribute(group, "samples", static_cast<std::int64_t>(u.samples));
  if (u.calibrated_probability.size() > 0) {
    file.write(group + "/infarct_probability_calibrated",
               std::vector<double>(u.calibrated_probability.data(),
                                   u.calibrated_probability.data() + u.calibrated_probability.size()));
    file.set_attribute(group + "/infarct_probability_calibrated", "calibration", u.calibration);
  }
}

LatentUncertainty read_uncertainty_group(const h5::File& file, const std::string& group, long nodes) {
  LatentUncertainty u;
  const std::vector<double> p = file.read_vector<double>(group + "/infarct_probability", nodes);
  u.infarct_probability = Eigen::Map<const Eigen::VectorXd>(p.data(), static_cast<long>(p.size()));
  u.effective_samples = file.attribute_double(group, "effective_samples");
  u.best_misfit = file.attribute_double(group, "best_misfit");
  // Files written before the likelihood was tempered sampled the untempered one.
  u.temperature = file.has_attribute(group, "temperature") ? file.attribute_double(group, "temperature") : 1.0;
  u.acceptance = file.attribute_double(group, "acceptance");
  u.samples = file.attribute_int(group, "samples");
  const std::string calibrated = group + "/infarct_probability_calibrated";
  if (file.exists(calibrated)) {
    const std::vector<double> q = file.read_vector<double>(calibrated, nodes);
    u.calibrated_probability = Eigen::Map<const Eigen::VectorXd>(q.data(), static_cast<long>(q.size()));
    u.calibration = file.attribute_string(calibrated, "calibration");
  }
  return u;
}

}  // namespace cardiobo

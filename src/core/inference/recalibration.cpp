// Isotonic recalibration of P(infarct) (recalibration.hpp).

#include "cardiobo/inference/recalibration.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "cardiobo/support/error.hpp"

namespace cardiobo {

double RecalibrationMap::operator()(double p) const {
  if (!std::isfinite(p)) return std::numeric_limits<double>::quiet_NaN();
  if (p <= probability.front()) return calibrated.front();
  if (p >= probability.back()) return calibrated.back();
  // The first knot above p (the knots increase strictly, check_recalibration_map).
  const auto above = std::upper_bound(probability.begin(), probability.end(), p);
  const size_t upper = static_cast<size_t>(above - probability.begin());
  const size_t lower = upper - 1;
  const double span = probability[upper] - probability[lower];
  const double weight = span > 0.0 ? (p - probability[lower]) / span : 0.0;
  return calibrated[lower] + weight * (calibrated[upper] - calibrated[lower]);
}

Eigen::VectorXd RecalibrationMap::apply(const Eigen::VectorXd& p) const {
  Eigen::VectorXd out(p.size());
  for (long i = 0; i < p.size(); ++i) out(i) = (*this)(p(i));
  return out;
}

void check_recalibration_map(const RecalibrationMap& map, const std::string& where) {
  if (map.probability.empty()) throw InputError(where + ": probability: no knots");
  if (map.calibrated.size() != map.probability.size()) {
    throw InputError(where + ": calibrated: " + std::to_string(map.calibrated.size()) + " values for " +
                     std::to_string(map.probability.size()) + " knots");
  }
  // Knots increase strictly (a map is a function of P); the values may stay level.
  const auto check = [&where](const std::vector<double>& values, const char* field, bool strictly) {
    for (size_t i = 0; i < values.size(); ++i) {
      if (!std::isfinite(values[i]) || values[i] < 0.0 || values[i] > 1.0) {
        throw InputError(where + ": " + field + ": value " + std::to_string(i) + " is not a probability in [0, 1]");
      }
      if (i > 0 && (values[i] < values[i - 1] || (strictly && values[i] == values[i - 1]))) {
        throw InputError(where + ": " + field + ": " + (strictly ? "does not increase" : "decreases") + " at value " +
                         std::to_string(i));
      }
    }
  };
  check(map.probability, "probability", true);
  check(map.calibrated, "calibrated", false);
}

RecalibrationMap fit_isotonic_recalibration(const std::vector<double>& probability, const std::vector<bool>& infarcted) {
  if (probability.empty()) throw InputError("recalibration: no nodes to fit");
  if (probability.size() != infarcted.size()) {
    throw InputError("recalibration: " + std::to_string(probability.size()) + " probabilities for " +
                     std::to_string(infarcted.size()) + " truth values");
  }
  // Equal P pooled first: the map is then a function of P, whatever order ties came in.
  std::map<double, std::pair<double, double>> levels;  // P → (infarcted, nodes)
  for (size_t i = 0; i < probability.size(); ++i) {
    const double p = probability[i];
    if (!std::isfinite(p) || p < 0.0 || p > 1.0) {
      throw InputError("recalibration: probability " + std::to_string(i) + " is not in [0, 1]");
    }
    auto& level = levels[p];
    level.first += infarcted[i] ? 1.0 : 0.0;
    level.second += 1.0;
  }
  struct Block {
    double low, high, infarcted, nodes;
    double rate() const { return infarcted / nodes; }
  };
  std::vector<Block> blocks;
  for (const auto& [p, level] : levels) {
    blocks.push_back({p, p, level.first, level.second});
    // Pool adjacent violators: merge while the last block's rate falls below its predecessor's.
    while (blocks.size() > 1 && blocks[blocks.size() - 2].rate() > blocks.back().rate()) {
      const Block last = blocks.back();
      blocks.pop_back();
      Block& merged = blocks.back();
      merged.high = last.high;
      merged.infarcted += last.infarcted;
      merged.nodes += last.nodes;
    }
  }
  RecalibrationMap map;
  for (const Block& block : blocks) {
    map.probability.push_back(block.low);
    map.calibrated.push_back(block.rate());
    if (block.high > block.low) {
      map.probability.push_back(block.high);
      map.calibrated.push_back(block.rate());
    }
  }
  return map;
}

std::vector<Eigen::VectorXd> leave_one_case_out_recalibration(const std::vector<Eigen::VectorXd>& probability,
                                                              const std::vector<std::vector<bool>>& infarcted) {
  if (probability.size() != infarcted.size()) {
    throw InputError("recalibration: " + std::to_string(probability.size()) + " cases of P for " +
                     std::to_string(infarcted.size()) + " truths");
  }
  if (probability.size() < 2) throw InputError("recalibration: leaving one case out needs at least 2 cases");
  for (size_t k = 0; k < probability.size(); ++k) {
    if (static_cast<size_t>(probability[k].size()) != infarcted[k].size()) {
      throw InputError("recalibration: case " + std::to_string(k) + " has " + std::to_string(probability[k].size()) +
                       " probabilities for " + std::to_string(infarcted[k].size()) + " truth values");
    }
  }
  std::vector<Eigen::VectorXd> out;
  for (size_t held_out = 0; held_out < probability.size(); ++held_out) {
    std::vector<double> p;
    std::vector<bool> truth;
    for (size_t k = 0; k < probability.size(); ++k) {
      if (k == held_out) continue;
      p.insert(p.end(), probability[k].data(), probability[k].data() + probability[k].size());
      truth.insert(truth.end(), infarcted[k].begin(), infarcted[k].end());
    }
    out.push_back(fit_isotonic_recalibration(p, truth).apply(probability[held_out]));
  }
  return out;
}

}  // namespace cardiobo

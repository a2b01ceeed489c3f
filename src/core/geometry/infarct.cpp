#include "cardiobo/geometry/infarct.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "cardiobo/support/error.hpp"

namespace cardiobo {

Eigen::VectorXd infarct_theta(const Heart& heart, const std::string& specification) {
  std::vector<int> segments;
  double theta = kInfarctTheta, healthy = kHealthyTheta;
  std::string layer = "all";
  std::istringstream words(specification);
  std::string word;
  auto fail = [&](const std::string& problem) -> void {
    throw InputError("--infarct \"" + specification + "\": " + problem);
  };
  auto number = [&](const std::string& text) {
    try {
      size_t used = 0;
      const double value = std::stod(text, &used);
      // stod reads "nan" and "inf"; no comparison can then keep them out of a range.
      if (used != text.size() || !std::isfinite(value)) fail("'" + text + "' is not a number");
      return value;
    } catch (const std::logic_error&) {
      fail("'" + text + "' is not a number");
    }
    return 0.0;
  };
  while (words >> word) {
    const auto eq = word.find('=');
    if (eq == std::string::npos) fail("expected key=value, got '" + word + "'");
    const std::string key = word.substr(0, eq), value = word.substr(eq + 1);
    if (key == "segments") {
      std::istringstream list(value);
      std::string item;
      while (std::getline(list, item, ',')) {
        const double segment = number(item);
        if (!(segment >= 1 && segment <= kSegmentCount) || segment != std::floor(segment)) {
          fail("segment " + item + " is not one of 1–18");
        }
        segments.push_back(static_cast<int>(segment));
      }
    } else if (key == "theta") {
      theta = number(value);
    } else if (key == "healthy") {
      healthy = number(value);
    } else if (key == "layer") {
      if (value != "all" && value != "endo" && value != "epi") fail("layer must be all, endo or epi");
      layer = value;
    } else {
      fail("unknown key '" + key + "' (segments, theta, healthy, layer)");
    }
  }
  if (segments.empty()) fail("no segments=... given");
  if (!(theta >= 0.0 && theta <= 1.0 && healthy >= 0.0 && healthy <= 1.0)) fail("θ values must lie in [0, 1]");
  Eigen::VectorXd field = Eigen::VectorXd::Constant(heart.size(), healthy);
  long count = 0;
  for (long i = 0; i < heart.size(); ++i) {
    const int segment = heart.segment[static_cast<size_t>(i)];
    const double depth = heart.depth[static_cast<size_t>(i)];
    if (std::find(segments.begin(), segments.end(), segment) == segments.end()) continue;
    if ((layer == "endo" && depth >= 0.5) || (layer == "epi" && depth < 0.5)) continue;
    field[i] = theta;
    ++count;
  }
  if (count == 0) fail("selects no node");
  return field;
}

}  // namespace cardiobo

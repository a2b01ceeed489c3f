#include "cardiobo/forward/forward_config.hpp"

namespace cardiobo {

std::vector<StimulusSite> default_stimulus_sites() {
  std::vector<StimulusSite> sites(3);
  sites[0].segments = {8, 9};
  sites[0].onset_ms = 0.0;
  sites[1].segments = {7, 10};
  sites[1].onset_ms = 5.0;
  sites[2].segments = {18};
  sites[2].radius_mm = 15.0;
  sites[2].onset_ms = 10.0;
  return sites;
}

}  // namespace cardiobo

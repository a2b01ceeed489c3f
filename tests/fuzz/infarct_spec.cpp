// The infarct specification of `simulate --infarct` / `synth` ("segments=7,8 theta=0.5 layer=endo")
// on a heart of two nodes per AHA segment (one endocardial, one epicardial).

#include <cstddef>
#include <cstdint>
#include <string>

#include "cardiobo/geometry/infarct.hpp"
#include "fuzz_support.hpp"

using namespace cardiobo;

namespace {

Heart two_nodes_per_segment() {
  constexpr int segments = 18;
  Heart heart;
  heart.nodes = Points::Zero(2 * segments, 3);
  for (int s = 0; s < segments; ++s) {
    for (int layer = 0; layer < 2; ++layer) {
      heart.nodes(2 * s + layer, 0) = s;
      heart.nodes(2 * s + layer, 1) = layer;
      heart.segment.push_back(static_cast<std::uint8_t>(s + 1));
      heart.depth.push_back(layer == 0 ? 0.25 : 0.75);
    }
  }
  return heart;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const Heart heart = two_nodes_per_segment();
  fuzz::expect_clean([&] { infarct_theta(heart, std::string(fuzz::as_text(data, size))); });
  return 0;
}

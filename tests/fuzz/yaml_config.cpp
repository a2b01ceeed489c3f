// The YAML configs: the forward-model and geometry configs (ConfigNode::parse with `--set`
// overrides) and the study config (a file). Input: one selector byte ('g' geometry, 's' study,
// anything else forward model), the YAML text, then optionally a NUL byte and one override
// "key.path=value" per line.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "cardiobo/io/config_reader.hpp"
#include "cardiobo/io/forward_config.hpp"
#include "cardiobo/io/geometry_config.hpp"
#include "cardiobo/io/study_config.hpp"
#include "fuzz_support.hpp"

using namespace cardiobo;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const char selector = static_cast<char>(data[0]);
  const auto parts = fuzz::split(fuzz::as_text(data + 1, size - 1), std::string_view("\0", 1));
  const std::string yaml(parts[0]);
  std::vector<ConfigOverride> overrides;
  bool overrides_ok = true;
  if (parts.size() > 1) {
    for (auto line : fuzz::split(parts[1], "\n")) {
      if (line.empty()) continue;
      try {
        overrides.push_back(parse_override(std::string(line)));
      } catch (const Error&) {
        overrides_ok = false;
      }
    }
  }
  if (!overrides_ok) return 0;
  if (selector == 's') {
    const std::string path = fuzz::write_input(yaml, ".yaml");
    fuzz::expect_clean([&] { read_study_config(path); });
  } else if (selector == 'g') {
    fuzz::expect_clean([&] { read_geometry_config(ConfigNode::parse(yaml, "fuzz.yaml", overrides), "/nonexistent"); });
  } else {
    fuzz::expect_clean([&] { read_forward_config(ConfigNode::parse(yaml, "fuzz.yaml", overrides)); });
  }
  return 0;
}

// Electrode tables in CSV (`name,x,y,z` with or without a header).

#include <cstddef>
#include <cstdint>

#include "cardiobo/io/surface_io.hpp"
#include "fuzz_support.hpp"

using namespace cardiobo;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = fuzz::write_input(fuzz::as_text(data, size), ".csv");
  fuzz::expect_clean([&] { read_electrodes_csv(path); });
  return 0;
}

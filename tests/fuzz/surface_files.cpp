// Triangle surfaces: the first byte picks the format ('o' .obj, 'p' .ply, anything else .vtk),
// the rest is the file.

#include <cstddef>
#include <cstdint>

#include "cardiobo/io/surface_io.hpp"
#include "fuzz_support.hpp"

using namespace cardiobo;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const char* extension = data[0] == 'o' ? ".obj" : data[0] == 'p' ? ".ply" : ".vtk";
  const std::string path = fuzz::write_input(fuzz::as_text(data + 1, size - 1), extension);
  fuzz::expect_clean([&] { read_surface(path); });
  return 0;
}

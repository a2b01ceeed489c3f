// openCARP meshes: the input is cut at lines "%%" into the .pts, .elem, .lon and .vtx texts; a
// missing .elem or .lon piece means that file is absent (the reader then reads the nodes only).

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "cardiobo/io/opencarp.hpp"
#include "fuzz_support.hpp"

using namespace cardiobo;

namespace {

/// The .elem and .lon beside the scratch .pts, removed when the fuzzer exits.
struct SiblingFiles {
  std::string elem, lon;
  ~SiblingFiles() {
    std::remove(elem.c_str());
    std::remove(lon.c_str());
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto parts = fuzz::split(fuzz::as_text(data, size), "\n%%\n");
  const std::string pts = fuzz::write_input(parts[0], ".pts");
  const std::string base = pts.substr(0, pts.size() - 4);
  // The .elem and .lon files sit beside the .pts under the same base name.
  static const SiblingFiles siblings{base + ".elem", base + ".lon"};
  auto place = [](const std::string& path, std::size_t piece, const auto& pieces) {
    if (piece < pieces.size()) {
      std::FILE* file = std::fopen(path.c_str(), "wb");
      if (!file) std::abort();
      std::fwrite(pieces[piece].data(), 1, pieces[piece].size(), file);
      std::fclose(file);
    } else {
      std::remove(path.c_str());
    }
  };
  place(siblings.elem, 1, parts);
  place(siblings.lon, 2, parts);
  fuzz::expect_clean([&] { read_opencarp(base); });
  if (parts.size() > 3) {
    const std::string vtx = fuzz::write_input(parts[3], ".vtx");
    fuzz::expect_clean([&] { read_vtx(vtx); });
  }
  return 0;
}

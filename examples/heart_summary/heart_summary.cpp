// heart_summary HEART.h5 "segments=7,8": reads a cardiobo heart file through the library, plants
// the infarct, and prints the heart's identity and how much of each AHA segment the infarct takes
// — a starting point for a program of one's own on cardiobo's API (docs/architecture.md).

#include <cstdio>
#include <exception>
#include <map>

#include "cardiobo/geometry/heart_identity.hpp"
#include "cardiobo/geometry/infarct.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/support/version.hpp"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: heart_summary HEART.h5 \"segments=7,8\"\n");
    return 2;
  }
  try {
    const cardiobo::Geometry geometry = cardiobo::read_geometry(argv[1]);
    const Eigen::VectorXd theta = cardiobo::infarct_theta(geometry.heart, argv[2]);
    std::map<int, std::pair<long, long>> by_segment;  // segment → (infarcted, nodes)
    for (long i = 0; i < geometry.heart.size(); ++i) {
      auto& counts = by_segment[geometry.heart.segment[static_cast<size_t>(i)]];
      counts.first += theta(i) > cardiobo::kHealthyTheta ? 1 : 0;
      counts.second += 1;
    }
    std::printf("cardiobo %s (commit %s): %s, %s\n", cardiobo::version_string(), cardiobo::source_commit(),
                geometry.name.c_str(), cardiobo::heart_identity(geometry.heart).describe().c_str());
    for (const auto& [segment, counts] : by_segment) {
      if (counts.first > 0) std::printf("segment %d: %ld of %ld nodes infarcted\n", segment, counts.first, counts.second);
    }
  } catch (const std::exception& error) {
    std::fprintf(stderr, "heart_summary: %s\n", error.what());
    return 1;
  }
  return 0;
}

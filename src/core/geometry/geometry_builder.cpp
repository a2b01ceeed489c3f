// `cardiobo geometry`: generate each part or build it from its imported file, then check the parts
// fit together.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>

#include <spdlog/spdlog.h>

#include "cardiobo/support/error.hpp"
#include "cardiobo/geometry/geometry.hpp"

namespace cardiobo {

namespace {

/// Nodes that decide whether a cloud lies inside a surface: the extreme nodes along 26
/// directions plus an even subsample, so the check stays cheap for million-node hearts.
std::vector<long> containment_probes(const Points& nodes) {
  std::vector<long> probes;
  const long n = nodes.rows();
  const long stride = std::max<long>(1, n / 4000);
  for (long i = 0; i < n; i += stride) probes.push_back(i);
  for (int dx = -1; dx <= 1; ++dx) {
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dz = -1; dz <= 1; ++dz) {
        if (dx == 0 && dy == 0 && dz == 0) continue;
        long best = 0;
        (nodes * Eigen::Vector3d(dx, dy, dz)).maxCoeff(&best);
        probes.push_back(best);
      }
    }
  }
  std::sort(probes.begin(), probes.end());
  probes.erase(std::unique(probes.begin(), probes.end()), probes.end());
  return probes;
}

/// What @p imports holds for the import key @p key naming the file @p path; a caller that did not
/// read it is a programming error, not an input one.
template <class Part>
const Part& imported(const std::optional<Part>& part, const char* key, const std::string& path) {
  if (!part) {
    throw Error(std::string("build_geometry: ") + key + " names " + path +
                ", whose contents were not read (read_geometry_imports)");
  }
  return *part;
}

}  // namespace

Geometry build_geometry(const GeometryConfig& config, const GeometryImports& imports) {
  Geometry geometry;
  geometry.name = config.name;
  if (config.import.heart_mesh.empty()) {
    geometry.heart = generate_heart(config.heart, config.seed);
  } else {
    geometry.heart = heart_from_mesh(imported(imports.heart_mesh, "import.heart_mesh", config.import.heart_mesh),
                                     config.import, config.heart.fibres);
  }

  std::string torso_source = "generated torso";
  if (config.import.torso_surface.empty()) {
    geometry.torso = generate_torso(config.torso);
  } else {
    geometry.torso = imported(imports.torso, "import.torso_surface", config.import.torso_surface);
    torso_source = config.import.torso_surface;
  }
  const TopologyReport topology = check_topology(geometry.torso);
  if (!topology.closed()) {
    throw InputError(torso_source + ": triangles: surface is not closed (" + std::to_string(topology.boundary_edges) +
                     " boundary edges, " + std::to_string(topology.non_manifold_edges) + " non-manifold edges)");
  }
  if (!topology.consistently_oriented()) {
    throw InputError(torso_source + ": triangles: inconsistent orientation on " +
                     std::to_string(topology.inconsistent_edges) + " edges");
  }
  if (signed_volume(geometry.torso) < 0.0) {
    // A closed surface listed clockwise: reverse it, so that normals point out of the body.
    geometry.torso.triangles.col(1).swap(geometry.torso.triangles.col(2));
    spdlog::info("{}: triangles were oriented inward; reversed", torso_source);
  }

  for (long i : containment_probes(geometry.heart.nodes)) {
    const Eigen::Vector3d p = geometry.heart.nodes.row(i).transpose();
    if (!contains(geometry.torso, p)) {
      char buffer[96];
      std::snprintf(buffer, sizeof buffer, "heart node %ld at (%.1f, %.1f, %.1f) mm", i, p.x(), p.y(), p.z());
      throw InputError(torso_source + ": " + buffer +
                       " lies outside the torso (check heart.placement or the imported meshes' units)");
    }
  }

  // Electrode heights follow the heart's centroid, which a generated and an imported copy of the
  // same heart share (their frame origins need not coincide).
  const Eigen::Vector3d heart_centre = geometry.heart.nodes.colwise().mean().transpose();
  if (config.import.electrodes_csv.empty()) {
    geometry.electrodes = place_electrodes(geometry.torso, config.electrodes, heart_centre);
  } else {
    const ElectrodeTable& table = imported(imports.electrodes, "import.electrodes_csv", config.import.electrodes_csv);
    // Electrodes are glued to the skin: a few millimetres off the surface is digitisation error,
    // more means the wrong torso or units.
    const double tolerance_mm = 5.0;
    geometry.electrodes =
        attach_electrodes(geometry.torso, table.names, table.positions, tolerance_mm, config.import.electrodes_csv);
  }
  if (geometry.electrodes.size() < 9) {
    throw InputError("electrodes: " + std::to_string(geometry.electrodes.size()) +
                     " electrodes; at least 9 are needed for the 12-lead derivation");
  }
  geometry.leads12 = derive_twelve_lead(geometry.torso, geometry.electrodes, heart_centre, config.electrodes);
  return geometry;
}

std::vector<std::string> describe(const Geometry& geometry) {
  const Heart& heart = geometry.heart;
  std::vector<std::string> lines;
  char buffer[256];
  std::array<long, 3> regions{0, 0, 0};
  std::array<long, kSegmentCount + 1> segments{};
  for (long i = 0; i < heart.size(); ++i) {
    ++regions[std::min<size_t>(2, heart.region[static_cast<size_t>(i)])];
    ++segments[std::min<size_t>(kSegmentCount, heart.segment[static_cast<size_t>(i)])];
  }
  Eigen::Vector3d lo = heart.nodes.colwise().minCoeff().transpose(), hi = heart.nodes.colwise().maxCoeff().transpose();
  std::snprintf(buffer, sizeof buffer, "heart '%s': %ld nodes, spacing %.2f mm, %ld tetrahedra", geometry.name.c_str(),
                heart.size(), heart.spacing_mm, static_cast<long>(heart.tets.rows()));
  lines.emplace_back(buffer);
  std::snprintf(buffer, sizeof buffer, "  extent %.0f × %.0f × %.0f mm; regions LV %ld, RV %ld, septum %ld",
                hi.x() - lo.x(), hi.y() - lo.y(), hi.z() - lo.z(), regions[0], regions[1], regions[2]);
  lines.emplace_back(buffer);
  std::string segment_line = "  segments (nodes):";
  for (int s = 1; s <= kSegmentCount; ++s) segment_line += " " + std::to_string(s) + ":" + std::to_string(segments[s]);
  lines.push_back(segment_line);
  const Eigen::Vector3d apex = -heart.frame.axes.col(2);
  std::snprintf(buffer, sizeof buffer, "  centre (%.1f, %.1f, %.1f) mm, apex direction (%.2f, %.2f, %.2f) [RAS]",
                heart.frame.origin.x(), heart.frame.origin.y(), heart.frame.origin.z(), apex.x(), apex.y(), apex.z());
  lines.emplace_back(buffer);
  std::snprintf(buffer, sizeof buffer, "torso: %ld vertices, %ld triangles, volume %.2f L, area %.0f cm²",
                static_cast<long>(geometry.torso.vertices.rows()), static_cast<long>(geometry.torso.triangles.rows()),
                signed_volume(geometry.torso) * 1e-6, surface_area(geometry.torso) * 1e-2);
  lines.emplace_back(buffer);
  std::string sites;
  for (size_t s = 0; s < geometry.leads12.site_names.size(); ++s) {
    sites += (s ? ", " : "") + geometry.leads12.site_names[s] + "=" +
             geometry.electrodes.names[static_cast<size_t>(geometry.leads12.site_electrode[s])];
  }
  std::snprintf(buffer, sizeof buffer, "electrodes: %ld; 12-lead sites: ", geometry.electrodes.size());
  lines.push_back(std::string(buffer) + sites);
  return lines;
}

}  // namespace cardiobo

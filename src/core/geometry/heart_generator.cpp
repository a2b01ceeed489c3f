// The generated heart: jittered lattice nodes in the analytic myocardium, rule-based fibres and
// AHA segments (docs/geometry.md).

#include <algorithm>
#include <array>
#include <cmath>
#include <unordered_map>

#include <spdlog/spdlog.h>

#include "cardiobo/support/error.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/support/progress.hpp"

namespace cardiobo {

namespace {

constexpr double kPi = 3.14159265358979323846;

/// SplitMix64 (Steele, Lea & Flood 2014): a counter-based generator, so each lattice site's jitter
/// depends only on (seed, i, j, k) and not on the order or number of sites visited.
std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

double unit_uniform(std::uint64_t bits) { return static_cast<double>(bits >> 11) * 0x1.0p-53; }

struct Lattice {
  Eigen::Vector3d origin;
  double h = 0.0;
  std::array<long, 3> size{};
};

Lattice make_lattice(const BiventricularShape& shape, double h) {
  auto [lo, hi] = shape.bounding_box();
  Lattice lattice;
  lattice.h = h;
  lattice.origin = lo;
  for (int d = 0; d < 3; ++d) lattice.size[d] = static_cast<long>(std::ceil((hi[d] - lo[d]) / h)) + 1;
  return lattice;
}

Eigen::Vector3d site(const Lattice& lattice, long i, long j, long k, double jitter, std::uint64_t seed) {
  std::uint64_t key = splitmix64(seed ^ splitmix64(static_cast<std::uint64_t>(i) * 0x100000001B3ULL ^
                                                   splitmix64(static_cast<std::uint64_t>(j) * 0xC2B2AE3D27D4EB4FULL ^
                                                              static_cast<std::uint64_t>(k))));
  Eigen::Vector3d offset;
  for (int d = 0; d < 3; ++d) {
    key = splitmix64(key);
    offset[d] = (2.0 * unit_uniform(key) - 1.0) * jitter;
  }
  return lattice.origin + lattice.h * (Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5) + offset);
}

long count_nodes(const BiventricularShape& shape, double h, double jitter, std::uint64_t seed) {
  const Lattice lattice = make_lattice(shape, h);
  long count = 0;
#pragma omp parallel for collapse(2) reduction(+ : count) schedule(static)
  for (long i = 0; i < lattice.size[0]; ++i) {
    for (long j = 0; j < lattice.size[1]; ++j) {
      for (long k = 0; k < lattice.size[2]; ++k) {
        if (shape.in_myocardium(site(lattice, i, j, k, jitter, seed))) ++count;
      }
    }
  }
  return count;
}

/// Finds h whose node count is within 0.5% of the target: count(h) ∝ h⁻³ away from the
/// boundary, so the fixed-point update h ← h (count/target)^(1/3) converges in a few steps.
double spacing_for_target(const BiventricularShape& shape, long target, double jitter, std::uint64_t seed) {
  auto [lo, hi] = shape.bounding_box();
  const Eigen::Vector3d extent = hi - lo;
  double h = std::cbrt(0.3 * extent.prod() / static_cast<double>(target));
  double best_h = h;
  long best_error = -1;
  Progress progress("choosing the lattice spacing", 40, "passes");
  for (int iteration = 0; iteration < 40; ++iteration) {
    const long count = count_nodes(shape, h, jitter, seed);
    progress.advance();
    const long error = std::labs(count - target);
    if (best_error < 0 || error < best_error) {
      best_error = error;
      best_h = h;
    }
    if (error <= std::max<long>(1, target / 200)) break;
    const double ratio = static_cast<double>(std::max<long>(count, 1)) / static_cast<double>(target);
    // Damped late in the search: the count is a step function of h and can oscillate.
    const double exponent = iteration < 10 ? 1.0 / 3.0 : 1.0 / 6.0;
    h *= std::pow(ratio, exponent);
  }
  progress.finish();
  return best_h;
}

/// Kuhn's split of a cube into six tetrahedra along its main diagonal; corner c is (c&1, c>>1&1, c>>2&1).
constexpr int kKuhnTets[6][4] = {{0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7}, {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7}};

}  // namespace

HeartFrame frame_from_placement(const HeartPlacement& placement) {
  HeartFrame frame;
  const Eigen::Vector3d apex(placement.apex_direction[0], placement.apex_direction[1], placement.apex_direction[2]);
  const Eigen::Vector3d z = -apex.normalized();
  // RAS torso frame: +x is the patient's right, where the RV lies relative to the LV.
  Eigen::Vector3d right = Eigen::Vector3d::UnitX();
  if (std::abs(right.dot(z)) > 0.99) right = Eigen::Vector3d::UnitY();
  Eigen::Vector3d x = (right - right.dot(z) * z).normalized();
  const double roll = placement.roll_deg * kPi / 180.0;
  x = (std::cos(roll) * x + std::sin(roll) * z.cross(x)).normalized();
  const Eigen::Vector3d y = z.cross(x);
  frame.axes.col(0) = x;
  frame.axes.col(1) = y;
  frame.axes.col(2) = z;
  frame.origin = Eigen::Vector3d(placement.centre_mm[0], placement.centre_mm[1], placement.centre_mm[2]);
  frame.anterior_sign = y.y() >= 0.0 ? 1.0 : -1.0;
  return frame;
}

std::vector<std::uint8_t> assign_segments(const Points& local, const std::vector<std::uint8_t>& region,
                                          double cavity_apex_height, double base_height, double anterior_sign) {
  const long n = local.rows();
  std::vector<std::uint8_t> segment(static_cast<size_t>(n), 0);
  const double third = (base_height - cavity_apex_height) / 3.0;
  auto ring_of = [&](long i) {  // 0 apical, 1 mid, 2 basal, −1 apex cap
    const double z = local(i, 2);
    if (z < cavity_apex_height) return -1;
    return std::min(2, static_cast<int>((z - cavity_apex_height) / third));
  };
  // Angle about the long axis, 0 at the septal centre (+x), positive towards anterior.
  auto angle_of = [&](long i) { return std::atan2(anterior_sign * local(i, 1), local(i, 0)) * 180.0 / kPi; };

  // The RV insertions bound the septal arc of each ring: the angular extent of its septal nodes.
  std::array<std::vector<double>, 3> septal_angles;
  for (long i = 0; i < n; ++i) {
    if (region[static_cast<size_t>(i)] != static_cast<std::uint8_t>(Region::Septum)) continue;
    const int ring = ring_of(i);
    if (ring >= 0) septal_angles[ring].push_back(angle_of(i));
  }
  std::array<double, 3> septal_min{0, 0, 0}, septal_max{0, 0, 0};
  std::array<bool, 3> seen{false, false, false};
  for (int ring = 0; ring < 3; ++ring) {
    auto& angles = septal_angles[ring];
    if (angles.empty()) continue;
    std::sort(angles.begin(), angles.end());
    septal_min[ring] = angles.front();
    septal_max[ring] = angles.back();
    seen[ring] = true;
  }
  for (int ring = 1; ring <= 2; ++ring) {
    if (!seen[ring]) {  // no septum in this ring: fall back to the nominal 120° septal arc
      septal_min[ring] = -60.0;
      septal_max[ring] = 60.0;
    }
  }

  for (long i = 0; i < n; ++i) {
    if (region[static_cast<size_t>(i)] == static_cast<std::uint8_t>(Region::RV)) {
      segment[static_cast<size_t>(i)] = 18;
      continue;
    }
    const int ring = ring_of(i);
    if (ring < 0) {
      segment[static_cast<size_t>(i)] = 17;
      continue;
    }
    const double phi = angle_of(i);
    if (ring == 0) {
      // Apical ring: 13 anterior, 14 septal, 15 inferior, 16 lateral, each 90°.
      std::uint8_t label = 16;
      if (phi >= -45.0 && phi < 45.0) label = 14;
      else if (phi >= 45.0 && phi < 135.0) label = 13;
      else if (phi >= -135.0 && phi < -45.0) label = 15;
      segment[static_cast<size_t>(i)] = label;
      continue;
    }
    // Basal (1–6) and mid (7–12): anterior insertion between 1|2, inferior between 3|4, the
    // septal arc halved into 2 (anteroseptal) and 3 (inferoseptal), the free wall in four:
    // 4 inferior, 5 inferolateral, 6 anterolateral, 1 anterior.
    const double lo = septal_min[ring], hi = septal_max[ring];
    const double mid = 0.5 * (lo + hi);
    const double free_arc = 360.0 - (hi - lo);
    int label = 0;
    if (phi >= mid && phi <= hi) {
      label = 2;
    } else if (phi >= lo && phi < mid) {
      label = 3;
    } else {
      // Walk from the inferior insertion (lo) away from the septum: 4, 5, 6, 1.
      double beyond = lo - phi;
      if (beyond < 0.0) beyond += 360.0;
      const int quarter = std::min(3, static_cast<int>(beyond / (free_arc / 4.0)));
      static constexpr int kFreeWall[4] = {4, 5, 6, 1};
      label = kFreeWall[quarter];
    }
    segment[static_cast<size_t>(i)] = static_cast<std::uint8_t>(ring == 2 ? label : label + 6);
  }
  return segment;
}

Heart generate_heart(const HeartConfig& config, std::uint64_t seed) {
  const BiventricularShape shape(config);
  const double h = config.target_nodes > 0 ? spacing_for_target(shape, config.target_nodes, config.jitter, seed)
                                           : config.spacing_mm;
  const Lattice lattice = make_lattice(shape, h);

  // Sites in lattice order (i slowest), so that neighbouring nodes are near in memory.
  std::vector<Eigen::Vector3d> kept;
  std::unordered_map<long, std::int32_t> index_of_site;
  auto site_key = [&](long i, long j, long k) { return (i * lattice.size[1] + j) * lattice.size[2] + k; };
  for (long i = 0; i < lattice.size[0]; ++i) {
    for (long j = 0; j < lattice.size[1]; ++j) {
      for (long k = 0; k < lattice.size[2]; ++k) {
        Eigen::Vector3d p = site(lattice, i, j, k, config.jitter, seed);
        if (!shape.in_myocardium(p)) continue;
        index_of_site.emplace(site_key(i, j, k), static_cast<std::int32_t>(kept.size()));
        kept.push_back(p);
      }
    }
  }
  const long n = static_cast<long>(kept.size());
  if (n < 10) throw InputError("heart: only " + std::to_string(n) + " nodes fit in the myocardium; reduce heart.spacing_mm");

  Heart heart;
  heart.frame = frame_from_placement(config.placement);
  heart.spacing_mm = h;
  heart.cavity_apex_height_mm = shape.cavity_apex_height();
  heart.base_height_mm = shape.base_height();
  Points local(n, 3);
  heart.nodes.resize(n, 3);
  heart.fibres.resize(n, 3);
  heart.depth.assign(static_cast<size_t>(n), 0.0);
  heart.region.assign(static_cast<size_t>(n), 0);
#pragma omp parallel for schedule(static)
  for (long i = 0; i < n; ++i) {
    const Eigen::Vector3d& p = kept[static_cast<size_t>(i)];
    local.row(i) = p.transpose();
    heart.nodes.row(i) = heart.frame.to_torso(p).transpose();
    const double depth = shape.depth(p);
    heart.depth[static_cast<size_t>(i)] = depth;
    heart.region[static_cast<size_t>(i)] = static_cast<std::uint8_t>(shape.region(p));
    const Eigen::Vector3d fibre = rule_based_fibre(shape.transmural_direction(p), depth, config.fibres);
    heart.fibres.row(i) = (heart.frame.axes * fibre).transpose();
  }
  heart.segment = assign_segments(local, heart.region, heart.cavity_apex_height_mm, heart.base_height_mm,
                                  heart.frame.anterior_sign);

  // Kuhn tetrahedra of the lattice cells whose four corners are all nodes: a conforming mesh (every
  // cell is split along the same diagonal), written for openCARP interoperability; the meshfree
  // physics needs only the nodes. A tetrahedron whose centre falls in a cavity would bridge it and is
  // left out.
  std::vector<std::array<std::int32_t, 4>> tets;
  for (long i = 0; i + 1 < lattice.size[0]; ++i) {
    for (long j = 0; j + 1 < lattice.size[1]; ++j) {
      for (long k = 0; k + 1 < lattice.size[2]; ++k) {
        std::array<std::int32_t, 8> corner{};
        for (int c = 0; c < 8; ++c) {
          auto it = index_of_site.find(site_key(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1)));
          corner[c] = it == index_of_site.end() ? -1 : it->second;
        }
        for (const auto& kuhn : kKuhnTets) {
          std::array<std::int32_t, 4> tet{corner[kuhn[0]], corner[kuhn[1]], corner[kuhn[2]], corner[kuhn[3]]};
          if (*std::min_element(tet.begin(), tet.end()) < 0) continue;
          const Eigen::Vector3d a = kept[tet[0]], b = kept[tet[1]], c = kept[tet[2]], d = kept[tet[3]];
          if (!shape.in_myocardium(0.25 * (a + b + c + d))) continue;
          if ((b - a).cross(c - a).dot(d - a) < 0.0) std::swap(tet[2], tet[3]);
          tets.push_back(tet);
        }
      }
    }
  }
  heart.tets.resize(static_cast<long>(tets.size()), 4);
  for (size_t t = 0; t < tets.size(); ++t) {
    for (int c = 0; c < 4; ++c) heart.tets(static_cast<long>(t), c) = tets[t][c];
  }
  spdlog::debug("heart: {} nodes at h = {:.3f} mm, {} lattice tetrahedra", n, h, tets.size());
  return heart;
}

}  // namespace cardiobo

// Body-surface electrodes (Dalhousie-style 120-lead layout) and the Mason–Likar 12-lead
// derivation (docs/geometry.md).

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "cardiobo/support/error.hpp"
#include "cardiobo/geometry/geometry.hpp"

namespace cardiobo {

namespace {

constexpr double kPi = 3.14159265358979323846;

/// Horizontal direction at azimuth φ: 0° anterior (+y), +90° the patient's left (−x in RAS).
Eigen::Vector3d azimuth_direction(double phi_deg) {
  const double phi = phi_deg * kPi / 180.0;
  return Eigen::Vector3d(-std::sin(phi), std::cos(phi), 0.0);
}

/// The torso surface point seen from the torso's vertical axis at height z, at azimuth φ; the
/// error names @p what was being placed, at which height relative to the heart, and the torso's
/// vertical extent, so that the config key to change is clear.
SurfacePoint surface_at(const TriangleMesh& torso, double z, double phi_deg, const std::string& what, double heart_z) {
  auto hit = intersect_ray(torso, Eigen::Vector3d(0.0, 0.0, z), azimuth_direction(phi_deg));
  if (!hit) {
    throw InputError(fmt::format(
        "electrodes: {}: no torso surface at height {:.1f} mm (heart centre {:+.1f} mm), azimuth {:g}°; the torso "
        "spans z = {:.1f} … {:.1f} mm: bring electrodes.band_top_mm / band_bottom_mm (or precordial_height_mm) "
        "inside it, name the electrodes RA, LA, LL, V1…V6 in an imported electrode file, or check that the heart "
        "is placed inside the torso",
        what, z, z - heart_z, phi_deg, torso.vertices.col(2).minCoeff(), torso.vertices.col(2).maxCoeff()));
  }
  return *hit;
}

std::string numbered(char prefix, int number) {
  char buffer[16];
  std::snprintf(buffer, sizeof buffer, "%c%02d", prefix, number);
  return buffer;
}

/// Anatomical Mason–Likar sites for the standard leads, relative to the heart's height.
struct Site {
  const char* name;
  double height_mm;  ///< above the heart centre
  double azimuth_deg;
};

/// Electrodes at given surface points, each tied to its triangle and that triangle's nearest vertex.
Electrodes electrodes_at(const TriangleMesh& torso, const std::vector<std::string>& names,
                         const std::vector<SurfacePoint>& points) {
  Electrodes electrodes;
  electrodes.names = names;
  const long l = static_cast<long>(points.size());
  electrodes.positions.resize(l, 3);
  electrodes.barycentric.resize(l, 3);
  for (long e = 0; e < l; ++e) {
    const SurfacePoint& s = points[static_cast<size_t>(e)];
    electrodes.positions.row(e) = s.point.transpose();
    electrodes.barycentric.row(e) = s.barycentric.transpose();
    electrodes.triangle.push_back(static_cast<std::int32_t>(s.triangle));
    long best = 0;
    s.barycentric.maxCoeff(&best);
    electrodes.vertex.push_back(torso.triangles(s.triangle, best));
  }
  return electrodes;
}

}  // namespace

Electrodes place_electrodes(const TriangleMesh& torso, const ElectrodeConfig& config, const Eigen::Vector3d& heart_centre) {
  const double heart_z = heart_centre.z();
  std::vector<std::string> names;
  std::vector<SurfacePoint> points;
  auto add_grid = [&](char prefix, int rows, int columns, double phi_first, double phi_last) {
    int number = 0;
    for (int r = 0; r < rows; ++r) {
      const double fraction = rows > 1 ? static_cast<double>(r) / (rows - 1) : 0.5;
      const double z = heart_z + config.band_top_mm - fraction * (config.band_top_mm - config.band_bottom_mm);
      for (int c = 0; c < columns; ++c) {
        const double phi = columns > 1 ? phi_first + (phi_last - phi_first) * c / (columns - 1) : 0.5 * (phi_first + phi_last);
        names.push_back(numbered(prefix, ++number));
        points.push_back(surface_at(torso, z, phi, "grid electrode " + names.back(), heart_z));
      }
    }
  };
  // Anterior: a dense grid over the chest from the right to the left anterior axillary line;
  // posterior: a sparser grid over the back (Dalhousie arrays are denser in front).
  add_grid('A', config.anterior_rows, config.anterior_columns, -80.0, 80.0);
  add_grid('P', config.posterior_rows, config.posterior_columns, 110.0, 250.0);
  // Limb electrodes at Mason–Likar torso sites: infraclavicular fossae and the left lower abdomen.
  const Site limbs[3] = {{"RA", config.band_top_mm + 15.0, -60.0},
                         {"LA", config.band_top_mm + 15.0, 60.0},
                         {"LL", config.band_bottom_mm - 30.0, 40.0}};
  for (const auto& limb : limbs) {
    points.push_back(surface_at(torso, heart_z + limb.height_mm, limb.azimuth_deg,
                                std::string("limb electrode ") + limb.name, heart_z));
    names.push_back(limb.name);
  }
  return electrodes_at(torso, names, points);
}

Electrodes attach_electrodes(const TriangleMesh& torso, const std::vector<std::string>& names, const Points& positions,
                             double tolerance_mm, const std::string& source) {
  std::vector<SurfacePoint> points;
  for (long e = 0; e < positions.rows(); ++e) {
    const Eigen::Vector3d p = positions.row(e).transpose();
    if (!p.allFinite()) throw InputError(source + ": electrode " + names[static_cast<size_t>(e)] + ": coordinate is not finite");
    const SurfacePoint s = closest_point(torso, p);
    if (s.distance > tolerance_mm) {
      char buffer[64];
      std::snprintf(buffer, sizeof buffer, "%.2f mm", s.distance);
      throw InputError(source + ": electrode " + names[static_cast<size_t>(e)] + ": " + buffer +
                       (contains(torso, p) ? " inside" : " outside") + " the torso surface (tolerance " +
                       std::to_string(tolerance_mm) + " mm)");
    }
    points.push_back(s);
  }
  return electrodes_at(torso, names, points);
}

TwelveLead derive_twelve_lead(const TriangleMesh& torso, const Electrodes& electrodes,
                              const Eigen::Vector3d& heart_centre, const ElectrodeConfig& config) {
  const double heart_z = heart_centre.z();
  const double v_low = config.precordial_height_mm;
  // V1/V2: 4th intercostal space beside the sternum; V4: 5th space, mid-clavicular line; V3
  // between V2 and V4; V5/V6: anterior and mid-axillary lines at the level of V4.
  const Site precordial[6] = {{"V1", v_low + 25.0, -12.0}, {"V2", v_low + 25.0, 12.0}, {"V3", v_low + 12.5, 26.0},
                              {"V4", v_low, 40.0},          {"V5", v_low, 62.0},        {"V6", v_low, 90.0}};
  TwelveLead leads;
  leads.site_names = {"RA", "LA", "LL", "V1", "V2", "V3", "V4", "V5", "V6"};
  std::map<std::string, long> by_name;
  for (long e = 0; e < electrodes.size(); ++e) by_name[electrodes.names[static_cast<size_t>(e)]] = e;
  for (size_t s = 0; s < leads.site_names.size(); ++s) {
    const std::string& site_name = leads.site_names[s];
    auto named = by_name.find(site_name);
    if (named != by_name.end()) {
      leads.site_electrode.push_back(static_cast<std::int32_t>(named->second));
      continue;
    }
    Eigen::Vector3d target;
    if (s < 3) {
      const double height = s < 2 ? config.band_top_mm + 15.0 : config.band_bottom_mm - 30.0;
      const double azimuth = s == 0 ? -60.0 : (s == 1 ? 60.0 : 40.0);
      target = surface_at(torso, heart_z + height, azimuth, "12-lead site " + site_name, heart_z).point;
    } else {
      const Site& site = precordial[s - 3];
      target = surface_at(torso, heart_z + site.height_mm, site.azimuth_deg, "12-lead site " + site_name, heart_z).point;
    }
    long best = 0;
    (electrodes.positions.rowwise() - target.transpose()).rowwise().squaredNorm().minCoeff(&best);
    leads.site_electrode.push_back(static_cast<std::int32_t>(best));
  }
  for (size_t a = 3; a < leads.site_electrode.size(); ++a) {
    for (size_t b = a + 1; b < leads.site_electrode.size(); ++b) {
      if (leads.site_electrode[a] == leads.site_electrode[b]) {
        spdlog::warn("12-lead: {} and {} share electrode {}; the anterior grid is too coarse for distinct precordial leads",
                     leads.site_names[a], leads.site_names[b], electrodes.names[static_cast<size_t>(leads.site_electrode[a])]);
      }
    }
  }
  leads.lead_names = {"I", "II", "III", "aVR", "aVL", "aVF", "V1", "V2", "V3", "V4", "V5", "V6"};
  leads.matrix = MatrixRM::Zero(12, electrodes.size());
  const long ra = leads.site_electrode[0], la = leads.site_electrode[1], ll = leads.site_electrode[2];
  auto add = [&](long lead, long electrode, double weight) { leads.matrix(lead, electrode) += weight; };
  // Einthoven limb leads and Goldberger augmented leads.
  add(0, la, 1.0), add(0, ra, -1.0);
  add(1, ll, 1.0), add(1, ra, -1.0);
  add(2, ll, 1.0), add(2, la, -1.0);
  add(3, ra, 1.0), add(3, la, -0.5), add(3, ll, -0.5);
  add(4, la, 1.0), add(4, ra, -0.5), add(4, ll, -0.5);
  add(5, ll, 1.0), add(5, ra, -0.5), add(5, la, -0.5);
  // Precordial leads against Wilson's central terminal (RA + LA + LL)/3.
  for (int v = 0; v < 6; ++v) {
    add(6 + v, leads.site_electrode[3 + static_cast<size_t>(v)], 1.0);
    add(6 + v, ra, -1.0 / 3.0), add(6 + v, la, -1.0 / 3.0), add(6 + v, ll, -1.0 / 3.0);
  }
  return leads;
}

}  // namespace cardiobo

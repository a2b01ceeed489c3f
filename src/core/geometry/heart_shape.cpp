// The analytic biventricular heart: two families of nested ellipsoids (docs/geometry.md).

#include <algorithm>
#include <cmath>

#include "cardiobo/geometry/geometry.hpp"

namespace cardiobo {

namespace {

constexpr double kPi = 3.14159265358979323846;

/// Solves g(s) = 1 for s, g strictly decreasing on (s_min, ∞), by bisection to 1e-12: robust
/// for every point, and cheap next to the rest of the pipeline.
template <class Level>
double solve_level(const Level& g, double s_min) {
  double lo = s_min, hi = 1.0;
  if (g(lo) <= 1.0) return lo;
  while (g(hi) > 1.0) hi = 2.0 * hi + 1.0;
  for (int i = 0; i < 200 && hi - lo > 1e-12; ++i) {
    double mid = 0.5 * (lo + hi);
    (g(mid) > 1.0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace

BiventricularShape::BiventricularShape(const HeartConfig& config) : config_(config) {}

double BiventricularShape::lv_level(const Eigen::Vector3d& p) const {
  const auto& lv = config_.lv;
  const double rho2 = p.x() * p.x() + p.y() * p.y();
  auto g = [&](double s) {
    const double a = lv.endo_radius_mm + s * lv.wall_mm;
    const double c = lv.endo_half_length_mm + s * lv.apex_wall_mm;
    return rho2 / (a * a) + p.z() * p.z() / (c * c);
  };
  const double s_min = -0.999 * std::min(lv.endo_radius_mm / lv.wall_mm, lv.endo_half_length_mm / lv.apex_wall_mm);
  return solve_level(g, s_min);
}

double BiventricularShape::rv_level(const Eigen::Vector3d& p) const {
  const auto& rv = config_.rv;
  const double dx = p.x() - rv.septal_offset_mm, dy = p.y(), dz = p.z() - rv.centre_height_mm;
  auto g = [&](double t) {
    const double ax = rv.endo_half_width_mm + t * rv.wall_mm;
    const double ay = rv.endo_half_depth_mm + t * rv.wall_mm;
    const double az = rv.endo_half_length_mm + t * rv.wall_mm;
    return dx * dx / (ax * ax) + dy * dy / (ay * ay) + dz * dz / (az * az);
  };
  const double smallest = std::min({rv.endo_half_width_mm, rv.endo_half_depth_mm, rv.endo_half_length_mm});
  return solve_level(g, -0.999 * smallest / rv.wall_mm);
}

namespace {

/// Value of the level function at a fixed member of a family; the member contains p when ≤ 1.
double lv_value(const LvShape& lv, const Eigen::Vector3d& p, double s) {
  const double a = lv.endo_radius_mm + s * lv.wall_mm;
  const double c = lv.endo_half_length_mm + s * lv.apex_wall_mm;
  return (p.x() * p.x() + p.y() * p.y()) / (a * a) + p.z() * p.z() / (c * c);
}

double rv_value(const RvShape& rv, const Eigen::Vector3d& p, double t) {
  const double ax = rv.endo_half_width_mm + t * rv.wall_mm;
  const double ay = rv.endo_half_depth_mm + t * rv.wall_mm;
  const double az = rv.endo_half_length_mm + t * rv.wall_mm;
  const double dx = p.x() - rv.septal_offset_mm, dz = p.z() - rv.centre_height_mm;
  return dx * dx / (ax * ax) + p.y() * p.y() / (ay * ay) + dz * dz / (az * az);
}

}  // namespace

bool BiventricularShape::in_myocardium(const Eigen::Vector3d& p) const {
  if (p.z() > config_.base_height_mm) return false;
  const double lv_endo = lv_value(config_.lv, p, 0.0), lv_epi = lv_value(config_.lv, p, 1.0);
  if (lv_endo >= 1.0 && lv_epi <= 1.0) return true;
  return lv_epi > 1.0 && rv_value(config_.rv, p, 0.0) >= 1.0 && rv_value(config_.rv, p, 1.0) <= 1.0;
}

bool BiventricularShape::in_cavity(const Eigen::Vector3d& p) const {
  if (p.z() > config_.base_height_mm) return false;
  if (lv_value(config_.lv, p, 0.0) < 1.0) return true;
  return rv_value(config_.rv, p, 0.0) < 1.0 && lv_value(config_.lv, p, 1.0) > 1.0;
}

Region BiventricularShape::region(const Eigen::Vector3d& p) const {
  const double lv_endo = lv_value(config_.lv, p, 0.0), lv_epi = lv_value(config_.lv, p, 1.0);
  if (lv_endo >= 1.0 && lv_epi <= 1.0) {
    // LV wall that bounds the RV cavity on its other side is the interventricular septum.
    return rv_value(config_.rv, p, 0.0) < 1.0 ? Region::Septum : Region::LV;
  }
  return Region::RV;
}

double BiventricularShape::depth(const Eigen::Vector3d& p) const {
  const double level = region(p) == Region::RV ? rv_level(p) : lv_level(p);
  return std::clamp(level, 0.0, 1.0);
}

Eigen::Vector3d BiventricularShape::transmural_direction(const Eigen::Vector3d& p) const {
  // The level s(p) is defined implicitly by F(p, s) = 1; ∇s is parallel to ∇_p F at fixed s.
  Eigen::Vector3d n;
  if (region(p) == Region::RV) {
    const auto& rv = config_.rv;
    const double t = rv_level(p);
    const double ax = rv.endo_half_width_mm + t * rv.wall_mm;
    const double ay = rv.endo_half_depth_mm + t * rv.wall_mm;
    const double az = rv.endo_half_length_mm + t * rv.wall_mm;
    n = Eigen::Vector3d((p.x() - rv.septal_offset_mm) / (ax * ax), p.y() / (ay * ay),
                        (p.z() - rv.centre_height_mm) / (az * az));
  } else {
    const auto& lv = config_.lv;
    const double s = lv_level(p);
    const double a = lv.endo_radius_mm + s * lv.wall_mm;
    const double c = lv.endo_half_length_mm + s * lv.apex_wall_mm;
    n = Eigen::Vector3d(p.x() / (a * a), p.y() / (a * a), p.z() / (c * c));
  }
  const double norm = n.norm();
  return norm > 0.0 ? Eigen::Vector3d(n / norm) : Eigen::Vector3d::UnitX();
}

std::pair<Eigen::Vector3d, Eigen::Vector3d> BiventricularShape::bounding_box() const {
  const auto& lv = config_.lv;
  const auto& rv = config_.rv;
  const double lv_radius = lv.endo_radius_mm + lv.wall_mm;
  const double rv_x = rv.septal_offset_mm + rv.endo_half_width_mm + rv.wall_mm;
  const double rv_y = rv.endo_half_depth_mm + rv.wall_mm;
  const double lv_apex = -(lv.endo_half_length_mm + lv.apex_wall_mm);
  const double rv_apex = rv.centre_height_mm - (rv.endo_half_length_mm + rv.wall_mm);
  Eigen::Vector3d lo(-lv_radius, -std::max(lv_radius, rv_y), std::min(lv_apex, rv_apex));
  Eigen::Vector3d hi(std::max(lv_radius, rv_x), std::max(lv_radius, rv_y), config_.base_height_mm);
  return {lo, hi};
}

Eigen::Vector3d rule_based_fibre(const Eigen::Vector3d& transmural, double depth, const FibreRule& rule) {
  const Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d circumferential = axis.cross(transmural);
  if (circumferential.norm() < 1e-6) {
    // At the apex the long axis is transmural and "circumferential" has no direction of its own.
    circumferential = Eigen::Vector3d::UnitY().cross(transmural);
  }
  circumferential.normalize();
  const Eigen::Vector3d longitudinal = transmural.cross(circumferential).normalized();
  const double helix_deg = rule.helix_endo_deg + (rule.helix_epi_deg - rule.helix_endo_deg) * depth;
  const double helix = helix_deg * kPi / 180.0;
  return (std::cos(helix) * circumferential + std::sin(helix) * longitudinal).normalized();
}

}  // namespace cardiobo

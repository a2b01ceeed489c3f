// Geometry of the generated patients (docs/geometry.md). References: the analytic ellipsoid
// inequalities of the config (evaluated here, independently of BiventricularShape), the helix
// rule's closed form, AHA segment proportions, ray-integrated torso volume, and Einthoven's law.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <random>
#include <set>

#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/io/config_reader.hpp"
#include "cardiobo/io/geometry_config.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

constexpr double kPi = 3.14159265358979323846;

GeometryConfig patient(int number) {
  const std::string path = test::source_path("configs/hearts/patient" + std::to_string(number) + ".yaml");
  return read_geometry_config(ConfigNode::load(path), "");
}

/// The config's ellipsoid families evaluated directly: ≤ 1 means inside that member.
double lv_family(const HeartConfig& c, const Eigen::Vector3d& p, double s) {
  const double a = c.lv.endo_radius_mm + s * c.lv.wall_mm, h = c.lv.endo_half_length_mm + s * c.lv.apex_wall_mm;
  return (p.x() * p.x() + p.y() * p.y()) / (a * a) + p.z() * p.z() / (h * h);
}
double rv_family(const HeartConfig& c, const Eigen::Vector3d& p, double t) {
  const double ax = c.rv.endo_half_width_mm + t * c.rv.wall_mm, ay = c.rv.endo_half_depth_mm + t * c.rv.wall_mm,
               az = c.rv.endo_half_length_mm + t * c.rv.wall_mm;
  const double dx = p.x() - c.rv.septal_offset_mm, dz = p.z() - c.rv.centre_height_mm;
  return dx * dx / (ax * ax) + p.y() * p.y() / (ay * ay) + dz * dz / (az * az);
}

Points heart_frame_nodes(const Heart& heart) {
  Points local(heart.size(), 3);
  for (long i = 0; i < heart.size(); ++i) local.row(i) = heart.frame.to_heart(heart.nodes.row(i).transpose()).transpose();
  return local;
}

class GeometryPatients : public ::testing::TestWithParam<int> {};

TEST_P(GeometryPatients, NodeCountWithinFivePercentOfTarget) {
  GeometryConfig config = patient(GetParam());
  for (long target : std::vector<long>{400, 900, static_cast<long>(config.heart.target_nodes)}) {
    config.heart.target_nodes = target;
    const Heart heart = generate_heart(config.heart, config.seed);
    EXPECT_NEAR(static_cast<double>(heart.size()), static_cast<double>(target), 0.05 * target) << "target " << target;
  }
}

TEST_P(GeometryPatients, NodesLieInTheMyocardiumAndNoneInTheCavities) {
  const GeometryConfig config = patient(GetParam());
  const Heart heart = generate_heart(config.heart, config.seed);
  const Points local = heart_frame_nodes(heart);
  const auto& c = config.heart;
  for (long i = 0; i < heart.size(); ++i) {
    const Eigen::Vector3d p = local.row(i).transpose();
    ASSERT_LE(p.z(), c.base_height_mm + 1e-9) << "node " << i << " above the base";
    const bool in_lv_cavity = lv_family(c, p, 0.0) < 1.0;
    const bool in_rv_cavity = rv_family(c, p, 0.0) < 1.0 && lv_family(c, p, 1.0) > 1.0;
    ASSERT_FALSE(in_lv_cavity || in_rv_cavity) << "node " << i << " in a cavity";
    const bool in_lv_wall = lv_family(c, p, 1.0) <= 1.0;
    const bool in_rv_wall = rv_family(c, p, 1.0) <= 1.0;
    ASSERT_TRUE(in_lv_wall || in_rv_wall) << "node " << i << " outside both epicardia";
  }
}

TEST_P(GeometryPatients, FrameIsOrthonormalAndFollowsThePlacement) {
  const GeometryConfig config = patient(GetParam());
  const HeartFrame frame = frame_from_placement(config.heart.placement);
  EXPECT_NEAR((frame.axes.transpose() * frame.axes - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(frame.axes.determinant(), 1.0, 1e-12);
  const auto& d = config.heart.placement.apex_direction;
  const Eigen::Vector3d apex = Eigen::Vector3d(d[0], d[1], d[2]).normalized();
  EXPECT_NEAR((frame.axes.col(2) + apex).norm(), 0.0, 1e-12);
  // Apex left (−x RAS), anterior (+y) and inferior (−z).
  EXPECT_LT(apex.x(), 0.0);
  EXPECT_GT(apex.y(), 0.0);
  EXPECT_LT(apex.z(), 0.0);
}

TEST_P(GeometryPatients, FibresAreUnitWithHelixAngleFromPlus60ToMinus60) {
  const GeometryConfig config = patient(GetParam());
  const Heart heart = generate_heart(config.heart, config.seed);
  const Points local = heart_frame_nodes(heart);
  const auto& c = config.heart;
  long checked = 0;
  double endo_depth_max = 0.0;
  for (long i = 0; i < heart.size(); ++i) {
    const Eigen::Vector3d p = local.row(i).transpose();
    const Eigen::Vector3d fibre = heart.frame.axes.transpose() * heart.fibres.row(i).transpose();
    ASSERT_NEAR(fibre.norm(), 1.0, 1e-12) << "node " << i;
    const double depth = heart.depth[static_cast<size_t>(i)];
    ASSERT_GE(depth, 0.0);
    ASSERT_LE(depth, 1.0);
    // Transmural normal from the analytic family member through p (found here by bisection).
    const bool rv = heart.region[static_cast<size_t>(i)] == static_cast<std::uint8_t>(Region::RV);
    double lo = 0.0, hi = 1.0;
    for (int k = 0; k < 100; ++k) {
      const double mid = 0.5 * (lo + hi);
      ((rv ? rv_family(c, p, mid) : lv_family(c, p, mid)) > 1.0 ? lo : hi) = mid;
    }
    const double s = 0.5 * (lo + hi);
    EXPECT_NEAR(depth, s, 1e-6) << "node " << i;
    if (std::abs(s) < 0.02) endo_depth_max = std::max(endo_depth_max, depth);
    Eigen::Vector3d normal;
    if (rv) {
      const double ax = c.rv.endo_half_width_mm + s * c.rv.wall_mm, ay = c.rv.endo_half_depth_mm + s * c.rv.wall_mm,
                   az = c.rv.endo_half_length_mm + s * c.rv.wall_mm;
      normal = Eigen::Vector3d((p.x() - c.rv.septal_offset_mm) / (ax * ax), p.y() / (ay * ay),
                               (p.z() - c.rv.centre_height_mm) / (az * az));
    } else {
      const double a = c.lv.endo_radius_mm + s * c.lv.wall_mm, h = c.lv.endo_half_length_mm + s * c.lv.apex_wall_mm;
      normal = Eigen::Vector3d(p.x() / (a * a), p.y() / (a * a), p.z() / (h * h));
    }
    normal.normalize();
    EXPECT_NEAR(fibre.dot(normal), 0.0, 1e-9) << "fibre not tangential at node " << i;
    const Eigen::Vector3d around = Eigen::Vector3d::UnitZ().cross(normal);
    if (around.norm() < 0.1) continue;  // near the apex the circumferential direction is undefined
    const Eigen::Vector3d circumferential = around.normalized();
    const Eigen::Vector3d longitudinal = normal.cross(circumferential);
    const double helix = std::atan2(fibre.dot(longitudinal), fibre.dot(circumferential)) * 180.0 / kPi;
    const double expected = c.fibres.helix_endo_deg + (c.fibres.helix_epi_deg - c.fibres.helix_endo_deg) * depth;
    EXPECT_NEAR(helix, expected, 1e-6) << "node " << i << " depth " << depth;
    ++checked;
  }
  EXPECT_GT(checked, heart.size() * 9 / 10);
  EXPECT_LT(endo_depth_max, 0.03);
}

TEST_P(GeometryPatients, AllEighteenSegmentsPresentWithPlausibleLvShares) {
  const GeometryConfig config = patient(GetParam());
  const Heart heart = generate_heart(config.heart, config.seed);
  std::array<long, kSegmentCount + 1> count{};
  long lv_nodes = 0;
  for (long i = 0; i < heart.size(); ++i) {
    const int s = heart.segment[static_cast<size_t>(i)];
    ASSERT_GE(s, 1);
    ASSERT_LE(s, kSegmentCount);
    ++count[s];
    const bool rv = heart.region[static_cast<size_t>(i)] == static_cast<std::uint8_t>(Region::RV);
    EXPECT_EQ(rv, s == 18) << "node " << i;
    lv_nodes += rv ? 0 : 1;
  }
  for (int s = 1; s <= 17; ++s) {
    const double share = static_cast<double>(count[s]) / lv_nodes;
    EXPECT_GE(share, 0.02) << "segment " << s;
    EXPECT_LE(share, 0.12) << "segment " << s;
  }
  EXPECT_GT(count[18], 0);
}

TEST_P(GeometryPatients, SeptalSegmentsAreSeptalAndAnteriorSegmentsAnterior) {
  const GeometryConfig config = patient(GetParam());
  const Heart heart = generate_heart(config.heart, config.seed);
  const Points local = heart_frame_nodes(heart);
  std::map<int, std::pair<long, long>> septal;  // segment → (septal nodes, all nodes)
  std::map<int, double> anterior;               // segment → mean anterior coordinate
  std::map<int, long> members;
  for (long i = 0; i < heart.size(); ++i) {
    const int s = heart.segment[static_cast<size_t>(i)];
    septal[s].first += heart.region[static_cast<size_t>(i)] == static_cast<std::uint8_t>(Region::Septum);
    ++septal[s].second;
    anterior[s] += heart.frame.anterior_sign * local(i, 1);
    ++members[s];
  }
  for (int s : {2, 3, 8, 9}) {
    EXPECT_GT(static_cast<double>(septal[s].first) / septal[s].second, 0.6) << "segment " << s;
  }
  for (int s : {4, 5, 6, 10, 11, 12, 16, 17}) EXPECT_EQ(septal[s].first, 0) << "segment " << s;
  for (int s : {1, 7, 13}) EXPECT_GT(anterior[s] / members[s], 10.0) << "segment " << s << " is anterior";
  for (int s : {4, 10, 15}) EXPECT_LT(anterior[s] / members[s], -10.0) << "segment " << s << " is inferior";
}

/// Volume by integrating the chord length of vertical rays over an nx × ny grid: each ray's
/// crossings with the triangles (found here by 2-D point-in-triangle tests) pair into in/out.
double ray_integrated_volume(const TriangleMesh& mesh, int nx, int ny) {
  const Eigen::Vector3d lo = mesh.vertices.colwise().minCoeff(), hi = mesh.vertices.colwise().maxCoeff();
  const double dx = (hi.x() - lo.x()) / nx, dy = (hi.y() - lo.y()) / ny;
  double volume = 0.0;
  for (int i = 0; i < nx; ++i) {
    for (int j = 0; j < ny; ++j) {
      const double x = lo.x() + (i + 0.5) * dx + 1e-7, y = lo.y() + (j + 0.5) * dy + 1.3e-7;
      std::vector<double> crossings;
      for (long t = 0; t < mesh.triangles.rows(); ++t) {
        const Eigen::Vector3d a = mesh.vertices.row(mesh.triangles(t, 0)), b = mesh.vertices.row(mesh.triangles(t, 1)),
                              c = mesh.vertices.row(mesh.triangles(t, 2));
        const double det = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
        if (std::abs(det) < 1e-14) continue;
        const double u = ((x - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (y - a.y())) / det;
        const double v = ((b.x() - a.x()) * (y - a.y()) - (x - a.x()) * (b.y() - a.y())) / det;
        if (u < 0.0 || v < 0.0 || u + v > 1.0) continue;
        crossings.push_back(a.z() + u * (b.z() - a.z()) + v * (c.z() - a.z()));
      }
      std::sort(crossings.begin(), crossings.end());
      if (crossings.size() % 2 != 0) ADD_FAILURE() << "odd crossing count at column " << i << "," << j;
      for (size_t k = 0; k + 1 < crossings.size(); k += 2) volume += (crossings[k + 1] - crossings[k]) * dx * dy;
    }
  }
  return volume;
}

TEST_P(GeometryPatients, TorsoIsClosedOutwardAndItsVolumeMatchesRayIntegration) {
  const GeometryConfig config = patient(GetParam());
  const TriangleMesh torso = generate_torso(config.torso);
  EXPECT_GE(torso.vertices.rows(), 1000);
  EXPECT_LE(torso.vertices.rows(), 3000);
  const TopologyReport topology = check_topology(torso);
  EXPECT_TRUE(topology.closed());
  EXPECT_TRUE(topology.consistently_oriented());
  EXPECT_NO_THROW(validate_surface(torso, "generated torso"));
  const double divergence_volume = signed_volume(torso);
  EXPECT_GT(divergence_volume, 0.0);
  // Midpoint rule on a 120 × 120 grid of a smooth body: ~0.1% quadrature error.
  EXPECT_NEAR(ray_integrated_volume(torso, 120, 120) / divergence_volume, 1.0, 5e-3);
  // Outward normals: just outside each sampled triangle is outside, just inside is inside.
  for (long t = 0; t < torso.triangles.rows(); t += 97) {
    const Eigen::Vector3d centre = (torso.vertices.row(torso.triangles(t, 0)) + torso.vertices.row(torso.triangles(t, 1)) +
                                    torso.vertices.row(torso.triangles(t, 2))).transpose() / 3.0;
    const Eigen::Vector3d n = triangle_normal(torso, t);
    EXPECT_LT(winding_number(torso, centre + 1.0 * n), 0.5) << "triangle " << t;
    EXPECT_GT(winding_number(torso, centre - 1.0 * n), 0.5) << "triangle " << t;
  }
}

TEST_P(GeometryPatients, HeartInsideTorsoAndElectrodesOnItsSurface) {
  const Geometry geometry = build_geometry(patient(GetParam()));
  for (long i = 0; i < geometry.heart.size(); ++i) {
    ASSERT_TRUE(contains(geometry.torso, geometry.heart.nodes.row(i).transpose())) << "heart node " << i;
  }
  const Electrodes& e = geometry.electrodes;
  ASSERT_EQ(e.size(), 120);
  EXPECT_EQ(std::set<std::string>(e.names.begin(), e.names.end()).size(), 120u);
  for (long k = 0; k < e.size(); ++k) {
    const Eigen::Vector3d p = e.positions.row(k).transpose();
    EXPECT_LT(closest_point(geometry.torso, p).distance, 1e-6) << e.names[static_cast<size_t>(k)];
    // The stored triangle and barycentric weights reproduce the position.
    Eigen::Vector3d rebuilt = Eigen::Vector3d::Zero();
    for (int c = 0; c < 3; ++c) {
      rebuilt += e.barycentric(k, c) * geometry.torso.vertices.row(geometry.torso.triangles(e.triangle[static_cast<size_t>(k)], c)).transpose();
    }
    EXPECT_LT((rebuilt - p).norm(), 1e-6);
  }
  // Denser in front: the anterior half of the torso (y > 0, of similar area to the back) holds more
  // than twice as many electrodes as the posterior half.
  long front = 0, back = 0;
  for (long k = 0; k < e.size(); ++k) (e.positions(k, 1) > 0.0 ? front : back) += 1;
  EXPECT_GT(front, 2 * back);
}

TEST_P(GeometryPatients, TwelveLeadObeysEinthovenAndWilson) {
  const Geometry geometry = build_geometry(patient(GetParam()));
  const TwelveLead& leads = geometry.leads12;
  ASSERT_EQ(leads.matrix.rows(), 12);
  ASSERT_EQ(leads.matrix.cols(), 120);
  const std::set<std::int32_t> precordial(leads.site_electrode.begin() + 3, leads.site_electrode.end());
  EXPECT_EQ(precordial.size(), 6u) << "V1–V6 must use six distinct electrodes";
  std::mt19937_64 rng(20261212);
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::VectorXd potentials(120);
  for (long k = 0; k < 120; ++k) potentials[k] = normal(rng);
  const Eigen::VectorXd lead = leads.matrix * potentials;
  auto at = [&](const std::string& site) {
    const auto it = std::find(leads.site_names.begin(), leads.site_names.end(), site);
    return potentials[leads.site_electrode[static_cast<size_t>(it - leads.site_names.begin())]];
  };
  const double ra = at("RA"), la = at("LA"), ll = at("LL"), wct = (ra + la + ll) / 3.0;
  EXPECT_NEAR(lead[0], la - ra, 1e-12);
  EXPECT_NEAR(lead[0] + lead[2], lead[1], 1e-12);            // Einthoven: I + III = II
  EXPECT_NEAR(lead[3] + lead[4] + lead[5], 0.0, 1e-12);      // aVR + aVL + aVF = 0
  EXPECT_NEAR(lead[5], ll - 0.5 * (ra + la), 1e-12);
  for (int v = 1; v <= 6; ++v) EXPECT_NEAR(lead[5 + v], at("V" + std::to_string(v)) - wct, 1e-12);
  // Every lead is a potential difference: adding a constant to all electrodes changes nothing.
  EXPECT_LT((leads.matrix * Eigen::VectorXd::Ones(120)).cwiseAbs().maxCoeff(), 1e-12);
}

INSTANTIATE_TEST_SUITE_P(Patients, GeometryPatients, ::testing::Values(1, 2, 3));

TEST(Geometry, SameSeedSameHeartOtherSeedOtherHeart) {
  GeometryConfig config = patient(1);
  config.heart.target_nodes = 500;
  const Heart a = generate_heart(config.heart, 7), b = generate_heart(config.heart, 7), c = generate_heart(config.heart, 8);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ((a.nodes - b.nodes).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((a.fibres - b.fibres).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(a.segment, b.segment);
  EXPECT_TRUE(a.size() != c.size() || (a.nodes - c.nodes).cwiseAbs().maxCoeff() > 0.01);
}

TEST(Geometry, SpacingGivesTheLatticeDensity) {
  GeometryConfig config = patient(1);
  config.heart.target_nodes = 0;
  config.heart.spacing_mm = 6.0;
  const Heart coarse = generate_heart(config.heart, 1);
  config.heart.spacing_mm = 3.0;
  const Heart fine = generate_heart(config.heart, 1);
  EXPECT_DOUBLE_EQ(coarse.spacing_mm, 6.0);
  // Halving h multiplies the node count by ≈ 8 (volume / h³), less the boundary layer.
  const double ratio = static_cast<double>(fine.size()) / coarse.size();
  EXPECT_GT(ratio, 6.5);
  EXPECT_LT(ratio, 9.5);
}

}  // namespace
}  // namespace cardiobo

// Import of an openCARP heart (docs/geometry.md). Reference: the generator's own heart, written as
// openCARP files (µm, tags 1/2/3, element fibres) and read back through the import path.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "cardiobo/support/error.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/io/config_reader.hpp"
#include "cardiobo/io/geometry_config.hpp"
#include "cardiobo/io/opencarp.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct ImportCase {
  GeometryConfig config;
  Heart generated;
  std::string base;
};

/// The generator's lattice mesh has a staircase boundary and, where a wall is under three spacings
/// thick, gaps between its tetrahedra; every surface-derived quantity differs from the analytic one
/// by O(h / wall). 12 k nodes (h ≈ 2.4 mm, four nodes across the LV wall) keeps that small.
ImportCase exported_heart(bool with_fibres, long nodes = 12000, const std::string& patient = "patient1") {
  ImportCase c;
  c.config = read_geometry_config(ConfigNode::load(test::source_path("configs/hearts/" + patient + ".yaml")), "");
  c.config.heart.target_nodes = nodes;
  c.generated = generate_heart(c.config.heart, c.config.seed);
  c.base = test::scratch_dir() + "/heart";
  TetMesh mesh = to_opencarp(c.generated);
  if (!with_fibres) mesh.fibres.resize(0, 3);
  write_opencarp(c.base, mesh);
  c.config.import.heart_mesh = c.base;
  return c;
}

/// The import path of `cardiobo geometry`: the openCARP files read, then the heart built from them.
Heart import_heart(const ImportCase& c) {
  return heart_from_mesh(read_opencarp(c.config.import.heart_mesh), c.config.import, c.config.heart.fibres);
}

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::min(1.0, std::abs(a.dot(b)))) * 180.0 / kPi;  // fibres are unsigned
}

TEST(HeartImport, GeneratedOpenCarpMeshImportsAsTheSameHeart) {
  const ImportCase c = exported_heart(true);
  const Heart imported = import_heart(c);
  const Heart& g = c.generated;
  ASSERT_EQ(imported.size(), g.size());
  // Coordinates pass through µm text with round-trip precision.
  EXPECT_LT((imported.nodes - g.nodes).cwiseAbs().maxCoeff(), 1e-9);

  long same_region = 0, same_segment = 0;
  std::vector<double> depth_error, fibre_error;
  for (long i = 0; i < g.size(); ++i) {
    same_region += imported.region[static_cast<size_t>(i)] == g.region[static_cast<size_t>(i)];
    same_segment += imported.segment[static_cast<size_t>(i)] == g.segment[static_cast<size_t>(i)];
    depth_error.push_back(std::abs(imported.depth[static_cast<size_t>(i)] - g.depth[static_cast<size_t>(i)]));
    fibre_error.push_back(angle_deg(imported.fibres.row(i).transpose(), g.fibres.row(i).transpose()));
  }
  const double n = static_cast<double>(g.size());
  // Regions come from element tags (majority of each element's nodes), so only nodes on a
  // region boundary can differ.
  EXPECT_GT(same_region / n, 0.97);
  // Segments also depend on the frame found by principal axes instead of the configured one.
  EXPECT_GT(same_segment / n, 0.85);
  std::sort(depth_error.begin(), depth_error.end());
  std::sort(fibre_error.begin(), fibre_error.end());
  // Depth from surface distances on a staircase lattice boundary vs the analytic ellipsoidal level.
  EXPECT_LT(depth_error[depth_error.size() / 2], 0.12);
  EXPECT_LT(depth_error[depth_error.size() * 9 / 10], 0.35);
  // Fibres averaged from elements to nodes: a few degrees where the helix turns 120° over the wall.
  EXPECT_LT(fibre_error[fibre_error.size() / 2], 12.0);
  std::printf("import vs generator at %ld nodes: regions %.3f, segments %.3f, depth median %.3f, fibre median %.1f deg\n",
              g.size(), same_region / n, same_segment / n, depth_error[depth_error.size() / 2],
              fibre_error[fibre_error.size() / 2]);
  // The frame found by principal axes is close to the configured one.
  EXPECT_GT(imported.frame.axes.col(2).dot(g.frame.axes.col(2)), std::cos(5.0 * kPi / 180.0));
  EXPECT_GT(imported.frame.axes.col(0).dot(g.frame.axes.col(0)), std::cos(15.0 * kPi / 180.0));
  for (long i = 0; i < imported.size(); ++i) ASSERT_NEAR(imported.fibres.row(i).norm(), 1.0, 1e-12);
}

TEST(HeartImport, DepthDiscrepancyShrinksWithRefinement) {
  auto median_depth_error = [](long nodes) {
    const ImportCase c = exported_heart(true, nodes);
    const Heart imported = import_heart(c);
    std::vector<double> error;
    for (long i = 0; i < imported.size(); ++i) {
      error.push_back(std::abs(imported.depth[static_cast<size_t>(i)] - c.generated.depth[static_cast<size_t>(i)]));
    }
    std::sort(error.begin(), error.end());
    return error[error.size() / 2];
  };
  const double coarse = median_depth_error(3000), fine = median_depth_error(12000);
  std::printf("median depth discrepancy: %.3f at 3 k nodes, %.3f at 12 k nodes\n", coarse, fine);
  EXPECT_LT(fine, 0.75 * coarse);
}

TEST(HeartImport, WithoutLonFibresFollowTheHelixRule) {
  const ImportCase c = exported_heart(false);
  ASSERT_FALSE(std::filesystem::exists(c.base + ".lon"));
  const Heart imported = import_heart(c);
  // Reference frame: the analytic transmural direction of the generating shape. The imported helix
  // angle, measured in that frame, must follow the rule for the imported depth; what remains is the
  // error of the least-squares depth gradient on the node cloud.
  const BiventricularShape shape(c.config.heart);
  std::vector<double> helix_error;
  for (long i = 0; i < imported.size(); ++i) {
    const Eigen::Vector3d p = c.generated.frame.to_heart(c.generated.nodes.row(i).transpose());
    const Eigen::Vector3d normal = shape.transmural_direction(p);
    const Eigen::Vector3d around = Eigen::Vector3d::UnitZ().cross(normal);
    if (around.norm() < 0.3) continue;
    const Eigen::Vector3d circumferential = around.normalized(), longitudinal = normal.cross(circumferential);
    const Eigen::Vector3d fibre = c.generated.frame.axes.transpose() * imported.fibres.row(i).transpose();
    double helix = std::atan2(fibre.dot(longitudinal), fibre.dot(circumferential)) * 180.0 / kPi;
    const double expected = 60.0 - 120.0 * imported.depth[static_cast<size_t>(i)];
    double difference = std::fmod(std::abs(helix - expected), 180.0);
    helix_error.push_back(std::min(difference, 180.0 - difference));  // fibres are unsigned
  }
  std::sort(helix_error.begin(), helix_error.end());
  std::printf("rule fibres on the imported cloud: median helix error %.1f deg\n", helix_error[helix_error.size() / 2]);
  EXPECT_LT(helix_error[helix_error.size() / 2], 10.0);
}

TEST(HeartImport, MillimetreUnitsAreHonoured) {
  ImportCase c = exported_heart(true);
  TetMesh mesh = read_opencarp(c.base);
  mesh.points *= 1e-3;
  write_opencarp(c.base, mesh);
  c.config.import.heart_units = "mm";
  const Heart imported = import_heart(c);
  EXPECT_LT((imported.nodes - c.generated.nodes).cwiseAbs().maxCoeff(), 1e-9);
}

/// At 600 nodes (h = 4.8–6.5 mm) the RV free wall (3.5–5 mm) is under a spacing thick: 8–15 elements
/// are RV-tagged, and most free-wall nodes are in none. The septum's RV side then looks through
/// the missing free wall, and its rays leave the mesh; it must still be found as RV endocardium
/// (patient2 at 600 nodes once failed with "found no RV endocardium", and patient1 and patient3
/// found an RV endocardium of only 1–3 faces, so that their septal depth was wrong).
TEST(HeartImport, SeptumFacesTheRvThroughAnUnmeshedFreeWall) {
  for (const char* patient : {"patient1", "patient2", "patient3"}) {
    SCOPED_TRACE(patient);
    const ImportCase c = exported_heart(true, 600, patient);
    Heart imported;
    try {
      imported = import_heart(c);
    } catch (const InputError& e) {
      ADD_FAILURE() << e.what();
      continue;
    }
    std::vector<double> septal_error;
    for (long i = 0; i < imported.size(); ++i) {
      if (c.generated.region[static_cast<size_t>(i)] != static_cast<std::uint8_t>(Region::Septum)) continue;
      septal_error.push_back(std::abs(imported.depth[static_cast<size_t>(i)] - c.generated.depth[static_cast<size_t>(i)]));
    }
    std::sort(septal_error.begin(), septal_error.end());
    const double median = septal_error[septal_error.size() / 2];
    std::printf("%s at %ld nodes: median septal depth difference %.3f\n", patient, imported.size(), median);
    // Septal depth runs from the LV endocardium (0) to the RV endocardium (1). With only a few RV
    // endocardial faces it was 0.36–0.40; with the septum's RV side found, 0.24–0.29.
    EXPECT_LT(median, 0.32);
  }
}

TEST(HeartImport, NoRvEndocardiumSaysWhatTheMeshLacks) {
  // The same coarse mesh with the septum tagged as LV: no face of an RV or septal element faces
  // the RV cavity, and the error says why and what to do.
  ImportCase c = exported_heart(true, 600, "patient2");
  c.config.import.lv_tags = {1, 3};
  c.config.import.septum_tags = {};
  try {
    import_heart(c);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("heart.elem: found no RV endocardium on the mesh boundary: no boundary face of its"), std::string::npos)
        << message;
    EXPECT_NE(message.find("thinner than about two mesh spacings"), std::string::npos) << message;
    EXPECT_NE(message.find("import.septum_tags"), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  }
}

TEST(HeartImport, AMeshWithoutVolumeIsRefusedByName) {
  // All nodes at one point, or on one line: no element has volume, so no normal, ray or depth is
  // defined (this crashed inside the parallel face classification before).
  const ImportCase c = exported_heart(true, 600);
  TetMesh mesh = read_opencarp(c.base);
  for (const char* shape : {"coincident", "collinear"}) {
    SCOPED_TRACE(shape);
    TetMesh flat = mesh;
    for (long i = 0; i < flat.points.rows(); ++i) {
      const double s = std::string(shape) == "collinear" ? static_cast<double>(i) : 0.0;
      flat.points.row(i) << 1000.0 + 10.0 * s, 2000.0 + 20.0 * s, 3000.0 + 30.0 * s;
    }
    try {
      heart_from_mesh(flat, c.config.import, c.config.heart.fibres);
      FAIL() << "expected InputError";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("heart.pts: the mesh has no volume: all " + std::to_string(mesh.tets.rows()) +
                                           " elements are flat"),
                std::string::npos)
          << e.what();
    }
  }
}

TEST(HeartImport, UnknownTagAndMissingElementsAreNamed) {
  ImportCase c = exported_heart(true);
  c.config.import.septum_tags = {9};
  try {
    import_heart(c);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("heart.elem: element tag 3"), std::string::npos) << e.what();
  }
  std::filesystem::remove(c.base + ".elem");
  std::filesystem::remove(c.base + ".lon");
  c.config.import.septum_tags = {3};
  try {
    import_heart(c);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("heart.elem: required"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cardiobo

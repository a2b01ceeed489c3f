#pragma once
/// @file geometry/geometry.hpp
/// @brief Patient heart–torso geometry (docs/geometry.md): the biventricular node cloud with
///        fibres, transmural depth, regions and AHA-17 + RV segments; the torso surface; the
///        120 electrodes and the 12-lead derivation. Generated from a config or built from
///        imported meshes (read by io/geometry_imports.hpp). The heart file: io/geometry_file.hpp.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "cardiobo/geometry/geometry_config.hpp"
#include "cardiobo/geometry/surface.hpp"
#include "cardiobo/geometry/tet_mesh.hpp"
#include "cardiobo/support/types.hpp"

namespace cardiobo {

/// @brief Region labels stored per node.
enum class Region : std::uint8_t { LV = 0, RV = 1, Septum = 2 };

/// @brief Number of segment labels: AHA 1–17 on the LV (septum included), 18 = RV free wall.
constexpr int kSegmentCount = 18;

/// @brief The heart's own frame: z the LV long axis pointing from apex to base, x from the LV
///        axis towards the RV (septal centre), y = z × x. Columns of @p axes are x, y, z in torso
///        coordinates; @p origin is the LV spheroid centre (generated) or the axis point level
///        with the base centre (imported).
struct HeartFrame {
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  /// @brief +1 when heart-frame +y points anteriorly in the torso, −1 otherwise (AHA naming).
  double anterior_sign = 1.0;
  /// @brief Torso → heart-frame coordinates.
  Eigen::Vector3d to_heart(const Eigen::Vector3d& torso_point) const { return axes.transpose() * (torso_point - origin); }
  /// @brief Heart-frame → torso coordinates.
  Eigen::Vector3d to_torso(const Eigen::Vector3d& heart_point) const { return origin + axes * heart_point; }
};

/// @brief The myocardium as a cloud of nodes with per-node anatomy.
struct Heart {
  Points nodes;                        ///< N×3, torso frame, mm
  Points fibres;                       ///< N×3 unit fibre directions
  std::vector<double> depth;           ///< transmural depth: 0 endocardium … 1 epicardium (septum: LV → RV side)
  std::vector<std::uint8_t> region;    ///< Region per node
  std::vector<std::uint8_t> segment;   ///< 1–17 AHA, 18 RV
  Tetrahedra tets;                     ///< M×4 elements (imported, or the generator's lattice cells); may be empty
  double spacing_mm = 0.0;             ///< lattice spacing (generated) or median nearest-neighbour distance (imported)
  HeartFrame frame;
  double cavity_apex_height_mm = 0.0;  ///< heart-frame z of the LV cavity's tip (segment 17 lies below it)
  double base_height_mm = 0.0;         ///< heart-frame z of the base plane
  long size() const { return static_cast<long>(nodes.rows()); }
};

/// @brief Body-surface electrodes, each tied to the torso triangle it lies on.
struct Electrodes {
  std::vector<std::string> names;   ///< "A01".. anterior, "P01".. posterior, "RA", "LA", "LL"
  Points positions;                 ///< L×3 on the torso surface, mm
  std::vector<std::int32_t> triangle;  ///< torso triangle holding each electrode
  Points barycentric;               ///< L×3 weights of that triangle's vertices
  std::vector<std::int32_t> vertex; ///< nearest torso vertex
  long size() const { return static_cast<long>(positions.rows()); }
};

/// @brief The standard 12-lead ECG as a linear map of the L electrode potentials.
struct TwelveLead {
  std::vector<std::string> lead_names;   ///< I, II, III, aVR, aVL, aVF, V1…V6
  MatrixRM matrix;                       ///< 12×L; lead = matrix · potentials
  std::vector<std::string> site_names;   ///< RA, LA, LL, V1…V6
  std::vector<std::int32_t> site_electrode;  ///< electrode index used for each site
};

/// @brief One patient's complete geometry.
struct Geometry {
  std::string name;
  Heart heart;
  TriangleMesh torso;
  Electrodes electrodes;
  TwelveLead leads12;
};

/// @brief The frame a placement describes: z = −apex_direction, x towards the patient's right
///        (−x in RAS is left, so +x RAS) made orthogonal, turned by roll_deg about z.
HeartFrame frame_from_placement(const HeartPlacement& placement);

/// @brief The analytic biventricular shape of a HeartConfig, in the heart frame.
class BiventricularShape {
 public:
  explicit BiventricularShape(const HeartConfig& config);
  /// @brief LV-family level: the s ∈ ℝ for which p lies on the spheroid interpolated between endo (0) and epi (1).
  double lv_level(const Eigen::Vector3d& p) const;
  /// @brief RV-family level, likewise between the RV inner (0) and outer (1) ellipsoids.
  double rv_level(const Eigen::Vector3d& p) const;
  /// @brief True inside the myocardium (either wall, below the base plane).
  bool in_myocardium(const Eigen::Vector3d& p) const;
  /// @brief True inside the LV or RV blood pool.
  bool in_cavity(const Eigen::Vector3d& p) const;
  /// @brief Region of a myocardial point.
  Region region(const Eigen::Vector3d& p) const;
  /// @brief Transmural depth in [0, 1] of a myocardial point.
  double depth(const Eigen::Vector3d& p) const;
  /// @brief Unit transmural direction (endo → epi) at a myocardial point.
  Eigen::Vector3d transmural_direction(const Eigen::Vector3d& p) const;
  /// @brief Heart-frame bounding box of the myocardium: (min, max).
  std::pair<Eigen::Vector3d, Eigen::Vector3d> bounding_box() const;
  /// @brief z of the LV cavity tip.
  double cavity_apex_height() const { return -config_.lv.endo_half_length_mm; }
  double base_height() const { return config_.base_height_mm; }

 private:
  HeartConfig config_;
};

/// @brief Fibre by the helix rule: f = cos α e_c + sin α e_l with α linear in depth from
///        helix_endo to helix_epi, e_c = ẑ × n / |ẑ × n| circumferential, e_l = n × e_c
///        longitudinal (apex → base), n the transmural direction; all in the heart frame.
Eigen::Vector3d rule_based_fibre(const Eigen::Vector3d& transmural, double depth, const FibreRule& rule);

/// @brief Labels AHA-17 + RV segments from heart-frame coordinates: 18 for RV nodes; 17 below the
///        cavity tip; basal/mid/apical thirds between the tip and the base; in the basal and mid
///        rings the septal arc between the two RV insertions (the angular extent of the ring's
///        septal nodes) is split into segments 2|3 (8|9) and the free wall into four; in the
///        apical ring 90° sectors centred on the septum (14). @p heart_frame_nodes are N×3.
std::vector<std::uint8_t> assign_segments(const Points& heart_frame_nodes, const std::vector<std::uint8_t>& region,
                                          double cavity_apex_height, double base_height, double anterior_sign);

/// @brief Generates the heart of @p config: a jittered lattice (the spacing whose node count comes
///        closest to the target, aiming at 0.5%; or the given spacing) clipped to the myocardium,
///        deterministic for a seed.
Heart generate_heart(const HeartConfig& config, std::uint64_t seed);

/// @brief Builds the node cloud from a tetrahedral mesh read from the openCARP files that
///        @p config.heart_mesh names, in @p config.heart_units, with regions by @p config's element
///        tags (see docs/geometry.md for the rules used for frame, depth and fibres when they are
///        not given). InputError naming the .elem file for a mesh without tetrahedra or an
///        unknown tag.
Heart heart_from_mesh(const TetMesh& mesh, const ImportConfig& config, const FibreRule& rule);

/// @brief The heart as an openCARP mesh in µm: its tetrahedra tagged 1 LV, 2 RV, 3 septum by the
///        majority region of their nodes, fibres the normalised sign-aligned mean of their nodes'.
///        InputError when the heart has no tetrahedra.
TetMesh to_opencarp(const Heart& heart);

/// @brief A closed, outward superellipsoidal torso (icosphere mapped radially).
TriangleMesh generate_torso(const TorsoConfig& config);

/// @brief Places the Dalhousie-style electrode grid and the limb electrodes on @p torso; heights
///        in @p config are relative to @p heart_centre (the centroid of the heart nodes).
Electrodes place_electrodes(const TriangleMesh& torso, const ElectrodeConfig& config, const Eigen::Vector3d& heart_centre);

/// @brief Attaches given electrode positions to the torso (nearest surface point), checking they
///        lie on it within @p tolerance_mm; InputError naming @p source and the electrode otherwise.
Electrodes attach_electrodes(const TriangleMesh& torso, const std::vector<std::string>& names, const Points& positions,
                             double tolerance_mm, const std::string& source);

/// @brief Mason–Likar 12-lead derivation: sites from the electrode names RA/LA/LL/V1…V6 when
///        present, else the nearest electrodes to the anatomical sites on @p torso, placed at
///        heights relative to @p heart_centre (the centroid of the heart nodes).
TwelveLead derive_twelve_lead(const TriangleMesh& torso, const Electrodes& electrodes,
                              const Eigen::Vector3d& heart_centre, const ElectrodeConfig& config);

/// @brief The meshes and tables that a config's import section names, as read from their files
///        (read_geometry_imports, io/geometry_imports.hpp); empty where the part is generated.
struct GeometryImports {
  std::optional<TetMesh> heart_mesh;         ///< import.heart_mesh
  std::optional<TriangleMesh> torso;         ///< import.torso_surface
  std::optional<ElectrodeTable> electrodes;  ///< import.electrodes_csv
};

/// @brief Everything `cardiobo geometry` does: generate each part, or build it from @p imports
///        where the config's import section names a file, and check that the parts fit together
///        (a closed, outward torso holding the heart; at least 9 electrodes). Error when the
///        config names a file whose contents @p imports lacks.
Geometry build_geometry(const GeometryConfig& config, const GeometryImports& imports = {});

/// @brief Lines describing a geometry (node count, spacing, regions, segments, torso, electrodes).
std::vector<std::string> describe(const Geometry& geometry);

}  // namespace cardiobo

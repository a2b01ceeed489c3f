#pragma once
/// @file geometry/geometry_config.hpp
/// @brief The typed configuration of `cardiobo geometry` (configs/hearts/*.yaml), with the
///        defaults of patient1. Lengths in mm, angles in degrees, torso frame RAS
///        (x to the patient's right, y anterior, z superior), origin at the torso centre.
///        Read from YAML by io/geometry_config.hpp.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace cardiobo {

/// @brief The left ventricle: a prolate-spheroidal shell about the long axis (heart-frame z).
struct LvShape {
  double endo_radius_mm = 25.0;        ///< cavity equatorial semi-axis
  double endo_half_length_mm = 65.0;   ///< cavity semi-axis along the long axis
  double wall_mm = 10.0;               ///< free-wall thickness at the equator
  double apex_wall_mm = 10.0;          ///< wall thickness at the apex
};

/// @brief The right ventricle: an ellipsoidal shell beside the LV on the septal side (+x heart
///        frame); its cavity is the part of its inner ellipsoid outside the LV epicardium.
struct RvShape {
  double septal_offset_mm = 18.0;        ///< cavity centre's distance from the LV axis, along +x
  double centre_height_mm = 5.0;         ///< cavity centre's height above the LV centre
  double endo_half_width_mm = 35.0;      ///< inner semi-axis along x (towards the free wall)
  double endo_half_depth_mm = 28.0;      ///< inner semi-axis along y
  double endo_half_length_mm = 55.0;     ///< inner semi-axis along the long axis
  double wall_mm = 4.0;                  ///< free-wall thickness
};

/// @brief Rule-based fibres: helix angle linear in transmural depth (Streeter 1969).
struct FibreRule {
  double helix_endo_deg = 60.0;
  double helix_epi_deg = -60.0;
};

/// @brief Where the heart sits in the torso.
struct HeartPlacement {
  std::array<double, 3> centre_mm{-25.0, 35.0, 60.0};       ///< LV spheroid centre, torso frame
  std::array<double, 3> apex_direction{-0.55, 0.5, -0.67};  ///< base→apex, torso frame (left-anterior-inferior)
  double roll_deg = 30.0;  ///< turn of the septum about the long axis from facing the patient's right
};

/// @brief The biventricular heart node cloud.
struct HeartConfig {
  long long target_nodes = 1500;  ///< wanted node count (the spacing aims at 0.5%); 0 when spacing_mm is given
  double spacing_mm = 0.0;        ///< lattice spacing h instead of a node count; 0 when nodes is given
  double jitter = 0.15;           ///< lattice jitter, fraction of h (uniform in [−jitter, jitter]·h)
  double base_height_mm = 15.0;   ///< base plane above the LV centre
  LvShape lv;
  RvShape rv;
  FibreRule fibres;
  HeartPlacement placement;
};

/// @brief A superellipsoidal torso: |x/a|^p + |y/b|^p ≤ 1 in the transverse plane (b the front or
///        back half-depth), |z/c|^q along the height.
struct TorsoConfig {
  double half_width_mm = 165.0;
  double half_depth_front_mm = 110.0;
  double half_depth_back_mm = 90.0;  ///< smaller than the front: the flattened back
  double half_height_mm = 280.0;
  double squareness = 3.0;           ///< transverse exponent p (2 = ellipse, larger = boxier)
  double height_exponent = 6.0;      ///< exponent q along the height (large = cylinder-like)
  int subdivisions = 4;              ///< icosphere levels: 3 → 642, 4 → 2562 vertices
};

/// @brief 120-lead layout (Dalhousie style): a dense anterior grid, a sparser posterior grid and
///        three limb electrodes at Mason–Likar sites, from which the 12-lead ECG is derived.
struct ElectrodeConfig {
  int anterior_rows = 7;       ///< 7 × 12 anterior + 3 × 11 posterior + RA, LA, LL = 120
  int anterior_columns = 12;   ///< from −80° (right) to +80° (left) about the torso axis
  int posterior_rows = 3;
  int posterior_columns = 11;  ///< from 110° to 250°
  double band_bottom_mm = -150.0;  ///< lowest row, relative to the height of the heart nodes' centroid
  double band_top_mm = 110.0;      ///< highest row, relative to the height of the heart nodes' centroid
  double precordial_height_mm = 0.0;  ///< V4–V6 level relative to the heart centroid (V1–V2 are 25 mm higher)
};

/// @brief Real meshes brought by the user; the generator's shape keys are then unused.
struct ImportConfig {
  std::string heart_mesh;       ///< openCARP base name (<base>.pts [.elem .lon]); empty: generate
  std::string heart_units = "um";  ///< units of the .pts: um (openCARP's) or mm
  std::vector<std::int32_t> lv_tags{1};   ///< element tags of the LV free wall
  std::vector<std::int32_t> rv_tags{2};   ///< element tags of the RV free wall
  std::vector<std::int32_t> septum_tags{3};
  std::string torso_surface;    ///< .obj/.ply/.vtk; empty: generate
  std::string electrodes_csv;   ///< name,x,y,z in mm; empty: generate
};

/// @brief Everything `cardiobo geometry` needs.
struct GeometryConfig {
  std::uint64_t seed = 1;
  std::string name = "patient1";
  HeartConfig heart;
  TorsoConfig torso;
  ElectrodeConfig electrodes;
  ImportConfig import;
};

}  // namespace cardiobo

#include "cardiobo/io/geometry_config.hpp"

#include <yaml-cpp/yaml.h>

#include "io/yaml_number.hpp"

#include <cstdio>
#include <filesystem>

#include "cardiobo/support/error.hpp"

namespace cardiobo {

namespace {

std::string resolve_path(const std::string& path, const std::string& base_folder) {
  if (path.empty() || base_folder.empty() || std::filesystem::path(path).is_absolute()) return path;
  return (std::filesystem::path(base_folder) / path).lexically_normal().string();
}

std::vector<std::int32_t> to_tags(const std::vector<long long>& values) {
  return std::vector<std::int32_t>(values.begin(), values.end());
}

std::vector<long long> from_tags(const std::vector<std::int32_t>& values) {
  return std::vector<long long>(values.begin(), values.end());
}

void read_heart(ConfigNode node, HeartConfig& heart) {
  const bool has_nodes = node.has("nodes");
  const bool has_spacing = node.has("spacing_mm");
  if (has_nodes && has_spacing) node.fail("spacing_mm", "contradicts heart.nodes: give a node count or a spacing, not both");
  heart.target_nodes = node.integer("nodes", heart.target_nodes, 50, 20'000'000);
  heart.spacing_mm = node.number("spacing_mm", 0.0, 0.05, 50.0);
  if (has_spacing) heart.target_nodes = 0;
  heart.jitter = node.number("jitter", heart.jitter, 0.0, 0.3);
  heart.base_height_mm = node.number("base_height_mm", heart.base_height_mm, -100.0, 100.0);

  ConfigNode lv = node.child("lv");
  heart.lv.endo_radius_mm = lv.number("endo_radius_mm", heart.lv.endo_radius_mm, 1.0, 200.0);
  heart.lv.endo_half_length_mm = lv.number("endo_half_length_mm", heart.lv.endo_half_length_mm, 1.0, 300.0);
  heart.lv.wall_mm = lv.number("wall_mm", heart.lv.wall_mm, 0.5, 100.0);
  heart.lv.apex_wall_mm = lv.number("apex_wall_mm", heart.lv.apex_wall_mm, 0.5, 100.0);
  lv.reject_unknown_keys();
  if (heart.base_height_mm >= heart.lv.endo_half_length_mm) {
    node.fail("base_height_mm", "the base plane must cut the LV cavity (below heart.lv.endo_half_length_mm = " +
                                    std::to_string(heart.lv.endo_half_length_mm) + ")");
  }
  if (heart.base_height_mm <= -0.5 * heart.lv.endo_half_length_mm) {
    node.fail("base_height_mm", "the base plane leaves less than a quarter of the LV cavity (it must lie above −½ "
                                "heart.lv.endo_half_length_mm)");
  }

  ConfigNode rv = node.child("rv");
  heart.rv.septal_offset_mm = rv.number("septal_offset_mm", heart.rv.septal_offset_mm, 0.0, 200.0);
  heart.rv.centre_height_mm = rv.number("centre_height_mm", heart.rv.centre_height_mm, -200.0, 200.0);
  heart.rv.endo_half_width_mm = rv.number("endo_half_width_mm", heart.rv.endo_half_width_mm, 1.0, 200.0);
  heart.rv.endo_half_depth_mm = rv.number("endo_half_depth_mm", heart.rv.endo_half_depth_mm, 1.0, 200.0);
  heart.rv.endo_half_length_mm = rv.number("endo_half_length_mm", heart.rv.endo_half_length_mm, 1.0, 300.0);
  heart.rv.wall_mm = rv.number("wall_mm", heart.rv.wall_mm, 0.5, 50.0);
  const double lv_epi_radius = heart.lv.endo_radius_mm + heart.lv.wall_mm;
  if (heart.rv.septal_offset_mm + heart.rv.endo_half_width_mm <= lv_epi_radius + 1.0) {
    rv.fail("endo_half_width_mm", "the RV cavity lies inside the LV wall (septal_offset_mm + endo_half_width_mm must "
                                  "exceed the LV epicardial radius by at least 1 mm)");
  }
  if (heart.rv.septal_offset_mm - heart.rv.endo_half_width_mm >= heart.lv.endo_radius_mm) {
    rv.fail("septal_offset_mm", "the RV does not reach the septum (septal_offset_mm − endo_half_width_mm must be "
                                "below the LV cavity radius)");
  }
  rv.reject_unknown_keys();

  ConfigNode fibres = node.child("fibres");
  heart.fibres.helix_endo_deg = fibres.number("helix_endo_deg", heart.fibres.helix_endo_deg, -90.0, 90.0);
  heart.fibres.helix_epi_deg = fibres.number("helix_epi_deg", heart.fibres.helix_epi_deg, -90.0, 90.0);
  fibres.reject_unknown_keys();

  ConfigNode placement = node.child("placement");
  heart.placement.centre_mm = placement.vector3("centre_mm", heart.placement.centre_mm, -2000.0, 2000.0);
  heart.placement.apex_direction = placement.vector3("apex_direction", heart.placement.apex_direction, -1.0e3, 1.0e3);
  const auto& d = heart.placement.apex_direction;
  if (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < 1e-12) placement.fail("apex_direction", "must not be the zero vector");
  heart.placement.roll_deg = placement.number("roll_deg", heart.placement.roll_deg, -180.0, 180.0);
  placement.reject_unknown_keys();
  node.reject_unknown_keys();
}

void read_torso(ConfigNode node, TorsoConfig& torso) {
  torso.half_width_mm = node.number("half_width_mm", torso.half_width_mm, 20.0, 1000.0);
  torso.half_depth_front_mm = node.number("half_depth_front_mm", torso.half_depth_front_mm, 20.0, 1000.0);
  torso.half_depth_back_mm = node.number("half_depth_back_mm", torso.half_depth_back_mm, 20.0, 1000.0);
  torso.half_height_mm = node.number("half_height_mm", torso.half_height_mm, 20.0, 2000.0);
  torso.squareness = node.number("squareness", torso.squareness, 2.0, 10.0);
  torso.height_exponent = node.number("height_exponent", torso.height_exponent, 2.0, 20.0);
  torso.subdivisions = static_cast<int>(node.integer("subdivisions", torso.subdivisions, 2, 6));
  node.reject_unknown_keys();
}

void read_electrodes(ConfigNode node, ElectrodeConfig& electrodes) {
  electrodes.anterior_rows = static_cast<int>(node.integer("anterior_rows", electrodes.anterior_rows, 2, 64));
  electrodes.anterior_columns = static_cast<int>(node.integer("anterior_columns", electrodes.anterior_columns, 2, 64));
  electrodes.posterior_rows = static_cast<int>(node.integer("posterior_rows", electrodes.posterior_rows, 1, 64));
  electrodes.posterior_columns =
      static_cast<int>(node.integer("posterior_columns", electrodes.posterior_columns, 1, 64));
  electrodes.band_bottom_mm = node.number("band_bottom_mm", electrodes.band_bottom_mm, -1000.0, 1000.0);
  electrodes.band_top_mm = node.number("band_top_mm", electrodes.band_top_mm, -1000.0, 1000.0);
  if (electrodes.band_top_mm <= electrodes.band_bottom_mm + 10.0) {
    node.fail("band_top_mm", "must lie more than 10 mm above electrodes.band_bottom_mm");
  }
  electrodes.precordial_height_mm =
      node.number("precordial_height_mm", electrodes.precordial_height_mm, -300.0, 300.0);
  node.reject_unknown_keys();
}

void read_import(ConfigNode node, ImportConfig& import, const std::string& config_folder) {
  // Paths in a config file are relative to that file; paths typed on the command line to the
  // working folder.
  auto folder = [&](const std::string& key) { return node.from_command_line(key) ? std::string() : config_folder; };
  import.heart_mesh = resolve_path(node.text("heart_mesh", ""), folder("heart_mesh"));
  import.heart_units = node.text("heart_units", import.heart_units, {"um", "mm"});
  import.lv_tags = to_tags(node.integers("lv_tags", from_tags(import.lv_tags), -2147483647, 2147483647));
  import.rv_tags = to_tags(node.integers("rv_tags", from_tags(import.rv_tags), -2147483647, 2147483647));
  import.septum_tags = to_tags(node.integers("septum_tags", from_tags(import.septum_tags), -2147483647, 2147483647));
  import.torso_surface = resolve_path(node.text("torso_surface", ""), folder("torso_surface"));
  import.electrodes_csv = resolve_path(node.text("electrodes_csv", ""), folder("electrodes_csv"));
  node.reject_unknown_keys();
}

}  // namespace

GeometryConfig read_geometry_config(ConfigNode root, const std::string& base_folder) {
  GeometryConfig config;
  config.seed = static_cast<std::uint64_t>(root.integer("seed", static_cast<long long>(config.seed), 0,
                                                        9'007'199'254'740'991LL));
  config.name = root.text("name", config.name);
  if (config.name.empty()) root.fail("name", "must not be empty");
  read_heart(root.child("heart"), config.heart);
  read_torso(root.child("torso"), config.torso);
  read_electrodes(root.child("electrodes"), config.electrodes);
  read_import(root.child("import"), config.import, base_folder);
  root.reject_unknown_keys();
  return config;
}

namespace {

YAML::Node sequence(const std::array<double, 3>& values) {
  YAML::Node node(YAML::NodeType::Sequence);
  for (double v : values) node.push_back(yaml_number(v));
  node.SetStyle(YAML::EmitterStyle::Flow);
  return node;
}

YAML::Node tag_sequence(const std::vector<std::int32_t>& values) {
  YAML::Node node(YAML::NodeType::Sequence);
  for (auto v : values) node.push_back(v);
  node.SetStyle(YAML::EmitterStyle::Flow);
  return node;
}

}  // namespace

std::string to_yaml(const GeometryConfig& config) {
  YAML::Node root;
  root["seed"] = config.seed;
  root["name"] = config.name;
  YAML::Node heart = root["heart"];
  if (config.heart.target_nodes > 0) {
    heart["nodes"] = config.heart.target_nodes;
  } else {
    heart["spacing_mm"] = yaml_number(config.heart.spacing_mm);
  }
  heart["jitter"] = yaml_number(config.heart.jitter);
  heart["base_height_mm"] = yaml_number(config.heart.base_height_mm);
  heart["lv"]["endo_radius_mm"] = yaml_number(config.heart.lv.endo_radius_mm);
  heart["lv"]["endo_half_length_mm"] = yaml_number(config.heart.lv.endo_half_length_mm);
  heart["lv"]["wall_mm"] = yaml_number(config.heart.lv.wall_mm);
  heart["lv"]["apex_wall_mm"] = yaml_number(config.heart.lv.apex_wall_mm);
  heart["rv"]["septal_offset_mm"] = yaml_number(config.heart.rv.septal_offset_mm);
  heart["rv"]["centre_height_mm"] = yaml_number(config.heart.rv.centre_height_mm);
  heart["rv"]["endo_half_width_mm"] = yaml_number(config.heart.rv.endo_half_width_mm);
  heart["rv"]["endo_half_depth_mm"] = yaml_number(config.heart.rv.endo_half_depth_mm);
  heart["rv"]["endo_half_length_mm"] = yaml_number(config.heart.rv.endo_half_length_mm);
  heart["rv"]["wall_mm"] = yaml_number(config.heart.rv.wall_mm);
  heart["fibres"]["helix_endo_deg"] = yaml_number(config.heart.fibres.helix_endo_deg);
  heart["fibres"]["helix_epi_deg"] = yaml_number(config.heart.fibres.helix_epi_deg);
  heart["placement"]["centre_mm"] = sequence(config.heart.placement.centre_mm);
  heart["placement"]["apex_direction"] = sequence(config.heart.placement.apex_direction);
  heart["placement"]["roll_deg"] = yaml_number(config.heart.placement.roll_deg);
  YAML::Node torso = root["torso"];
  torso["half_width_mm"] = yaml_number(config.torso.half_width_mm);
  torso["half_depth_front_mm"] = yaml_number(config.torso.half_depth_front_mm);
  torso["half_depth_back_mm"] = yaml_number(config.torso.half_depth_back_mm);
  torso["half_height_mm"] = yaml_number(config.torso.half_height_mm);
  torso["squareness"] = yaml_number(config.torso.squareness);
  torso["height_exponent"] = yaml_number(config.torso.height_exponent);
  torso["subdivisions"] = config.torso.subdivisions;
  YAML::Node electrodes = root["electrodes"];
  electrodes["anterior_rows"] = config.electrodes.anterior_rows;
  electrodes["anterior_columns"] = config.electrodes.anterior_columns;
  electrodes["posterior_rows"] = config.electrodes.posterior_rows;
  electrodes["posterior_columns"] = config.electrodes.posterior_columns;
  electrodes["band_bottom_mm"] = yaml_number(config.electrodes.band_bottom_mm);
  electrodes["band_top_mm"] = yaml_number(config.electrodes.band_top_mm);
  electrodes["precordial_height_mm"] = yaml_number(config.electrodes.precordial_height_mm);
  YAML::Node import = root["import"];
  import["heart_mesh"] = config.import.heart_mesh;
  import["heart_units"] = config.import.heart_units;
  import["lv_tags"] = tag_sequence(config.import.lv_tags);
  import["rv_tags"] = tag_sequence(config.import.rv_tags);
  import["septum_tags"] = tag_sequence(config.import.septum_tags);
  import["torso_surface"] = config.import.torso_surface;
  import["electrodes_csv"] = config.import.electrodes_csv;
  YAML::Emitter out;
  out << root;
  return std::string(out.c_str()) + "\n";
}

}  // namespace cardiobo

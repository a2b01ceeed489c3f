// Config reading: every defect is a ConfigError "file:line: key.path: problem" (line 1-based)
// pointing at the right line and key; overrides apply on top and are reported as "command line";
// geometry configs read every key into the right field. References: line numbers counted in the
// hand-written YAML texts below; the shipped YAML files walked independently with yaml-cpp; the
// config itself for the to_yaml round trip (exact, since every value is a short decimal).

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <array>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <iostream>
#include <map>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "cardiobo/support/error.hpp"
#include "cardiobo/geometry/geometry_config.hpp"
#include "cardiobo/io/config_reader.hpp"
#include "cardiobo/io/geometry_config.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

std::mt19937_64 seeded_rng(std::uint64_t seed) {
  std::cout << "[ seed     ] " << seed << '\n';
  return std::mt19937_64(seed);
}

::testing::AssertionResult starts_with(const std::string& message, const std::string& prefix) {
  if (message.compare(0, prefix.size(), prefix) == 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "'" << message << "' does not start with '" << prefix << "'";
}

::testing::AssertionResult contains(const std::string& message, const std::string& part) {
  if (message.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "'" << message << "' lacks '" << part << "'";
}

GeometryConfig read_text(const std::string& yaml, const std::vector<ConfigOverride>& overrides = {},
                         const std::string& base_folder = "") {
  return read_geometry_config(ConfigNode::parse(yaml, "test.yaml", overrides), base_folder);
}

/// Every field of a GeometryConfig under the YAML key that sets it. Numbers (and number lists) as
/// doubles, which is exact for every value here (integers below 2^53).
struct Flat {
  std::map<std::string, std::vector<double>> numbers;
  std::map<std::string, std::string> texts;
  size_t size() const { return numbers.size() + texts.size(); }
  bool operator==(const Flat& other) const { return numbers == other.numbers && texts == other.texts; }
};

Flat flatten(const GeometryConfig& c) {
  Flat f;
  auto num = [&](const std::string& key, double v) { f.numbers[key] = {v}; };
  auto vec = [&](const std::string& key, const auto& values) {
    f.numbers[key] = std::vector<double>(values.begin(), values.end());
  };
  num("seed", static_cast<double>(c.seed));
  f.texts["name"] = c.name;
  num("heart.nodes", static_cast<double>(c.heart.target_nodes));
  num("heart.spacing_mm", c.heart.spacing_mm);
  num("heart.jitter", c.heart.jitter);
  num("heart.base_height_mm", c.heart.base_height_mm);
  num("heart.lv.endo_radius_mm", c.heart.lv.endo_radius_mm);
  num("heart.lv.endo_half_length_mm", c.heart.lv.endo_half_length_mm);
  num("heart.lv.wall_mm", c.heart.lv.wall_mm);
  num("heart.lv.apex_wall_mm", c.heart.lv.apex_wall_mm);
  num("heart.rv.septal_offset_mm", c.heart.rv.septal_offset_mm);
  num("heart.rv.centre_height_mm", c.heart.rv.centre_height_mm);
  num("heart.rv.endo_half_width_mm", c.heart.rv.endo_half_width_mm);
  num("heart.rv.endo_half_depth_mm", c.heart.rv.endo_half_depth_mm);
  num("heart.rv.endo_half_length_mm", c.heart.rv.endo_half_length_mm);
  num("heart.rv.wall_mm", c.heart.rv.wall_mm);
  num("heart.fibres.helix_endo_deg", c.heart.fibres.helix_endo_deg);
  num("heart.fibres.helix_epi_deg", c.heart.fibres.helix_epi_deg);
  vec("heart.placement.centre_mm", c.heart.placement.centre_mm);
  vec("heart.placement.apex_direction", c.heart.placement.apex_direction);
  num("heart.placement.roll_deg", c.heart.placement.roll_deg);
  num("torso.half_width_mm", c.torso.half_width_mm);
  num("torso.half_depth_front_mm", c.torso.half_depth_front_mm);
  num("torso.half_depth_back_mm", c.torso.half_depth_back_mm);
  num("torso.half_height_mm", c.torso.half_height_mm);
  num("torso.squareness", c.torso.squareness);
  num("torso.height_exponent", c.torso.height_exponent);
  num("torso.subdivisions", c.torso.subdivisions);
  num("electrodes.anterior_rows", c.electrodes.anterior_rows);
  num("electrodes.anterior_columns", c.electrodes.anterior_columns);
  num("electrodes.posterior_rows", c.electrodes.posterior_rows);
  num("electrodes.posterior_columns", c.electrodes.posterior_columns);
  num("electrodes.band_bottom_mm", c.electrodes.band_bottom_mm);
  num("electrodes.band_top_mm", c.electrodes.band_top_mm);
  num("electrodes.precordial_height_mm", c.electrodes.precordial_height_mm);
  f.texts["import.heart_mesh"] = c.import.heart_mesh;
  f.texts["import.heart_units"] = c.import.heart_units;
  vec("import.lv_tags", c.import.lv_tags);
  vec("import.rv_tags", c.import.rv_tags);
  vec("import.septum_tags", c.import.septum_tags);
  f.texts["import.torso_surface"] = c.import.torso_surface;
  f.texts["import.electrodes_csv"] = c.import.electrodes_csv;
  return f;
}

// The number of fields of GeometryConfig and its parts (2 + 4 + 4 + 6 + 2 + 3 + 7 + 7 + 7): a
// field added to the structs without a line in flatten() fails here rather than silently.
constexpr size_t kGeometryFields = 42;

::testing::AssertionResult same_config(const GeometryConfig& expected, const GeometryConfig& actual) {
  const Flat a = flatten(expected);
  const Flat b = flatten(actual);
  std::ostringstream diff;
  for (const auto& [key, v] : a.numbers) {
    if (b.numbers.at(key) != v) {
      diff << " " << key << ":";
      for (double x : b.numbers.at(key)) diff << " " << std::setprecision(17) << x;
      diff << " vs";
      for (double x : v) diff << " " << std::setprecision(17) << x;
    }
  }
  for (const auto& [key, v] : a.texts) {
    if (b.texts.at(key) != v) diff << " " << key << ": '" << b.texts.at(key) << "' vs '" << v << "'";
  }
  if (diff.str().empty()) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "configs differ:" << diff.str();
}

/// Walks a YAML mapping independently of ConfigNode and checks that each leaf it sets landed in
/// the field flatten() files under that key.
void expect_leaves_read(const YAML::Node& node, const std::string& prefix, const Flat& flat, const std::string& file) {
  for (auto it = node.begin(); it != node.end(); ++it) {
    const std::string key = prefix.empty() ? it->first.as<std::string>() : prefix + "." + it->first.as<std::string>();
    const YAML::Node value = it->second;
    if (value.IsMap()) {
      expect_leaves_read(value, key, flat, file);
    } else if (flat.texts.count(key)) {
      EXPECT_EQ(flat.texts.at(key), value.as<std::string>()) << file << ": " << key;
    } else if (flat.numbers.count(key)) {
      std::vector<double> expected;
      if (value.IsSequence()) {
        for (const auto& item : value) expected.push_back(item.as<double>());
      } else {
        expected.push_back(value.as<double>());
      }
      EXPECT_EQ(flat.numbers.at(key), expected) << file << ": " << key;
    } else {
      ADD_FAILURE() << file << ": " << key << " has no field in GeometryConfig";
    }
  }
}

// ---- error messages: file, line, key, problem -------------------------------------------------

TEST(ConfigErrors, MisspeltKeyNamesLineAndFullKeyPath) {
  const std::string yaml =
      "name: patient9\n"   // 1
      "heart:\n"           // 2
      "  lv:\n"            // 3
      "    wal_mm: 9\n"    // 4
      "  jitter: 0.1\n";   // 5
  const std::string message = test::message_of<ConfigError>([&] { read_text(yaml); });
  EXPECT_TRUE(starts_with(message, "test.yaml:4: heart.lv.wal_mm: unknown key"));
  EXPECT_TRUE(contains(message, "wall_mm")) << "the known keys should be listed";

  const std::string top = test::message_of<ConfigError>([&] { read_text("seed: 3\nname: x\n\ntorsoo:\n  half_width_mm: 150\n"); });
  EXPECT_TRUE(starts_with(top, "test.yaml:4: torsoo: unknown key"));
  const std::string deep =
      test::message_of<ConfigError>([&] { read_text("heart:\n  placement:\n    centre_mm: [0, 0, 0]\n    rol_deg: 5\n"); });
  EXPECT_TRUE(starts_with(deep, "test.yaml:4: heart.placement.rol_deg: unknown key"));
  const std::string import = test::message_of<ConfigError>([&] { read_text("import:\n  heart_units: mm\n  heartmesh: h\n"); });
  EXPECT_TRUE(starts_with(import, "test.yaml:3: import.heartmesh: unknown key"));
}

TEST(ConfigErrors, WrongTypeNamesLineKeyAndExpectedType) {
  const std::string nodes = test::message_of<ConfigError>([&] { read_text("name: x\nheart:\n  nodes: many\n"); });
  EXPECT_TRUE(starts_with(nodes, "test.yaml:3: heart.nodes: expected an integer"));
  EXPECT_TRUE(contains(nodes, "many"));
  const std::string fractional = test::message_of<ConfigError>([&] { read_text("heart:\n  nodes: 1500.5\n"); });
  EXPECT_TRUE(starts_with(fractional, "test.yaml:2: heart.nodes: expected an integer"));
  const std::string number = test::message_of<ConfigError>([&] { read_text("\ntorso:\n  squareness: boxy\n"); });
  EXPECT_TRUE(starts_with(number, "test.yaml:3: torso.squareness: expected a number"));
  const std::string mapping = test::message_of<ConfigError>([&] { read_text("seed: 1\nheart: 12\n"); });
  EXPECT_TRUE(starts_with(mapping, "test.yaml:2: heart: expected a mapping"));
  const std::string list = test::message_of<ConfigError>([&] { read_text("heart:\n  placement:\n    centre_mm: 5\n"); });
  EXPECT_TRUE(starts_with(list, "test.yaml:3: heart.placement.centre_mm: expected a list of three numbers"));
  const std::string units = test::message_of<ConfigError>([&] { read_text("import:\n  heart_units: cm\n"); });
  EXPECT_TRUE(starts_with(units, "test.yaml:2: import.heart_units: 'cm' is not one of: um, mm"));
  const std::string seed = test::message_of<ConfigError>([&] { read_text("seed: [1, 2]\n"); });
  EXPECT_TRUE(starts_with(seed, "test.yaml:1: seed: expected an integer"));
}

TEST(ConfigErrors, OutOfRangeValuesNameTheRange) {
  const std::string jitter = test::message_of<ConfigError>([&] { read_text("heart:\n  jitter: 0.5\n"); });
  EXPECT_TRUE(starts_with(jitter, "test.yaml:2: heart.jitter: 0.5 is out of range [0, 0.3]"));
  const std::string nodes = test::message_of<ConfigError>([&] { read_text("heart:\n  nodes: 10\n"); });
  EXPECT_TRUE(starts_with(nodes, "test.yaml:2: heart.nodes: 10 is out of range [50, 20000000]"));
  const std::string subdivisions = test::message_of<ConfigError>([&] { read_text("torso:\n  half_width_mm: 150\n  subdivisions: 9\n"); });
  EXPECT_TRUE(starts_with(subdivisions, "test.yaml:3: torso.subdivisions: 9 is out of range [2, 6]"));
  const std::string element = test::message_of<ConfigError>([&] { read_text("heart:\n  placement:\n    centre_mm: [0, 2500, 0]\n"); });
  EXPECT_TRUE(starts_with(element, "test.yaml:3: heart.placement.centre_mm: element 1 = 2500 is out of range [-2000, 2000]"));
  const std::string infinite = test::message_of<ConfigError>([&] { read_text("heart:\n  base_height_mm: .inf\n"); });
  EXPECT_TRUE(starts_with(infinite, "test.yaml:2: heart.base_height_mm: must be finite"));
  // The ends of a range are inside it.
  EXPECT_EQ(read_text("heart:\n  jitter: 0.3\n").heart.jitter, 0.3);
  EXPECT_EQ(read_text("heart:\n  jitter: 0\n").heart.jitter, 0.0);
}

TEST(ConfigErrors, MalformedYamlGivesTheLine) {
  const std::regex with_line("^test\\.yaml:([0-9]+): malformed YAML");
  struct Case {
    std::string text;
    int first_line;  // the reported line lies between where the defect starts and where a parser must notice it
    int last_line;
  };
  const std::vector<Case> cases{
      {"name: x\nheart:\n  placement:\n    centre_mm: [1, 2, 3\n  nodes: 1500\n", 4, 6},
      {"name: x\nheart: {nodes: 1500\n", 2, 3},
      {"name: x\nseed: 1\n  jitter: 0.1\n", 3, 3},
      {"name: x\nheart:\n  lv: [1, 2]]\n  jitter: 0.1\n", 3, 3},
      {"seed: 1\nheart:\n  - 1\n  nodes: 2\n", 3, 4},
  };
  for (const auto& c : cases) {
    const std::string message = test::message_of<ConfigError>([&] { ConfigNode::parse(c.text, "test.yaml"); });
    std::smatch match;
    ASSERT_TRUE(std::regex_search(message, match, with_line)) << "'" << message << "' for\n" << c.text;
    const int line = std::stoi(match[1]);
    EXPECT_GE(line, c.first_line) << message;
    EXPECT_LE(line, c.last_line) << message;
  }
  const std::string not_mapping = test::message_of<ConfigError>([&] { ConfigNode::parse("- 1\n- 2\n", "test.yaml"); });
  EXPECT_TRUE(starts_with(not_mapping, "test.yaml:1: the config must be a mapping"));
}

TEST(ConfigErrors, AliasesOfAliasesAreCheckedOnceAndNonScalarKeysNamed) {
  // Twenty levels of seven aliases each: walked as a tree, 7^20 maps (the duplicate-key check
  // took 95 s at ten levels); each anchored map is checked once, and the config then reads as
  // any other (here: an unknown top-level key, named).
  std::string bomb = "a0: &a0 {x: 1, y: 2}\n";
  for (int level = 1; level <= 20; ++level) {
    const std::string below = "*a" + std::to_string(level - 1);
    bomb += "a" + std::to_string(level) + ": &a" + std::to_string(level) + " {";
    for (int k = 0; k < 7; ++k) bomb += std::string(k ? ", " : "") + "k" + std::to_string(k) + ": " + below;
    bomb += "}\n";
  }
  EXPECT_NO_THROW(ConfigNode::parse(bomb, "bomb.yaml"));
  const std::string read = test::message_of<ConfigError>([&] { read_text(bomb); });
  EXPECT_TRUE(starts_with(read, "test.yaml:1: a0: unknown key")) << read;

  const std::string key = test::message_of<ConfigError>([&] { ConfigNode::parse("heart:\n  ? [a, b]\n  : 1\n", "test.yaml"); });
  EXPECT_TRUE(starts_with(key, "test.yaml:2: heart: a key must be a plain name, not a sequence")) << key;
}

TEST(ConfigGeometry, NodesAndSpacingTogetherNameSpacing) {
  const std::string message = test::message_of<ConfigError>([&] { read_text("name: x\nheart:\n  nodes: 1500\n  spacing_mm: 2\n"); });
  EXPECT_TRUE(starts_with(message, "test.yaml:4: heart.spacing_mm: "));
  EXPECT_TRUE(contains(message, "heart.nodes"));
  const GeometryConfig spacing = read_text("heart:\n  spacing_mm: 2.5\n");
  EXPECT_EQ(spacing.heart.spacing_mm, 2.5);
  EXPECT_EQ(spacing.heart.target_nodes, 0);
  const GeometryConfig nodes = read_text("heart:\n  nodes: 3000\n");
  EXPECT_EQ(nodes.heart.target_nodes, 3000);
  EXPECT_EQ(nodes.heart.spacing_mm, 0.0);
}

TEST(ConfigGeometry, BasePlaneMustCutTheLvCavity) {
  // Default LV cavity half length is 65 mm: 65 is at the tip, 70 beyond it.
  for (const char* height : {"65", "70"}) {
    const std::string message = test::message_of<ConfigError>([&] { read_text(std::string("heart:\n  base_height_mm: ") + height + "\n"); });
    EXPECT_TRUE(starts_with(message, "test.yaml:2: heart.base_height_mm: ")) << height;
    EXPECT_TRUE(contains(message, "endo_half_length_mm")) << height;
  }
  const std::string shorter =
      test::message_of<ConfigError>([&] { read_text("heart:\n  base_height_mm: 30\n  lv:\n    endo_half_length_mm: 28\n"); });
  EXPECT_TRUE(starts_with(shorter, "test.yaml:2: heart.base_height_mm: "));
  const std::string too_low = test::message_of<ConfigError>([&] { read_text("heart:\n  base_height_mm: -40\n"); });
  EXPECT_TRUE(starts_with(too_low, "test.yaml:2: heart.base_height_mm: "));
  EXPECT_EQ(read_text("heart:\n  base_height_mm: 60\n").heart.base_height_mm, 60.0);
}

TEST(ConfigGeometry, InconsistentRvAndElectrodeBandAreRejected) {
  const std::string inside = test::message_of<ConfigError>([&] { read_text("heart:\n  rv:\n    endo_half_width_mm: 10\n"); });
  EXPECT_TRUE(starts_with(inside, "test.yaml:3: heart.rv.endo_half_width_mm: "));
  const std::string band =
      test::message_of<ConfigError>([&] { read_text("electrodes:\n  band_bottom_mm: 0\n  band_top_mm: 5\n"); });
  EXPECT_TRUE(starts_with(band, "test.yaml:3: electrodes.band_top_mm: "));
  const std::string name = test::message_of<ConfigError>([&] { read_text("name: ''\n"); });
  EXPECT_TRUE(starts_with(name, "test.yaml:1: name: must not be empty"));
}

// ---- overrides -----------------------------------------------------------------------------------

TEST(ConfigOverrides, ParseOverrideSplitsAtTheFirstEquals) {
  const ConfigOverride simple = parse_override("heart.nodes=2500");
  EXPECT_EQ(simple.key, "heart.nodes");
  EXPECT_EQ(simple.value, "2500");
  const ConfigOverride list = parse_override("heart.placement.centre_mm=[1, 2, 3]");
  EXPECT_EQ(list.key, "heart.placement.centre_mm");
  EXPECT_EQ(list.value, "[1, 2, 3]");
  const ConfigOverride equals = parse_override("name=a=b");
  EXPECT_EQ(equals.key, "name");
  EXPECT_EQ(equals.value, "a=b");
  for (const char* bad : {"novalue", "=3", "a..b=1", ".a=1", "a.=1", "a.b=", ""}) {
    const std::string message = test::message_of<ConfigError>([&] { parse_override(bad); });
    EXPECT_TRUE(starts_with(message, "command line: ")) << "'" << bad << "': " << message;
    EXPECT_TRUE(contains(message, bad)) << "'" << bad << "'";
  }
}

TEST(ConfigOverrides, ReplaceValuesAndCreateMissingMappings) {
  const std::string yaml =
      "name: patient1\n"
      "heart:\n"
      "  nodes: 1500\n"
      "  lv:\n"
      "    wall_mm: 10\n";
  const GeometryConfig config = read_text(yaml, {parse_override("heart.lv.wall_mm=12.5"),
                                                 parse_override("heart.fibres.helix_endo_deg=45"),
                                                 parse_override("torso.half_width_mm=150"),
                                                 parse_override("heart.placement.centre_mm=[1.5, -2, 3]"),
                                                 parse_override("name=override"),
                                                 parse_override("heart.nodes=2000"),
                                                 parse_override("heart.nodes=2500")});
  EXPECT_EQ(config.heart.lv.wall_mm, 12.5);
  EXPECT_EQ(config.heart.fibres.helix_endo_deg, 45.0);
  EXPECT_EQ(config.heart.fibres.helix_epi_deg, -60.0);  // untouched default next to the created key
  EXPECT_EQ(config.torso.half_width_mm, 150.0);
  EXPECT_EQ(config.heart.placement.centre_mm, (std::array<double, 3>{1.5, -2.0, 3.0}));
  EXPECT_EQ(config.name, "override");
  EXPECT_EQ(config.heart.target_nodes, 2500) << "the last override of a key wins";

  // The CLI's --spacing: null out the node count, then give a spacing.
  const GeometryConfig spacing = read_text(yaml, {{"heart.nodes", "~"}, {"heart.spacing_mm", "1.25"}});
  EXPECT_EQ(spacing.heart.target_nodes, 0);
  EXPECT_EQ(spacing.heart.spacing_mm, 1.25);

  // Deeper than anything in the text, checked through ConfigNode directly.
  ConfigNode root = ConfigNode::parse("a: 1\n", "inline", {parse_override("b.c.d=5")});
  EXPECT_EQ(root.integer("a", 0, 0, 10), 1);
  ConfigNode c = root.child("b").child("c");
  EXPECT_EQ(c.integer("d", 0, 0, 10), 5);
  EXPECT_EQ(c.path(), "b.c");
}

TEST(ConfigOverrides, ErrorsInOverriddenValuesSayCommandLine) {
  const std::string yaml = "name: patient1\nheart:\n  nodes: 1500\n  lv:\n    wall_mm: 10\n";
  const std::string type = test::message_of<ConfigError>([&] { read_text(yaml, {parse_override("heart.nodes=many")}); });
  EXPECT_TRUE(starts_with(type, "command line: heart.nodes: expected an integer"));
  const std::string range = test::message_of<ConfigError>([&] { read_text(yaml, {parse_override("heart.lv.wall_mm=500")}); });
  EXPECT_TRUE(starts_with(range, "command line: heart.lv.wall_mm: 500 is out of range"));
  const std::string created = test::message_of<ConfigError>([&] { read_text(yaml, {parse_override("torso.squareness=1")}); });
  EXPECT_TRUE(starts_with(created, "command line: torso.squareness: 1 is out of range"));
  const std::string unknown = test::message_of<ConfigError>([&] { read_text(yaml, {parse_override("heart.lv.wal_mm=9")}); });
  EXPECT_TRUE(starts_with(unknown, "command line: heart.lv.wal_mm: unknown key"));
  const std::string through_scalar = test::message_of<ConfigError>([&] { read_text(yaml, {parse_override("name.first=x")}); });
  EXPECT_TRUE(starts_with(through_scalar, "command line: name.first: "));
  const std::string invalid = test::message_of<ConfigError>([&] { read_text(yaml, {parse_override("heart.nodes=[1, 2")}); });
  EXPECT_TRUE(starts_with(invalid, "command line: heart.nodes: "));
  // A key the override did not touch still reports its line in the file.
  const std::string untouched =
      test::message_of<ConfigError>([&] { read_text("name: p\nheart:\n  jitter: 0.9\n", {parse_override("heart.nodes=2000")}); });
  EXPECT_TRUE(starts_with(untouched, "test.yaml:3: heart.jitter: 0.9 is out of range"));
}

// ---- typed accessors -----------------------------------------------------------------------------

TEST(ConfigNodeAccess, Vector3NeedsExactlyThreeNumbers) {
  ConfigNode node = ConfigNode::parse("two: [1, 2]\nfour: [1, 2, 3, 4]\nthree: [0.5, -7, 1e3]\nword: [1, x, 3]\n",
                                      "inline.yaml");
  EXPECT_TRUE(starts_with(test::message_of<ConfigError>([&] { node.vector3("two", {0, 0, 0}, -1e6, 1e6); }),
                          "inline.yaml:1: two: expected a list of three numbers"));
  EXPECT_TRUE(starts_with(test::message_of<ConfigError>([&] { node.vector3("four", {0, 0, 0}, -1e6, 1e6); }),
                          "inline.yaml:2: four: expected a list of three numbers"));
  EXPECT_EQ(node.vector3("three", {0, 0, 0}, -1e6, 1e6), (std::array<double, 3>{0.5, -7.0, 1000.0}));
  EXPECT_TRUE(starts_with(test::message_of<ConfigError>([&] { node.vector3("word", {0, 0, 0}, -1e6, 1e6); }),
                          "inline.yaml:4: word: element 1 is not a number"));
  EXPECT_EQ(node.vector3("absent", {4, 5, 6}, -1e6, 1e6), (std::array<double, 3>{4, 5, 6}));
}

TEST(ConfigNodeAccess, IntegersAcceptAScalarOrAList) {
  ConfigNode node = ConfigNode::parse("one: 7\nmany: [3, -1, 12]\nempty: []\nbad: [1, 2.5]\nhigh: [1, 99]\nmap: {a: 1}\n",
                                      "inline.yaml");
  EXPECT_EQ(node.integers("one", {}, -100, 100), (std::vector<long long>{7}));
  EXPECT_EQ(node.integers("many", {}, -100, 100), (std::vector<long long>{3, -1, 12}));
  EXPECT_EQ(node.integers("empty", {5}, -100, 100), (std::vector<long long>{}));
  EXPECT_EQ(node.integers("absent", {5, 6}, -100, 100), (std::vector<long long>{5, 6}));
  EXPECT_TRUE(starts_with(test::message_of<ConfigError>([&] { node.integers("bad", {}, -100, 100); }),
                          "inline.yaml:4: bad: element 1 is not an integer"));
  EXPECT_TRUE(starts_with(test::message_of<ConfigError>([&] { node.integers("high", {}, -100, 50); }),
                          "inline.yaml:5: high: element 1 = 99 is out of range [-100, 50]"));
  EXPECT_TRUE(starts_with(test::message_of<ConfigError>([&] { node.integers("map", {}, -100, 100); }),
                          "inline.yaml:6: map: expected a list of integers"));

  const GeometryConfig config = read_text("import:\n  lv_tags: 4\n  rv_tags: [5, 6]\n  septum_tags: []\n");
  EXPECT_EQ(config.import.lv_tags, (std::vector<std::int32_t>{4}));
  EXPECT_EQ(config.import.rv_tags, (std::vector<std::int32_t>{5, 6}));
  EXPECT_EQ(config.import.septum_tags, (std::vector<std::int32_t>{}));
}

TEST(ConfigNodeAccess, FlagsTextsAndDefaults) {
  ConfigNode node = ConfigNode::parse("on: true\noff: false\nmaybe: perhaps\nname: µm heart\nnothing:\n",
                                      "inline.yaml");
  EXPECT_TRUE(node.flag("on", false));
  EXPECT_FALSE(node.flag("off", true));
  EXPECT_TRUE(node.flag("absent", true));
  EXPECT_TRUE(starts_with(test::message_of<ConfigError>([&] { node.flag("maybe", false); }), "inline.yaml:3: maybe: expected true or false"));
  EXPECT_EQ(node.text("name", ""), "µm heart");
  EXPECT_FALSE(node.has("nothing")) << "a key without a value counts as absent";
  EXPECT_EQ(node.number("nothing", 2.5, 0, 10), 2.5);
  EXPECT_TRUE(node.has("name"));
  EXPECT_FALSE(node.has("absent"));
  EXPECT_NO_THROW(node.reject_unknown_keys());
  ConfigNode partial = ConfigNode::parse("a: 1\nb: 2\n", "inline.yaml");
  partial.integer("a", 0, 0, 9);
  EXPECT_TRUE(starts_with(test::message_of<ConfigError>([&] { partial.reject_unknown_keys(); }), "inline.yaml:2: b: unknown key"));
}

TEST(ConfigNodeAccess, LoadOfAMissingFileNamesIt) {
  const std::string dir = test::scratch_dir();
  const std::string path = dir + "/no_such_config.yaml";
  const std::string message = test::message_of<ConfigError>([&] { ConfigNode::load(path); });
  EXPECT_TRUE(starts_with(message, path + ": ")) << message;
  // And a file that exists is named in its messages.
  const std::string real = dir + "/real.yaml";
  {
    std::ofstream out(real);
    out << "# a comment\nheart:\n  nodes: lots\n";
  }
  const std::string typed = test::message_of<ConfigError>([&] { read_geometry_config(ConfigNode::load(real), ""); });
  EXPECT_TRUE(starts_with(typed, real + ":3: heart.nodes: expected an integer"));
}

// ---- geometry configs ----------------------------------------------------------------------------

std::vector<std::string> shipped_configs() {
  return {test::source_path("configs/hearts/patient1.yaml"), test::source_path("configs/hearts/patient2.yaml"),
          test::source_path("configs/hearts/patient3.yaml")};
}

std::string folder_of(const std::string& path) { return std::filesystem::path(path).parent_path().string(); }

// Reference: the YAML files walked with yaml-cpp, each leaf compared with the field of that key.
TEST(ConfigGeometry, ShippedConfigsReadEveryKeyAndDiffer) {
  std::vector<GeometryConfig> configs;
  for (const auto& path : shipped_configs()) {
    SCOPED_TRACE(path);
    GeometryConfig config;
    ASSERT_NO_THROW(config = read_geometry_config(ConfigNode::load(path), folder_of(path)));
    const Flat flat = flatten(config);
    ASSERT_EQ(flat.size(), kGeometryFields);
    expect_leaves_read(YAML::LoadFile(path), "", flat, path);
    EXPECT_EQ(config.name, std::filesystem::path(path).stem().string());
    EXPECT_TRUE(config.import.heart_mesh.empty());
    configs.push_back(config);
  }
  for (size_t i = 0; i < configs.size(); ++i) {
    for (size_t j = i + 1; j < configs.size(); ++j) {
      const auto& a = configs[i].heart;
      const auto& b = configs[j].heart;
      SCOPED_TRACE(configs[i].name + " vs " + configs[j].name);
      EXPECT_NE(a.lv.endo_radius_mm, b.lv.endo_radius_mm);
      EXPECT_NE(a.lv.endo_half_length_mm, b.lv.endo_half_length_mm);
      EXPECT_NE(a.lv.wall_mm, b.lv.wall_mm);
      EXPECT_NE(a.placement.centre_mm, b.placement.centre_mm);
      EXPECT_NE(a.placement.apex_direction, b.placement.apex_direction);
      EXPECT_NE(configs[i].torso.half_width_mm, configs[j].torso.half_width_mm);
      EXPECT_NE(configs[i].torso.half_depth_front_mm, configs[j].torso.half_depth_front_mm);
      EXPECT_NE(configs[i].seed, configs[j].seed);
    }
  }
  // The descriptions in the files: patient2 is larger and thicker-walled, patient3 smaller and thinner.
  ASSERT_EQ(configs.size(), 3u);
  EXPECT_GT(configs[1].heart.lv.endo_radius_mm, configs[0].heart.lv.endo_radius_mm);
  EXPECT_GT(configs[1].heart.lv.wall_mm, configs[0].heart.lv.wall_mm);
  EXPECT_LT(configs[2].heart.lv.endo_radius_mm, configs[0].heart.lv.endo_radius_mm);
  EXPECT_LT(configs[2].heart.lv.wall_mm, configs[0].heart.lv.wall_mm);
  EXPECT_GT(configs[1].torso.half_width_mm, configs[0].torso.half_width_mm);
  EXPECT_LT(configs[2].torso.half_width_mm, configs[0].torso.half_width_mm);
}

/// A config with every key given, values drawn from @p rng and written with 10 significant digits,
/// as a user would type them, within ranges that satisfy the cross-checks (RV outside the LV
/// wall and reaching the septum, base plane inside the cavity, electrode band ≥ 10 mm high).
std::string random_config_yaml(std::mt19937_64& rng, bool spacing) {
  auto u = [&](double lo, double hi) {
    std::ostringstream out;
    out << std::setprecision(10) << std::uniform_real_distribution<double>(lo, hi)(rng);
    return out.str();
  };
  auto i = [&](long long lo, long long hi) { return std::to_string(std::uniform_int_distribution<long long>(lo, hi)(rng)); };
  std::ostringstream y;
  y << "seed: " << i(0, 9'007'199'254'740'991LL) << "\n"
    << "name: random µ patient\n"
    << "heart:\n"
    << (spacing ? "  spacing_mm: " + u(0.5, 3) : "  nodes: " + i(50, 100000)) << "\n"
    << "  jitter: " << u(0, 0.3) << "\n"
    << "  base_height_mm: " << u(5, 20) << "\n"
    << "  lv: {endo_radius_mm: " << u(20, 26) << ", endo_half_length_mm: " << u(50, 70) << ", wall_mm: " << u(6, 10)
    << ", apex_wall_mm: " << u(3, 12) << "}\n"
    << "  rv: {septal_offset_mm: " << u(15, 20) << ", centre_height_mm: " << u(-10, 10)
    << ", endo_half_width_mm: " << u(30, 40) << ", endo_half_depth_mm: " << u(20, 35)
    << ", endo_half_length_mm: " << u(40, 60) << ", wall_mm: " << u(2, 6) << "}\n"
    << "  fibres: {helix_endo_deg: " << u(30, 90) << ", helix_epi_deg: " << u(-90, -30) << "}\n"
    << "  placement:\n"
    << "    centre_mm: [" << u(-50, 0) << ", " << u(0, 60) << ", " << u(30, 90) << "]\n"
    << "    apex_direction: [" << u(-1, 0) << ", " << u(0, 1) << ", " << u(-1, -0.3) << "]\n"
    << "    roll_deg: " << u(-180, 180) << "\n"
    << "torso: {half_width_mm: " << u(140, 200) << ", half_depth_front_mm: " << u(90, 130)
    << ", half_depth_back_mm: " << u(70, 110) << ", half_height_mm: " << u(250, 320) << ", squareness: " << u(2, 10)
    << ", height_exponent: " << u(2, 20) << ", subdivisions: " << i(2, 6) << "}\n"
    << "electrodes: {anterior_rows: " << i(2, 64) << ", anterior_columns: " << i(2, 64)
    << ", posterior_rows: " << i(1, 64) << ", posterior_columns: " << i(1, 64) << ", band_bottom_mm: " << u(-170, -130)
    << ", band_top_mm: " << u(90, 130) << ", precordial_height_mm: " << u(-20, 20) << "}\n"
    << "import:\n"
    << "  heart_mesh: meshes/heart\n"
    << "  heart_units: mm\n"
    << "  lv_tags: [" << i(1, 9) << ", " << i(10, 99) << "]\n"
    << "  rv_tags: " << i(-5, 5) << "\n"
    << "  septum_tags: []\n"
    << "  torso_surface: ../shared/torso.obj\n"
    << "  electrodes_csv: /abs/leads.csv\n";
  return y.str();
}

// Reference: the config read from the source text. to_yaml prints 15 significant digits, which
// reproduces every value that came from a decimal of at most 15 digits (DBL_DIG), hence equality.
TEST(ConfigGeometry, ToYamlRoundTripsEveryField) {
  std::vector<std::pair<std::string, GeometryConfig>> cases;
  for (const auto& path : shipped_configs()) cases.emplace_back(path, read_geometry_config(ConfigNode::load(path), folder_of(path)));
  auto rng = seeded_rng(90210);
  for (int k = 0; k < 6; ++k) {
    const std::string yaml = random_config_yaml(rng, k % 2 == 1);
    cases.emplace_back("random " + std::to_string(k) + ":\n" + yaml,
                       read_geometry_config(ConfigNode::parse(yaml, "random.yaml"), "/data/patients/p7"));
  }
  for (const auto& [label, config] : cases) {
    SCOPED_TRACE(label);
    const std::string yaml = to_yaml(config);
    GeometryConfig back;
    ASSERT_NO_THROW(back = read_geometry_config(ConfigNode::parse(yaml, "to_yaml"), "/elsewhere")) << yaml;
    EXPECT_TRUE(same_config(config, back)) << yaml;
    EXPECT_EQ(flatten(back).size(), kGeometryFields);
  }
}

TEST(ConfigGeometry, RelativeImportPathsResolveAgainstTheConfigFolder) {
  const std::string yaml =
      "import:\n"
      "  heart_mesh: meshes/heart\n"
      "  torso_surface: ../shared/./torso.obj\n"
      "  electrodes_csv: /abs/leads.csv\n";
  const GeometryConfig absolute_base = read_text(yaml, {}, "/data/patients/p7");
  EXPECT_EQ(absolute_base.import.heart_mesh, "/data/patients/p7/meshes/heart");
  EXPECT_EQ(absolute_base.import.torso_surface, "/data/patients/shared/torso.obj");
  EXPECT_EQ(absolute_base.import.electrodes_csv, "/abs/leads.csv");
  const GeometryConfig relative_base = read_text(yaml, {}, "configs/hearts");
  EXPECT_EQ(relative_base.import.heart_mesh, "configs/hearts/meshes/heart");
  EXPECT_EQ(relative_base.import.torso_surface, "configs/shared/torso.obj");
  const GeometryConfig no_base = read_text(yaml, {}, "");
  EXPECT_EQ(no_base.import.heart_mesh, "meshes/heart");
  EXPECT_EQ(no_base.import.electrodes_csv, "/abs/leads.csv");
  // Keys left out stay empty (generate), not the folder itself.
  const GeometryConfig generated = read_text("name: x\n", {}, "/data/patients/p7");
  EXPECT_EQ(generated.import.heart_mesh, "");
  EXPECT_EQ(generated.import.torso_surface, "");
  EXPECT_EQ(generated.import.electrodes_csv, "");
  // Through a real file: ConfigNode::load + the folder of the file.
  const std::string dir = test::scratch_dir();
  const std::string path = dir + "/patient.yaml";
  {
    std::ofstream out(path);
    out << yaml;
  }
  const GeometryConfig loaded = read_geometry_config(ConfigNode::load(path), folder_of(path));
  EXPECT_EQ(loaded.import.heart_mesh, (std::filesystem::path(dir) / "meshes/heart").lexically_normal().string());
}

}  // namespace
}  // namespace cardiobo

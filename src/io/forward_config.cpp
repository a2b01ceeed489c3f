#include "cardiobo/io/forward_config.hpp"

#include <yaml-cpp/yaml.h>

#include "io/yaml_number.hpp"

#include <cstdio>

namespace cardiobo {

ForwardConfig read_forward_config(ConfigNode root) {
  ForwardConfig config;
  config.seed = static_cast<std::uint64_t>(root.integer("seed", 1, 0, 9'007'199'254'740'991LL));

  ConfigNode meshfree = root.child("meshfree");
  auto& m = config.meshfree;
  m.support_factor = meshfree.number("support_factor", m.support_factor, 1.2, 5.0);
  m.quadrature_points = static_cast<int>(meshfree.integer("quadrature_points", m.quadrature_points, 1, 4));
  m.cell_factor = meshfree.number("cell_factor", m.cell_factor, 0.25, 2.0);
  m.domain_radius_factor = meshfree.number("domain_radius_factor", m.domain_radius_factor, 0.3, 2.0);
  meshfree.reject_unknown_keys();

  ConfigNode conductivity = root.child("conductivity");
  auto& c = config.conductivity;
  c.diffusion_longitudinal_mm2_per_ms =
      conductivity.number("diffusion_longitudinal_mm2_per_ms", c.diffusion_longitudinal_mm2_per_ms, 1e-4, 100.0);
  c.diffusion_transverse_mm2_per_ms =
      conductivity.number("diffusion_transverse_mm2_per_ms", c.diffusion_transverse_mm2_per_ms, 1e-4, 100.0);
  c.intracellular_longitudinal_S_per_m =
      conductivity.number("intracellular_longitudinal_S_per_m", c.intracellular_longitudinal_S_per_m, 1e-4, 10.0);
  c.intracellular_transverse_S_per_m =
      conductivity.number("intracellular_transverse_S_per_m", c.intracellular_transverse_S_per_m, 1e-4, 10.0);
  c.torso_S_per_m = conductivity.number("torso_S_per_m", c.torso_S_per_m, 1e-4, 10.0);
  c.calibrate = conductivity.flag("calibrate", c.calibrate);
  c.target_velocity_longitudinal_m_per_s =
      conductivity.number("target_velocity_longitudinal_m_per_s", c.target_velocity_longitudinal_m_per_s, 0.01, 10.0);
  c.target_velocity_transverse_m_per_s =
      conductivity.number("target_velocity_transverse_m_per_s", c.target_velocity_transverse_m_per_s, 0.01, 10.0);
  conductivity.reject_unknown_keys();

  ConfigNode model = root.child("model");
  auto& p = config.model;
  p.k = model.number("k", p.k, 0.1, 100.0);
  p.epsilon0 = model.number("epsilon0", p.epsilon0, 1e-6, 1.0);
  p.mu1 = model.number("mu1", p.mu1, 0.0, 10.0);
  p.mu2 = model.number("mu2", p.mu2, 1e-3, 10.0);
  p.constant_epsilon = model.text("epsilon", "variable", {"variable", "constant"}) == "constant";
  p.epsilon_constant = model.number("epsilon_constant", p.epsilon_constant, 1e-6, 1.0);
  p.ms_per_unit = model.number("ms_per_unit", p.ms_per_unit, 1e-3, 1e3);
  model.reject_unknown_keys();

  ConfigNode time = root.child("time");
  auto& t = config.time;
  t.duration_ms = time.number("duration_ms", t.duration_ms, 1.0, 1e5);
  t.dt_ms = time.number("dt_ms", t.dt_ms, 0.0, 10.0);
  t.safety = time.number("safety", t.safety, 0.01, 1.0);
  t.max_dt_ms = time.number("max_dt_ms", t.max_dt_ms, 1e-4, 10.0);
  t.reaction_substeps = time.integer("reaction_substeps", t.reaction_substeps, 1, 64);
  t.max_diffusion_dt_ms = time.number("max_diffusion_dt_ms", t.max_diffusion_dt_ms, 1e-4, 10.0);
  t.sample_interval_ms = time.number("sample_interval_ms", t.sample_interval_ms, 0.01, 100.0);
  t.snapshot_interval_ms = time.number("snapshot_interval_ms", t.snapshot_interval_ms, 0.0, 1e4);
  if (t.sample_interval_ms > t.duration_ms) time.fail("sample_interval_ms", "is longer than time.duration_ms");
  time.reject_unknown_keys();

  ConfigNode stimulus = root.child("stimulus");
  auto& s = config.stimulus;
  s.amplitude = stimulus.number("amplitude", s.amplitude, 0.0, 100.0);
  s.duration_ms = stimulus.number("duration_ms", s.duration_ms, 0.01, 1000.0);
  bool sites_given = false;
  for (ConfigNode& site_node : stimulus.children("sites", &sites_given)) {
    StimulusSite site;
    std::vector<long long> segments = site_node.integers("segments", {}, 1, 18);
    site.segments.assign(segments.begin(), segments.end());
    std::vector<long long> nodes = site_node.integers("nodes", {}, 0, 2'000'000'000LL);
    site.nodes.assign(nodes.begin(), nodes.end());
    if (site.segments.empty() == site.nodes.empty()) {
      site_node.fail("segments", "give either segments or nodes for a stimulus site");
    }
    site.layer = site_node.text("layer", site.layer, {"endo", "epi", "all"});
    site.radius_mm = site_node.number("radius_mm", 0.0, 0.0, 1000.0);
    site.onset_ms = site_node.number("onset_ms", 0.0, 0.0, 1e5);
    site_node.reject_unknown_keys();
    s.sites.push_back(site);
  }
  if (!sites_given) s.sites = default_stimulus_sites();
  if (s.sites.empty()) stimulus.fail("sites", "needs at least one site");
  stimulus.reject_unknown_keys();
  root.reject_unknown_keys();
  return config;
}

std::string to_yaml(const ForwardConfig& config) {
  YAML::Node root;
  root["seed"] = config.seed;
  const auto& m = config.meshfree;
  root["meshfree"]["support_factor"] = yaml_number(m.support_factor);
  root["meshfree"]["quadrature_points"] = m.quadrature_points;
  root["meshfree"]["cell_factor"] = yaml_number(m.cell_factor);
  root["meshfree"]["domain_radius_factor"] = yaml_number(m.domain_radius_factor);
  const auto& c = config.conductivity;
  root["conductivity"]["diffusion_longitudinal_mm2_per_ms"] = yaml_number(c.diffusion_longitudinal_mm2_per_ms);
  root["conductivity"]["diffusion_transverse_mm2_per_ms"] = yaml_number(c.diffusion_transverse_mm2_per_ms);
  root["conductivity"]["intracellular_longitudinal_S_per_m"] = yaml_number(c.intracellular_longitudinal_S_per_m);
  root["conductivity"]["intracellular_transverse_S_per_m"] = yaml_number(c.intracellular_transverse_S_per_m);
  root["conductivity"]["torso_S_per_m"] = yaml_number(c.torso_S_per_m);
  root["conductivity"]["calibrate"] = c.calibrate;
  root["conductivity"]["target_velocity_longitudinal_m_per_s"] = yaml_number(c.target_velocity_longitudinal_m_per_s);
  root["conductivity"]["target_velocity_transverse_m_per_s"] = yaml_number(c.target_velocity_transverse_m_per_s);
  const auto& p = config.model;
  root["model"]["k"] = yaml_number(p.k);
  root["model"]["epsilon0"] = yaml_number(p.epsilon0);
  root["model"]["mu1"] = yaml_number(p.mu1);
  root["model"]["mu2"] = yaml_number(p.mu2);
  root["model"]["epsilon"] = p.constant_epsilon ? "constant" : "variable";
  root["model"]["epsilon_constant"] = yaml_number(p.epsilon_constant);
  root["model"]["ms_per_unit"] = yaml_number(p.ms_per_unit);
  const auto& t = config.time;
  root["time"]["duration_ms"] = yaml_number(t.duration_ms);
  root["time"]["dt_ms"] = yaml_number(t.dt_ms);
  root["time"]["safety"] = yaml_number(t.safety);
  root["time"]["max_dt_ms"] = yaml_number(t.max_dt_ms);
  root["time"]["reaction_substeps"] = t.reaction_substeps;
  root["time"]["max_diffusion_dt_ms"] = yaml_number(t.max_diffusion_dt_ms);
  root["time"]["sample_interval_ms"] = yaml_number(t.sample_interval_ms);
  root["time"]["snapshot_interval_ms"] = yaml_number(t.snapshot_interval_ms);
  root["stimulus"]["amplitude"] = yaml_number(config.stimulus.amplitude);
  root["stimulus"]["duration_ms"] = yaml_number(config.stimulus.duration_ms);
  YAML::Node sites(YAML::NodeType::Sequence);
  for (const auto& site : config.stimulus.sites) {
    YAML::Node node;
    if (!site.segments.empty()) {
      for (int segment : site.segments) node["segments"].push_back(segment);
      node["segments"].SetStyle(YAML::EmitterStyle::Flow);
    } else {
      for (long id : site.nodes) node["nodes"].push_back(id);
      node["nodes"].SetStyle(YAML::EmitterStyle::Flow);
    }
    node["layer"] = site.layer;
    node["radius_mm"] = yaml_number(site.radius_mm);
    node["onset_ms"] = yaml_number(site.onset_ms);
    node.SetStyle(YAML::EmitterStyle::Flow);
    sites.push_back(node);
  }
  root["stimulus"]["sites"] = sites;
  YAML::Emitter out;
  out << root;
  return std::string(out.c_str()) + "\n";
}

}  // namespace cardiobo

// The study YAML (io/study_config.hpp; docs/study.md has every key).

#include "cardiobo/io/study_config.hpp"

#include <yaml-cpp/yaml.h>

#include <cctype>
#include <filesystem>
#include <functional>
#include <set>

#include "cardiobo/support/error.hpp"
#include "cardiobo/io/config_reader.hpp"

namespace cardiobo {

namespace {

std::string resolve(const std::string& folder, const std::string& path) {
  if (path.empty() || std::filesystem::path(path).is_absolute()) return path;
  return (std::filesystem::path(folder) / path).lexically_normal().string();
}

/// A study's or a case generator's seed: any integer a YAML reader keeps exactly (below 2^53).
std::uint64_t read_seed(ConfigNode& node) {
  return static_cast<std::uint64_t>(node.integer("seed", 1, 0, 9'007'199'254'740'991LL));
}

/// An occlusion's core θ and border zone, listed or drawn alike.
void read_infarct_levels(ConfigNode& node, CoronaryOcclusion& occlusion) {
  occlusion.theta = node.number("theta", occlusion.theta, 0.0, 1.0);
  occlusion.border_mm = node.number("border_mm", occlusion.border_mm, 0.0, 1000.0);
  occlusion.border_theta = node.number("border_theta", occlusion.border_theta, 0.0, 1.0);
}

/// The `simulation:` mapping as "a.b=value" overrides of the forward-model config, which checks
/// every key itself when it is read.
void flatten(const YAML::Node& node, const std::string& prefix, std::vector<std::string>& out) {
  if (node.IsMap()) {
    for (const auto& item : node) flatten(item.second, prefix.empty() ? item.first.as<std::string>() : prefix + "." + item.first.as<std::string>(), out);
  } else if (node.IsScalar()) {
    out.push_back(prefix + "=" + node.Scalar());
  } else {
    throw ConfigError("simulation." + prefix + ": a number, flag or text expected");
  }
}

/// Names become folder and HDF5 group names.
void require_plain_name(ConfigNode& node, const std::string& key, const std::string& name) {
  for (char c : name) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.')) {
      node.fail(key, "'" + name + "': use letters, digits, '-', '_' and '.' only");
    }
  }
}

StudyMethod read_method(ConfigNode& node) {
  StudyMethod method;
  method.name = node.text("name", "");
  if (method.name.empty()) node.fail("name", "missing");
  require_plain_name(node, "name", method.name);
  const std::string kind = node.text("kind", "", study_method_kind_names());
  if (kind.empty()) node.fail("kind", "missing (bo-vae, fs or fh)");
  method.kind = *parse_study_method_kind(kind);
  if (method.kind == StudyMethodKind::BoVae) {
    method.acquisition = parse_acquisition_kind(node.text("acquisition", "ei-post1", {"ei", "ei-iso", "ei-post1", "ei-postK"}));
    method.budget = node.integer("budget", 105, 1, 1'000'000);
    method.initial_points = node.integer("initial", 0, 0, 1'000'000);
    method.vae = node.text("vae", "default");
    // BOBYQA's first 2p + 1 points of the 18 segments (AHA 17 + RV) come before any model step.
    method.refine_budget = node.integer("refine", 0, 0, 1'000'000);
    method.composite = node.text("model", "scalar", {"scalar", "composite"}) == "composite";
    method.gp_refit_every = node.integer("gp_refit_every", method.gp_refit_every, 1, 1'000'000);
    method.gp_random_starts = node.integer("gp_random_starts", method.gp_random_starts, 0, 1000);
    method.gp_noise_min = node.number("gp_noise_min", method.gp_noise_min, 1e-12, 0.05);
    method.posterior_temperature = node.number("posterior_temperature", method.posterior_temperature, 1e-3, 1e9);
    method.decoding.binary = node.text("theta_decoding", "mean", {"mean", "binary"}) == "binary";
    method.decoding.threshold = node.number("binary_threshold", method.decoding.threshold, 0.01, 0.99);
    if (method.decoding.binary && method.composite) {
      node.fail("theta_decoding", "binary is for the scalar model (model: composite decodes the mean)");
    }
    const bool bumps = node.text("refine_basis", "segments", {"segments", "bumps"}) == "bumps";
    method.refine_bumps = bumps ? node.integer("refine_bumps", 24, 2, 10'000) : 0;
    if (!bumps && node.has("refine_bumps")) node.fail("refine_bumps", "is for refine_basis: bumps");
    const long design = bumps ? 2 * method.refine_bumps + 1 : 37;
    if (method.refine_budget > 0 && method.refine_budget < design) {
      node.fail("refine", bumps ? "is below the refinement's initial design of " + std::to_string(design) +
                                      " evaluations (2 × refine_bumps + 1)"
                                : "is below the refinement's initial design of 37 evaluations (2 × 18 segments + 1)");
    }
    if (method.refine_budget == 0 && bumps) node.fail("refine_basis", "needs refine: R, the refinement's budget");
  } else if (method.kind == StudyMethodKind::Segments) {
    SegmentSearchOptions& fs = method.segments;
    fs.budget = node.integer("budget", fs.budget, 1, 10'000'000);
    fs.initial_step = node.number("initial_step", fs.initial_step, 1e-3, 0.175);
    fs.x_tolerance = node.number("x_tolerance", fs.x_tolerance, 0.0, 0.1);
    fs.f_tolerance = node.number("f_tolerance", fs.f_tolerance, 0.0, 0.1);
    method.budget = fs.budget;
  } else {
    HierarchySearchOptions& fh = method.hierarchy;
    fh.budget = node.integer("budget", fh.budget, 2, 10'000'000);
    fh.evaluations_per_partition = node.integer("per_partition", fh.evaluations_per_partition, 2, 10'000);
    fh.max_active = node.integer("max_active", fh.max_active, 2, 64);
    fh.initial_partitions = node.integer("initial_partitions", fh.initial_partitions, 1, 64);
    if (fh.initial_partitions > fh.max_active) node.fail("initial_partitions", "is above max_active");
    fh.min_partition_nodes = node.integer("min_partition_nodes", fh.min_partition_nodes, 1, 1'000'000);
    fh.homogeneous_margin = node.number("margin", fh.homogeneous_margin, 0.0, 0.49);
    fh.stop_at_infarct = node.flag("stop_at_infarct", fh.stop_at_infarct);
    method.budget = fh.budget;
  }
  node.reject_unknown_keys();
  return method;
}

}  // namespace

StudyConfig read_study_config(const std::string& path) {
  ConfigNode root = ConfigNode::load(path);
  const std::string folder = std::filesystem::path(path).parent_path().string();
  StudyConfig study;
  study.source = path;
  study.name = root.text("name", std::filesystem::path(path).stem().string());
  study.snr_db = root.number("snr_db", study.snr_db, -20.0, 200.0);
  study.seed = read_seed(root);
  study.batch_size = root.integer("batch", study.batch_size, 1, 1024);
  study.max_fields_per_run = root.integer("max_fields_per_run", 0, 0, 1'000'000);

  if (root.has("simulation")) {
    root.child("simulation");  // its keys are checked by the forward-model config that reads them
    try {
      flatten(YAML::LoadFile(path)["simulation"], "", study.simulation_set);
    } catch (const ConfigError& error) {
      throw ConfigError(path + ": " + error.what());
    }
  }

  std::set<std::string> heart_names;
  bool present = false;
  for (ConfigNode& node : root.children("hearts", &present)) {
    StudyHeart heart;
    heart.name = node.text("name", "");
    if (heart.name.empty()) node.fail("name", "missing");
    require_plain_name(node, "name", heart.name);
    if (!heart_names.insert(heart.name).second) node.fail("name", "'" + heart.name + "' appears twice");
    heart.heart_file = resolve(folder, node.text("heart", ""));
    if (heart.heart_file.empty()) node.fail("heart", "missing (a prepared heart file)");
    const std::string vae = resolve(folder, node.text("vae", ""));
    if (!vae.empty()) heart.vaes.emplace_back("default", vae);
    for (ConfigNode& extra : node.children("vaes")) {
      const std::string name = extra.text("name", "");
      if (name.empty() || name == "default") extra.fail("name", "missing or 'default' (that is the heart's `vae`)");
      heart.vaes.emplace_back(name, resolve(folder, extra.text("file", "")));
      extra.reject_unknown_keys();
    }
    heart.measure_on = resolve(folder, node.text("measure_on", ""));
    node.reject_unknown_keys();
    study.hearts.push_back(heart);
  }
  if (!present || study.hearts.empty()) root.fail("hearts", "missing: a study needs at least one heart");

  ConfigNode cases = root.child("cases");
  std::set<std::string> case_ids;
  for (ConfigNode& node : cases.children("list")) {
    StudyCase study_case;
    study_case.heart = node.text("heart", "");
    if (!heart_names.count(study_case.heart)) node.fail("heart", "'" + study_case.heart + "' is not one of the study's hearts");
    for (long long s : node.integers("segments", {}, 1, 18)) study_case.segments.push_back(static_cast<int>(s));
    study_case.theta_file = resolve(folder, node.text("theta", ""));
    if (node.has("territory")) {
      ConfigNode territory = node.child("territory");
      CoronaryOcclusion o;
      o.artery = parse_coronary_artery(territory.text("artery", "lad", {"lad", "lcx", "rca"}), "territory.artery");
      o.position = territory.number("position", o.position, 0.0, 0.999);
      o.transmural = territory.flag("transmural", o.transmural);
      read_infarct_levels(territory, o);
      territory.reject_unknown_keys();
      study_case.occlusion = o;
    }
    const int kinds = !study_case.segments.empty() + !study_case.theta_file.empty() + study_case.occlusion.has_value();
    if (kinds > 1) node.fail(study_case.occlusion ? "territory" : "theta", "a case is one of segments, theta or territory");
    if (kinds == 0) node.fail("segments", "missing (AHA segments 1–17, 18 = RV; or theta: a θ file; or territory:)");
    study_case.id = node.text("id", study_case.heart + "-c" + std::to_string(study.cases.size() + 1));
    require_plain_name(node, "id", study_case.id);
    if (!case_ids.insert(study_case.id).second) node.fail("id", "'" + study_case.id + "' appears twice");
    node.reject_unknown_keys();
    study.cases.push_back(study_case);
  }
  ConfigNode generate = cases.child("generate");
  CaseGenerator& g = study.generator;
  g.per_heart = generate.integer("per_heart", 0, 0, 10'000);
  g.min_fraction = generate.number("min_fraction", g.min_fraction, 0.0, 1.0);
  g.max_fraction = generate.number("max_fraction", g.max_fraction, 0.0, 1.0);
  if (g.max_fraction < g.min_fraction) generate.fail("max_fraction", "is below min_fraction");
  g.max_segments = generate.integer("max_segments", g.max_segments, 1, 18);
  g.seed = read_seed(generate);
  generate.reject_unknown_keys();
  ConfigNode blobs = cases.child("blobs");
  BlobGenerator& b = study.blobs;
  b.per_heart = blobs.integer("per_heart", 0, 0, 10'000);
  b.min_fraction = blobs.number("min_fraction", b.min_fraction, 0.0, 1.0);
  b.max_fraction = blobs.number("max_fraction", b.max_fraction, 0.0, 1.0);
  if (b.max_fraction < b.min_fraction) blobs.fail("max_fraction", "is below min_fraction");
  if (b.per_heart > 0 && !(b.min_fraction > 0.0 && b.max_fraction < 1.0)) {
    blobs.fail("min_fraction", "and max_fraction: 0 < min_fraction ≤ max_fraction < 1");
  }
  b.compactness = blobs.number("compactness", b.compactness, 0.0, 1.0);
  b.theta = blobs.number("theta", b.theta, 0.0, 1.0);
  b.seed = read_seed(blobs);
  blobs.reject_unknown_keys();
  ConfigNode territories = cases.child("territories");
  TerritoryGenerator& t = study.territories;
  t.per_heart = territories.integer("per_heart", 0, 0, 10'000);
  t.min_position = territories.number("min_position", t.min_position, 0.0, 0.999);
  t.max_position = territories.number("max_position", t.max_position, 0.0, 0.999);
  if (t.max_position < t.min_position) territories.fail("max_position", "is below min_position");
  t.transmural_fraction = territories.number("transmural_fraction", t.transmural_fraction, 0.0, 1.0);
  read_infarct_levels(territories, t.infarct);
  t.seed = read_seed(territories);
  territories.reject_unknown_keys();
  cases.reject_unknown_keys();
  if (study.cases.empty() && g.per_heart == 0 && b.per_heart == 0 && t.per_heart == 0) {
    root.fail("cases", "missing: list cases, or generate segments, blobs or territories");
  }

  std::set<std::string> method_names;
  for (ConfigNode& node : root.children("methods", &present)) {
    StudyMethod method = read_method(node);
    if (!method_names.insert(method.name).second) node.fail("name", "'" + method.name + "' appears twice");
    if (method.kind == StudyMethodKind::BoVae) {
      for (const StudyHeart& heart : study.hearts) {
        bool found = false;
        for (const auto& [name, file] : heart.vaes) found = found || name == method.vae;
        if (!found) node.fail("vae", "heart '" + heart.name + "' has no VAE named '" + method.vae + "'");
      }
    }
    study.methods.push_back(method);
  }
  if (study.methods.empty()) root.fail("methods", "missing: a study needs at least one method");
  study.reference_method = root.text("reference", study.methods.front().name);
  if (!method_names.count(study.reference_method)) {
    root.fail("reference", "'" + study.reference_method + "' is not one of the study's methods");
  }
  root.reject_unknown_keys();
  return study;
}

}  // namespace cardiobo

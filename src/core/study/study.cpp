// The study model (study.hpp): segment fractions, the segments' adjacency and the seeded case
// generator.

#include "cardiobo/study/study.hpp"

#include <algorithm>
#include <set>
#include <sstream>
#include <utility>

#include "cardiobo/support/counter_rng.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/geometry/infarct.hpp"
#include "cardiobo/geometry/kdtree.hpp"
#include "cardiobo/inference/metrics.hpp"
#include "cardiobo/learning/dataset.hpp"

namespace cardiobo {

namespace {

/// Each kind with its name, in the enum's order.
constexpr std::pair<StudyMethodKind, const char*> kMethodKinds[] = {
    {StudyMethodKind::BoVae, "bo-vae"}, {StudyMethodKind::Segments, "fs"}, {StudyMethodKind::Hierarchy, "fh"}};

}  // namespace

std::string to_string(StudyMethodKind kind) {
  for (const auto& [known, name] : kMethodKinds) {
    if (known == kind) return name;
  }
  return "?";
}

std::optional<StudyMethodKind> parse_study_method_kind(const std::string& text) {
  for (const auto& [kind, name] : kMethodKinds) {
    if (text == name) return kind;
  }
  return std::nullopt;
}

std::vector<std::string> study_method_kind_names() {
  std::vector<std::string> names;
  for (const auto& [kind, name] : kMethodKinds) names.emplace_back(name);
  return names;
}

void require_same_method(const std::string& where, const StudyRun& run, const StudyMethod& method) {
  const std::string now = study_method_options(method);
  if (run.options != now) {
    throw InputError(where + ": @options: ran as \"" + run.options + "\", the study now says \"" + now +
                     "\"; delete the run (or name the method anew) to run it again");
  }
}

std::vector<bool> truth_infarct_mask(const Eigen::VectorXd& truth) {
  std::vector<bool> mask(static_cast<size_t>(truth.size()));
  for (long i = 0; i < truth.size(); ++i) mask[static_cast<size_t>(i)] = truth(i) >= kTruthInfarctThreshold;
  return mask;
}

Eigen::VectorXd run_infarct_probability(const StudyRun& run) {
  if (run.uncertainty) return run.uncertainty->infarct_probability;
  // A latent search's P is its posterior; a certain 0/1 in its place would mix two kinds of P.
  if (run.kind == to_string(StudyMethodKind::BoVae)) return {};
  if (!run.metrics || run.report.best_theta.size() != run.truth.size()) return {};
  return (run.report.best_theta.array() >= run.metrics->estimate_threshold).cast<double>().matrix();
}

double segment_fraction(const Heart& heart, const std::vector<int>& segments) {
  if (heart.size() == 0) return 0.0;
  const std::set<int> chosen(segments.begin(), segments.end());
  long count = 0;
  for (std::uint8_t s : heart.segment) count += chosen.count(s) ? 1 : 0;
  return static_cast<double>(count) / static_cast<double>(heart.size());
}

std::vector<std::vector<int>> segment_adjacency(const Heart& heart) {
  std::vector<std::set<int>> neighbours(kSegmentCount + 1);
  const KdTree tree(heart.nodes);
  const double radius = 1.5 * heart.spacing_mm;
  for (long i = 0; i < heart.size(); ++i) {
    const int a = heart.segment[static_cast<size_t>(i)];
    for (const auto& [j, distance] : tree.within_radius(heart.nodes.row(i).transpose(), radius)) {
      const int b = heart.segment[static_cast<size_t>(j)];
      if (a != b) neighbours[static_cast<size_t>(a)].insert(b);
    }
  }
  std::vector<std::vector<int>> adjacency;
  for (const std::set<int>& set : neighbours) adjacency.emplace_back(set.begin(), set.end());
  return adjacency;
}

std::vector<StudyCase> generate_blob_cases(const Heart& heart, const std::string& heart_name,
                                           const BlobGenerator& generator, std::uint64_t heart_index) {
  std::vector<StudyCase> cases;
  if (generator.per_heart <= 0) return cases;
  DatasetOptions growth;
  growth.samples = generator.per_heart;
  growth.seed = derive_seed(generator.seed, heart_index);
  growth.min_fraction = generator.min_fraction;
  growth.max_fraction = generator.max_fraction;
  growth.compact_fraction = generator.compactness;
  const NeighbourGraph graph = knn_graph(heart.nodes);
  for (long k = 0; k < generator.per_heart; ++k) {
    const InfarctSample blob = generate_sample(heart, graph, growth, k);
    StudyCase study_case;
    study_case.id = heart_name + "-b" + std::to_string(k + 1);
    study_case.heart = heart_name;
    study_case.theta = Eigen::VectorXd::Constant(heart.size(), kHealthyTheta);
    for (std::int32_t node : blob.members) study_case.theta(node) = generator.theta;
    cases.push_back(std::move(study_case));
  }
  return cases;
}

std::vector<StudyCase> generate_territory_cases(const Heart& heart, const std::string& heart_name,
                                                const TerritoryGenerator& generator, std::uint64_t heart_index) {
  std::vector<StudyCase> cases;
  const std::uint64_t seed = derive_seed(generator.seed, heart_index);
  constexpr CoronaryArtery kArteries[] = {CoronaryArtery::Lad, CoronaryArtery::Lcx, CoronaryArtery::Rca};
  const auto first = static_cast<long>(counter_uniform(seed, 0, 0, 0) * 3.0);
  // An occlusion with no node downstream on this heart (an artery that ends above the drawn
  // level) is drawn again.
  for (std::uint32_t draw = 0; static_cast<long>(cases.size()) < generator.per_heart; ++draw) {
    if (draw >= 1000 * static_cast<std::uint32_t>(generator.per_heart)) {
      throw InputError("territories: heart " + heart_name + " gives no infarct for " +
                       std::to_string(generator.per_heart - static_cast<long>(cases.size())) +
                       " of its occlusions in [min_position, max_position]");
    }
    const auto k = static_cast<long>(cases.size());
    CoronaryOcclusion occlusion = generator.infarct;
    occlusion.artery = kArteries[(first + k) % 3];
    occlusion.position = generator.min_position +
                         counter_uniform(seed, 1, draw, 0) * (generator.max_position - generator.min_position);
    occlusion.transmural = counter_uniform(seed, 2, draw, 0) < generator.transmural_fraction;
    try {
      coronary_theta(heart, occlusion);
    } catch (const InputError&) {
      continue;
    }
    StudyCase study_case;
    study_case.id = heart_name + "-t" + std::to_string(k + 1);
    study_case.heart = heart_name;
    study_case.occlusion = occlusion;
    cases.push_back(std::move(study_case));
  }
  return cases;
}

std::vector<StudyCase> generate_segment_cases(const Heart& heart, const std::string& heart_name,
                                              const CaseGenerator& generator, std::uint64_t heart_index) {
  std::vector<StudyCase> cases;
  if (generator.per_heart <= 0) return cases;
  const std::vector<std::vector<int>> adjacency = segment_adjacency(heart);
  std::vector<int> present;
  for (int s = 1; s <= kSegmentCount; ++s) {
    if (segment_fraction(heart, {s}) > 0.0) present.push_back(s);
  }
  const std::uint64_t seed = derive_seed(generator.seed, heart_index);
  std::set<std::vector<int>> seen;
  std::uint32_t draw = 0;
  const std::uint32_t max_draws = 2000 * static_cast<std::uint32_t>(generator.per_heart);
  while (static_cast<long>(cases.size()) < generator.per_heart && draw < max_draws) {
    ++draw;
    // A target size uniform in the range, and a first segment that cycles through the heart in a
    // seeded order, so the cases' locations spread.
    const double target = generator.min_fraction +
                          counter_uniform(seed, 0, draw, 0) * (generator.max_fraction - generator.min_fraction);
    const size_t first = (static_cast<size_t>(cases.size()) +
                          static_cast<size_t>(counter_uniform(seed, 1, 0, 0) * static_cast<double>(present.size()))) %
                         present.size();
    std::vector<int> chosen = {present[first]};
    std::uint32_t step = 0;
    while (segment_fraction(heart, chosen) < target && static_cast<long>(chosen.size()) < generator.max_segments) {
      std::vector<int> frontier;
      for (int s : chosen) {
        for (int t : adjacency[static_cast<size_t>(s)]) {
          if (std::find(chosen.begin(), chosen.end(), t) == chosen.end() &&
              std::find(frontier.begin(), frontier.end(), t) == frontier.end() &&
              segment_fraction(heart, {t}) > 0.0) {
            frontier.push_back(t);
          }
        }
      }
      if (frontier.empty()) break;
      std::sort(frontier.begin(), frontier.end());
      const double u = counter_uniform(seed, 2, draw, ++step);
      chosen.push_back(frontier[std::min(frontier.size() - 1, static_cast<size_t>(u * static_cast<double>(frontier.size())))]);
    }
    std::sort(chosen.begin(), chosen.end());
    const double fraction = segment_fraction(heart, chosen);
    if (fraction < generator.min_fraction || fraction > generator.max_fraction || !seen.insert(chosen).second) continue;
    StudyCase study_case;
    study_case.id = heart_name + "-g" + std::to_string(cases.size() + 1);
    study_case.heart = heart_name;
    study_case.segments = chosen;
    cases.push_back(std::move(study_case));
  }
  if (static_cast<long>(cases.size()) < generator.per_heart) {
    throw InputError("cases.generate: heart " + heart_name + " gave only " + std::to_string(cases.size()) + " of " +
                     std::to_string(generator.per_heart) + " distinct segment combinations with " +
                     std::to_string(generator.min_fraction) + "–" + std::to_string(generator.max_fraction) +
                     " of its nodes; widen the range or ask for fewer");
  }
  return cases;
}

std::string study_method_options(const StudyMethod& method) {
  std::ostringstream text;
  text.precision(10);
  switch (method.kind) {
    case StudyMethodKind::BoVae:
      text << "kind=bo-vae acquisition=" << acquisition_kind_name(method.acquisition) << " budget=" << method.budget
           << " initial=" << method.initial_points << " vae=" << method.vae;
      // The GP fit's settings only where they differ from the defaults, so that runs written
      // before they were options still match their method.
      if (method.gp_refit_every != StudyMethod{}.gp_refit_every || method.gp_random_starts != StudyMethod{}.gp_random_starts ||
          method.gp_noise_min != StudyMethod{}.gp_noise_min) {
        text << " gp_refit_every=" << method.gp_refit_every << " gp_random_starts=" << method.gp_random_starts
             << " gp_noise_min=" << method.gp_noise_min;
      }
      if (method.composite) text << " model=composite";
      if (method.decoding.binary) text << " theta_decoding=" << to_string(method.decoding);
      if (method.refine_budget > 0) text << " refine=" << method.refine_budget << " refine_optimiser=nlopt-bobyqa";
      if (method.refine_budget > 0 && method.refine_bumps > 0) {
        text << " refine_basis=bumps refine_bumps=" << method.refine_bumps;
      }
      break;
    case StudyMethodKind::Segments:
      text << "kind=fs optimiser=nlopt-bobyqa budget=" << method.segments.budget
           << " initial_step=" << method.segments.initial_step << " x_tolerance=" << method.segments.x_tolerance
           << " f_tolerance=" << method.segments.f_tolerance;
      break;
    case StudyMethodKind::Hierarchy:
      text << "kind=fh budget=" << method.hierarchy.budget << " initial_partitions="
           << method.hierarchy.initial_partitions << " per_partition=" << method.hierarchy.evaluations_per_partition
           << " max_active=" << method.hierarchy.max_active << " min_partition_nodes=" << method.hierarchy.min_partition_nodes
           << " margin=" << method.hierarchy.homogeneous_margin
           << " stop_at_infarct=" << (method.hierarchy.stop_at_infarct ? "true" : "false");
      break;
  }
  return text.str();
}

std::string infarct_specification(const StudyCase& study_case) {
  std::ostringstream text;
  text << "segments=";
  for (size_t i = 0; i < study_case.segments.size(); ++i) text << (i ? "," : "") << study_case.segments[i];
  text << " theta=" << kInfarctTheta;
  return text.str();
}

}  // namespace cardiobo

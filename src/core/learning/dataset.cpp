#include "cardiobo/learning/dataset.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <exception>
#include <limits>

#include "cardiobo/support/error.hpp"
#include "cardiobo/geometry/coronary.hpp"
#include "cardiobo/geometry/infarct.hpp"
#include "cardiobo/geometry/kdtree.hpp"
#include "cardiobo/support/progress.hpp"

namespace cardiobo {

namespace {

/// splitmix64 (Steele, Lea & Flood 2014): decorrelates nearby inputs (seed, seed + 1, index,
/// index + 1), so per-sample generators seeded from consecutive indices are independent streams.
std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

/// Uniform on {0, …, n − 1} by rejection. std::uniform_int_distribution's algorithm differs
/// between standard libraries; this keeps a data set identical wherever it is generated.
std::uint64_t uniform_below(std::mt19937_64& rng, std::uint64_t n) {
  constexpr std::uint64_t kMax = std::numeric_limits<std::uint64_t>::max();
  const std::uint64_t limit = kMax - kMax % n;  // a multiple of n: every residue equally often below it
  std::uint64_t x = rng();
  while (x >= limit) x = rng();
  return x % n;
}

/// Uniform on [0, 1) with 53 random bits, for the same reason.
double uniform_unit(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

enum class NodeState : std::uint8_t { Outside, Frontier, Member };

/// The seed of the territory samples' stream (any constant other than 0).
constexpr std::uint64_t kTerritoryStream = 0x7e1a5c0d3b9f2461ULL;

/// A union of 1–6 segments drawn from @p rng whose size lies in [smallest, largest] nodes: from a
/// random segment present on the heart, a random neighbour of the union (joined by an edge of the
/// growth graph @p graph, which the dataset has at hand; the study's segment_adjacency is a
/// distance radius over a k-d tree) added until the drawn count.
std::vector<std::int32_t> segment_union_members(const Heart& heart, const NeighbourGraph& graph, long smallest,
                                                long largest, std::mt19937_64& rng) {
  constexpr int kMostSegments = 6;
  std::array<std::array<bool, kSegmentCount + 1>, kSegmentCount + 1> adjacent{};
  std::array<long, kSegmentCount + 1> count{};
  for (long i = 0; i < graph.size(); ++i) {
    const int a = heart.segment[static_cast<size_t>(i)];
    ++count[static_cast<size_t>(a)];
    for (const std::int32_t* j = graph.begin(i); j != graph.end(i); ++j) {
      adjacent[static_cast<size_t>(a)][heart.segment[static_cast<size_t>(*j)]] = true;
    }
  }
  std::vector<int> present;
  for (int s = 1; s <= kSegmentCount; ++s) {
    if (count[static_cast<size_t>(s)] > 0) present.push_back(s);
  }
  for (int draw = 0; draw < 1000; ++draw) {
    const long wanted = 1 + static_cast<long>(uniform_below(rng, kMostSegments));
    std::vector<int> chosen = {present[uniform_below(rng, present.size())]};
    while (static_cast<long>(chosen.size()) < wanted) {
      std::vector<int> frontier;
      for (const int s : present) {
        if (std::find(chosen.begin(), chosen.end(), s) != chosen.end()) continue;
        for (const int c : chosen) {
          if (adjacent[static_cast<size_t>(c)][static_cast<size_t>(s)]) {
            frontier.push_back(s);
            break;
          }
        }
      }
      if (frontier.empty()) break;
      chosen.push_back(frontier[uniform_below(rng, frontier.size())]);
    }
    long size = 0;
    for (const int s : chosen) size += count[static_cast<size_t>(s)];
    if (size < smallest || size > largest) continue;
    std::vector<std::int32_t> members;
    for (long i = 0; i < heart.size(); ++i) {
      if (std::find(chosen.begin(), chosen.end(), heart.segment[static_cast<size_t>(i)]) != chosen.end()) {
        members.push_back(static_cast<std::int32_t>(i));
      }
    }
    return members;
  }
  throw InputError("dataset: no union of adjacent segments of " + std::to_string(smallest) + "–" +
                   std::to_string(largest) + " nodes in 1000 draws on this heart (--min-size, --max-size)");
}

/// The core of an occlusion drawn from @p rng whose size lies in [smallest, largest] nodes: the
/// artery uniform of three, its level uniform in [0, 0.8], transmural with probability ½.
std::vector<std::int32_t> territory_members(const Heart& heart, long smallest, long largest, std::mt19937_64& rng) {
  constexpr CoronaryArtery kArteries[] = {CoronaryArtery::Lad, CoronaryArtery::Lcx, CoronaryArtery::Rca};
  for (int draw = 0; draw < 1000; ++draw) {
    CoronaryOcclusion occlusion;
    occlusion.artery = kArteries[uniform_below(rng, 3)];
    occlusion.position = 0.8 * uniform_unit(rng);
    occlusion.transmural = uniform_unit(rng) < 0.5;
    Eigen::VectorXd theta;
    try {
      theta = coronary_theta(heart, occlusion);
    } catch (const InputError&) {
      continue;  // no node downstream of this level on this heart
    }
    std::vector<std::int32_t> members;
    for (long i = 0; i < theta.size(); ++i) {
      if (theta(i) >= 0.5 * (kHealthyTheta + kInfarctTheta)) members.push_back(static_cast<std::int32_t>(i));
    }
    const auto size = static_cast<long>(members.size());
    if (size >= smallest && size <= largest) return members;
  }
  throw InputError("dataset: no coronary territory of " + std::to_string(smallest) + "–" + std::to_string(largest) +
                   " nodes in 1000 draws on this heart (--min-size, --max-size)");
}

}  // namespace

const char* family_name(InfarctFamily family) {
  switch (family) {
    case InfarctFamily::Compact: return "compact";
    case InfarctFamily::Territory: return "territory";
    case InfarctFamily::Segments: return "segments";
    case InfarctFamily::Random: break;
  }
  return "random";
}

void validate_dataset_options(const DatasetOptions& options) {
  if (options.samples < 1) throw InputError("dataset: --samples " + std::to_string(options.samples) + ": must be at least 1");
  auto fraction_text = [](double value) { return fmt::format("{:g}", value); };
  for (const auto& [flag, value] : {std::pair{"--min-size", options.min_fraction}, std::pair{"--max-size", options.max_fraction}}) {
    if (!(value > 0.0 && value < 1.0)) {
      throw InputError(std::string("dataset: ") + flag + " " + fraction_text(value) +
                       ": must lie in (0, 1) (a fraction of the heart's nodes)");
    }
  }
  if (options.min_fraction > options.max_fraction) {
    throw InputError("dataset: --min-size " + fraction_text(options.min_fraction) + " is larger than --max-size " +
                     fraction_text(options.max_fraction));
  }
  if (!(options.compact_fraction >= 0.0 && options.compact_fraction <= 1.0)) {
    throw InputError("dataset: --compact-fraction " + fraction_text(options.compact_fraction) + ": must lie in [0, 1]");
  }
  if (!(options.territory_fraction >= 0.0 && options.territory_fraction <= 1.0)) {
    throw InputError("dataset: --territory-fraction " + fraction_text(options.territory_fraction) + ": must lie in [0, 1]");
  }
  // The sum, with a rounding's slack: 0.9 + 0.1 is a valid pair though 1 − 0.9 < 0.1 in doubles.
  if (!(options.segment_fraction >= 0.0 && options.segment_fraction + options.territory_fraction <= 1.0 + 1e-12)) {
    throw InputError("dataset: --segment-fraction " + fraction_text(options.segment_fraction) +
                     ": must lie in [0, 1 − --territory-fraction " + fraction_text(options.territory_fraction) + "]");
  }
}

std::pair<long, long> target_size_range(const DatasetOptions& options, long nodes) {
  const long smallest = std::max(1L, static_cast<long>(std::ceil(options.min_fraction * static_cast<double>(nodes))));
  const long largest = std::max(smallest, static_cast<long>(std::floor(options.max_fraction * static_cast<double>(nodes))));
  return {smallest, std::min(largest, nodes)};
}

NeighbourGraph knn_graph(const Points& nodes, int k) {
  const long n = nodes.rows();
  const KdTree tree(nodes);
  std::vector<std::vector<std::int32_t>> nearest(static_cast<size_t>(n));
#pragma omp parallel for schedule(static)
  for (long i = 0; i < n; ++i) {
    auto& row = nearest[static_cast<size_t>(i)];
    // k + 1: the query point itself comes back (distance 0) and is skipped by index, which also
    // keeps a duplicate point as a neighbour.
    for (const auto& [j, distance2] : tree.k_nearest(nodes.row(i).transpose(), k + 1)) {
      (void)distance2;
      if (j != i && static_cast<long>(row.size()) < k) row.push_back(static_cast<std::int32_t>(j));
    }
  }
  std::vector<std::vector<std::int32_t>> adjacent = nearest;
  for (long i = 0; i < n; ++i) {
    for (const std::int32_t j : nearest[static_cast<size_t>(i)]) adjacent[static_cast<size_t>(j)].push_back(static_cast<std::int32_t>(i));
  }
  NeighbourGraph graph;
  graph.offsets.assign(static_cast<size_t>(n) + 1, 0);
  for (long i = 0; i < n; ++i) {
    auto& row = adjacent[static_cast<size_t>(i)];
    std::sort(row.begin(), row.end());
    row.erase(std::unique(row.begin(), row.end()), row.end());
    graph.offsets[static_cast<size_t>(i) + 1] = graph.offsets[static_cast<size_t>(i)] + static_cast<std::int64_t>(row.size());
  }
  graph.neighbours.reserve(static_cast<size_t>(graph.offsets.back()));
  for (const auto& row : adjacent) graph.neighbours.insert(graph.neighbours.end(), row.begin(), row.end());
  return graph;
}

long component_count(const NeighbourGraph& graph) {
  const long n = graph.size();
  std::vector<bool> seen(static_cast<size_t>(n), false);
  std::vector<std::int32_t> stack;
  long components = 0;
  for (long start = 0; start < n; ++start) {
    if (seen[static_cast<size_t>(start)]) continue;
    ++components;
    seen[static_cast<size_t>(start)] = true;
    stack.assign(1, static_cast<std::int32_t>(start));
    while (!stack.empty()) {
      const std::int32_t node = stack.back();
      stack.pop_back();
      for (const std::int32_t* j = graph.begin(node); j != graph.end(node); ++j) {
        if (!seen[static_cast<size_t>(*j)]) {
          seen[static_cast<size_t>(*j)] = true;
          stack.push_back(*j);
        }
      }
    }
  }
  return components;
}

std::vector<std::int32_t> grow_region(const NeighbourGraph& graph, const Points& nodes, std::int32_t seed_node,
                                      long target_size, InfarctFamily family, std::mt19937_64& rng) {
  const long n = graph.size();
  if (seed_node < 0 || seed_node >= n) throw InputError("grow_region: seed node " + std::to_string(seed_node) + " is not a node");
  if (target_size < 1 || target_size > n) {
    throw InputError("grow_region: target size " + std::to_string(target_size) + " outside 1.." + std::to_string(n));
  }
  std::vector<NodeState> state(static_cast<size_t>(n), NodeState::Outside);
  // The frontier as an unordered array plus each node's position in it: O(1) removal by
  // swapping with the last entry, and O(1) uniform choice for the random family.
  std::vector<std::int32_t> frontier, position(static_cast<size_t>(n), -1);
  std::vector<std::int32_t> members;
  members.reserve(static_cast<size_t>(target_size));
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();

  // A node enters the region from outside (the seed, a restart) or after leaving the frontier.
  auto add_member = [&](std::int32_t node) {
    state[static_cast<size_t>(node)] = NodeState::Member;
    members.push_back(node);
    sum += nodes.row(node).transpose();
    for (const std::int32_t* j = graph.begin(node); j != graph.end(node); ++j) {
      if (state[static_cast<size_t>(*j)] != NodeState::Outside) continue;
      state[static_cast<size_t>(*j)] = NodeState::Frontier;
      position[static_cast<size_t>(*j)] = static_cast<std::int32_t>(frontier.size());
      frontier.push_back(*j);
    }
  };
  auto take_from_frontier = [&](size_t slot) {
    const std::int32_t node = frontier[slot];
    frontier[slot] = frontier.back();
    position[static_cast<size_t>(frontier[slot])] = static_cast<std::int32_t>(slot);
    frontier.pop_back();
    return node;
  };
  // Position in @p candidates of the node nearest to the centroid, ties to the lower node index,
  // so the choice does not depend on the order in which the frontier happens to be stored.
  auto nearest_to_centroid = [&](const std::vector<std::int32_t>& candidates) {
    const Eigen::Vector3d centroid = sum / static_cast<double>(members.size());
    size_t best = 0;
    double best_distance2 = std::numeric_limits<double>::infinity();
    for (size_t c = 0; c < candidates.size(); ++c) {
      const double distance2 = (nodes.row(candidates[c]).transpose() - centroid).squaredNorm();
      if (distance2 < best_distance2 || (distance2 == best_distance2 && candidates[c] < candidates[best])) {
        best = c;
        best_distance2 = distance2;
      }
    }
    return best;
  };

  add_member(seed_node);
  while (static_cast<long>(members.size()) < target_size) {
    if (frontier.empty()) {
      // The seed's component is used up (never on a generated heart, which is one component):
      // restart in the nearest other component, keeping the region as compact as the graph allows.
      std::vector<std::int32_t> outside;
      for (long i = 0; i < n; ++i) {
        if (state[static_cast<size_t>(i)] == NodeState::Outside) outside.push_back(static_cast<std::int32_t>(i));
      }
      add_member(outside[nearest_to_centroid(outside)]);
      continue;
    }
    const size_t slot = family == InfarctFamily::Random ? static_cast<size_t>(uniform_below(rng, frontier.size()))
                                                        : nearest_to_centroid(frontier);
    add_member(take_from_frontier(slot));
  }
  return members;
}

InfarctSample generate_sample(const Heart& heart, const NeighbourGraph& graph, const DatasetOptions& options,
                              long index) {
  InfarctSample sample;
  const auto [smallest, largest] = target_size_range(options, heart.size());
  bool grown = true;
  if (options.territory_fraction > 0.0 || options.segment_fraction > 0.0) {
    // Its own stream, so that the grown samples of a mixed set are those of one without the others.
    std::mt19937_64 choice(splitmix64(splitmix64(options.seed ^ kTerritoryStream) ^ static_cast<std::uint64_t>(index)));
    const double u = uniform_unit(choice);
    if (u < options.territory_fraction) {
      sample.family = InfarctFamily::Territory;
      sample.members = territory_members(heart, smallest, largest, choice);
      grown = false;
    } else if (u < options.territory_fraction + options.segment_fraction) {
      sample.family = InfarctFamily::Segments;
      sample.members = segment_union_members(heart, graph, smallest, largest, choice);
      grown = false;
    }
  }
  if (grown) {
    std::mt19937_64 rng(splitmix64(splitmix64(options.seed) ^ static_cast<std::uint64_t>(index)));
    // uniform_unit < p: a compact fraction of 0 or 1 gives one family only, exactly.
    sample.family = uniform_unit(rng) < options.compact_fraction ? InfarctFamily::Compact : InfarctFamily::Random;
    const long target = smallest + static_cast<long>(uniform_below(rng, static_cast<std::uint64_t>(largest - smallest + 1)));
    sample.seed_node = static_cast<std::int32_t>(uniform_below(rng, static_cast<std::uint64_t>(heart.size())));
    sample.members = grow_region(graph, heart.nodes, sample.seed_node, target, sample.family, rng);
  } else {
    sample.seed_node = sample.members.front();
  }

  sample.size_fraction = static_cast<double>(sample.members.size()) / static_cast<double>(heart.size());
  std::array<long, kSegmentCount + 1> per_segment{};
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const std::int32_t node : sample.members) {
    sum += heart.nodes.row(node).transpose();
    ++per_segment[heart.segment[static_cast<size_t>(node)]];
  }
  sample.centre_mm = sum / static_cast<double>(sample.members.size());
  // max_element returns the first maximum: ties go to the lower segment id.
  sample.dominant_segment =
      static_cast<std::uint8_t>(std::max_element(per_segment.begin() + 1, per_segment.end()) - per_segment.begin());
  return sample;
}

InfarctDataset generate_dataset(const Heart& heart, const NeighbourGraph& graph, const DatasetOptions& options,
                                const Communicator& comm) {
  validate_dataset_options(options);
  const long n = heart.size();
  if (n < 1) throw InputError("dataset: the heart has no nodes");
  if (graph.size() != n) throw InputError("dataset: the neighbour graph does not belong to this heart");
  if (static_cast<long>(heart.segment.size()) != n) throw InputError("dataset: the heart has no segment labels");
  for (const std::uint8_t segment : heart.segment) {
    if (segment < 1 || segment > kSegmentCount) {
      throw InputError("dataset: segment label " + std::to_string(segment) + " outside 1.." + std::to_string(kSegmentCount));
    }
  }

  // Rank r takes samples [S·r/R, S·(r+1)/R): contiguous, so gathering in rank order restores
  // the index order, and the file does not depend on the number of ranks.
  const long first = options.samples * comm.rank() / comm.size();
  const long share = options.samples * (comm.rank() + 1) / comm.size() - first;
  std::vector<std::uint8_t> masks(static_cast<size_t>(share * n), 0);
  std::vector<double> size_fraction(static_cast<size_t>(share)), centre(static_cast<size_t>(share * 3));
  std::vector<std::int32_t> seed_node(static_cast<size_t>(share));
  std::vector<std::uint8_t> dominant_segment(static_cast<size_t>(share)), family(static_cast<size_t>(share));

  Progress progress("dataset", share, "samples");
  // An exception must not leave the parallel loop (that terminates the program): the first one
  // is kept and thrown after it.
  std::exception_ptr failure;
  // Dynamic schedule: a 40% region costs twenty times a 2% one.
#pragma omp parallel for schedule(dynamic, 16)
  for (long s = 0; s < share; ++s) {
    InfarctSample sample;
    try {
      sample = generate_sample(heart, graph, options, first + s);
    } catch (...) {
#pragma omp critical(dataset_failure)
      if (!failure) failure = std::current_exception();
      continue;
    }
    std::uint8_t* row = masks.data() + s * n;
    for (const std::int32_t node : sample.members) row[node] = 1;
    size_fraction[static_cast<size_t>(s)] = sample.size_fraction;
    seed_node[static_cast<size_t>(s)] = sample.seed_node;
    for (int d = 0; d < 3; ++d) centre[static_cast<size_t>(3 * s + d)] = sample.centre_mm[d];
    dominant_segment[static_cast<size_t>(s)] = sample.dominant_segment;
    family[static_cast<size_t>(s)] = static_cast<std::uint8_t>(sample.family);
    progress.advance();
  }
  if (failure) std::rethrow_exception(failure);
  progress.finish();

  comm.gather(masks);
  comm.gather(size_fraction);
  comm.gather(centre);
  comm.gather(seed_node);
  comm.gather(dominant_segment);
  comm.gather(family);

  InfarctDataset dataset;
  dataset.heart = heart_identity(heart);
  dataset.options = options;
  dataset.nodes = n;
  if (!comm.is_root()) return dataset;
  dataset.masks = std::move(masks);
  dataset.size_fraction = std::move(size_fraction);
  dataset.seed_node = std::move(seed_node);
  dataset.dominant_segment = std::move(dominant_segment);
  dataset.family = std::move(family);
  dataset.centre_mm = Eigen::Map<const Points>(centre.data(), options.samples, 3);
  return dataset;
}

Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> masks_as_float(const InfarctDataset& dataset,
                                                                                    MaskScale scale, long first,
                                                                                    long count) {
  if (count < 0) count = dataset.samples() - first;
  if (first < 0 || first + count > dataset.samples()) {
    throw InputError("masks_as_float: rows " + std::to_string(first) + "+" + std::to_string(count) + " outside the " +
                     std::to_string(dataset.samples()) + " samples");
  }
  // Selected, not computed as 0.15 + 0.35·m, so that θ is exactly the float nearest 0.5 or 0.15.
  const float inside = scale == MaskScale::Theta ? static_cast<float>(kInfarctTheta) : 1.0f;
  const float outside = scale == MaskScale::Theta ? static_cast<float>(kHealthyTheta) : 0.0f;
  return dataset.mask_matrix().middleRows(first, count).unaryExpr([inside, outside](std::uint8_t m) {
    return m ? inside : outside;
  });
}

}  // namespace cardiobo

// Training data by random region growing (docs/dataset.md) and the dataset file. References: a
// brute-force O(N²) k-nearest-neighbour graph and breadth-first search written here, independent
// of the k-d tree and the grower; the mean and the mode of the members computed here from the mask
// rows; FNV-1a of known bytes (computed with Python's struct.pack('<6d', …)); the binomial and χ²
// distributions for the statistical checks, with thresholds at tail probabilities of ~1e-6; the
// HDF5 C API for the storage layout.

#include <gtest/gtest.h>
#include <hdf5.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <numeric>
#include <queue>
#include <random>
#include <set>

#include "cardiobo/geometry/coronary.hpp"
#include "cardiobo/learning/dataset.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/geometry/heart_identity.hpp"
#include "cardiobo/geometry/infarct.hpp"
#include "cardiobo/io/config_reader.hpp"
#include "cardiobo/io/dataset_file.hpp"
#include "cardiobo/io/geometry_config.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/io/simulation_file.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

namespace fs = std::filesystem;

using test::small_generated_heart;

const NeighbourGraph& small_graph() {
  static const NeighbourGraph graph = knn_graph(small_generated_heart().nodes);
  return graph;
}

/// Brute-force symmetrised k-NN adjacency: sort every other node by distance, ties by index.
std::vector<std::set<long>> reference_knn(const Points& nodes, int k) {
  const long n = nodes.rows();
  std::vector<std::set<long>> adjacent(static_cast<size_t>(n));
  for (long i = 0; i < n; ++i) {
    std::vector<std::pair<double, long>> by_distance;
    for (long j = 0; j < n; ++j) {
      if (j != i) by_distance.emplace_back((nodes.row(i) - nodes.row(j)).squaredNorm(), j);
    }
    std::partial_sort(by_distance.begin(), by_distance.begin() + k, by_distance.end());
    for (int m = 0; m < k; ++m) {
      adjacent[static_cast<size_t>(i)].insert(by_distance[static_cast<size_t>(m)].second);
      adjacent[static_cast<size_t>(by_distance[static_cast<size_t>(m)].second)].insert(i);
    }
  }
  return adjacent;
}

/// True when @p members induce a connected subgraph of @p adjacent (breadth-first search).
bool induces_connected_subgraph(const std::vector<std::set<long>>& adjacent, const std::vector<std::int32_t>& members) {
  const std::set<long> inside(members.begin(), members.end());
  std::set<long> reached{members.front()};
  std::queue<long> queue;
  queue.push(members.front());
  while (!queue.empty()) {
    const long node = queue.front();
    queue.pop();
    for (const long j : adjacent[static_cast<size_t>(node)]) {
      if (inside.count(j) && reached.insert(j).second) queue.push(j);
    }
  }
  return reached.size() == inside.size();
}

long components_by_bfs(const std::vector<std::set<long>>& adjacent) {
  std::vector<bool> seen(adjacent.size(), false);
  long components = 0;
  for (size_t start = 0; start < adjacent.size(); ++start) {
    if (seen[start]) continue;
    ++components;
    std::queue<long> queue;
    queue.push(static_cast<long>(start));
    seen[start] = true;
    while (!queue.empty()) {
      const long node = queue.front();
      queue.pop();
      for (const long j : adjacent[static_cast<size_t>(node)]) {
        if (!seen[static_cast<size_t>(j)]) {
          seen[static_cast<size_t>(j)] = true;
          queue.push(j);
        }
      }
    }
  }
  return components;
}

std::vector<std::int32_t> members_of(const InfarctDataset& dataset, long sample) {
  std::vector<std::int32_t> members;
  for (long i = 0; i < dataset.nodes; ++i) {
    if (dataset.mask_matrix()(sample, i)) members.push_back(static_cast<std::int32_t>(i));
  }
  return members;
}

/// RMS distance of the members from their centroid, in mm.
double rms_radius(const Points& nodes, const std::vector<std::int32_t>& members) {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto m : members) centre += nodes.row(m).transpose();
  centre /= static_cast<double>(members.size());
  double sum = 0.0;
  for (const auto m : members) sum += (nodes.row(m).transpose() - centre).squaredNorm();
  return std::sqrt(sum / static_cast<double>(members.size()));
}

DatasetOptions options_with(long samples, std::uint64_t seed) {
  std::cout << "[ seed     ] " << seed << '\n';
  DatasetOptions options;
  options.samples = samples;
  options.seed = seed;
  return options;
}

void expect_same(const InfarctDataset& a, const InfarctDataset& b) {
  EXPECT_TRUE(a.masks == b.masks);
  EXPECT_EQ(a.size_fraction, b.size_fraction);
  EXPECT_EQ(a.seed_node, b.seed_node);
  EXPECT_TRUE(a.centre_mm == b.centre_mm);
  EXPECT_EQ(a.dominant_segment, b.dominant_segment);
  EXPECT_EQ(a.family, b.family);
}

// ---------------------------------------------------------------------------------------------
// The graph

TEST(DatasetGraph, SymmetrisedKnnGraphEqualsTheBruteForceOne) {
  const Heart& heart = small_generated_heart();
  const NeighbourGraph& graph = small_graph();
  const auto reference = reference_knn(heart.nodes, kGrowthNeighbours);
  ASSERT_EQ(graph.size(), heart.size());
  for (long i = 0; i < heart.size(); ++i) {
    const std::set<long> found(graph.begin(i), graph.end(i));
    EXPECT_EQ(found, reference[static_cast<size_t>(i)]) << "node " << i;
    EXPECT_EQ(static_cast<size_t>(graph.degree(i)), found.size()) << "node " << i << ": duplicate neighbours";
    EXPECT_GE(graph.degree(i), kGrowthNeighbours) << "node " << i;
  }
}

TEST(DatasetGraph, GeneratedPatientHeartsAreOneComponent) {
  // The restart rule of grow_region never runs on a generated heart; this is what says so.
  for (int patient = 1; patient <= 3; ++patient) {
    const GeometryConfig config = read_geometry_config(
        ConfigNode::load(test::source_path("configs/hearts/patient" + std::to_string(patient) + ".yaml")), "");
    const Heart heart = generate_heart(config.heart, config.seed);
    EXPECT_EQ(components_by_bfs(reference_knn(heart.nodes, kGrowthNeighbours)), 1) << "patient " << patient;
    EXPECT_EQ(component_count(knn_graph(heart.nodes)), 1) << "patient " << patient;
  }
}

// ---------------------------------------------------------------------------------------------
// Growth

TEST(DatasetGrowth, RegionsHaveExactlyTheTargetSizeAndAreConnected) {
  const Heart& heart = small_generated_heart();
  const auto reference = reference_knn(heart.nodes, kGrowthNeighbours);
  std::mt19937_64 rng(20240611);
  std::cout << "[ seed     ] 20240611\n";
  std::uniform_int_distribution<long> node(0, heart.size() - 1);
  for (const long target : {1L, 2L, 3L, 17L, 120L, 240L, heart.size() - 1, heart.size()}) {
    for (const auto family : {InfarctFamily::Random, InfarctFamily::Compact}) {
      for (int repeat = 0; repeat < 5; ++repeat) {
        const auto seed_node = static_cast<std::int32_t>(node(rng));
        const auto members = grow_region(small_graph(), heart.nodes, seed_node, target, family, rng);
        SCOPED_TRACE(std::string(family_name(family)) + " target " + std::to_string(target) + " seed " +
                     std::to_string(seed_node));
        ASSERT_EQ(static_cast<long>(members.size()), target);
        EXPECT_EQ(members.front(), seed_node);
        EXPECT_EQ(std::set<std::int32_t>(members.begin(), members.end()).size(), members.size()) << "repeated member";
        EXPECT_TRUE(induces_connected_subgraph(reference, members));
      }
    }
  }
}

TEST(DatasetGrowth, EveryGeneratedSampleIsConnectedAndWithinTheSizeRange) {
  const Heart& heart = small_generated_heart();
  const auto reference = reference_knn(heart.nodes, kGrowthNeighbours);
  const DatasetOptions options = options_with(600, 11);
  const auto [smallest, largest] = target_size_range(options, heart.size());
  EXPECT_EQ(smallest, static_cast<long>(std::ceil(0.02 * heart.size())));
  EXPECT_EQ(largest, static_cast<long>(std::floor(0.40 * heart.size())));
  const InfarctDataset dataset = generate_dataset(heart, small_graph(), options, Communicator::world());
  ASSERT_EQ(dataset.samples(), 600);
  for (long s = 0; s < dataset.samples(); ++s) {
    const auto members = members_of(dataset, s);
    ASSERT_GE(static_cast<long>(members.size()), smallest) << "sample " << s;
    ASSERT_LE(static_cast<long>(members.size()), largest) << "sample " << s;
    EXPECT_TRUE(induces_connected_subgraph(reference, members)) << "sample " << s;
  }
}

TEST(DatasetGrowth, AnExhaustedComponentContinuesInTheNearestOther) {
  // Three clusters of 20 points, 1 m apart along x, with the third nearer the second: a region of
  // 30 grown in cluster 0 takes all of it, then continues in cluster 1 (nearer to its centroid
  // than cluster 2), and stays connected within each cluster.
  std::mt19937_64 rng(5);
  std::cout << "[ seed     ] 5\n";
  std::uniform_real_distribution<double> jitter(0.0, 10.0);
  Points nodes(60, 3);
  const double offset[3] = {0.0, 1000.0, 2500.0};
  for (long i = 0; i < 60; ++i) nodes.row(i) << offset[i / 20] + jitter(rng), jitter(rng), jitter(rng);
  const NeighbourGraph graph = knn_graph(nodes);
  ASSERT_EQ(component_count(graph), 3);
  for (const auto family : {InfarctFamily::Random, InfarctFamily::Compact}) {
    const auto members = grow_region(graph, nodes, 7, 30, family, rng);
    ASSERT_EQ(members.size(), 30u) << family_name(family);
    std::vector<int> per_cluster(3, 0);
    for (const auto m : members) ++per_cluster[static_cast<size_t>(m / 20)];
    EXPECT_EQ(per_cluster, (std::vector<int>{20, 10, 0})) << family_name(family);
    EXPECT_EQ(std::set<std::int32_t>(members.begin(), members.end()).size(), 30u);
    // Deterministic: the same generator state gives the same region.
    std::mt19937_64 a(9), b(9);
    EXPECT_EQ(grow_region(graph, nodes, 7, 30, family, a), grow_region(graph, nodes, 7, 30, family, b));
  }
}

TEST(DatasetGrowth, CompactFamilyIsMoreCompactThanRandom) {
  // Same seed node and size for both families; compactness as the RMS distance from the centroid
  // (a disc of m nodes minimises it). Measured on this heart: compact ≈ 0.83 × random on average
  // (21.4 vs 25.7 mm), smaller in 200 of 200 pairs. The check asks for < 0.9 and for compact to
  // win in at least 90% of pairs; a compact family that grew at random would give ≈ 1 and 50%.
  const Heart& heart = small_generated_heart();
  std::mt19937_64 rng(77);
  std::cout << "[ seed     ] 77\n";
  std::uniform_int_distribution<long> node(0, heart.size() - 1), size(30, 240);
  double random_sum = 0.0, compact_sum = 0.0;
  int compact_wins = 0;
  constexpr int kPairs = 200;
  for (int p = 0; p < kPairs; ++p) {
    const auto seed_node = static_cast<std::int32_t>(node(rng));
    const long target = size(rng);
    const double random = rms_radius(heart.nodes, grow_region(small_graph(), heart.nodes, seed_node, target, InfarctFamily::Random, rng));
    const double compact = rms_radius(heart.nodes, grow_region(small_graph(), heart.nodes, seed_node, target, InfarctFamily::Compact, rng));
    random_sum += random;
    compact_sum += compact;
    compact_wins += compact < random ? 1 : 0;
  }
  std::cout << "mean RMS radius: random " << random_sum / kPairs << " mm, compact " << compact_sum / kPairs
            << " mm; compact smaller in " << compact_wins << "/" << kPairs << "\n";
  EXPECT_LT(compact_sum, 0.9 * random_sum);
  EXPECT_GE(compact_wins, 0.9 * kPairs);
}

// ---------------------------------------------------------------------------------------------
// The data set

TEST(Dataset, SizesAreUniformOverTheRequestedRangeAndFamiliesMixAsAsked) {
  const Heart& heart = small_generated_heart();
  const DatasetOptions options = options_with(4000, 3);
  const auto [smallest, largest] = target_size_range(options, heart.size());
  const InfarctDataset dataset = generate_dataset(heart, small_graph(), options, Communicator::world());
  const long range = largest - smallest + 1;
  std::vector<long> sizes;
  for (const double f : dataset.size_fraction) sizes.push_back(std::lround(f * static_cast<double>(heart.size())));
  // The extremes: P(no sample within 5 of an end) = (1 − 5/range)^4000 ≈ e^-87 for range 229.
  EXPECT_LE(*std::min_element(sizes.begin(), sizes.end()), smallest + 5);
  EXPECT_GE(*std::max_element(sizes.begin(), sizes.end()), largest - 5);
  EXPECT_GE(*std::min_element(sizes.begin(), sizes.end()), smallest);
  EXPECT_LE(*std::max_element(sizes.begin(), sizes.end()), largest);
  // χ² over 10 bins of consecutive sizes, expected counts from the number of integers in each bin;
  // 44.8 is the 1e-6 tail of χ² with 9 degrees of freedom.
  constexpr int kBins = 10;
  std::vector<double> observed(kBins, 0.0), expected(kBins, 0.0);
  // A copy: C++17 lambdas cannot capture a structured binding (clang refuses; gcc allows it).
  const long lowest = smallest;
  auto bin_of = [&](long size) { return static_cast<int>((size - lowest) * kBins / range); };
  for (long size = smallest; size <= largest; ++size) expected[static_cast<size_t>(bin_of(size))] += 4000.0 / range;
  for (const long size : sizes) observed[static_cast<size_t>(bin_of(size))] += 1.0;
  double chi2 = 0.0;
  for (int b = 0; b < kBins; ++b) chi2 += std::pow(observed[b] - expected[b], 2) / expected[b];
  std::cout << "size χ² (9 dof) = " << chi2 << "\n";
  EXPECT_LT(chi2, 44.8);
  // Binomial(4000, 0.5): standard deviation 0.0079 in the fraction; 5σ is a 6e-7 tail.
  const double compact = static_cast<double>(std::count(dataset.family.begin(), dataset.family.end(), 1)) / 4000.0;
  EXPECT_NEAR(compact, 0.5, 5 * 0.0079);
}

TEST(Dataset, TerritoriesAndSegmentUnionsJoinAsAskedAndLeaveTheGrownSamplesAsTheyWere) {
  const Heart& heart = small_generated_heart();
  const DatasetOptions grown_only = options_with(1500, 5);
  DatasetOptions mixed = grown_only;
  mixed.territory_fraction = 0.4;
  mixed.segment_fraction = 0.3;
  const auto [smallest, largest] = target_size_range(mixed, heart.size());
  std::vector<std::vector<int>> perfused;
  for (const CoronaryArtery artery : {CoronaryArtery::Lad, CoronaryArtery::Lcx, CoronaryArtery::Rca}) {
    perfused.push_back(coronary_territory(artery));
  }
  long territories = 0, unions = 0;
  for (long index = 0; index < 1500; ++index) {
    SCOPED_TRACE("sample " + std::to_string(index));
    const InfarctSample sample = generate_sample(heart, small_graph(), mixed, index);
    if (sample.family == InfarctFamily::Segments) {
      ++unions;
      // Whole segments: every node of a member's segment is a member.
      std::set<int> segments;
      for (const std::int32_t node : sample.members) segments.insert(heart.segment[static_cast<size_t>(node)]);
      long whole = 0;
      for (long i = 0; i < heart.size(); ++i) whole += segments.count(heart.segment[static_cast<size_t>(i)]) ? 1 : 0;
      EXPECT_EQ(whole, static_cast<long>(sample.members.size()));
      EXPECT_LE(segments.size(), 6u);
      EXPECT_GE(static_cast<long>(sample.members.size()), smallest);
      EXPECT_LE(static_cast<long>(sample.members.size()), largest);
      continue;
    }
    if (sample.family != InfarctFamily::Territory) {
      EXPECT_EQ(sample.members, generate_sample(heart, small_graph(), grown_only, index).members);
      continue;
    }
    ++territories;
    const auto size = static_cast<long>(sample.members.size());
    EXPECT_GE(size, smallest);
    EXPECT_LE(size, largest);
    EXPECT_EQ(sample.seed_node, sample.members.front());
    // Every member in the segments of one artery (an occlusion's core is downstream of it).
    bool one_artery = false;
    for (const std::vector<int>& segments : perfused) {
      bool inside = true;
      for (const std::int32_t node : sample.members) {
        inside = inside && std::count(segments.begin(), segments.end(), heart.segment[static_cast<size_t>(node)]) > 0;
      }
      one_artery = one_artery || inside;
    }
    EXPECT_TRUE(one_artery);
  }
  // Binomial(1500, 0.4): standard deviation 0.0126 in the fraction; 5σ is a 6e-7 tail.
  EXPECT_NEAR(static_cast<double>(territories) / 1500.0, 0.4, 5 * 0.0126);
  // Binomial(1500, 0.3): standard deviation 0.0118.
  EXPECT_NEAR(static_cast<double>(unions) / 1500.0, 0.3, 5 * 0.0118);
  EXPECT_STREQ(family_name(InfarctFamily::Territory), "territory");
  EXPECT_STREQ(family_name(InfarctFamily::Segments), "segments");
  mixed.segment_fraction = 0.7;
  test::expect_error<InputError>([&] { validate_dataset_options(mixed); }, {"--segment-fraction", "0.7"});
  DatasetOptions pair = grown_only;
  pair.territory_fraction = 0.9;
  pair.segment_fraction = 0.1;
  EXPECT_NO_THROW(validate_dataset_options(pair)) << "0.9 + 0.1 is 1 though 1 − 0.9 < 0.1 in doubles";
  // No union of whole segments is this small: one line from the threads' loop, not an abort.
  DatasetOptions tiny = options_with(64, 5);
  tiny.min_fraction = 0.001;
  tiny.max_fraction = 0.004;
  tiny.segment_fraction = 1.0;
  test::expect_error<InputError>([&] { generate_dataset(heart, small_graph(), tiny, Communicator::world()); },
                                 {"no union of adjacent segments", "--max-size"});
  mixed.territory_fraction = 1.5;
  test::expect_error<InputError>([&] { validate_dataset_options(mixed); }, {"--territory-fraction", "1.5"});
}

TEST(Dataset, MetadataAreTheMeanAndModeOfTheMembers) {
  const Heart& heart = small_generated_heart();
  const InfarctDataset dataset = generate_dataset(heart, small_graph(), options_with(300, 8), Communicator::world());
  long ties = 0;
  for (long s = 0; s < dataset.samples(); ++s) {
    SCOPED_TRACE("sample " + std::to_string(s));
    const auto members = members_of(dataset, s);
    EXPECT_EQ(dataset.size_fraction[static_cast<size_t>(s)], static_cast<double>(members.size()) / heart.size());
    EXPECT_TRUE(std::binary_search(members.begin(), members.end(), dataset.seed_node[static_cast<size_t>(s)]));
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    std::map<int, long> count;
    for (const auto m : members) {
      mean += heart.nodes.row(m).transpose();
      ++count[heart.segment[static_cast<size_t>(m)]];
    }
    mean /= static_cast<double>(members.size());
    // Summation order differs (growth order vs index order): a few ulps of ~100 mm coordinates.
    EXPECT_LT((dataset.centre_mm.row(s).transpose() - mean).norm(), 1e-10);
    long most = 0;
    for (const auto& [segment, c] : count) most = std::max(most, c);
    int mode = 0;
    for (const auto& [segment, c] : count) {
      if (c == most) {
        if (mode) ++ties;
        if (!mode) mode = segment;  // std::map iterates in id order: the first maximum is the lowest id
      }
    }
    EXPECT_EQ(dataset.dominant_segment[static_cast<size_t>(s)], mode);
  }
  std::cout << ties << " samples with tied segment counts\n";
}

TEST(Dataset, SameSeedSameDataDifferentSeedDifferentData) {
  const Heart& heart = small_generated_heart();
  const InfarctDataset a = generate_dataset(heart, small_graph(), options_with(200, 42), Communicator::world());
  const InfarctDataset b = generate_dataset(heart, small_graph(), options_with(200, 42), Communicator::world());
  const InfarctDataset c = generate_dataset(heart, small_graph(), options_with(200, 43), Communicator::world());
  expect_same(a, b);
  EXPECT_FALSE(a.masks == c.masks);
  // Sample i depends on (seed, i) only: the first 50 of a 200-sample set are a 50-sample set.
  const InfarctDataset first = generate_dataset(heart, small_graph(), options_with(50, 42), Communicator::world());
  EXPECT_TRUE(std::equal(first.masks.begin(), first.masks.end(), a.masks.begin()));
  const InfarctSample sample = generate_sample(heart, small_graph(), options_with(200, 42), 123);
  std::vector<std::int32_t> sorted = sample.members;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(sorted, members_of(a, 123));
}

TEST(Dataset, OneAndTwoThreadsGiveIdenticalData) {
  const Heart& heart = small_generated_heart();
  const int before = omp_get_max_threads();
  omp_set_num_threads(1);
  const InfarctDataset one = generate_dataset(heart, small_graph(), options_with(400, 5), Communicator::world());
  omp_set_num_threads(2);
  const InfarctDataset two = generate_dataset(heart, small_graph(), options_with(400, 5), Communicator::world());
  omp_set_num_threads(before);
  expect_same(one, two);
}

TEST(Dataset, MasksAsFloatGiveThetaOrUnitValues) {
  const Heart& heart = small_generated_heart();
  const InfarctDataset dataset = generate_dataset(heart, small_graph(), options_with(20, 2), Communicator::world());
  const auto theta = masks_as_float(dataset, MaskScale::Theta, 5, 10);
  const auto unit = masks_as_float(dataset, MaskScale::Unit);
  ASSERT_EQ(theta.rows(), 10);
  ASSERT_EQ(unit.rows(), 20);
  for (long s = 0; s < 10; ++s) {
    for (long i = 0; i < heart.size(); ++i) {
      const bool inside = dataset.mask_matrix()(s + 5, i) == 1;
      EXPECT_EQ(theta(s, i), inside ? static_cast<float>(kInfarctTheta) : static_cast<float>(kHealthyTheta));
      EXPECT_EQ(unit(s + 5, i), inside ? 1.0f : 0.0f);
    }
  }
  EXPECT_THROW(masks_as_float(dataset, MaskScale::Unit, 15, 10), InputError);
}

TEST(Dataset, InvalidOptionsNameTheFlag) {
  auto message = [](DatasetOptions options) {
    try {
      validate_dataset_options(options);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  DatasetOptions o;
  o.samples = 0;
  EXPECT_NE(message(o).find("--samples 0"), std::string::npos) << message(o);
  o = {};
  o.min_fraction = 0.0;
  EXPECT_NE(message(o).find("--min-size 0"), std::string::npos) << message(o);
  o = {};
  o.max_fraction = 1.0;
  EXPECT_NE(message(o).find("--max-size 1"), std::string::npos) << message(o);
  o = {};
  o.min_fraction = 0.3;
  o.max_fraction = 0.2;
  EXPECT_NE(message(o).find("larger than --max-size"), std::string::npos) << message(o);
  o = {};
  o.compact_fraction = -0.1;
  EXPECT_NE(message(o).find("--compact-fraction"), std::string::npos) << message(o);
  o = {};
  o.min_fraction = o.max_fraction = 0.1;  // one size only is allowed
  EXPECT_EQ(message(o), "no error");
}

// ---------------------------------------------------------------------------------------------
// Heart identity and the file

TEST(HeartIdentity, ChecksumIsFnv1aOfTheCoordinateBytes) {
  Heart heart;
  heart.nodes.resize(2, 3);
  heart.nodes << 1.0, 2.0, 3.0, -4.5, 0.25, 100.0;
  EXPECT_EQ(heart_identity(heart).nodes, 2);
  EXPECT_EQ(heart_identity(heart).checksum, 0xd7555f14b686b0faULL);  // Python, struct.pack('<6d', ...)
  Heart empty;
  EXPECT_EQ(heart_identity(empty).checksum, 0xcbf29ce484222325ULL);  // FNV-1a offset basis
  Heart swapped = heart;
  swapped.nodes.row(0).swap(swapped.nodes.row(1));
  EXPECT_NE(heart_identity(swapped), heart_identity(heart));
  Heart nudged = heart;
  nudged.nodes(1, 2) = std::nextafter(100.0, 200.0);
  EXPECT_NE(heart_identity(nudged), heart_identity(heart));
}

/// Storage of dataset @p name in @p path through the C API: (chunked, deflate filter present).
std::pair<bool, bool> chunked_and_deflated(const std::string& path, const std::string& name) {
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  const hid_t dataset = H5Dopen2(file, name.c_str(), H5P_DEFAULT);
  const hid_t plist = H5Dget_create_plist(dataset);
  const bool chunked = H5Pget_layout(plist) == H5D_CHUNKED;
  bool deflate = false;
  for (int f = 0; f < H5Pget_nfilters(plist); ++f) {
    unsigned flags = 0;
    size_t elements = 0;
    deflate = deflate || H5Pget_filter2(plist, static_cast<unsigned>(f), &flags, &elements, nullptr, 0, nullptr, nullptr) == H5Z_FILTER_DEFLATE;
  }
  H5Pclose(plist);
  H5Dclose(dataset);
  H5Fclose(file);
  return {chunked, deflate};
}

class DatasetFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = test::scratch_dir();
    path = dir + "/train.h5";
    dataset = generate_dataset(small_generated_heart(), small_graph(), options_with(500, 21), Communicator::world());
    write_dataset(path, dataset, "heart.h5", "patient1");
  }
  /// A copy of the file with dataset @p name rewritten by @p edit.
  template <class T, class Edit>
  std::string damaged(const std::string& name, Edit edit) const {
    const std::string copy = dir + "/damaged.h5";
    fs::copy_file(path, copy, fs::copy_options::overwrite_existing);
    h5::File file = h5::File::open_write(copy);
    std::vector<std::uint64_t> dims;
    std::vector<T> values = file.read<T>(name, &dims);
    edit(values, dims);
    file.write(name, values.data(), dims);
    return copy;
  }
  std::string read_error(const std::string& file, const HeartIdentity& heart) const {
    try {
      read_dataset(file, heart);
    } catch (const FileError& e) {
      return e.what();
    }
    return "no error";
  }
  std::string dir, path;
  InfarctDataset dataset;
};

TEST_F(DatasetFile, RoundTripIsExactAndMasksAreChunkedAndCompressed) {
  const InfarctDataset back = read_dataset(path, heart_identity(small_generated_heart()));
  expect_same(back, dataset);
  EXPECT_EQ(back.nodes, small_generated_heart().size());
  EXPECT_EQ(back.options.samples, 500);
  EXPECT_EQ(back.options.seed, 21u);
  EXPECT_EQ(back.options.min_fraction, 0.02);
  EXPECT_EQ(back.options.max_fraction, 0.40);
  EXPECT_EQ(back.options.compact_fraction, 0.5);
  const h5::File file = h5::File::open_read(path);
  EXPECT_EQ(h5::read_meta(file).schema, kDatasetSchema);
  EXPECT_EQ(file.attribute_string("/meta", "heart"), "patient1");
  EXPECT_NE(h5::read_meta(file).config_yaml.find("samples: 500"), std::string::npos);
  EXPECT_EQ(chunked_and_deflated(path, "/masks"), std::make_pair(true, true));
  // 500 × 600 one-byte values stored raw would be 300 kB; deflate takes 0/1 bytes to a fraction.
  EXPECT_LT(fs::file_size(path), 500u * 600u / 3);
}

TEST_F(DatasetFile, AnotherHeartIsRefusedNamingFileAndField) {
  HeartIdentity other = heart_identity(small_generated_heart());
  other.checksum ^= 1;
  const std::string message = read_error(path, other);
  EXPECT_NE(message.find(path), std::string::npos) << message;
  EXPECT_NE(message.find("/meta@heart_checksum"), std::string::npos) << message;
  EXPECT_NE(message.find("another heart"), std::string::npos) << message;
}

TEST_F(DatasetFile, EmptyTruncatedAndInconsistentFilesAreRefused) {
  const HeartIdentity heart = heart_identity(small_generated_heart());
  const std::string empty = dir + "/empty.h5";
  std::ofstream(empty).close();
  EXPECT_NE(read_error(empty, heart).find("not an HDF5 file"), std::string::npos) << read_error(empty, heart);

  const std::string truncated = dir + "/truncated.h5";
  fs::copy_file(path, truncated);
  fs::resize_file(truncated, fs::file_size(path) / 2);
  EXPECT_NE(read_error(truncated, heart).find(truncated), std::string::npos) << read_error(truncated, heart);

  const std::string no_samples = damaged<std::uint8_t>("/masks", [](auto& values, auto& dims) {
    values.clear();
    dims[0] = 0;
  });
  EXPECT_NE(read_error(no_samples, heart).find("/masks: no samples"), std::string::npos) << read_error(no_samples, heart);

  const std::string bad_value = damaged<std::uint8_t>("/masks", [](auto& values, auto&) { values[1234] = 2; });
  EXPECT_NE(read_error(bad_value, heart).find("/masks: value 2"), std::string::npos) << read_error(bad_value, heart);

  const std::string flipped = damaged<std::uint8_t>("/masks", [](auto& values, auto&) { values[77] ^= 1; });
  EXPECT_NE(read_error(flipped, heart).find("/samples/size_fraction"), std::string::npos) << read_error(flipped, heart);

  const std::string short_meta = damaged<double>("/samples/size_fraction", [](auto& values, auto& dims) {
    values.pop_back();
    dims[0] -= 1;
  });
  EXPECT_NE(read_error(short_meta, heart).find("/samples/size_fraction: shape"), std::string::npos)
      << read_error(short_meta, heart);

  const std::string bad_segment = damaged<std::uint8_t>("/samples/dominant_segment", [](auto& values, auto&) { values[3] = 19; });
  EXPECT_NE(read_error(bad_segment, heart).find("/samples/dominant_segment: 19"), std::string::npos)
      << read_error(bad_segment, heart);

  const std::string theta = dir + "/theta.h5";
  write_theta(theta, MatrixRM::Constant(small_generated_heart().size(), 1, 0.15), "", 1);
  EXPECT_NE(read_error(theta, heart).find("expected 'cardiobo.dataset'"), std::string::npos) << read_error(theta, heart);
}

}  // namespace
}  // namespace cardiobo

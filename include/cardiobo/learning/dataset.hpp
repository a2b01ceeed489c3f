#pragma once
/// @file learning/dataset.hpp
/// @brief Training data for the VAE (docs/dataset.md): infarct masks made by random region growing
///        on the k = 5 nearest-neighbour graph of the heart nodes, in two families ("random" and
///        "compact"), and on request coronary territories and segment unions, with per-sample metadata; generated over OpenMP threads and MPI ranks, and
///        the masks as floats for the VAE. Choices: docs/dataset.md. The dataset file
///        (cardiobo.dataset) that holds them: io/dataset_file.hpp.

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "cardiobo/support/comm.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/geometry/heart_identity.hpp"

namespace cardiobo {

/// @brief Neighbours per node of the growth graph (docs/dataset.md, as in the paper).
constexpr int kGrowthNeighbours = 5;

/// @brief How a mask is made. Stored as uint8 (0, 1, 2) in the dataset file.
enum class InfarctFamily : std::uint8_t {
  Random = 0,     ///< grown: add a frontier node chosen uniformly at random
  Compact = 1,    ///< grown: add the frontier node nearest to the region's current centroid
  Territory = 2,  ///< a coronary occlusion's core (geometry/coronary.hpp), not grown
  Segments = 3,   ///< a union of adjacent AHA segments, the shape FS searches
};

/// @brief "random", "compact", "territory" or "segments".
const char* family_name(InfarctFamily family);

/// @brief What `cardiobo dataset` generates.
struct DatasetOptions {
  long samples = 120000;         ///< number of masks (the paper used ~116k–155k per heart)
  std::uint64_t seed = 1;        ///< sample i draws from its own generator seeded from (seed, i)
  double min_fraction = 0.02;    ///< smallest target size, as a fraction of the heart's nodes
  double max_fraction = 0.40;    ///< largest target size
  double compact_fraction = 0.5; ///< probability that a grown sample belongs to the compact family
  /// Probability that a sample is a coronary territory instead of a grown region: the LAD, LCx or
  /// RCA occluded at a level uniform in [0, 0.8] of its course, transmural or subendocardial with
  /// equal odds, its core as the mask, drawn again until its size lies in [min, max]. 0 (the
  /// paper's set) draws no territory and leaves every grown sample as it was.
  double territory_fraction = 0.0;
  /// Probability that a sample is a union of 1–6 adjacent segments (AHA 17 + RV; adjacent: joined
  /// by an edge of the growth graph), grown segment by segment from a random one, drawn again
  /// until its size lies in [min, max]. territory_fraction + segment_fraction ≤ 1.
  double segment_fraction = 0.0;
};

/// @brief InputError naming the command-line flag (--samples, --min-size, --max-size,
///        --compact-fraction, --territory-fraction, --segment-fraction) when a value is out of
///        range: samples ≥ 1, 0 < min ≤ max < 1, the fractions in [0, 1], territories and
///        segments together at most 1.
void validate_dataset_options(const DatasetOptions& options);

/// @brief Smallest and largest target size in nodes for a heart of @p nodes nodes:
///        [max(1, ⌈min·N⌉), max(that, ⌊max·N⌋)]; the target is drawn uniformly from these integers.
std::pair<long, long> target_size_range(const DatasetOptions& options, long nodes);

/// @brief An undirected graph on the heart nodes in compressed-row form.
struct NeighbourGraph {
  std::vector<std::int64_t> offsets;     ///< N + 1 entries; the neighbours of i are [offsets[i], offsets[i+1])
  std::vector<std::int32_t> neighbours;  ///< sorted by index within each node's range
  long size() const { return static_cast<long>(offsets.size()) - 1; }
  long degree(long node) const { return static_cast<long>(offsets[node + 1] - offsets[node]); }
  const std::int32_t* begin(long node) const { return neighbours.data() + offsets[node]; }
  const std::int32_t* end(long node) const { return neighbours.data() + offsets[node + 1]; }
};

/// @brief The k-nearest-neighbour graph of @p nodes, symmetrised: i–j is an edge when j is among
///        the k nearest of i or i among the k nearest of j. A directed k-NN graph can have nodes
///        that no other node points to, which growth would never reach from elsewhere.
NeighbourGraph knn_graph(const Points& nodes, int k = kGrowthNeighbours);

/// @brief Number of connected components of @p graph (a generated heart has one).
long component_count(const NeighbourGraph& graph);

/// @brief Grows a region of exactly @p target_size nodes from @p seed_node on @p graph.
///        Random family: the frontier is the set of distinct non-member nodes adjacent to the
///        region, and each step adds one of them with equal probability (a node touching several
///        members is not more likely). Compact family: each step adds the frontier node nearest
///        (Euclidean) to the centroid of the current members, ties to the lower index. When the
///        frontier empties before the target (the seed's component is used up), growth continues
///        from the non-member node nearest to the centroid (ties: lower index), so the size is
///        always exact. Members are returned in the order they were added (seed first). @p rng
///        is used by the random family only.
std::vector<std::int32_t> grow_region(const NeighbourGraph& graph, const Points& nodes, std::int32_t seed_node,
                                      long target_size, InfarctFamily family, std::mt19937_64& rng);

/// @brief One generated infarct with its metadata.
struct InfarctSample {
  std::vector<std::int32_t> members;  ///< node indices in growth order, members[0] = seed_node
  InfarctFamily family = InfarctFamily::Random;
  std::int32_t seed_node = 0;
  double size_fraction = 0.0;          ///< members / heart nodes
  Eigen::Vector3d centre_mm = Eigen::Vector3d::Zero();  ///< mean of the members' coordinates
  std::uint8_t dominant_segment = 0;   ///< segment (1–18) holding most members; ties to the lower id
};

/// @brief Sample @p index of a data set: its own std::mt19937_64 seeded with
///        splitmix64(splitmix64(seed) XOR index) draws the family, then the target size, then the
///        seed node, then the growth steps; so the sample depends on (seed, index) only, not on
///        threads or ranks. With a territory or segment fraction a second generator, of the same
///        seed and index on another stream, decides territory, segments or grown and draws the
///        occlusion or the segments (such a sample's seed node is its first member). InputError
///        when no draw of a territory or segments sample fits the size range in 1 000.
InfarctSample generate_sample(const Heart& heart, const NeighbourGraph& graph, const DatasetOptions& options,
                              long index);

/// @brief A data set: S masks over the N nodes of one heart, and per-sample metadata.
struct InfarctDataset {
  HeartIdentity heart;
  DatasetOptions options;
  long nodes = 0;
  std::vector<std::uint8_t> masks;           ///< S×N row-major; 1 infarct (θ = 0.5), 0 healthy (θ = 0.15)
  std::vector<double> size_fraction;         ///< S
  std::vector<std::int32_t> seed_node;       ///< S
  Points centre_mm;                          ///< S×3
  std::vector<std::uint8_t> dominant_segment;///< S, 1–18
  std::vector<std::uint8_t> family;          ///< S, InfarctFamily values
  long samples() const { return static_cast<long>(size_fraction.size()); }
  /// @brief The masks as an S×N matrix view.
  Eigen::Map<const Eigen::Matrix<std::uint8_t, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> mask_matrix() const {
    return {masks.data(), samples(), nodes};
  }
};

/// @brief Generates options.samples samples for @p heart. Each rank of @p comm computes a
///        contiguous share of the indices on its OpenMP threads (progress logged with rate and
///        ETA); the shares are gathered to rank 0, which returns the whole set. Other ranks return
///        the set without samples. InputError for invalid options or a heart without segments.
InfarctDataset generate_dataset(const Heart& heart, const NeighbourGraph& graph, const DatasetOptions& options,
                                const Communicator& comm);

/// @brief How masks_as_float maps a mask value m ∈ {0, 1}.
enum class MaskScale {
  Theta,  ///< θ = 0.15 + 0.35·m (healthy 0.15, infarct 0.5, the paper's levels)
  Unit,   ///< x = (θ − 0.15)/0.35 = m, the VAE's Bernoulli target (docs/vae.md)
};

/// @brief Rows [first, first + count) of the masks as floats (count < 0: to the end).
Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> masks_as_float(const InfarctDataset& dataset,
                                                                                    MaskScale scale, long first = 0,
                                                                                    long count = -1);

}  // namespace cardiobo

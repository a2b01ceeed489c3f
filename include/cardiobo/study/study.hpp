#pragma once
/// @file study/study.hpp
/// @brief A study (`cardiobo experiment`, docs/study.md): hearts, cases of infarcts made of AHA
///        segments (listed, or drawn by a seeded generator over a size range), methods with their
///        options, the noise and the seeds. Read from YAML by io/study_config.hpp; run by
///        study_runner.hpp through the estimators of estimator.hpp.

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "cardiobo/inference/acquisition.hpp"
#include "cardiobo/inference/estimator.hpp"
#include "cardiobo/inference/latent_posterior.hpp"
#include "cardiobo/geometry/coronary.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/inference/metrics.hpp"

namespace cardiobo {

/// @brief One heart of a study: its prepared file and the VAEs trained for it, by name.
struct StudyHeart {
  std::string name;
  std::string heart_file;  ///< `cardiobo prepare` output
  std::vector<std::pair<std::string, std::string>> vaes;  ///< (name, file); the first is "default"
  /// A finer discretisation of the same patient (its own prepared file) on which the measured ECG
  /// is simulated, θ carried by nearest node; empty: the measurement uses the heart itself (the
  /// inverse crime of the paper's synthetic study).
  std::string measure_on;
};

/// @brief One infarct of one heart: AHA segments (1–17, 18 = RV) at θ_infarct, the rest healthy;
///        or a θ given node by node (a user's scar, an earlier estimate), read from a file by io.
struct StudyCase {
  std::string id;  ///< unique; names the case's outputs
  std::string heart;
  std::vector<int> segments;  ///< empty for a case of a given θ
  std::optional<CoronaryOcclusion> occlusion;  ///< a coronary occlusion's infarct (geometry/coronary.hpp)
  std::string theta_file;     ///< the file a listed case's θ is read from ("" for segments and blobs)
  Eigen::VectorXd theta;      ///< a given θ on the heart's nodes (theta_file's, filled by io; a blob's)
  /// @brief Whether the case's truth is a given θ rather than segments.
  bool given_theta() const { return !theta_file.empty() || theta.size() > 0; }
};

/// @brief Draws @p per_heart cases per heart: connected combinations of adjacent segments whose
///        node fraction lies in [min_fraction, max_fraction], at most max_segments each, all
///        distinct, their first segments spread over the heart.
struct CaseGenerator {
  long per_heart = 0;
  double min_fraction = 0.02, max_fraction = 0.40;
  long max_segments = 6;
  std::uint64_t seed = 1;
};

/// @brief Draws @p per_heart region-grown infarcts per heart (docs/study.md, "Blob cases"): the VAE
///        data set's growth (learning/dataset.hpp: the random and compact families, a target size
///        uniform in [min_fraction, max_fraction]) from the study's own seed, so that the cases are
///        not masks the VAE was trained on; θ = theta on the region, healthy elsewhere.
struct BlobGenerator {
  long per_heart = 0;
  double min_fraction = 0.02, max_fraction = 0.40;
  double compactness = 0.5;  ///< the probability that a blob grows compact (toward its centroid)
  double theta = 0.5;
  std::uint64_t seed = 1;
};

/// @brief Draws @p per_heart coronary occlusions per heart (docs/study.md, "Territory cases"): the
///        artery in turn LAD, LCx, RCA from a seeded start, the position uniform in
///        [min_position, max_position], transmural with probability transmural_fraction (else
///        subendocardial), the core's θ and the border zone those of @p infarct.
struct TerritoryGenerator {
  long per_heart = 0;
  double min_position = 0.0, max_position = 0.6;
  double transmural_fraction = 0.5;
  CoronaryOcclusion infarct;  ///< every occlusion's θ and border zone; artery, position, layer drawn
  std::uint64_t seed = 1;
};

enum class StudyMethodKind { BoVae, Segments, Hierarchy };
/// @brief The kind's name in study files, run files and results: "bo-vae", "fs", "fh".
std::string to_string(StudyMethodKind kind);
/// @brief The kind named @p text; std::nullopt for any other text.
std::optional<StudyMethodKind> parse_study_method_kind(const std::string& text);
/// @brief Every kind's name, in the enum's order.
std::vector<std::string> study_method_kind_names();

/// @brief One method of a study and its options.
struct StudyMethod {
  std::string name;  ///< unique; a column of the results ("bo-ei-post1", "fs", ...)
  StudyMethodKind kind = StudyMethodKind::BoVae;
  // BO-VAE
  AcquisitionKind acquisition = AcquisitionKind::EiPost1;
  long budget = 105;
  long initial_points = 0;      ///< 0: default_initial_points(d)
  std::string vae = "default";  ///< which of the heart's VAEs
  /// > 0: after the latent search, this many evaluations refining θ itself — one offset per
  /// segment added to the best decoded θ, BOBYQA (make_segment_estimator with an anchor).
  long refine_budget = 0;
  /// > 0: the refinement's offsets are this many smooth bumps (smooth_bump_basis), not the segments.
  long refine_bumps = 0;
  /// The latent search's model: false, a GP of the misfit (the paper); true, the composite model
  /// of the ECG (make_composite_latent_estimator; plain EI, q = 1).
  bool composite = false;
  ThetaDecoding decoding;       ///< θ from the decoder's x̂: the paper's mean, or binary
  long gp_refit_every = 5;      ///< EstimateOptions::gp_refit_every
  long gp_random_starts = 4;    ///< EstimateOptions::gp_random_starts
  double gp_noise_min = 1e-6;   ///< EstimateOptions::gp_noise_min
  /// P(infarct)'s tempered likelihood (LatentUncertaintyOptions::temperature). Not part of the
  /// run's options: a change samples the posterior of a finished search again, the search stays.
  double posterior_temperature = kDefaultPosteriorTemperature;
  // FS and FH
  SegmentSearchOptions segments;
  HierarchySearchOptions hierarchy;
};

struct StudyConfig {
  std::string name;
  std::string source;  ///< the YAML file, for messages
  std::vector<StudyHeart> hearts;
  std::vector<StudyCase> cases;  ///< listed
  CaseGenerator generator;       ///< drawn in addition (per_heart 0: none)
  BlobGenerator blobs;           ///< drawn in addition (per_heart 0: none)
  TerritoryGenerator territories;  ///< drawn in addition (per_heart 0: none)
  std::vector<StudyMethod> methods;
  std::string reference_method;  ///< the paired tests compare every other method with this one
  double snr_db = 20.0;
  std::uint64_t seed = 1;        ///< noise and optimiser seeds derive from it and the case
  long batch_size = 1;           ///< q of every BO method
  long max_fields_per_run = 0;   ///< ensemble size cap (0: all pending fields of a heart at once)
  std::vector<std::string> simulation_set;  ///< "key=value" overrides of the forward-model config
};

/// @brief One case × method of a study: what ran, what it found, how it scored.
struct StudyRun {
  std::string case_id, heart, method, kind;  ///< kind: to_string(StudyMethodKind)
  std::vector<int> segments;                 ///< the case's infarct
  std::string options;                       ///< the method's options as text (study_method_options)
  std::string inputs;                        ///< checksums of its measured ECG and VAE ("" in older files)
  bool finished = false;                     ///< false: a checkpoint
  EstimatorReport report;
  double seconds = 0.0;                      ///< its share of the wall time (EstimationTask::seconds)
  Eigen::VectorXd truth;                     ///< N
  std::optional<EstimateMetrics> metrics;    ///< finished runs
  /// Dice of the truth's own encode → decode through the VAE named @p vae, read by the run's
  /// decoding (the share of the error the VAE's approximation alone accounts for): a BO-VAE run's
  /// own VAE, the heart's default (its mean) for FS and FH; NaN without a VAE.
  double vae_reconstruction_dice = std::numeric_limits<double>::quiet_NaN();
  /// The misfit f = −‖Y_meas − Y(θ)‖² of that encode → decode: a best_value below it is the
  /// search's miss, a point of its own latent space it did not find. NaN without a VAE.
  double vae_reconstruction_value = std::numeric_limits<double>::quiet_NaN();
  /// The misfit of the truth itself on the model heart: a best_value at or above it means the
  /// objective cannot tell the estimate from the truth (noise, and the model's error with measure_on).
  double truth_value = std::numeric_limits<double>::quiet_NaN();
  /// The misfit of no infarct at all (θ healthy everywhere) on the model heart: how far the
  /// infarct shows in the ECG above the noise (healthy_value − truth_value). NaN until measured.
  double healthy_value = std::numeric_limits<double>::quiet_NaN();
  std::string vae = "default";
  /// BO-VAE runs once finished: the posterior of their latent search (latent_posterior.hpp).
  std::optional<LatentUncertainty> uncertainty;
};

/// @brief "kind=fs budget=1000 initial_step=0.1 ..." — every option that shapes the run.
std::string study_method_options(const StudyMethod& method);

/// @brief InputError "<where>: @options: ..." unless @p run ran @p method as it stands now (a run
///        kept from an earlier start belongs to the study only then).
void require_same_method(const std::string& where, const StudyRun& run, const StudyMethod& method);

/// @brief The nodes a truth θ calls infarcted (θ ≥ kTruthInfarctThreshold, the rule of the Dice).
std::vector<bool> truth_infarct_mask(const Eigen::VectorXd& truth);

/// @brief A run's P(infarct) per node: a latent search's posterior, or FS's and FH's point estimate
///        read as a certain one (1 where θ is at or above its Otsu threshold, the rule of its Dice);
///        empty for a BO-VAE run without its posterior and a run without an estimate.
Eigen::VectorXd run_infarct_probability(const StudyRun& run);

/// @brief The fraction of @p heart's nodes in @p segments.
double segment_fraction(const Heart& heart, const std::vector<int>& segments);

/// @brief Pairs of segments with nodes closer than 1.5 spacings (adjacency[s] lists the neighbours
///        of segment s, 0..kSegmentCount).
std::vector<std::vector<int>> segment_adjacency(const Heart& heart);

/// @brief The cases of @p generator on @p heart, ids "<heart>-g<k>". InputError when the heart
///        cannot give that many distinct cases in the size range.
std::vector<StudyCase> generate_segment_cases(const Heart& heart, const std::string& heart_name,
                                              const CaseGenerator& generator, std::uint64_t heart_index);

/// @brief The blobs of @p generator on @p heart, ids "<heart>-b<k>", each a case of a given θ.
std::vector<StudyCase> generate_blob_cases(const Heart& heart, const std::string& heart_name,
                                           const BlobGenerator& generator, std::uint64_t heart_index);

/// @brief The occlusions of @p generator on @p heart, ids "<heart>-t<k>".
std::vector<StudyCase> generate_territory_cases(const Heart& heart, const std::string& heart_name,
                                                const TerritoryGenerator& generator, std::uint64_t heart_index);

/// @brief "segments=7,8 theta=0.5": the infarct_theta specification of a segment case.
std::string infarct_specification(const StudyCase& study_case);

}  // namespace cardiobo

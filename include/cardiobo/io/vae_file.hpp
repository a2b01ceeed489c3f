#pragma once
/// @file io/vae_file.hpp
/// @brief The VAE file (cardiobo.vae, docs/file-formats.md): a trained VAE of one heart with its
///        architecture, normalisation, flat float32 parameters (per-layer shapes for readers in
///        other languages), training options and curve, Adam state, the latent priors
///        (docs/latent-priors.md) and the held-out reconstruction Dice. The same schema without priors is
///        the training checkpoint `cardiobo train` writes after every epoch. Also the codes file
///        (cardiobo.codes) that `cardiobo encode` writes.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "cardiobo/geometry/heart_identity.hpp"
#include "cardiobo/learning/latent_prior.hpp"
#include "cardiobo/learning/vae.hpp"

namespace cardiobo {

constexpr const char* kVaeSchema = "cardiobo.vae";
constexpr std::int64_t kVaeSchemaVersion = 1;
constexpr const char* kCodesSchema = "cardiobo.codes";
constexpr std::int64_t kCodesSchemaVersion = 1;

/// @brief Names of the six layers of vae_layers(), in order, as they appear under /layers.
const std::vector<std::string>& vae_layer_names();

/// @brief Which training data a VAE was trained on: a resumed run must see the same rows.
struct TrainingDataIdentity {
  std::string path;            ///< the dataset file as given on the command line
  long samples = 0;            ///< rows trained on (the first --max-samples of the file, or all)
  std::uint64_t checksum = 0;  ///< FNV-1a 64 of those rows' mask bytes (mask_checksum)
  bool operator==(const TrainingDataIdentity& other) const {
    return samples == other.samples && checksum == other.checksum;  // the path may move
  }
};

/// @brief FNV-1a 64-bit hash (fnv1a64, hash.hpp) of the S×N row-major mask bytes:
///        any changed, added or reordered sample changes it.
std::uint64_t mask_checksum(const MaskMatrix& masks);

/// @brief Reconstruction quality on the held-out split (docs/vae.md: Dice of the mask and the
///        decoded encoder mean thresholded at its Otsu threshold).
struct VaeEvaluation {
  std::vector<std::int64_t> samples;  ///< held-out rows of the data
  std::vector<double> dice;           ///< one per held-out row
  double mean_dice = 0.0;
};

/// @brief Everything in a VAE file. A checkpoint has neither priors nor evaluation.
struct VaeFile {
  HeartIdentity heart;
  std::string heart_name;  ///< the patient's name from the heart file
  std::string heart_file;  ///< the heart file as given on the command line (provenance only)
  TrainingDataIdentity data;
  AdamOptions adam;
  VaeState state;  ///< architecture, normalisation, options, parameters, Adam state, epoch, curve
  std::string trained_on;  ///< the engine's description, e.g. "cpu (float32, 1 threads)"
  std::optional<VaePriors> priors;
  std::optional<VaeEvaluation> evaluation;
  bool is_checkpoint() const { return !priors.has_value(); }
};

/// @brief Writes @p vae atomically to @p path (through "<path>.tmp", so an earlier file at
///        @p path survives any failure). InputError when the parts disagree in size.
void write_vae_file(const std::string& path, const VaeFile& vae);

/// @brief Reads and checks a VAE file (or checkpoint). FileError "<path>: <field>: problem" for
///        another schema, a missing field, a length that disagrees with the architecture, a
///        non-finite parameter or moment, an epoch count that disagrees with the curve, or
///        priors of the wrong dimension.
VaeFile read_vae_file(const std::string& path);

/// @brief FileError "<path>: /meta@heart_checksum: made for another heart (...)" unless the VAE
///        read from @p path was trained for @p heart.
void require_same_heart(const std::string& path, const VaeFile& vae, const HeartIdentity& heart);

/// @brief What `cardiobo encode` writes: q(z | x) of each input row, and the dataset's per-sample
///        metadata when the input was a dataset file (so plots can colour by size and segment).
struct LatentCodes {
  HeartIdentity heart;
  std::string vae_path, source_path, source_schema;
  FloatMatrixRM mean, log_variance;  ///< samples × d
  /// Copied from a dataset file; empty for a θ file.
  std::vector<double> size_fraction;
  std::vector<std::uint8_t> dominant_segment, family;
  std::vector<std::int32_t> seed_node;
  Points centre_mm;
};

/// @brief Writes the codes file atomically; InputError when the metadata lengths disagree.
void write_codes_file(const std::string& path, const LatentCodes& codes);

}  // namespace cardiobo

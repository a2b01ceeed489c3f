// The dataset file (cardiobo.dataset, docs/file-formats.md): infarct masks and their metadata.

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <string>

#include "cardiobo/support/error.hpp"
#include "cardiobo/geometry/infarct.hpp"
#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/dataset_file.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/io/heart_identity.hpp"
#include "io/yaml_number.hpp"

namespace cardiobo {

namespace {

std::string options_yaml(const DatasetOptions& options, const std::string& heart_file) {
  YAML::Node dataset;
  dataset["heart"] = heart_file;
  dataset["samples"] = options.samples;
  dataset["seed"] = options.seed;
  dataset["min_size"] = yaml_number(options.min_fraction);
  dataset["max_size"] = yaml_number(options.max_fraction);
  dataset["compact_fraction"] = yaml_number(options.compact_fraction);
  dataset["territory_fraction"] = yaml_number(options.territory_fraction);
  dataset["segment_fraction"] = yaml_number(options.segment_fraction);
  dataset["neighbours"] = kGrowthNeighbours;
  YAML::Node root;
  root["dataset"] = dataset;
  YAML::Emitter out;
  out << root;
  return std::string(out.c_str()) + "\n";
}

}  // namespace

void write_dataset(const std::string& path, const InfarctDataset& dataset, const std::string& heart_file,
                   const std::string& heart_name) {
  const auto samples = static_cast<std::uint64_t>(dataset.samples());
  AtomicOutput output(path);
  {
    h5::File file = h5::File::create(output.temporary_path());
    file.set_display_name(path);
    h5::write_meta(file, kDatasetSchema, kDatasetSchemaVersion, options_yaml(dataset.options, heart_file),
                   dataset.options.seed);
    file.set_attribute("/meta", "heart", heart_name);
    write_heart_identity(file, dataset.heart);
    // uint8 0/1 rows deflate to a few percent of their size; the default ≈ 1 MiB chunks of whole
    // rows let a reader fetch a batch of samples without inflating the whole set.
    file.write("/masks", dataset.masks.data(), {samples, static_cast<std::uint64_t>(dataset.nodes)});
    file.set_attribute("/masks", "layout", std::string("samples x nodes; 1 = infarct, 0 = healthy"));
    file.set_attribute("/masks", "theta_infarct", kInfarctTheta);
    file.set_attribute("/masks", "theta_healthy", kHealthyTheta);
    file.write("/samples/size_fraction", dataset.size_fraction);
    file.write("/samples/seed_node", dataset.seed_node);
    file.write_matrix("/samples/centre_mm", dataset.centre_mm);
    file.write("/samples/dominant_segment", dataset.dominant_segment);
    file.write("/samples/family", dataset.family);
    file.set_attribute("/samples", "family_names", std::string("0 random, 1 compact, 2 territory, 3 segments"));
    file.set_attribute("/samples", "neighbours", static_cast<std::int64_t>(kGrowthNeighbours));
    file.set_attribute("/samples", "min_size", dataset.options.min_fraction);
    file.set_attribute("/samples", "max_size", dataset.options.max_fraction);
    file.set_attribute("/samples", "compact_fraction", dataset.options.compact_fraction);
    file.set_attribute("/samples", "territory_fraction", dataset.options.territory_fraction);
    file.set_attribute("/samples", "segment_fraction", dataset.options.segment_fraction);
    file.close();
  }
  output.commit();
}

InfarctDataset read_dataset(const std::string& path, const HeartIdentity& expected) {
  const h5::File file = h5::File::open_read(path);
  const h5::Meta meta = h5::require_schema(file, kDatasetSchema, kDatasetSchemaVersion);
  InfarctDataset dataset;
  dataset.heart = read_heart_identity(file);
  require_same_heart(file, dataset.heart, expected);
  auto fail = [&](const std::string& field, const std::string& problem) -> void {
    throw FileError(path + ": " + field + ": " + problem);
  };

  dataset.nodes = expected.nodes;
  std::vector<std::uint64_t> dims;
  dataset.masks = file.read<std::uint8_t>("/masks", &dims);
  if (dims.size() != 2 || dims[1] != static_cast<std::uint64_t>(expected.nodes)) {
    fail("/masks", "expected samples × " + std::to_string(expected.nodes) + " (one column per heart node)");
  }
  const long samples = static_cast<long>(dims[0]);
  if (samples == 0) fail("/masks", "no samples");
  dataset.size_fraction = file.read_vector<double>("/samples/size_fraction", samples);
  dataset.seed_node = file.read_vector<std::int32_t>("/samples/seed_node", samples);
  dataset.centre_mm = file.read_matrix<double>("/samples/centre_mm", samples, 3);
  dataset.dominant_segment = file.read_vector<std::uint8_t>("/samples/dominant_segment", samples);
  dataset.family = file.read_vector<std::uint8_t>("/samples/family", samples);
  dataset.options.samples = samples;
  dataset.options.seed = meta.seed;
  dataset.options.min_fraction = file.attribute_double("/samples", "min_size");
  dataset.options.max_fraction = file.attribute_double("/samples", "max_size");
  dataset.options.compact_fraction = file.attribute_double("/samples", "compact_fraction");
  // Sets written before territories were a family have none.
  if (file.has_attribute("/samples", "territory_fraction")) {
    dataset.options.territory_fraction = file.attribute_double("/samples", "territory_fraction");
  }
  if (file.has_attribute("/samples", "segment_fraction")) {
    dataset.options.segment_fraction = file.attribute_double("/samples", "segment_fraction");
  }

  // A damaged or hand-edited file shows as metadata that disagree with the masks: refuse it here
  // rather than train a VAE on it.
  const auto masks = dataset.mask_matrix();
  for (long s = 0; s < samples; ++s) {
    const std::string sample = " (sample " + std::to_string(s) + ")";
    long members = 0;
    for (long i = 0; i < dataset.nodes; ++i) {
      const std::uint8_t m = masks(s, i);
      if (m > 1) fail("/masks", "value " + std::to_string(m) + " at node " + std::to_string(i) + sample + ", expected 0 or 1");
      members += m;
    }
    if (members == 0) fail("/masks", "an empty mask" + sample);
    if (std::lround(dataset.size_fraction[static_cast<size_t>(s)] * static_cast<double>(dataset.nodes)) != members) {
      fail("/samples/size_fraction", "does not match the mask's " + std::to_string(members) + " nodes" + sample);
    }
    const std::int32_t seed = dataset.seed_node[static_cast<size_t>(s)];
    if (seed < 0 || seed >= dataset.nodes || masks(s, seed) != 1) {
      fail("/samples/seed_node", std::to_string(seed) + " is not a node of the mask" + sample);
    }
    const std::uint8_t segment = dataset.dominant_segment[static_cast<size_t>(s)];
    if (segment < 1 || segment > kSegmentCount) {
      fail("/samples/dominant_segment", std::to_string(segment) + " outside 1.." + std::to_string(kSegmentCount) + sample);
    }
    if (dataset.family[static_cast<size_t>(s)] > static_cast<std::uint8_t>(InfarctFamily::Segments)) {
      fail("/samples/family", std::to_string(dataset.family[static_cast<size_t>(s)]) + sample + ", expected 0, 1, 2 or 3");
    }
  }
  if (!dataset.centre_mm.allFinite()) fail("/samples/centre_mm", "holds NaN or infinite values");
  return dataset;
}

}  // namespace cardiobo

// cardiobo dataset: random-region-growing infarct masks for VAE training (docs/dataset.md) into a
// dataset file.

#include <omp.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <unistd.h>

#include "app/app.hpp"
#include "cardiobo/support/comm.hpp"
#include "cardiobo/learning/dataset.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/dataset_file.hpp"
#include "cardiobo/io/geometry_file.hpp"

namespace cardiobo::app {

namespace {

struct DatasetCommandOptions {
  std::string heart_file;
  std::string output;
  DatasetOptions dataset;
};

int run_dataset(const DatasetCommandOptions& options) {
  const Communicator world = Communicator::world();
  validate_dataset_options(options.dataset);
  refuse_outputs_over_inputs({options.output}, {options.heart_file});
  // Every rank checks what it reads and where rank 0 will write, so that a bad input stops all
  // of them before the gather rather than leaving some waiting for the others.
  { const AtomicOutput probe(options.output); }
  const Geometry geometry = read_geometry(options.heart_file);
  const Heart& heart = geometry.heart;
  // The masks are one byte per node and sample, held in memory until written.
  const double mask_bytes = static_cast<double>(options.dataset.samples) * static_cast<double>(heart.size());
  const double memory_bytes = static_cast<double>(sysconf(_SC_PHYS_PAGES)) * static_cast<double>(sysconf(_SC_PAGE_SIZE));
  if (mask_bytes > 0.5 * memory_bytes) {
    throw InputError(fmt::format("dataset: --samples {}: {} samples × {} nodes are {:.3g} GB of masks, more than half of "
                                 "this machine's {:.3g} GB of memory",
                                 options.dataset.samples, options.dataset.samples, heart.size(), mask_bytes / 1e9,
                                 memory_bytes / 1e9));
  }

  auto start = std::chrono::steady_clock::now();
  const NeighbourGraph graph = knn_graph(heart.nodes);
  const long components = component_count(graph);
  const auto [smallest, largest] = target_size_range(options.dataset, heart.size());
  spdlog::info("heart '{}': {} nodes; {}-NN graph (symmetrised): {:.1f} neighbours per node, {} component{}",
               geometry.name, heart.size(), kGrowthNeighbours,
               static_cast<double>(graph.neighbours.size()) / static_cast<double>(heart.size()), components,
               components == 1 ? "" : "s (a region that fills one continues in the nearest other)");
  spdlog::info("generating {} samples (seed {}): sizes {}–{} nodes, {:.0f}% compact, on {} rank(s) × {} thread(s)",
               options.dataset.samples, options.dataset.seed, smallest, largest, 100.0 * options.dataset.compact_fraction,
               world.size(), omp_get_max_threads());
  const InfarctDataset dataset = generate_dataset(heart, graph, options.dataset, world);
  const double generate_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!world.is_root()) return 0;
  spdlog::info("generated {} samples in {:.2f} s ({:.3g} samples/s)", dataset.samples(), generate_s,
               static_cast<double>(dataset.samples()) / generate_s);

  start = std::chrono::steady_clock::now();
  write_dataset(options.output, dataset, options.heart_file, geometry.name);
  const double write_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::error_code ec;
  const double megabytes = static_cast<double>(std::filesystem::file_size(options.output, ec)) / 1e6;
  spdlog::info("wrote {} ({:.1f} MB, {:.2f} bytes per node-sample) in {:.2f} s", options.output, megabytes,
               1e6 * megabytes / (static_cast<double>(dataset.samples()) * static_cast<double>(heart.size())), write_s);
  return 0;
}

}  // namespace

Runner register_dataset(CLI::App& app) {
  auto options = std::make_shared<DatasetCommandOptions>();
  CLI::App* command = app.add_subcommand(
      "dataset", "Generate random-region-growing infarct masks (+ metadata) on a heart, the VAE's training set");
  command->add_option("heart", options->heart_file, "Heart file (`cardiobo geometry`; prepare is not needed)")->required();
  command->add_option("-o,--output", options->output, "Dataset file to write (HDF5), e.g. train.h5")->required();
  command->add_option("--samples", options->dataset.samples, "Number of infarct masks")->capture_default_str();
  command->add_option("--seed", options->dataset.seed, "Random seed; sample i depends only on (seed, i)")
      ->capture_default_str()
      ->check(seed_range());
  command->add_option("--min-size", options->dataset.min_fraction,
                      "Smallest infarct, as a fraction of the heart's nodes, in (0, 1)")
      ->capture_default_str();
  command->add_option("--max-size", options->dataset.max_fraction,
                      "Largest infarct, as a fraction of the heart's nodes, in (0, 1); sizes are uniform between")
      ->capture_default_str();
  command->add_option("--territory-fraction", options->dataset.territory_fraction,
                      "Share of samples that are coronary territories (an occluded LAD, LCx or RCA's core) instead of "
                      "grown regions (docs/dataset.md)")
      ->capture_default_str();
  command->add_option("--segment-fraction", options->dataset.segment_fraction,
                      "Share of samples that are unions of 1–6 adjacent AHA segments instead of grown regions")
      ->capture_default_str();
  command->add_option("--compact-fraction", options->dataset.compact_fraction,
                      "Share of samples grown compactly (nearest node to the centroid first) rather than at random")
      ->capture_default_str();
  command->footer(
      "Each infarct grows from a random seed node on the 5-nearest-neighbour graph of the heart nodes to a\n"
      "size drawn uniformly between --min-size and --max-size (docs/dataset.md). The output is the same for\n"
      "any number of OpenMP threads (OMP_NUM_THREADS) and MPI ranks (mpirun -n R).");
  return [options](const Device&) { return run_dataset(*options); };
}

}  // namespace cardiobo::app

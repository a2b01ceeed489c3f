#pragma once
// The inputs of the `cardiobo estimate` suites (tests/regression/test_cli_estimate.cpp and
// tests/mpi/test_cli_estimate_mpi.cpp) and of `cardiobo experiment`: a tiny VAE of the shared 600-node heart trained by the
// CLI, a synthetic measurement, and a VAE of another heart; plus a reader of the trace.

#include <Eigen/Core>
#include <filesystem>
#include <algorithm>
#include <fstream>
#include <sstream>
#include <vector>
#include <string>
#include <unistd.h>

#include "cardiobo/inference/bayes_opt.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "test_support.hpp"

namespace cardiobo::test {

/// 150 ms covers the depolarisation of the small heart (its QRS lasts ~60–80 ms) and some of the
/// plateau, which is where an infarct's lower excitability shows; shorter keeps the tests quick.
inline constexpr const char* kShort = " --set time.duration_ms=150";

/// The inputs every test reads: a tiny VAE of the shared heart, a synthetic measurement of
/// segments 7,8 and a VAE of another heart. ctest runs every test in a process of its own, so they
/// are built once per cardiobo executable into a folder that appears by one atomic rename (the
/// scheme of test_support.cpp's shared heart).
struct EstimateInputs {
  bool ok = false;
  std::string log, heart, vae, measured, other_vae;
};

inline const EstimateInputs& estimate_inputs() {
  namespace fs = std::filesystem;
  static const EstimateInputs inputs = [] {
    EstimateInputs in;
    const auto& shared = test::shared_prepared_heart();
    if (!shared.ok) {
      in.log = shared.log;
      return in;
    }
    in.heart = shared.prepared;
    std::error_code ec;
    const auto size = fs::file_size(test::cardiobo_executable(), ec);
    const auto time = fs::last_write_time(test::cardiobo_executable(), ec).time_since_epoch().count();
    const fs::path cache =
        fs::temp_directory_path() / ("cardiobo_cli_estimate_" + std::to_string(size) + "_" + std::to_string(time));
    if (!fs::exists(cache / "done")) {
      const fs::path folder = fs::temp_directory_path() / ("cardiobo_estimate_" + std::to_string(::getpid()));
      fs::create_directories(folder);
      const std::string f = folder.string();
      for (const std::string& command :
           {"dataset -q " + in.heart + " -o " + f + "/train.h5 --samples 3000 --seed 2",
            "train -q " + in.heart + " " + f + "/train.h5 -o " + f + "/vae.h5 --epochs 8 --hidden 128 --seed 3",
            "synth -q " + in.heart + " --infarct \"segments=7,8 theta=0.5\"" + kShort + " --seed 4 -o " + f +
                "/measured.h5",
            "geometry -q --nodes 420 -o " + f + "/other.h5",
            "dataset -q " + f + "/other.h5 -o " + f + "/other_train.h5 --samples 200",
            "train -q " + f + "/other.h5 " + f + "/other_train.h5 -o " + f + "/other_vae.h5 --epochs 1 --hidden 16"}) {
        const auto run = run_cardiobo(command);
        in.log += command + "\n" + run.output;
        if (run.exit_code != 0) return in;
      }
      std::ofstream(folder / "done") << "ok\n";
      fs::rename(folder, cache, ec);  // fails harmlessly when another test got there first
      if (ec) fs::remove_all(folder);
    }
    in.vae = (cache / "vae.h5").string();
    in.measured = (cache / "measured.h5").string();
    in.other_vae = (cache / "other_vae.h5").string();
    in.ok = fs::exists(cache / "done");
    return in;
  }();
  return inputs;
}

/// The CI study cut for tests that compare two runs of it (ensemble against one field per run, MPI
/// against serial): its listed and one generated case, one method of each kind (BO-VAE with its refinement, and with the composite model) at the smallest
/// budgets that still leave each a search (FS needs 2p + 1 = 37 points), 60 ms simulated (the
/// depolarisation's first part: enough to tell two runs apart).
inline constexpr const char* kQuickStudy = R"(name: quick
snr_db: 20
seed: 7
batch: 1
reference: bo-ei-post1
simulation: {time: {duration_ms: 60}}
hearts:
  - {name: small, heart: small.h5, vae: small_vae.h5}
cases:
  list:
    - {id: small-lateral, heart: small, segments: [5, 6, 11, 12]}
  generate: {per_heart: 1, min_fraction: 0.05, max_fraction: 0.25, max_segments: 3, seed: 3}
methods:
  - {name: bo-ei-post1, kind: bo-vae, acquisition: ei-post1, budget: 12, refine: 37}
  - {name: bo-composite, kind: bo-vae, model: composite, budget: 10}
  - {name: fs, kind: fs, budget: 40}
  - {name: fh, kind: fh, budget: 24, initial_partitions: 4, per_partition: 5, max_active: 4, min_partition_nodes: 20}
)";

/// A folder with ci.yaml (or @p yaml_text under that name) and its inputs beside it (the fixture's
/// heart and VAE).
inline std::string study_folder(const std::string& yaml_text = "") {
  namespace fs = std::filesystem;
  const EstimateInputs& in = estimate_inputs();
  const fs::path folder = scratch_dir();
  fs::copy_file(in.heart, folder / "small.h5");
  fs::copy_file(in.vae, folder / "small_vae.h5");
  fs::copy_file(in.other_vae, folder / "other_vae.h5");
  if (yaml_text.empty()) {
    fs::copy_file(source_path("configs/experiments/ci.yaml"), folder / "ci.yaml");
  } else {
    std::ofstream(folder / "ci.yaml") << yaml_text;
  }
  return folder.string();
}

/// results.csv without its seconds column (wall time differs between runs).
inline std::string csv_without_seconds(const std::string& path) {
  std::ifstream in(path);
  std::string line, out;
  size_t seconds = std::string::npos;  // the column, from the header
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream row(line);
    std::string cell;
    while (std::getline(row, cell, ',')) cells.push_back(cell);
    if (seconds == std::string::npos) seconds = static_cast<size_t>(std::find(cells.begin(), cells.end(), "seconds") - cells.begin());
    for (size_t i = 0; i < cells.size(); ++i) {
      if (i != seconds) out += cells[i] + ",";
    }
    out += "\n";
  }
  return out;
}

/// The trace of an estimate (or checkpoint) file as a BayesOptState, for same_trace.
inline BayesOptState read_trace(const std::string& path) {
  const h5::File file = h5::File::open_read(path);
  BayesOptState state;
  const long d = file.attribute_int("/trace", "dimension");
  state.iterations = file.attribute_int("/trace", "iterations");
  const std::vector<double> values = file.read_vector<double>("/trace/values", -1);
  state.values = Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<long>(values.size()));
  state.points = file.read_matrix<double>("/trace/points", state.values.size(), d);
  for (std::int64_t i : file.read_vector<std::int64_t>("/trace/iteration", state.values.size())) {
    state.point_iteration.push_back(static_cast<long>(i));
  }
  state.hyperparameters = file.read_matrix<double>("/trace/hyperparameters", state.iterations, d + 2);
  return state;
}

}  // namespace cardiobo::test

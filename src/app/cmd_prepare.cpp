// cardiobo prepare: meshfree operators and the ECG transfer matrix, stored in the heart file.

#include <spdlog/spdlog.h>

#include <chrono>

#include "app/app.hpp"
#include "cardiobo/support/comm.hpp"
#include "cardiobo/forward/forward_model.hpp"
#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/forward_config.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/prepared_file.hpp"

namespace cardiobo::app {

namespace {

struct PrepareOptions {
  CommonOptions common;
  std::string heart_file;
};

int run_prepare(const PrepareOptions& options, const Device& device) {
  const ForwardConfig config =
      read_forward_config(load_config(options.common, overrides_of(options.common), DefaultConfig::Simulation));
  if (!Communicator::world().is_root()) return 0;
  const auto start = std::chrono::steady_clock::now();
  const Geometry geometry = read_geometry(options.heart_file);
  // The heart is rewritten through a temporary beside it: a folder that cannot take one is found
  // now, not after the operators and the BEM are computed.
  { const AtomicOutput probe(options.heart_file); }
  spdlog::info("preparing {} ({} nodes, h = {:.2f} mm)", options.heart_file, geometry.heart.size(), geometry.heart.spacing_mm);
  const PreparedHeart prepared = prepare_heart(geometry, config, device);
  write_prepared(options.heart_file, prepared, to_yaml(config));
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  spdlog::info("stable explicit step {:.4f} ms (2/ρ(A)); time step used by simulate {:.4f} ms", 2.0 / prepared.spectral_radius * prepared.ms_per_unit,
               choose_time_step(prepared, config) * prepared.ms_per_unit);
  spdlog::info("wrote /operators and /ecg into {} in {:.1f} s", options.heart_file, seconds);
  return 0;
}

}  // namespace

Runner register_prepare(CLI::App& app) {
  auto options = std::make_shared<PrepareOptions>();
  CLI::App* command = app.add_subcommand(
      "prepare", "Compute the meshfree operators (K, M, A = -M^-1 K) and the BEM ECG transfer matrix into a heart file");
  add_forward_model_options(*command, options->common);
  command->add_option("heart", options->heart_file, "Heart file from `cardiobo geometry` (updated in place, atomically)")
      ->required();
  return [options](const Device& device) { return run_prepare(*options, device); };
}

}  // namespace cardiobo::app

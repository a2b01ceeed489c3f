// Every reader of cardiobo's HDF5 files on one input: heart, prepared heart, θ, dataset, VAE,
// measurement, estimate checkpoint, study run, and an ECG recording in HDF5 (or MATLAB v7.3).

#include <cstddef>
#include <cstdint>

#include "cardiobo/io/dataset_file.hpp"
#include "cardiobo/io/ecg_table.hpp"
#include "cardiobo/io/estimate_file.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/io/heart_identity.hpp"
#include "cardiobo/io/measurement_file.hpp"
#include "cardiobo/io/prepared_file.hpp"
#include "cardiobo/io/recalibration_file.hpp"
#include "cardiobo/io/simulation_file.hpp"
#include "cardiobo/io/study_file.hpp"
#include "cardiobo/io/vae_file.hpp"
#include "fuzz_support.hpp"

using namespace cardiobo;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = fuzz::write_input(fuzz::as_text(data, size), ".h5");
  // The file's own identity, so that the readers that check the heart get past that check.
  HeartIdentity identity;
  fuzz::expect_clean([&] { identity = read_heart_identity(h5::File::open_read(path)); });
  fuzz::expect_clean([&] { read_geometry(path); });
  fuzz::expect_clean([&] { read_prepared(path); });
  fuzz::expect_clean([&] { read_theta(path, identity); });
  fuzz::expect_clean([&] { read_dataset(path, identity); });
  fuzz::expect_clean([&] { read_vae_file(path); });
  fuzz::expect_clean([&] { read_measurement(path); });
  fuzz::expect_clean([&] { read_estimate_checkpoint(path); });
  fuzz::expect_clean([&] { read_study_run(path); });
  fuzz::expect_clean([&] { read_recalibration(path); });
  fuzz::expect_clean([&] {
    EcgTableOptions options;
    options.rate_hz = 1000.0;
    read_ecg_recording(path, options);
  });
  fuzz::expect_clean([&] {
    // The datasets a simulation file holds, as `ecg import --values ... --times ...` would name them.
    EcgTableOptions options;
    options.values_dataset = "/fields/0/ecg";
    options.names_dataset = "/electrodes/names";
    options.times_dataset = "/ecg/times_ms";
    read_ecg_recording(path, options);
  });
  return 0;
}

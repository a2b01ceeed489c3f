// cardiobo ecg import | export: recorded body-surface ECGs in as measurements of a heart, and
// any cardiobo ECG out as CSV (docs/ecg-import.md).

#include <spdlog/spdlog.h>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <filesystem>

#include "app/app.hpp"
#include "cardiobo/support/comm.hpp"
#include "cardiobo/forward/ecg_import.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/forward/forward_model.hpp"
#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/ecg_table.hpp"
#include "cardiobo/io/forward_config.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/io/measurement_file.hpp"
#include "cardiobo/io/prepared_file.hpp"
#include "cardiobo/io/simulation_file.hpp"

namespace cardiobo::app {

namespace {

struct EcgImportCommand {
  CommonOptions common;
  std::string heart_file, recording_file, output;
  std::string units = "mV", time_units = "ms";
  std::vector<std::string> excluded;
  EcgImportOptions import;
  EcgTableOptions table;
};

double millivolts_per(const std::string& units) {
  if (units == "uV" || units == "µV") return 1e-3;
  if (units == "V") return 1e3;
  return 1.0;
}

int run_ecg_import(EcgImportCommand& command) {
  const ForwardConfig config =
      read_forward_config(load_config(command.common, overrides_of(command.common), DefaultConfig::Simulation));
  if (!Communicator::world().is_root()) return 0;
  refuse_outputs_over_inputs({command.output}, {command.heart_file, command.recording_file});
  { const AtomicOutput probe(command.output); }
  command.table.ms_per_time_unit = command.time_units == "s" ? 1000.0 : 1.0;
  command.import.millivolts_per_unit = millivolts_per(command.units);
  command.import.excluded = command.excluded;
  const EcgRecording recording = read_ecg_recording(command.recording_file, command.table);
  const Geometry geometry = read_geometry(command.heart_file);
  const SimulationProblem problem = make_problem(geometry.heart, read_prepared(command.heart_file), config);
  EcgImportReport report;
  const Measurement measurement = import_recording(recording, geometry, recorded_times_ms(problem), command.import, &report);
  write_measurement(command.output, measurement, to_yaml(config), config.seed);
  spdlog::info("{}: {} samples of {} leads ({:g}–{:g} ms) → {} samples every {:g} ms from {:g} ms", recording.source,
               recording.times_ms.size(), recording.names.size(), recording.times_ms.front(),
               recording.times_ms.back(), measurement.times_ms.size(), config.time.sample_interval_ms,
               command.import.start_ms);
  if (!report.excluded.empty()) spdlog::info("excluded: {}", fmt::join(report.excluded, ","));
  if (!report.incomplete.empty()) {
    spdlog::warn("{} lead(s) with missing samples in the window, left out of the misfit: {}", report.incomplete.size(),
                 fmt::join(report.incomplete, ","));
  }
  spdlog::info("wrote {}: {} of the torso's {} electrodes, average-referenced{}", command.output,
               measurement.electrode_names.size(), geometry.electrodes.size(),
               measurement.ecg12.size() > 0 ? ", with the 12-lead ECG" : " (no 12-lead ECG: a limb or V electrode is missing)");
  return 0;
}

struct EcgExportCommand {
  std::string input, output;
  long field = 0;
  bool twelve = false;
};

int run_ecg_export(const EcgExportCommand& command) {
  if (!Communicator::world().is_root()) return 0;
  refuse_outputs_over_inputs({command.output}, {command.input});
  { const AtomicOutput probe(command.output); }
  const h5::File file = h5::File::open_read(command.input);
  const std::string schema = h5::read_meta(file).schema;
  std::vector<double> times;
  std::vector<std::string> names;
  MatrixRM values;
  if (schema == kMeasurementSchema) {
    if (command.field != 0) throw InputError(command.input + ": --field " + std::to_string(command.field) + ": a measurement has one");
    const Measurement m = read_measurement(command.input);
    if (command.twelve && m.ecg12.size() == 0) throw InputError(command.input + ": /ecg12: missing (--twelve-lead)");
    times = m.times_ms;
    names = command.twelve ? m.leads12_names : m.electrode_names;
    values = command.twelve ? m.ecg12 : m.ecg;
  } else if (schema == kSimulationSchema) {
    h5::require_schema(file, kSimulationSchema, 1);
    const long fields = file.attribute_int("/fields", "count");
    if (command.field < 0 || command.field >= fields) {
      throw InputError(fmt::format("{}: --field {}: the file has fields 0..{}", command.input, command.field, fields - 1));
    }
    times = file.read_vector<double>("/ecg/times_ms", -1);
    names = file.read_strings(command.twelve ? "/ecg/leads12_names" : "/ecg/electrode_names");
    values = file.read_matrix<double>(fmt::format("/fields/{}/{}", command.field, command.twelve ? "ecg12" : "ecg"),
                                      static_cast<long>(times.size()), static_cast<long>(names.size()));
  } else {
    throw FileError(command.input + ": /meta/schema: is '" + schema + "'; ecg export reads " + kMeasurementSchema +
                    " or " + kSimulationSchema + " files");
  }
  write_ecg_csv(command.output, times, names, values);
  spdlog::info("wrote {}: {} samples × {} leads (mV)", command.output, values.rows(), values.cols());
  return 0;
}

}  // namespace

Runner register_ecg(CLI::App& app) {
  CLI::App* ecg = app.add_subcommand("ecg", "Body-surface ECGs in and out: import a recording, export as CSV");
  ecg->require_subcommand(1);

  auto in = std::make_shared<EcgImportCommand>();
  CLI::App* import = ecg->add_subcommand(
      "import", "Make a recorded ECG (CSV/TSV table or HDF5 arrays) a measurement of a prepared heart for `estimate`");
  add_forward_model_options(*import, in->common, " — its time.duration_ms and time.sample_interval_ms are the sampling");
  import->add_option("heart", in->heart_file, "Prepared heart file (`cardiobo prepare`)")->required();
  import->add_option("recording", in->recording_file,
                     "Recording: .csv/.tsv/.txt (a time column, then one column per lead named as the torso's "
                     "electrodes) or .h5/.hdf5/.mat (HDF5 arrays)")
      ->required();
  import->add_option("-o,--output", in->output, "Measurement file to write (HDF5, schema cardiobo.ecg)")->required();
  import->add_option("--units", in->units, "Units of the potentials: mV, uV or V")
      ->check(CLI::IsMember({"mV", "uV", "µV", "V"}))
      ->capture_default_str();
  import->add_option("--time-units", in->time_units, "Units of the time column or dataset: ms or s")
      ->check(CLI::IsMember({"ms", "s"}))
      ->capture_default_str();
  import->add_option("--time-column", in->table.time_column, "Header of the time column (default: the first column)");
  import->add_option("--rate-hz", in->table.rate_hz, "Sampling rate, for a recording without times (every column a lead)");
  import->add_option("--start-ms", in->import.start_ms,
                     "Recording time of the model's t = 0, the pacing stimulus (in ms, after --time-units)")
      ->capture_default_str();
  import->add_option("--exclude", in->excluded, "Leads to leave out of the misfit, e.g. A07,P12 (bad contacts)")
      ->delimiter(',');
  import->add_option("--dataset", in->table.values_dataset, "HDF5: the potentials, samples × leads or leads × samples")
      ->capture_default_str();
  import->add_option("--names", in->table.names_dataset, "HDF5: the lead names (strings)")->capture_default_str();
  import->add_option("--times", in->table.times_dataset, "HDF5: the sampling instants (else --rate-hz)");

  auto out = std::make_shared<EcgExportCommand>();
  CLI::App* exporter = ecg->add_subcommand("export", "Write a measurement's or a simulation field's ECG as CSV (mV)");
  exporter->add_option("file", out->input, "Measurement (cardiobo.ecg) or simulation (cardiobo.simulation) file")->required();
  exporter->add_option("-o,--output", out->output, "CSV to write: t_ms, then one column per lead")->required();
  exporter->add_option("--field", out->field, "Simulation field")->capture_default_str();
  exporter->add_flag("--twelve-lead", out->twelve, "The standard 12 leads instead of the body-surface electrodes");

  return when_parsed(import, [in](const Device&) { return run_ecg_import(*in); },
                     [out](const Device&) { return run_ecg_export(*out); });
}

}  // namespace cardiobo::app

// The recalibration file (recalibration_file.hpp).

#include "cardiobo/io/recalibration_file.hpp"

#include <cstdint>

#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/support/error.hpp"

namespace cardiobo {

void write_recalibration(const std::string& path, const RecalibrationFile& recalibration) {
  check_recalibration_map(recalibration.map, path);
  AtomicOutput output(path);
  {
    h5::File file = h5::File::create(output.temporary_path());
    file.set_display_name(path);
    h5::write_meta(file, kRecalibrationSchema, kRecalibrationSchemaVersion, "", 0);
    file.write("/recalibration/probability", recalibration.map.probability);
    file.write("/recalibration/calibrated", recalibration.map.calibrated);
    file.set_attribute("/recalibration", "method", recalibration.method);
    file.set_attribute("/recalibration", "method_options", recalibration.method_options);
    file.set_attribute("/recalibration", "fit", std::string("isotonic (pool-adjacent-violators), linear between knots"));
    file.set_attribute("/recalibration", "cases", static_cast<std::int64_t>(recalibration.cases));
    file.set_attribute("/recalibration", "nodes", static_cast<std::int64_t>(recalibration.nodes));
    file.set_attribute("/recalibration", "temperature", recalibration.temperature);
    file.write_strings("/recalibration/studies", recalibration.studies);
    file.close();
  }
  output.commit();
}

RecalibrationFile read_recalibration(const std::string& path) {
  const h5::File file = h5::File::open_read(path);
  h5::require_schema(file, kRecalibrationSchema, kRecalibrationSchemaVersion);
  RecalibrationFile out;
  out.map.probability = file.read_vector<double>("/recalibration/probability", -1);
  out.map.calibrated = file.read_vector<double>("/recalibration/calibrated", -1);
  out.method = file.attribute_string("/recalibration", "method");
  out.method_options = file.attribute_string("/recalibration", "method_options");
  out.cases = file.attribute_int("/recalibration", "cases");
  out.nodes = file.attribute_int("/recalibration", "nodes");
  out.temperature = file.attribute_double("/recalibration", "temperature");
  out.studies = file.read_strings("/recalibration/studies");
  try {
    check_recalibration_map(out.map, path + ": /recalibration");
  } catch (const InputError& e) {
    throw FileError(e.what());
  }
  return out;
}

}  // namespace cardiobo

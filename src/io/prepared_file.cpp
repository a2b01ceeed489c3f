// /operators and /ecg of a prepared heart file (docs/file-formats.md).

#include <filesystem>

#include "cardiobo/support/error.hpp"
#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/io/prepared_file.hpp"
#include "io/csr_io.hpp"

namespace cardiobo {

void write_csr(h5::File& file, const std::string& group, const SparseMatrixRM& matrix) {
  std::vector<std::int64_t> indptr(matrix.outerIndexPtr(), matrix.outerIndexPtr() + matrix.rows() + 1);
  std::vector<std::int32_t> indices(matrix.innerIndexPtr(), matrix.innerIndexPtr() + matrix.nonZeros());
  std::vector<double> data(matrix.valuePtr(), matrix.valuePtr() + matrix.nonZeros());
  file.write(group + "/indptr", indptr);
  file.write(group + "/indices", indices);
  file.write(group + "/data", data);
  file.set_attribute(group, "shape", std::vector<double>{static_cast<double>(matrix.rows()), static_cast<double>(matrix.cols())});
  file.set_attribute(group, "format", std::string("CSR (scipy.sparse.csr_matrix((data, indices, indptr)))"));
}

SparseMatrixRM read_csr(const h5::File& file, const std::string& group, long n) {
  const auto indptr = file.read_vector<std::int64_t>(group + "/indptr", n + 1);
  const auto indices = file.read_vector<std::int32_t>(group + "/indices", -1);
  const auto data = file.read_vector<double>(group + "/data", static_cast<long>(indices.size()));
  if (indptr.front() != 0 || indptr.back() != static_cast<std::int64_t>(indices.size())) {
    throw FileError(file.name() + ": " + group + "/indptr: inconsistent with " + group + "/indices");
  }
  std::vector<Eigen::Triplet<double, std::int32_t>> triplets;
  triplets.reserve(indices.size());
  for (long row = 0; row < n; ++row) {
    if (indptr[static_cast<size_t>(row + 1)] < indptr[static_cast<size_t>(row)]) {
      throw FileError(file.name() + ": " + group + "/indptr: decreasing at row " + std::to_string(row));
    }
    for (auto k = indptr[static_cast<size_t>(row)]; k < indptr[static_cast<size_t>(row + 1)]; ++k) {
      const auto column = indices[static_cast<size_t>(k)];
      if (column < 0 || column >= n) {
        throw FileError(file.name() + ": " + group + "/indices: column " + std::to_string(column) + " out of range");
      }
      if (!std::isfinite(data[static_cast<size_t>(k)])) {
        throw FileError(file.name() + ": " + group + "/data: entry " + std::to_string(k) + " is not finite");
      }
      triplets.emplace_back(static_cast<std::int32_t>(row), column, data[static_cast<size_t>(k)]);
    }
  }
  SparseMatrixRM matrix(n, n);
  matrix.setFromTriplets(triplets.begin(), triplets.end());
  return matrix;
}

void write_prepared(const std::string& path, const PreparedHeart& prepared, const std::string& config_yaml) {
  AtomicOutput output(path);
  std::error_code ec;
  std::filesystem::copy_file(path, output.temporary_path(), std::filesystem::copy_options::overwrite_existing, ec);
  if (ec) throw FileError(path + ": cannot copy to " + output.temporary_path() + ": " + ec.message());
  {
    h5::File file = h5::File::open_write(output.temporary_path());
    file.set_display_name(path);
    file.remove("/operators");
    file.remove("/ecg");
    write_csr(file, "/operators/stiffness", prepared.stiffness);
    write_csr(file, "/operators/diffusion", prepared.diffusion);
    file.write("/operators/lumped_mass", std::vector<double>(prepared.lumped_mass.data(),
                                                              prepared.lumped_mass.data() + prepared.lumped_mass.size()));
    file.set_attribute("/operators", "spectral_radius_per_unit", prepared.spectral_radius);
    file.set_attribute("/operators", "support_radius_mm", prepared.support_radius_mm);
    file.set_attribute("/operators", "ms_per_unit", prepared.ms_per_unit);
    file.set_attribute("/operators", "quadrature_points", static_cast<std::int64_t>(prepared.quadrature_points));
    file.set_attribute("/operators", "nonzeros_per_row", prepared.nonzeros_per_row());
    file.set_attribute("/operators", "stable_dt_ms", 2.0 / prepared.spectral_radius * prepared.ms_per_unit);
    file.set_attribute("/operators", "config", config_yaml);
    file.set_attribute("/operators", "diffusion_longitudinal_mm2_per_ms", prepared.conductivity.diffusion_longitudinal_mm2_per_ms);
    file.set_attribute("/operators", "diffusion_transverse_mm2_per_ms", prepared.conductivity.diffusion_transverse_mm2_per_ms);
    file.set_attribute("/operators", "calibrated", static_cast<std::int64_t>(prepared.conductivity.calibrate ? 1 : 0));
    file.set_attribute("/operators", "meaning",
                       std::string("element-free Galerkin stiffness K, lumped mass M (mm^3), diffusion A = -M^-1 K in "
                                   "dimensionless time (1/unit; ms = unit * ms_per_unit)"));
    file.write_matrix("/ecg/transfer", prepared.transfer);
    file.set_attribute("/ecg", "reference", std::string("average of all electrodes"));
    file.set_attribute("/ecg", "units", std::string("mV per unit of u (V = 100 u - 80 mV); ECG = transfer . u"));
    file.set_attribute("/ecg", "model",
                       std::string("homogeneous torso, vertex-collocation BEM with deflation; primary current "
                                   "J = -sigma_i grad V at the meshfree quadrature points"));
    file.close();
  }
  output.commit();
}

PreparedHeart read_prepared(const std::string& path) {
  h5::File file = h5::File::open_read(path);
  h5::require_schema(file, kHeartSchema, kHeartSchemaVersion);
  if (!file.exists("/operators") || !file.exists("/ecg/transfer")) {
    throw FileError(path + ": /operators: missing; run `cardiobo prepare " + path + "` first");
  }
  const long n = static_cast<long>(file.shape("/heart/nodes").at(0));
  PreparedHeart prepared;
  prepared.stiffness = read_csr(file, "/operators/stiffness", n);
  prepared.diffusion = read_csr(file, "/operators/diffusion", n);
  const auto mass = file.read_vector<double>("/operators/lumped_mass", n);
  prepared.lumped_mass = Eigen::Map<const Eigen::VectorXd>(mass.data(), n);
  prepared.spectral_radius = file.attribute_double("/operators", "spectral_radius_per_unit");
  prepared.support_radius_mm = file.attribute_double("/operators", "support_radius_mm");
  prepared.ms_per_unit = file.attribute_double("/operators", "ms_per_unit");
  prepared.quadrature_points = file.attribute_int("/operators", "quadrature_points");
  prepared.conductivity.diffusion_longitudinal_mm2_per_ms = file.attribute_double("/operators", "diffusion_longitudinal_mm2_per_ms");
  prepared.conductivity.diffusion_transverse_mm2_per_ms = file.attribute_double("/operators", "diffusion_transverse_mm2_per_ms");
  prepared.transfer = file.read_matrix<double>("/ecg/transfer", -1, n);
  for (long k = 0; k < prepared.transfer.size(); ++k) {
    if (!std::isfinite(prepared.transfer.data()[k])) throw FileError(path + ": /ecg/transfer: entry " + std::to_string(k) + " is not finite");
  }
  return prepared;
}

}  // namespace cardiobo

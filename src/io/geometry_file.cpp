// Heart files (schema cardiobo.heart v1, docs/file-formats.md) and their XDMF.

#include <cmath>
#include <filesystem>

#include "cardiobo/support/error.hpp"
#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/io/xdmf.hpp"

namespace cardiobo {

namespace {

std::string xdmf_path_for(const std::string& h5_path) {
  return std::filesystem::path(h5_path).replace_extension(".xdmf").string();
}

void write_xdmf(const std::string& h5_path, const Geometry& geometry) {
  XdmfWriter xdmf(std::filesystem::path(h5_path).filename().string());
  const auto n = static_cast<std::size_t>(geometry.heart.size());
  if (geometry.heart.tets.rows() > 0) {
    xdmf.add_volume("heart", "/heart/nodes", n, "/heart/tets", static_cast<std::size_t>(geometry.heart.tets.rows()));
  } else {
    xdmf.add_point_cloud("heart", "/heart/nodes", n);
  }
  xdmf.add_attribute("heart", "fibre", "/heart/fibres", XdmfNumber::Float64, 3);
  xdmf.add_attribute("heart", "depth", "/heart/depth", XdmfNumber::Float64);
  xdmf.add_attribute("heart", "region", "/heart/region", XdmfNumber::UInt8);
  xdmf.add_attribute("heart", "segment", "/heart/segment", XdmfNumber::UInt8);
  xdmf.add_surface("torso", "/torso/vertices", static_cast<std::size_t>(geometry.torso.vertices.rows()),
                   "/torso/triangles", static_cast<std::size_t>(geometry.torso.triangles.rows()));
  xdmf.add_point_cloud("electrodes", "/electrodes/positions", static_cast<std::size_t>(geometry.electrodes.size()));
  xdmf.write(xdmf_path_for(h5_path));
}

}  // namespace

void write_heart_grid(h5::File& file, XdmfWriter& xdmf, const Heart& heart) {
  const auto n = static_cast<std::size_t>(heart.size());
  file.write_matrix("/heart/nodes", heart.nodes);
  file.write("/heart/segment", heart.segment);
  if (heart.tets.rows() > 0) {
    file.write_matrix("/heart/tets", heart.tets);
    xdmf.add_volume("heart", "/heart/nodes", n, "/heart/tets", static_cast<std::size_t>(heart.tets.rows()));
  } else {
    xdmf.add_point_cloud("heart", "/heart/nodes", n);
  }
  xdmf.add_attribute("heart", "segment", "/heart/segment", XdmfNumber::UInt8);
}

void write_geometry(const std::string& path, const Geometry& geometry, const std::string& config_yaml,
                    std::uint64_t seed) {
  AtomicOutput output(path);
  {
    h5::File file = h5::File::create(output.temporary_path());
    file.set_display_name(path);
    h5::write_meta(file, kHeartSchema, kHeartSchemaVersion, config_yaml, seed);
    file.set_attribute("/meta", "name", geometry.name);
    const Heart& heart = geometry.heart;
    file.write_matrix("/heart/nodes", heart.nodes);
    file.write_matrix("/heart/fibres", heart.fibres);
    file.write("/heart/depth", heart.depth);
    file.write("/heart/region", heart.region);
    file.write("/heart/segment", heart.segment);
    if (heart.tets.rows() > 0) file.write_matrix("/heart/tets", heart.tets);
    file.set_attribute("/heart", "units", std::string("mm, torso frame RAS (x right, y anterior, z superior)"));
    file.set_attribute("/heart", "region_labels", std::string("0=LV 1=RV 2=septum"));
    file.set_attribute("/heart", "segment_labels", std::string("1-17 AHA (LV and septum), 18=RV free wall"));
    file.set_attribute("/heart", "spacing_mm", heart.spacing_mm);
    file.set_attribute("/heart", "cavity_apex_height_mm", heart.cavity_apex_height_mm);
    file.set_attribute("/heart", "base_height_mm", heart.base_height_mm);
    std::vector<double> axes(heart.frame.axes.data(), heart.frame.axes.data() + 9);  // column-major: x, y, z axes
    file.set_attribute("/heart", "frame_axes", axes);
    file.set_attribute("/heart", "frame_origin_mm",
                       std::vector<double>{heart.frame.origin.x(), heart.frame.origin.y(), heart.frame.origin.z()});
    file.set_attribute("/heart", "anterior_sign", heart.frame.anterior_sign);

    file.write_matrix("/torso/vertices", geometry.torso.vertices);
    file.write_matrix("/torso/triangles", geometry.torso.triangles);
    file.set_attribute("/torso", "orientation", std::string("counter-clockwise seen from outside"));

    const Electrodes& electrodes = geometry.electrodes;
    file.write_matrix("/electrodes/positions", electrodes.positions);
    file.write_strings("/electrodes/names", electrodes.names);
    file.write("/electrodes/triangle", electrodes.triangle);
    file.write_matrix("/electrodes/barycentric", electrodes.barycentric);
    file.write("/electrodes/vertex", electrodes.vertex);

    file.write_matrix("/leads12/matrix", geometry.leads12.matrix);
    file.write_strings("/leads12/names", geometry.leads12.lead_names);
    file.write_strings("/leads12/site_names", geometry.leads12.site_names);
    file.write("/leads12/site_electrode", geometry.leads12.site_electrode);
    file.set_attribute("/leads12", "derivation",
                       std::string("Mason-Likar sites; precordial leads against Wilson's central terminal"));
    file.close();
  }
  write_xdmf(path, geometry);
  output.commit();
}

namespace {

void require_finite(const std::string& file, const std::string& dataset, const double* data, long count) {
  for (long i = 0; i < count; ++i) {
    if (!std::isfinite(data[i])) throw FileError(file + ": " + dataset + ": value " + std::to_string(i) + " is not finite");
  }
}

template <class T>
void require_range(const std::string& file, const std::string& dataset, const std::vector<T>& values, long lo,
                   long hi) {
  for (size_t i = 0; i < values.size(); ++i) {
    if (static_cast<long>(values[i]) < lo || static_cast<long>(values[i]) > hi) {
      throw FileError(file + ": " + dataset + ": entry " + std::to_string(i) + " = " +
                      std::to_string(static_cast<long>(values[i])) + " outside [" + std::to_string(lo) + ", " +
                      std::to_string(hi) + "]");
    }
  }
}

}  // namespace

Geometry read_geometry(const std::string& path) {
  h5::File file = h5::File::open_read(path);
  h5::require_schema(file, kHeartSchema, kHeartSchemaVersion);
  Geometry geometry;
  geometry.name = file.has_attribute("/meta", "name") ? file.attribute_string("/meta", "name") : "";
  Heart& heart = geometry.heart;
  heart.nodes = file.read_matrix<double>("/heart/nodes", -1, 3);
  const long n = heart.nodes.rows();
  require_finite(path, "/heart/nodes", heart.nodes.data(), heart.nodes.size());
  heart.fibres = file.read_matrix<double>("/heart/fibres", n, 3);
  require_finite(path, "/heart/fibres", heart.fibres.data(), heart.fibres.size());
  heart.depth = file.read_vector<double>("/heart/depth", n);
  require_finite(path, "/heart/depth", heart.depth.data(), n);
  heart.region = file.read_vector<std::uint8_t>("/heart/region", n);
  require_range(path, "/heart/region", heart.region, 0, 2);
  heart.segment = file.read_vector<std::uint8_t>("/heart/segment", n);
  require_range(path, "/heart/segment", heart.segment, 1, kSegmentCount);
  if (file.exists("/heart/tets")) {
    heart.tets = file.read_matrix<std::int32_t>("/heart/tets", -1, 4);
    std::vector<std::int32_t> flat(heart.tets.data(), heart.tets.data() + heart.tets.size());
    require_range(path, "/heart/tets", flat, 0, n - 1);
  }
  heart.spacing_mm = file.attribute_double("/heart", "spacing_mm");
  heart.cavity_apex_height_mm = file.attribute_double("/heart", "cavity_apex_height_mm");
  heart.base_height_mm = file.attribute_double("/heart", "base_height_mm");
  const auto axes = file.attribute_doubles("/heart", "frame_axes");
  const auto origin = file.attribute_doubles("/heart", "frame_origin_mm");
  if (axes.size() != 9 || origin.size() != 3) throw FileError(path + ": /heart: frame attributes have the wrong size");
  heart.frame.axes = Eigen::Map<const Eigen::Matrix3d>(axes.data());
  heart.frame.origin = Eigen::Vector3d(origin[0], origin[1], origin[2]);
  heart.frame.anterior_sign = file.attribute_double("/heart", "anterior_sign");

  geometry.torso.vertices = file.read_matrix<double>("/torso/vertices", -1, 3);
  require_finite(path, "/torso/vertices", geometry.torso.vertices.data(), geometry.torso.vertices.size());
  geometry.torso.triangles = file.read_matrix<std::int32_t>("/torso/triangles", -1, 3);
  {
    std::vector<std::int32_t> flat(geometry.torso.triangles.data(),
                                   geometry.torso.triangles.data() + geometry.torso.triangles.size());
    require_range(path, "/torso/triangles", flat, 0, geometry.torso.vertices.rows() - 1);
  }

  Electrodes& electrodes = geometry.electrodes;
  electrodes.positions = file.read_matrix<double>("/electrodes/positions", -1, 3);
  const long l = electrodes.positions.rows();
  require_finite(path, "/electrodes/positions", electrodes.positions.data(), electrodes.positions.size());
  electrodes.names = file.read_strings("/electrodes/names");
  if (static_cast<long>(electrodes.names.size()) != l) {
    throw FileError(path + ": /electrodes/names: " + std::to_string(electrodes.names.size()) + " names for " +
                    std::to_string(l) + " electrodes");
  }
  electrodes.triangle = file.read_vector<std::int32_t>("/electrodes/triangle", l);
  require_range(path, "/electrodes/triangle", electrodes.triangle, 0, geometry.torso.triangles.rows() - 1);
  electrodes.barycentric = file.read_matrix<double>("/electrodes/barycentric", l, 3);
  electrodes.vertex = file.read_vector<std::int32_t>("/electrodes/vertex", l);
  require_range(path, "/electrodes/vertex", electrodes.vertex, 0, geometry.torso.vertices.rows() - 1);

  geometry.leads12.matrix = file.read_matrix<double>("/leads12/matrix", 12, l);
  geometry.leads12.lead_names = file.read_strings("/leads12/names");
  geometry.leads12.site_names = file.read_strings("/leads12/site_names");
  geometry.leads12.site_electrode = file.read_vector<std::int32_t>("/leads12/site_electrode", 9);
  require_range(path, "/leads12/site_electrode", geometry.leads12.site_electrode, 0, l - 1);
  return geometry;
}

}  // namespace cardiobo

// XDMF descriptions: the XML parses and says what was added (checked with a small strict XML
// parser below), and tools/check_xdmf.py, an independent h5py-based check, agrees with an HDF5
// file written here with the HDF5 C API.

#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>

#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "cardiobo/io/dataset_file.hpp"
#include "cardiobo/io/xdmf.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

// ---- a strict parser for the XML subset the writer emits --------------------------------------
// Elements, attributes in double quotes, text, the five predefined entities and the <?xml?>
// declaration. Anything else (a mismatched closing tag, a raw '<' or '&' in text or attributes,
// trailing content) throws, which is what "well-formed" means for this subset.

struct XmlElement {
  std::string name;
  std::map<std::string, std::string> attributes;
  std::string text;
  std::vector<XmlElement> children;

  const std::string& attribute(const std::string& key) const {
    auto it = attributes.find(key);
    if (it == attributes.end()) throw std::runtime_error("<" + name + "> has no attribute " + key);
    return it->second;
  }
  std::vector<const XmlElement*> all(const std::string& child_name) const {
    std::vector<const XmlElement*> found;
    for (const XmlElement& child : children) {
      if (child.name == child_name) found.push_back(&child);
    }
    return found;
  }
  const XmlElement& only(const std::string& child_name) const {
    auto found = all(child_name);
    if (found.size() != 1) {
      throw std::runtime_error("<" + name + "> has " + std::to_string(found.size()) + " <" + child_name + ">");
    }
    return *found[0];
  }
};

class XmlParser {
 public:
  explicit XmlParser(std::string text) : s_(std::move(text)) {}

  XmlElement document() {
    skip_space();
    if (s_.compare(i_, 5, "<?xml") == 0) {
      std::size_t end = s_.find("?>", i_);
      if (end == std::string::npos) fail("unterminated declaration");
      i_ = end + 2;
    }
    skip_space();
    XmlElement root = element();
    skip_space();
    if (i_ != s_.size()) fail("content after the root element");
    return root;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error("XML offset " + std::to_string(i_) + ": " + what);
  }
  void skip_space() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
  }
  void expect(char c) {
    if (i_ >= s_.size() || s_[i_] != c) fail(std::string("expected '") + c + "'");
    ++i_;
  }
  std::string name() {
    std::size_t start = i_;
    while (i_ < s_.size() && (std::isalnum(static_cast<unsigned char>(s_[i_])) || s_[i_] == ':' || s_[i_] == '_')) {
      ++i_;
    }
    if (i_ == start) fail("expected a name");
    return s_.substr(start, i_ - start);
  }
  // Text up to `stop`, with entities decoded; a raw '<' (or '"' inside attributes) is malformed.
  std::string characters(char stop) {
    std::string out;
    while (i_ < s_.size() && s_[i_] != stop) {
      char c = s_[i_];
      if (c == '<' || (stop == '<' && c == '>')) fail("raw markup character in text");
      if (c == '&') {
        std::size_t end = s_.find(';', i_);
        if (end == std::string::npos) fail("unterminated entity");
        static const std::map<std::string, char> entities{
            {"amp", '&'}, {"lt", '<'}, {"gt", '>'}, {"quot", '"'}, {"apos", '\''}};
        auto it = entities.find(s_.substr(i_ + 1, end - i_ - 1));
        if (it == entities.end()) fail("unknown entity");
        out += it->second;
        i_ = end + 1;
      } else {
        out += c;
        ++i_;
      }
    }
    return out;
  }
  XmlElement element() {
    XmlElement e;
    expect('<');
    e.name = name();
    for (;;) {
      skip_space();
      if (i_ < s_.size() && (s_[i_] == '/' || s_[i_] == '>')) break;
      std::string key = name();
      expect('=');
      expect('"');
      std::string value = characters('"');
      expect('"');
      if (!e.attributes.emplace(key, value).second) fail("duplicate attribute " + key);
    }
    if (s_[i_] == '/') {
      ++i_;
      expect('>');
      return e;
    }
    expect('>');
    for (;;) {
      e.text += characters('<');
      if (s_.compare(i_, 2, "</") == 0) {
        i_ += 2;
        if (name() != e.name) fail("closing tag does not match <" + e.name + ">");
        skip_space();
        expect('>');
        return e;
      }
      if (i_ >= s_.size()) fail("unterminated <" + e.name + ">");
      e.children.push_back(element());
    }
  }

  std::string s_;
  std::size_t i_ = 0;
};

std::string trimmed(const std::string& text) {
  std::istringstream in(text);
  std::string word, out;
  while (in >> word) out += (out.empty() ? "" : " ") + word;
  return out;
}

void expect_hdf_item(const XmlElement& item, const std::string& dims, const std::string& type,
                     const std::string& precision, const std::string& where) {
  SCOPED_TRACE(where);
  EXPECT_EQ(item.name, "DataItem");
  EXPECT_EQ(item.attribute("Format"), "HDF");
  EXPECT_EQ(item.attribute("Dimensions"), dims);
  EXPECT_EQ(item.attribute("NumberType"), type);
  EXPECT_EQ(item.attribute("Precision"), precision);
  EXPECT_EQ(trimmed(item.text), where);
}

// The example used throughout: a 5-point cloud with a scalar and a vector field and a 3-step
// series, and a 4-vertex, 2-triangle surface with a label. Sizes differ on purpose so that a
// count copied from the wrong grid or axis shows.
constexpr std::size_t cloud_n = 5, surface_n = 4, surface_triangles = 2;
const std::vector<double> series_times_ms{0.0, 1.0 / 3.0, 2.5};

XdmfWriter example_writer(std::size_t cloud_points = cloud_n, std::vector<double> times = series_times_ms,
                          const std::string& series_path = "/cloud/vm") {
  XdmfWriter writer("fields.h5");
  writer.add_point_cloud("cloud", "/cloud/coords", cloud_points);
  writer.add_attribute("cloud", "activation_ms", "/cloud/activation", XdmfNumber::Float64);
  writer.add_attribute("cloud", "fibre", "/cloud/fibre", XdmfNumber::Float32, 3);
  writer.add_surface("surface", "/surface/vertices", surface_n, "/surface/triangles", surface_triangles);
  writer.add_attribute("surface", "label", "/surface/label", XdmfNumber::UInt8);
  writer.add_attribute("surface", "region", "/surface/region", XdmfNumber::Int32);
  writer.add_time_series("cloud", "vm", series_path, XdmfNumber::Float64, times);
  return writer;
}

TEST(Xdmf, VolumeGridHasTetrahedronCellsOnItsPoints) {
  XdmfWriter writer("heart.h5");
  writer.add_volume("heart", "/heart/nodes", 9, "/heart/tets", 6);
  writer.add_attribute("heart", "theta", "/theta", XdmfNumber::Float64);
  const XmlElement root = XmlParser(writer.to_string()).document();
  const XmlElement& grid = root.only("Domain").only("Grid").only("Grid");
  const XmlElement& topology = grid.only("Topology");
  EXPECT_EQ(topology.attribute("TopologyType"), "Tetrahedron");
  EXPECT_EQ(topology.attribute("NumberOfElements"), "6");
  EXPECT_EQ(topology.attribute("NodesPerElement"), "4");
  expect_hdf_item(topology.only("DataItem"), "6 4", "Int", "4", "heart.h5:/heart/tets");
  expect_hdf_item(grid.only("Geometry").only("DataItem"), "9 3", "Float", "8", "heart.h5:/heart/nodes");
  expect_hdf_item(grid.only("Attribute").only("DataItem"), "9", "Float", "8", "heart.h5:/theta");
}

// The checks below are only as good as the parser's strictness.
TEST(Xdmf, TestParserRejectsMalformedXml) {
  EXPECT_NO_THROW(XmlParser(R"(<?xml version="1.0"?><a x="1 &amp; 2"><b/>t&lt;</a>)").document());
  EXPECT_THROW(XmlParser("<a><b></a></b>").document(), std::runtime_error);
  EXPECT_THROW(XmlParser("<a>x & y</a>").document(), std::runtime_error);
  EXPECT_THROW(XmlParser(R"(<a n="x<y"/>)").document(), std::runtime_error);
  EXPECT_THROW(XmlParser("<a/><b/>").document(), std::runtime_error);
  EXPECT_THROW(XmlParser("<a>").document(), std::runtime_error);
}

// Reference: the calls in example_writer, spelled out as the XDMF 3 elements they must produce.
TEST(Xdmf, DocumentIsWellFormedAndDescribesEveryGrid) {
  const std::string xml = example_writer().to_string();
  XmlElement root;
  ASSERT_NO_THROW(root = XmlParser(xml).document()) << xml;
  SCOPED_TRACE(xml);
  EXPECT_EQ(root.name, "Xdmf");
  EXPECT_EQ(root.attribute("Version"), "3.0");
  const auto grids = root.only("Domain").all("Grid");
  ASSERT_EQ(grids.size(), 2u);

  const XmlElement& spatial = *grids[0];
  EXPECT_EQ(spatial.attribute("GridType"), "Collection");
  EXPECT_EQ(spatial.attribute("CollectionType"), "Spatial");
  const auto uniform = spatial.all("Grid");
  ASSERT_EQ(uniform.size(), 2u);

  const XmlElement& cloud = *uniform[0];
  EXPECT_EQ(cloud.attribute("Name"), "cloud");
  EXPECT_EQ(cloud.attribute("GridType"), "Uniform");
  const XmlElement& vertices = cloud.only("Topology");
  EXPECT_EQ(vertices.attribute("TopologyType"), "Polyvertex");
  EXPECT_EQ(vertices.attribute("NumberOfElements"), "5");
  EXPECT_EQ(vertices.attribute("NodesPerElement"), "1");
  // One vertex cell per point, connectivity inline: without it the Xdmf3 reader counts no cells.
  const XmlElement& ids = vertices.only("DataItem");
  EXPECT_EQ(ids.attribute("Format"), "XML");
  EXPECT_EQ(ids.attribute("Dimensions"), "5");
  EXPECT_EQ(ids.text, "0 1 2 3 4");
  EXPECT_EQ(cloud.only("Geometry").attribute("GeometryType"), "XYZ");
  expect_hdf_item(cloud.only("Geometry").only("DataItem"), "5 3", "Float", "8", "fields.h5:/cloud/coords");
  const auto cloud_attributes = cloud.all("Attribute");
  ASSERT_EQ(cloud_attributes.size(), 2u);
  EXPECT_EQ(cloud_attributes[0]->attribute("Name"), "activation_ms");
  EXPECT_EQ(cloud_attributes[0]->attribute("AttributeType"), "Scalar");
  EXPECT_EQ(cloud_attributes[0]->attribute("Center"), "Node");
  expect_hdf_item(cloud_attributes[0]->only("DataItem"), "5", "Float", "8", "fields.h5:/cloud/activation");
  EXPECT_EQ(cloud_attributes[1]->attribute("AttributeType"), "Vector");
  expect_hdf_item(cloud_attributes[1]->only("DataItem"), "5 3", "Float", "4", "fields.h5:/cloud/fibre");

  const XmlElement& surface = *uniform[1];
  EXPECT_EQ(surface.attribute("Name"), "surface");
  const XmlElement& triangles = surface.only("Topology");
  EXPECT_EQ(triangles.attribute("TopologyType"), "Triangle");
  EXPECT_EQ(triangles.attribute("NumberOfElements"), "2");
  expect_hdf_item(triangles.only("DataItem"), "2 3", "Int", "4", "fields.h5:/surface/triangles");
  expect_hdf_item(surface.only("Geometry").only("DataItem"), "4 3", "Float", "8", "fields.h5:/surface/vertices");
  const auto surface_attributes = surface.all("Attribute");
  ASSERT_EQ(surface_attributes.size(), 2u);
  expect_hdf_item(surface_attributes[0]->only("DataItem"), "4", "UChar", "1", "fields.h5:/surface/label");
  expect_hdf_item(surface_attributes[1]->only("DataItem"), "4", "Int", "4", "fields.h5:/surface/region");

  const XmlElement& temporal = *grids[1];
  EXPECT_EQ(temporal.attribute("Name"), "cloud vm");
  EXPECT_EQ(temporal.attribute("GridType"), "Collection");
  EXPECT_EQ(temporal.attribute("CollectionType"), "Temporal");
  const auto steps = temporal.all("Grid");
  ASSERT_EQ(steps.size(), series_times_ms.size());
  for (std::size_t k = 0; k < steps.size(); ++k) {
    SCOPED_TRACE("step " + std::to_string(k));
    const XmlElement& step = *steps[k];
    // Exact: the writer prints the shortest decimal that reads back as the same double.
    EXPECT_EQ(std::strtod(step.only("Time").attribute("Value").c_str(), nullptr), series_times_ms[k]);
    EXPECT_EQ(step.only("Topology").attribute("NumberOfElements"), "5");
    expect_hdf_item(step.only("Geometry").only("DataItem"), "5 3", "Float", "8", "fields.h5:/cloud/coords");
    const XmlElement& attribute = step.only("Attribute");
    EXPECT_EQ(attribute.attribute("Name"), "vm");
    EXPECT_EQ(attribute.attribute("AttributeType"), "Scalar");
    const XmlElement& slab = attribute.only("DataItem");
    EXPECT_EQ(slab.attribute("ItemType"), "HyperSlab");
    EXPECT_EQ(slab.attribute("Dimensions"), "1 5");
    ASSERT_EQ(slab.children.size(), 2u);
    EXPECT_EQ(slab.children[0].attribute("Dimensions"), "3 2");
    EXPECT_EQ(slab.children[0].attribute("Format"), "XML");
    EXPECT_EQ(trimmed(slab.children[0].text), std::to_string(k) + " 0 1 1 1 5");
    expect_hdf_item(slab.children[1], "3 5", "Float", "8", "fields.h5:/cloud/vm");
  }
}

TEST(Xdmf, EscapesXmlSpecialCharacters) {
  const std::string odd = "a<b>&\"c'd";
  XdmfWriter writer("run & 1.h5");
  writer.add_point_cloud(odd, "/p<&>", 2);
  writer.add_attribute(odd, odd, "/q\"'", XdmfNumber::Float64);
  writer.add_time_series(odd, odd, "/t", XdmfNumber::Float32, {1.0});
  const std::string xml = writer.to_string();
  EXPECT_EQ(xml.find("<b>"), std::string::npos) << xml;
  XmlElement root;
  ASSERT_NO_THROW(root = XmlParser(xml).document()) << xml;
  const auto grids = root.only("Domain").all("Grid");
  ASSERT_EQ(grids.size(), 2u);
  const XmlElement& grid = grids[0]->only("Grid");
  EXPECT_EQ(grid.attribute("Name"), odd);
  EXPECT_EQ(trimmed(grid.only("Geometry").only("DataItem").text), "run & 1.h5:/p<&>");
  EXPECT_EQ(grid.only("Attribute").attribute("Name"), odd);
  EXPECT_EQ(trimmed(grid.only("Attribute").only("DataItem").text), "run & 1.h5:/q\"'");
  EXPECT_EQ(grids[1]->attribute("Name"), odd + " " + odd);
}

TEST(Xdmf, RejectsProgrammingErrors) {
  XdmfWriter writer("f.h5");
  writer.add_point_cloud("cloud", "/c", 3);
  EXPECT_THROW(writer.add_point_cloud("cloud", "/d", 3), std::invalid_argument) << "duplicate grid";
  EXPECT_THROW(writer.add_attribute("nowhere", "a", "/a", XdmfNumber::Float64), std::invalid_argument);
  EXPECT_THROW(writer.add_time_series("nowhere", "s", "/s", XdmfNumber::Float64, {0.0}), std::invalid_argument);
  EXPECT_THROW(writer.add_attribute("cloud", "a", "/a", XdmfNumber::Float64, 2), std::invalid_argument);
  EXPECT_THROW(writer.add_attribute("cloud", "a", "/a", XdmfNumber::Float64, 0), std::invalid_argument);
  EXPECT_THROW(writer.add_time_series("cloud", "s", "/s", XdmfNumber::Float64, {}), std::invalid_argument);
  EXPECT_THROW(writer.add_time_series("cloud", "s", "/s", XdmfNumber::Float64, {0.0, 1.0, 1.0}),
               std::invalid_argument);
  EXPECT_THROW(writer.add_time_series("cloud", "s", "/s", XdmfNumber::Float64, {0.0, std::nan("")}),
               std::invalid_argument);
  EXPECT_THROW(writer.add_point_cloud("bell\a", "/c", 3), std::invalid_argument) << "not representable in XML";
  writer.add_attribute("cloud", "a", "/a", XdmfNumber::Float64);
  EXPECT_THROW(writer.add_attribute("cloud", "a", "/b", XdmfNumber::Float64), std::invalid_argument);
}

// ---- the independent check: tools/check_xdmf.py against a real HDF5 file ----------------------

class H5Id {
 public:
  H5Id(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {
    if (id_ < 0) throw std::runtime_error("HDF5 call failed");
  }
  ~H5Id() { close_(id_); }
  H5Id(const H5Id&) = delete;
  H5Id& operator=(const H5Id&) = delete;
  hid_t get() const { return id_; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

template <typename T>
void write_dataset(hid_t file, const std::string& path, hid_t type, const std::vector<hsize_t>& dims,
                   const std::vector<T>& values) {
  H5Id links(H5Pcreate(H5P_LINK_CREATE), H5Pclose);
  H5Pset_create_intermediate_group(links.get(), 1);
  H5Id space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
  H5Id set(H5Dcreate2(file, path.c_str(), type, space.get(), links.get(), H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
  if (H5Dwrite(set.get(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) < 0) {
    throw std::runtime_error("cannot write " + path);
  }
}

// The datasets example_writer refers to, with the shapes and types XDMF announces.
void write_example_h5(const std::string& path) {
  const std::uint64_t seed = 4242;
  std::printf("Xdmf HDF5 data seed: %llu\n", static_cast<unsigned long long>(seed));
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  auto doubles = [&](std::size_t n) {
    std::vector<double> v(n);
    for (double& x : v) x = uniform(rng);
    return v;
  };
  auto floats = [&](std::size_t n) {
    std::vector<float> v(n);
    for (float& x : v) x = static_cast<float>(uniform(rng));
    return v;
  };
  H5Id file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  const hid_t f = file.get();
  write_dataset(f, "/cloud/coords", H5T_NATIVE_DOUBLE, {cloud_n, 3}, doubles(cloud_n * 3));
  write_dataset(f, "/cloud/activation", H5T_NATIVE_DOUBLE, {cloud_n}, doubles(cloud_n));
  write_dataset(f, "/cloud/fibre", H5T_NATIVE_FLOAT, {cloud_n, 3}, floats(cloud_n * 3));
  write_dataset(f, "/cloud/vm", H5T_NATIVE_DOUBLE, {series_times_ms.size(), cloud_n},
                doubles(series_times_ms.size() * cloud_n));
  write_dataset(f, "/surface/vertices", H5T_NATIVE_DOUBLE, {surface_n, 3}, doubles(surface_n * 3));
  write_dataset(f, "/surface/triangles", H5T_NATIVE_INT32, {surface_triangles, 3},
                std::vector<std::int32_t>{0, 1, 2, 0, 2, 3});
  write_dataset(f, "/surface/label", H5T_NATIVE_UINT8, {surface_n}, std::vector<std::uint8_t>{3, 1, 4, 1});
  write_dataset(f, "/surface/region", H5T_NATIVE_INT32, {surface_n}, std::vector<std::int32_t>{-2, 7, 1, 8});
}

const char* const system_python = "/usr/bin/python3";

struct CheckResult {
  int exit_code = -1;
  std::string output;
};

CheckResult run_checker(const std::string& xdmf_path) {
  const std::string log = xdmf_path + ".log";
  const std::string command = std::string(system_python) + " '" + test::source_path("tools/check_xdmf.py") + "' '" +
                              xdmf_path + "' > '" + log + "' 2>&1";
  int status = std::system(command.c_str());
  CheckResult result;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(log);
  std::ostringstream text;
  text << in.rdbuf();
  result.output = text.str();
  return result;
}

TEST(Xdmf, IndependentCheckerAgreesWithHdf5File) {
  if (!std::ifstream(system_python).good()) GTEST_SKIP() << system_python << " is absent";
  const std::string probe = std::string(system_python) + " -c 'import h5py, numpy' > /dev/null 2>&1";
  if (std::system(probe.c_str()) != 0) GTEST_SKIP() << system_python << " has no h5py (Debian python3-h5py)";

  const std::string dir = test::scratch_dir();
  write_example_h5(dir + "/fields.h5");
  example_writer().write(dir + "/good.xdmf");
  CheckResult good = run_checker(dir + "/good.xdmf");
  EXPECT_EQ(good.exit_code, 0) << good.output;
  // 3 items of the cloud, 4 of the surface, and per time step its geometry and its series.
  EXPECT_NE(good.output.find("ok: " + std::to_string(7 + 2 * series_times_ms.size()) + " data items"),
            std::string::npos)
      << good.output;

  struct Broken {
    const char* what;
    XdmfWriter writer;
    const char* expected;
  };
  const Broken broken[] = {
      {"dataset path that does not exist", example_writer(cloud_n, series_times_ms, "/cloud/missing"),
       "dataset '/cloud/missing' does not exist"},
      {"point count that differs from the dataset", example_writer(cloud_n + 1), "but the dataset's shape is"},
      {"more times than the series has rows", example_writer(cloud_n, {0.0, 1.0, 2.0, 3.0}), "outside 0..2"},
  };
  for (const Broken& b : broken) {
    SCOPED_TRACE(b.what);
    b.writer.write(dir + "/bad.xdmf");
    CheckResult bad = run_checker(dir + "/bad.xdmf");
    EXPECT_EQ(bad.exit_code, 1) << bad.output;
    EXPECT_NE(bad.output.find(b.expected), std::string::npos) << bad.output;
  }
}

}  // namespace
}  // namespace cardiobo

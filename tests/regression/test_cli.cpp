// The cardiobo command line end to end: the three patients, `info`, the import round trip, and
// every class of bad input (one error line naming file and field, non-zero exit, no output
// written, an existing output left untouched).

#include <gtest/gtest.h>
#include <hdf5.h>

#include <filesystem>
#include <fstream>
#include <vector>
#include <sstream>

#include "cardiobo/support/device.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/support/version.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

namespace fs = std::filesystem;
using test::expect_clean_failure;
using test::file_bytes;
using test::run_cardiobo;
using test::write_file;

TEST(Cli, VersionAndHelpOfEverySubcommand) {
  auto version = run_cardiobo("--version");
  EXPECT_EQ(version.exit_code, 0);
  EXPECT_NE(version.output.find(version_string()), std::string::npos);
  EXPECT_NE(version.output.find(std::string("(commit ") + source_commit() + ")"), std::string::npos) << version.output;
  EXPECT_GT(std::string(source_commit()).size(), 0u);
  for (const std::string command : {"", "geometry ", "info ", "export "}) {
    auto help = run_cardiobo(command + "--help");
    EXPECT_EQ(help.exit_code, 0) << command;
    EXPECT_NE(help.output.find("Usage"), std::string::npos) << command;
  }
  EXPECT_NE(run_cardiobo("").exit_code, 0);
  const auto unknown = run_cardiobo("frobnicate");
  EXPECT_NE(unknown.exit_code, 0);
  EXPECT_NE(unknown.output.find("unknown subcommand 'frobnicate'; one of geometry, info"), std::string::npos) << unknown.output;
  EXPECT_NE(run_cardiobo("").output.find("A subcommand is required"), std::string::npos);
  // A seed is a non-negative integer everywhere (a negative one wrapped into 2⁶⁴ − 1 before).
  for (const std::string command : {"dataset x.h5 -o y.h5", "synth x.h5 -o y.h5", "geometry -o y.h5"}) {
    const auto negative = run_cardiobo(command + " --seed -1");
    EXPECT_NE(negative.exit_code, 0) << command;
    EXPECT_NE(negative.output.find("--seed"), std::string::npos) << command << ": " << negative.output;
  }
  // An empty output name is refused before any work (dataset renamed onto "" after all of it).
  for (const std::string command : {"geometry --nodes 400", "dataset x.h5", "simulate x.h5 --healthy"}) {
    const auto empty = run_cardiobo(command + " -o \"\"");
    EXPECT_NE(empty.exit_code, 0) << command;
    EXPECT_NE(empty.output.find("the output file name is empty"), std::string::npos) << command << ": " << empty.output;
  }
  // A typo is named even when a required option is missing too.
  const auto typo = run_cardiobo("geometry --frob");
  EXPECT_NE(typo.exit_code, 0);
  EXPECT_NE(typo.output.find("unknown argument '--frob'"), std::string::npos) << typo.output;
  // --set's example is a key of the config the command reads, so that it works as shown.
  EXPECT_NE(run_cardiobo("geometry --help").output.find("--set heart.lv.wall_mm=12"), std::string::npos);
  for (const std::string command : {"prepare", "simulate", "synth", "estimate", "experiment", "bench simulate", "bench integrator"}) {
    const auto help = run_cardiobo(command + " --help");
    EXPECT_NE(help.output.find("--set time.duration_ms=150"), std::string::npos) << command << "\n" << help.output;
    EXPECT_EQ(help.output.find("heart.lv"), std::string::npos) << command;
  }
}

TEST(Cli, GeometryOfEachPatientIsDescribedByInfo) {
  const std::string dir = test::scratch_dir();
  for (int p = 1; p <= 3; ++p) {
    const std::string name = "patient" + std::to_string(p);
    const std::string out = dir + "/" + name + ".h5";
    auto built = run_cardiobo("geometry -q --config " + test::source_path("configs/hearts/" + name + ".yaml") + " -o " + out);
    ASSERT_EQ(built.exit_code, 0) << built.output;
    EXPECT_TRUE(fs::exists(dir + "/" + name + ".xdmf"));
    auto info = run_cardiobo("info " + out);
    ASSERT_EQ(info.exit_code, 0) << info.output;
    for (const std::string& expected : std::vector<std::string>{"cardiobo.heart v1", "/heart/nodes  float64", "/torso/triangles  int32",
                                       "/electrodes/positions  float64  [120 x 3]", "/leads12/matrix  float64  [12 x 120]",
                                       "heart '" + name + "'", "segments (nodes):"}) {
      EXPECT_NE(info.output.find(expected), std::string::npos) << expected << "\n" << info.output;
    }
    if (fs::exists("/usr/bin/python3")) {
      EXPECT_EQ(std::system(("/usr/bin/python3 " + test::source_path("tools/check_xdmf.py") + " " + dir + "/" + name +
                             ".xdmf > /dev/null").c_str()),
                0);
    }
  }
}

TEST(Cli, StoredConfigReproducesTheGeometry) {
  const std::string dir = test::scratch_dir();
  ASSERT_EQ(run_cardiobo("geometry -q --nodes 700 --seed 11 --set heart.lv.wall_mm=11 -o " + dir + "/a.h5").exit_code, 0);
  auto shown = run_cardiobo("info --config " + dir + "/a.h5");
  ASSERT_EQ(shown.exit_code, 0);
  const std::string yaml = shown.output.substr(shown.output.find("config used:\n") + 13);
  EXPECT_NE(yaml.find("wall_mm: 11"), std::string::npos) << yaml;
  write_file(dir + "/used.yaml", yaml);
  ASSERT_EQ(run_cardiobo("geometry -q --config " + dir + "/used.yaml -o " + dir + "/b.h5").exit_code, 0);
  const Geometry a = read_geometry(dir + "/a.h5"), b = read_geometry(dir + "/b.h5");
  ASSERT_EQ(a.heart.size(), b.heart.size());
  EXPECT_EQ((a.heart.nodes - b.heart.nodes).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(a.heart.segment, b.heart.segment);
}

TEST(Cli, HeartFileRoundTripsEveryDataset) {
  const std::string dir = test::scratch_dir();
  ASSERT_EQ(run_cardiobo("geometry -q --nodes 600 -o " + dir + "/h.h5").exit_code, 0);
  const Geometry a = read_geometry(dir + "/h.h5");
  write_geometry(dir + "/copy.h5", a, "copy", 1);
  const Geometry b = read_geometry(dir + "/copy.h5");
  EXPECT_EQ((a.heart.nodes - b.heart.nodes).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((a.heart.fibres - b.heart.fibres).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(a.heart.depth, b.heart.depth);
  EXPECT_EQ(a.heart.region, b.heart.region);
  EXPECT_EQ(a.heart.segment, b.heart.segment);
  EXPECT_EQ(a.heart.tets, b.heart.tets);
  EXPECT_EQ(a.heart.frame.axes, b.heart.frame.axes);
  EXPECT_EQ(a.heart.frame.origin, b.heart.frame.origin);
  EXPECT_EQ(a.heart.spacing_mm, b.heart.spacing_mm);
  EXPECT_EQ(a.torso.vertices, b.torso.vertices);
  EXPECT_EQ(a.torso.triangles, b.torso.triangles);
  EXPECT_EQ(a.electrodes.names, b.electrodes.names);
  EXPECT_EQ(a.electrodes.positions, b.electrodes.positions);
  EXPECT_EQ(a.electrodes.triangle, b.electrodes.triangle);
  EXPECT_EQ(a.electrodes.barycentric, b.electrodes.barycentric);
  EXPECT_EQ(a.electrodes.vertex, b.electrodes.vertex);
  EXPECT_EQ(a.leads12.matrix, b.leads12.matrix);
  EXPECT_EQ(a.leads12.site_electrode, b.leads12.site_electrode);
  EXPECT_EQ(a.leads12.lead_names, b.leads12.lead_names);
}

TEST(Cli, ExportedMeshesImportBack) {
  const std::string dir = test::scratch_dir();
  ASSERT_EQ(run_cardiobo("geometry -q --nodes 8000 -o " + dir + "/g.h5").exit_code, 0);
  auto exported = run_cardiobo("export -q " + dir + "/g.h5 --opencarp " + dir + "/heart --torso " + dir +
                               "/torso.ply --electrodes " + dir + "/electrodes.csv");
  ASSERT_EQ(exported.exit_code, 0) << exported.output;
  auto imported = run_cardiobo("geometry -q --set import.heart_mesh=" + dir + "/heart --set import.torso_surface=" + dir +
                               "/torso.ply --set import.electrodes_csv=" + dir + "/electrodes.csv -o " + dir + "/i.h5");
  ASSERT_EQ(imported.exit_code, 0) << imported.output;
  const Geometry g = read_geometry(dir + "/g.h5"), i = read_geometry(dir + "/i.h5");
  ASSERT_EQ(g.heart.size(), i.heart.size());
  EXPECT_LT((g.heart.nodes - i.heart.nodes).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((g.torso.vertices - i.torso.vertices).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(g.torso.triangles, i.torso.triangles);
  EXPECT_LT((g.electrodes.positions - i.electrodes.positions).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(g.electrodes.names, i.electrodes.names);
  EXPECT_EQ(g.leads12.site_electrode, i.leads12.site_electrode);
}

TEST(Cli, DuplicatedMeshPointsAreCountedInAWarning) {
  const std::string dir = test::scratch_dir();
  ASSERT_EQ(run_cardiobo("geometry -q --nodes 600 -o " + dir + "/g.h5").exit_code, 0);
  ASSERT_EQ(run_cardiobo("export -q " + dir + "/g.h5 --opencarp " + dir + "/heart").exit_code, 0);
  // Node 1 moved onto node 0 (the .pts file's first line is the count).
  std::vector<std::string> lines;
  {
    std::ifstream in(dir + "/heart.pts");
    for (std::string line; std::getline(in, line);) lines.push_back(line);
  }
  ASSERT_GT(lines.size(), 3u);
  lines[2] = lines[1];
  std::string text;
  for (const std::string& line : lines) text += line + "\n";
  write_file(dir + "/heart.pts", text);
  const auto imported = run_cardiobo("geometry -q --set import.heart_mesh=" + dir + "/heart -o " + dir + "/i.h5");
  ASSERT_EQ(imported.exit_code, 0) << imported.output;
  EXPECT_NE(imported.output.find("heart.pts: 1 node(s) share their coordinates with another node"), std::string::npos)
      << imported.output;
}

class CliBadInput : public ::testing::Test {
 protected:
  void SetUp() override { dir = test::scratch_dir(); }
  std::string config_with(const std::string& yaml) {
    const std::string path = dir + "/bad.yaml";
    write_file(path, yaml);
    return path;
  }
  std::string dir;
};

TEST_F(CliBadInput, UnknownKeyNamesFileLineAndKey) {
  const std::string config = config_with("name: x\nheart:\n  lv:\n    wal_mm: 9\n");
  expect_clean_failure("geometry --config " + config + " -o " + dir + "/o.h5", {config + ":4: heart.lv.wal_mm: unknown key"},
                       dir + "/o.h5");
}

TEST_F(CliBadInput, MalformedYamlWrongTypeAndRange) {
  expect_clean_failure("geometry --config " + config_with("heart: [1, 2\n") + " -o " + dir + "/o.h5",
                       {"bad.yaml:", "malformed YAML"}, dir + "/o.h5");
  expect_clean_failure("geometry --config " + config_with("heart:\n  nodes: many\n") + " -o " + dir + "/o.h5",
                       {"bad.yaml:2: heart.nodes: expected an integer"}, dir + "/o.h5");
  expect_clean_failure("geometry --config " + config_with("heart:\n  jitter: 0.9\n") + " -o " + dir + "/o.h5",
                       {"bad.yaml:2: heart.jitter:", "out of range"}, dir + "/o.h5");
  expect_clean_failure("geometry --set heart.nodes=-5 -o " + dir + "/o.h5", {"command line: heart.nodes:"}, dir + "/o.h5");
  expect_clean_failure("geometry --set heart.nodes -o " + dir + "/o.h5", {"--set heart.nodes: expected key.path=value"},
                       dir + "/o.h5");
}

TEST_F(CliBadInput, ContradictoryKeys) {
  expect_clean_failure("geometry --config " + config_with("heart:\n  nodes: 900\n  spacing_mm: 3\n") + " -o " + dir + "/o.h5",
                       {"bad.yaml:3: heart.spacing_mm: contradicts heart.nodes"}, dir + "/o.h5");
  expect_clean_failure(
      "geometry --config " + config_with("heart:\n  base_height_mm: 80\n") + " -o " + dir + "/o.h5",
      {"bad.yaml:2: heart.base_height_mm: the base plane must cut the LV cavity"}, dir + "/o.h5");
  expect_clean_failure("geometry --config " + config_with("heart:\n  nodes: 900\n  nodes: 800\n") + " -o " + dir + "/o.h5",
                       {"bad.yaml:3: heart.nodes: duplicate key"}, dir + "/o.h5");
}

TEST_F(CliBadInput, OutputsThatAreInputsAreRefusedAndTheInputsKept) {
  const std::string heart = dir + "/g.h5", torso = dir + "/torso.obj";
  ASSERT_EQ(run_cardiobo("geometry -q --nodes 400 -o " + heart).exit_code, 0);
  ASSERT_EQ(run_cardiobo("export -q " + heart + " --torso " + torso).exit_code, 0);
  const std::string heart_bytes = test::file_bytes(heart), torso_bytes = test::file_bytes(torso);
  expect_clean_failure("export " + heart + " --electrodes " + heart, {heart + ": is an input of this run"});
  expect_clean_failure("geometry --nodes 400 --set import.torso_surface=" + torso + " -o " + torso,
                       {torso + ": is an input of this run"});
  EXPECT_TRUE(test::file_bytes(heart) == heart_bytes) << "the heart was changed";
  EXPECT_TRUE(test::file_bytes(torso) == torso_bytes) << "the torso was changed";
}

TEST_F(CliBadInput, ElectrodesAboveTheTorsoNameTheSiteTheKeyAndTheTorsosExtent) {
  // The default torso ends some 300 mm above the heart: a band 900 mm up misses it.
  const std::string line = expect_clean_failure("geometry --nodes 400 --set electrodes.band_top_mm=900 -o " + dir + "/o.h5",
                                                {"electrodes: grid electrode A01: no torso surface at height",
                                                 "(heart centre +900.0 mm)", "the torso spans z = ",
                                                 "electrodes.band_top_mm"},
                                                dir + "/o.h5");
  EXPECT_EQ(line.find("nan"), std::string::npos) << line;
}

TEST_F(CliBadInput, ExistingOutputSurvivesAFailedRun) {
  const std::string out = dir + "/keep.h5";
  write_file(out, "previous result");
  expect_clean_failure("geometry --set heart.lv.wall_mm=abc -o " + out, {"heart.lv.wall_mm"});
  EXPECT_EQ(file_bytes(out), "previous result");
  EXPECT_FALSE(test::temporary_left(out));
  expect_clean_failure("geometry -o " + dir + "/no/such/folder/x.h5", {"no/such/folder", "does not exist"});
}

TEST_F(CliBadInput, InfoOnMissingForeignAndCorruptFiles) {
  expect_clean_failure("info " + dir + "/missing.h5", {dir + "/missing.h5: no such file"});
  write_file(dir + "/text.h5", "not hdf5 at all\n");
  expect_clean_failure("info " + dir + "/text.h5", {dir + "/text.h5: not an HDF5 file"});
  {
    h5::File other = h5::File::create(dir + "/other.h5");
    h5::write_meta(other, "cardiobo.sim", 1, "", 0);
  }
  {
    h5::File plain = h5::File::create(dir + "/plain.h5");
    plain.write("/x", std::vector<double>{1.0, 2.0});
  }
  expect_clean_failure("info " + dir + "/plain.h5", {dir + "/plain.h5: not a cardiobo file"});
  expect_clean_failure("export " + dir + "/other.h5 --torso " + dir + "/t.obj",
                       {dir + "/other.h5: /meta/schema: is 'cardiobo.sim', expected 'cardiobo.heart'"}, dir + "/t.obj");
  ASSERT_EQ(run_cardiobo("geometry -q --nodes 500 -o " + dir + "/good.h5").exit_code, 0);
  const std::string bytes = file_bytes(dir + "/good.h5");
  write_file(dir + "/truncated.h5", bytes.substr(0, bytes.size() / 2));
  expect_clean_failure("info " + dir + "/truncated.h5", {dir + "/truncated.h5"});
}

TEST_F(CliBadInput, HeartFileWithBrokenDatasetsIsNamed) {
  ASSERT_EQ(run_cardiobo("geometry -q --nodes 500 -o " + dir + "/h.h5").exit_code, 0);
  {
    h5::File file = h5::File::open_write(dir + "/h.h5");
    auto nodes = file.read_matrix<double>("/heart/nodes", -1, 3);
    nodes(3, 1) = std::nan("");
    file.write_matrix("/heart/nodes", nodes);
    file.write("/heart/segment", std::vector<std::uint8_t>(5, 1));
  }
  expect_clean_failure("export " + dir + "/h.h5 --torso " + dir + "/t.obj", {dir + "/h.h5: /heart/nodes: value 10 is not finite"},
                       dir + "/t.obj");
}

TEST_F(CliBadInput, ImportedMeshDefectsNameFileAndField) {
  // A torso with a NaN vertex, one with a degenerate triangle, electrodes off the torso, a heart
  // mesh with a NaN coordinate.
  ASSERT_EQ(run_cardiobo("geometry -q --nodes 8000 -o " + dir + "/g.h5").exit_code, 0);
  ASSERT_EQ(run_cardiobo("export -q " + dir + "/g.h5 --opencarp " + dir + "/heart --torso " + dir + "/torso.obj --electrodes " +
                         dir + "/e.csv").exit_code, 0);
  const std::string torso = file_bytes(dir + "/torso.obj");
  std::string nan_torso = torso;
  nan_torso.replace(nan_torso.find("v ") + 2, 1, "nan 1");
  write_file(dir + "/nan.obj", nan_torso);
  expect_clean_failure("geometry --set import.torso_surface=" + dir + "/nan.obj -o " + dir + "/o.h5", {dir + "/nan.obj", "vertex"},
                       dir + "/o.h5");
  write_file(dir + "/degenerate.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n");
  expect_clean_failure("geometry --set import.torso_surface=" + dir + "/degenerate.obj -o " + dir + "/o.h5",
                       {dir + "/degenerate.obj", "triangle"}, dir + "/o.h5");
  write_file(dir + "/far.csv", "name,x,y,z\nV1,0,0,0\n" + file_bytes(dir + "/e.csv").substr(12));
  expect_clean_failure("geometry --set import.electrodes_csv=" + dir + "/far.csv -o " + dir + "/o.h5",
                       {dir + "/far.csv: electrode V1:", "inside the torso"}, dir + "/o.h5");
  std::string pts = file_bytes(dir + "/heart.pts");
  const auto second_line = pts.find('\n') + 1;
  pts.replace(second_line, pts.find(' ', second_line) - second_line, "nan");
  write_file(dir + "/heart.pts", pts);
  expect_clean_failure("geometry --set import.heart_mesh=" + dir + "/heart -o " + dir + "/o.h5", {dir + "/heart.pts:2"},
                       dir + "/o.h5");
}

TEST_F(CliBadInput, UnknownOrUnavailableDevice) {
  expect_clean_failure("geometry --device gpu -o " + dir + "/o.h5", {"--device: unknown device 'gpu'"}, dir + "/o.h5");
  if (!built_with_cuda()) {
    expect_clean_failure("geometry --device cuda -o " + dir + "/o.h5", {"built without CUDA"}, dir + "/o.h5");
  } else if (cuda_device_count() == 0) {
    expect_clean_failure("geometry --device cuda -o " + dir + "/o.h5", {"no CUDA device"}, dir + "/o.h5");
  }
}

}  // namespace
}  // namespace cardiobo

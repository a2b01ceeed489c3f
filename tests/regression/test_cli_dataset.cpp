// `cardiobo dataset` end to end on a 600-node heart: the file it writes reads back with the
// requested counts and the heart's identity, the same file for one and two OpenMP threads, and
// every class of bad input fails with one error line naming the flag or file, a non-zero exit and
// no output. References: the options given (counts, sizes), read_dataset's consistency checks,
// and the bytes of a run on one thread.

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "cardiobo/learning/dataset.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/geometry/heart_identity.hpp"
#include "cardiobo/io/dataset_file.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/io/simulation_file.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

namespace fs = std::filesystem;
using test::expect_clean_failure;
using test::run_cardiobo;

class CliDataset : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = test::scratch_dir();
    heart = dir + "/heart.h5";
    const auto built = run_cardiobo("geometry -q --nodes 600 -o " + heart);  // ~0.3 s
    ASSERT_EQ(built.exit_code, 0) << built.output;
  }
  std::string dir, heart;
};

TEST_F(CliDataset, WritesAReadableFileWithTheRequestedCounts) {
  const std::string out = dir + "/train.h5";
  const auto run = run_cardiobo("dataset " + heart + " -o " + out +
                                " --samples 300 --seed 9 --min-size 0.05 --max-size 0.2 --compact-fraction 0.25");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("samples/s"), std::string::npos) << run.output;
  EXPECT_FALSE(test::temporary_left(out));
  const Geometry geometry = read_geometry(heart);
  const InfarctDataset dataset = read_dataset(out, heart_identity(geometry.heart));
  EXPECT_EQ(dataset.samples(), 300);
  EXPECT_EQ(dataset.nodes, geometry.heart.size());
  EXPECT_EQ(dataset.options.seed, 9u);
  EXPECT_EQ(dataset.options.compact_fraction, 0.25);
  const auto [smallest, largest] = target_size_range(dataset.options, geometry.heart.size());
  for (const double f : dataset.size_fraction) {
    EXPECT_GE(f * geometry.heart.size(), smallest - 1e-9);
    EXPECT_LE(f * geometry.heart.size(), largest + 1e-9);
  }
  const h5::File file = h5::File::open_read(out);
  EXPECT_EQ(file.attribute_string("/meta", "heart"), geometry.name);
  EXPECT_NE(h5::read_meta(file).config_yaml.find(heart), std::string::npos);
}

TEST_F(CliDataset, OneAndTwoThreadsWriteTheSameData) {
  const std::string one = dir + "/one.h5", two = dir + "/two.h5";
  ASSERT_EQ(run_cardiobo("dataset -q " + heart + " -o " + one + " --samples 200").exit_code, 0);
  ::setenv("OMP_NUM_THREADS", "2", 1);
  const auto run = run_cardiobo("dataset -q " + heart + " -o " + two + " --samples 200");
  ::setenv("OMP_NUM_THREADS", "1", 1);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const HeartIdentity identity = heart_identity(read_geometry(heart).heart);
  const InfarctDataset a = read_dataset(one, identity), b = read_dataset(two, identity);
  EXPECT_TRUE(a.masks == b.masks);
  EXPECT_EQ(a.seed_node, b.seed_node);
  EXPECT_EQ(a.family, b.family);
  EXPECT_TRUE(a.centre_mm == b.centre_mm);
}

TEST_F(CliDataset, BadInputFailsWithOneLineAndNoOutput) {
  const std::string out = dir + "/train.h5";
  const std::string run = "dataset " + heart + " -o " + out;
  expect_clean_failure("dataset " + dir + "/missing.h5 -o " + out, {"missing.h5", "no such file"}, out);
  const std::string theta = dir + "/theta.h5";
  write_theta(theta, MatrixRM::Constant(600, 1, 0.15), "", 1);
  expect_clean_failure("dataset " + theta + " -o " + out, {"theta.h5", "/meta/schema", "cardiobo.heart"}, out);
  const std::string text = dir + "/text.h5";
  std::ofstream(text) << "not a heart\n";
  expect_clean_failure("dataset " + text + " -o " + out, {"text.h5", "not an HDF5 file"}, out);
  expect_clean_failure(run + " --samples 0", {"--samples 0", "at least 1"}, out);
  expect_clean_failure(run + " --min-size 0", {"--min-size 0", "(0, 1)"}, out);
  expect_clean_failure(run + " --max-size 1.5", {"--max-size 1.5", "(0, 1)"}, out);
  expect_clean_failure(run + " --min-size 0.3 --max-size 0.2", {"--min-size 0.3", "larger than --max-size 0.2"}, out);
  expect_clean_failure(run + " --compact-fraction 2", {"--compact-fraction 2", "[0, 1]"}, out);
  expect_clean_failure(run + " --samples many", {"--samples"}, out);
  expect_clean_failure("dataset " + heart + " -o " + dir + "/no/such/folder/train.h5", {"does not exist"},
                       dir + "/no/such/folder/train.h5");
  expect_clean_failure("dataset " + heart + " -o " + heart, {"is an input of this run"});
  EXPECT_EQ(read_geometry(heart).heart.size(), read_geometry(heart).heart.nodes.rows()) << "heart damaged";
}

TEST_F(CliDataset, HelpNamesEveryOption) {
  const auto help = run_cardiobo("dataset --help");
  EXPECT_EQ(help.exit_code, 0);
  for (const char* option : {"--samples", "--seed", "--min-size", "--max-size", "--compact-fraction", "-o,--output"}) {
    EXPECT_NE(help.output.find(option), std::string::npos) << option << "\n" << help.output;
  }
}

}  // namespace
}  // namespace cardiobo

// A full disk and a read-only output folder, on a small tmpfs the test mounts (skipped where
// mounting is not allowed, e.g. without root): one line naming the file, the earlier result
// intact, no temporary left behind.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "test_support.hpp"

namespace cardiobo {
namespace {

namespace fs = std::filesystem;

class SmallDisk : public ::testing::Test {
 protected:
  void SetUp() override {
    disk = test::scratch_dir() + "/disk";
    fs::create_directories(disk);
    const auto mounted = test::run_command("mount -t tmpfs -o size=1m tmpfs " + disk + " 2>&1");
    if (mounted.exit_code != 0) GTEST_SKIP() << "cannot mount a tmpfs here: " << mounted.output;
    this->mounted = true;
  }
  void TearDown() override {
    if (mounted) test::run_command("umount " + disk + " 2>&1");
  }

  /// Fills the disk to its last byte.
  void fill() const {
    std::ofstream filler(disk + "/filler", std::ios::binary);
    const std::vector<char> block(4096, 'x');
    while (filler.write(block.data(), static_cast<std::streamsize>(block.size())) && filler.flush()) {
    }
  }

  std::string disk;
  bool mounted = false;
};

TEST_F(SmallDisk, AFullDiskIsOneLineNamingTheFileAndTheEarlierResultStays) {
  const std::string heart = disk + "/heart.h5";
  const auto first = test::run_cardiobo("geometry -q --nodes 300 -o " + heart);
  ASSERT_EQ(first.exit_code, 0) << first.output;
  const std::string before = test::file_bytes(heart), xdmf_before = test::file_bytes(disk + "/heart.xdmf");
  fill();
  // An HDF5 output (and its XDMF companion) and a text output.
  test::expect_clean_failure("geometry -q --nodes 300 --seed 3 -o " + heart, {heart, "No space left on device"});
  // An error, not a crash: HDF5's clean-up at exit once crashed on the half-closed temporary.
  EXPECT_EQ(test::run_cardiobo("geometry -q --nodes 300 --seed 3 -o " + heart).exit_code, 1);
  EXPECT_EQ(test::file_bytes(heart), before);
  EXPECT_EQ(test::file_bytes(disk + "/heart.xdmf"), xdmf_before);
  EXPECT_FALSE(test::temporary_left(heart));
  const std::string csv = disk + "/electrodes.csv";
  test::expect_clean_failure("export " + heart + " --electrodes " + csv, {csv}, csv);
  const auto info = test::run_cardiobo("info " + heart);
  EXPECT_EQ(info.exit_code, 0) << info.output;
}

TEST_F(SmallDisk, AReadOnlyFolderIsRefusedBeforeAnyWorkAndTheEarlierResultStays) {
  const std::string heart = disk + "/heart.h5";
  const auto first = test::run_cardiobo("geometry -q --nodes 300 -o " + heart);
  ASSERT_EQ(first.exit_code, 0) << first.output;
  const std::string before = test::file_bytes(heart);
  const auto remounted = test::run_command("mount -o remount,ro " + disk + " 2>&1");
  ASSERT_EQ(remounted.exit_code, 0) << remounted.output;
  test::expect_clean_failure("geometry -q --nodes 300 --seed 3 -o " + heart, {heart, "not writable"});
  test::expect_clean_failure("synth -q " + heart + " --infarct segments=7 -o " + disk + "/measured.h5",
                             {disk + "/measured.h5", "not writable"}, disk + "/measured.h5");
  EXPECT_EQ(test::file_bytes(heart), before);
}

}  // namespace
}  // namespace cardiobo

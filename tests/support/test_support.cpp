#include "test_support.hpp"

#include "cardiobo/io/hdf5.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

namespace cardiobo::test {

namespace fs = std::filesystem;

std::string scratch_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "cardiobo";
  for (char& c : name) {
    if (c == '/') c = '_';
  }
  fs::path dir = fs::temp_directory_path() / ("cardiobo_test_" + std::to_string(::getpid())) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

std::string source_path(const std::string& relative) {
  return (fs::path(CARDIOBO_SOURCE_DIR) / relative).string();
}

CommandResult run_cardiobo(const std::string& arguments) {
  return run_command(std::string(CARDIOBO_EXECUTABLE) + " " + arguments);
}

CommandResult run_command(const std::string& shell_command) {
  const std::string command = shell_command + " 2>&1";
  CommandResult result;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) {
    result.exit_code = -1;
    return result;
  }
  std::array<char, 4096> buffer{};
  size_t n = 0;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) result.output.append(buffer.data(), n);
  int status = ::pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

std::string expect_clean_failure(const std::string& arguments, const std::vector<std::string>& fragments,
                                 const std::string& output) {
  const auto result = run_cardiobo(arguments);
  EXPECT_NE(result.exit_code, 0) << arguments << "\n" << result.output;
  std::istringstream lines(result.output);
  std::string line, error_line;
  int error_lines = 0;
  while (std::getline(lines, line)) {
    if (line.rfind("cardiobo: error: ", 0) == 0) {
      ++error_lines;
      error_line = line;
    }
  }
  EXPECT_EQ(error_lines, 1) << arguments << "\n" << result.output;
  for (const auto& fragment : fragments) {
    EXPECT_NE(error_line.find(fragment), std::string::npos) << "missing '" << fragment << "' in: " << error_line;
  }
  if (!output.empty()) {
    EXPECT_FALSE(fs::exists(output)) << output << " was written by: " << arguments;
    EXPECT_FALSE(temporary_left(output)) << output << ": a temporary left behind by: " << arguments;
  }
  return error_line;
}

bool temporary_left(const std::string& output) {
  const fs::path path(output);
  const fs::path folder = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  const std::string prefix = path.filename().string() + ".";
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) == 0 && name.size() > 4 && name.compare(name.size() - 4, 4, ".tmp") == 0) return true;
  }
  return false;
}

std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

namespace {

/// Builds the shared heart in @p folder; false (with the commands' output in @p log) on failure.
bool build_shared_heart(const fs::path& folder, std::string& log) {
  fs::remove_all(folder);
  fs::create_directories(folder);
  const std::string geometry = (folder / "geometry.h5").string(), prepared = (folder / "prepared.h5").string();
  const auto built = run_cardiobo("geometry -q --nodes 600 -o " + geometry);
  log += built.output;
  if (built.exit_code != 0) return false;
  fs::copy_file(geometry, prepared);
  const auto run = run_cardiobo("prepare -q " + prepared + " --set conductivity.calibrate=false");
  log += run.output;
  return run.exit_code == 0;
}

}  // namespace

/// ctest runs every test in a process of its own, so a heart prepared once per process would be
/// prepared once per test (3 s each). It is kept instead in a folder named after the size and time
/// of the cardiobo executable, so that a rebuilt cardiobo prepares afresh; the folder appears by
/// one atomic rename, so tests running side by side see it complete or not at all.
const SharedHeart& shared_prepared_heart() {
  static const SharedHeart heart = [] {
    SharedHeart h;
    std::error_code ec;
    const auto size = fs::file_size(CARDIOBO_EXECUTABLE, ec);
    const auto time = fs::last_write_time(CARDIOBO_EXECUTABLE, ec).time_since_epoch().count();
    const fs::path cache =
        fs::temp_directory_path() / ("cardiobo_cli_heart_" + std::to_string(size) + "_" + std::to_string(time));
    fs::path folder = cache;
    if (!fs::exists(cache / "prepared.h5")) {
      folder = fs::temp_directory_path() / ("cardiobo_test_" + std::to_string(::getpid())) / "shared_heart";
      if (!build_shared_heart(folder, h.log)) return h;
      fs::rename(folder, cache, ec);  // fails harmlessly when another test got there first
      if (fs::exists(cache / "prepared.h5")) folder = cache;
    }
    h.geometry = (folder / "geometry.h5").string();
    h.prepared = (folder / "prepared.h5").string();
    h.nodes = static_cast<long>(h5::File::open_read(h.geometry).shape("/heart/nodes").at(0));
    h.ok = h.nodes > 0;
    return h;
  }();
  return heart;
}

}  // namespace cardiobo::test

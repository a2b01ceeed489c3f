#include "test_support.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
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
  std::string command = std::string(CARDIOBO_EXECUTABLE) + " " + arguments + " 2>&1";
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
    EXPECT_FALSE(fs::exists(output + ".tmp")) << output << ".tmp left behind by: " << arguments;
  }
  return error_line;
}

}  // namespace cardiobo::test

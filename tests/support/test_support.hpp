#pragma once
// Helpers shared by the test binaries: scratch folders, running the cardiobo executable.

#include <string>
#include <vector>

namespace cardiobo::test {

/// A fresh empty folder under the system temporary directory, unique to the calling test.
std::string scratch_dir();

/// Path of a file in the source tree (configs, tests/data).
std::string source_path(const std::string& relative);

/// Result of running the cardiobo executable.
struct CommandResult {
  int exit_code = 0;
  std::string output;  ///< stdout and stderr together
};

/// Runs `cardiobo <arguments>` through the shell and captures its output.
CommandResult run_cardiobo(const std::string& arguments);

/// Runs a command that must fail cleanly: exit ≠ 0, exactly one "cardiobo: error:" line holding
/// every fragment, and @p output (when given) and "<output>.tmp" not created. Returns that line.
std::string expect_clean_failure(const std::string& arguments, const std::vector<std::string>& fragments,
                                 const std::string& output = "");

}  // namespace cardiobo::test

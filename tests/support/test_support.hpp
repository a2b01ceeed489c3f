#pragma once
// Helpers shared by the test binaries: scratch folders, running the cardiobo executable.

#include <string>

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

}  // namespace cardiobo::test

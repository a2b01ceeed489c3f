#pragma once
// Helpers shared by the test binaries: random matrices, the VAE tests' small network and data,
// scratch folders, reading and writing files, expected exceptions, running the cardiobo executable.

#include <gtest/gtest.h>

#include <cstdint>
#include <exception>
#include <random>
#include <string>
#include <vector>

#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/learning/vae.hpp"

namespace cardiobo::test {

/// A rows × cols Eigen matrix of independent uniform values in [low, high), drawn in storage order
/// from @p seed (tests print the seed they pass).
template <class Matrix>
Matrix random_uniform(long rows, long cols, typename Matrix::Scalar low, typename Matrix::Scalar high,
                      std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<typename Matrix::Scalar> uniform(low, high);
  Matrix m(rows, cols);
  for (long k = 0; k < m.size(); ++k) m.data()[k] = uniform(rng);
  return m;
}

/// A VAE of @p inputs inputs, @p hidden hidden units and @p latent latent dimensions; the defaults
/// (7, 5, 2) are small enough that a test can take a finite difference for every parameter.
VaeArchitecture test_vae_architecture(VaeActivation activation, VaeLikelihood likelihood, long inputs = 7, long hidden = 5,
                                      long latent = 2);

/// Soft targets in [0, 1] (not only 0/1, so that every term of the Bernoulli loss is exercised).
FloatMatrixRM random_vae_inputs(long samples, long inputs, std::uint64_t seed);

/// Infarct masks of independent fair 0/1 draws from @p seed, in storage order.
MaskMatrix random_vae_masks(long samples, long nodes, std::uint64_t seed);

/// Glorot weights plus N(0, 0.3²) on every parameter, so no bias is zero and no weight special.
std::vector<double> perturbed_vae_parameters(const VaeArchitecture& architecture, std::uint64_t seed);

/// A fresh empty folder under the system temporary directory, unique to the calling test.
std::string scratch_dir();

/// Path of a file in the repository (configs, tests/data): under $CARDIOBO_SOURCE_DIR, else the
/// source folder of the build, else beside the test binary (test_support.cpp says why).
std::string source_path(const std::string& relative);

/// The cardiobo executable the tests run: $CARDIOBO_EXECUTABLE, else the build's, else the one in
/// the test binary's folder.
const std::string& cardiobo_executable();

/// The whole content of the file @p path, read as bytes ("" when it cannot be read).
std::string file_bytes(const std::string& path);

/// Writes @p content to @p path as bytes, replacing the file; a test failure naming it when that fails.
void write_file(const std::string& path, const std::string& content);

/// The what() of the @p E that @p call throws; "" and a test failure when it throws nothing or
/// another exception.
template <class E, class Callable>
std::string message_of(Callable&& call) {
  try {
    call();
  } catch (const E& error) {
    return error.what();
  } catch (const std::exception& error) {
    ADD_FAILURE() << "an exception of another type than expected; what(): " << error.what();
    return "";
  }
  ADD_FAILURE() << "no exception thrown";
  return "";
}

/// Checks that @p call throws an @p E whose what() holds every one of @p fragments (failures print what()).
template <class E, class Callable>
void expect_error(Callable&& call, const std::vector<std::string>& fragments) {
  std::string expected;
  for (const std::string& fragment : fragments) expected += (expected.empty() ? "'" : ", '") + fragment + "'";
  try {
    call();
    ADD_FAILURE() << "no exception thrown; expected one mentioning " << expected;
  } catch (const E& error) {
    const std::string message = error.what();
    for (const std::string& fragment : fragments) {
      EXPECT_NE(message.find(fragment), std::string::npos) << "'" << fragment << "' not in: " << message;
    }
  } catch (const std::exception& error) {
    ADD_FAILURE() << "an exception of another type than expected, mentioning " << expected << "; what(): "
                  << error.what();
  }
}

/// True when a temporary of @p output ("<output>.<pid>-<n>.tmp", or a plain "<output>.tmp") is
/// left in its folder.
bool temporary_left(const std::string& output);

/// Result of running the cardiobo executable.
struct CommandResult {
  int exit_code = 0;
  std::string output;  ///< stdout and stderr together
};

/// Runs a shell command and captures its output.
CommandResult run_command(const std::string& command);

/// Runs `cardiobo <arguments>` through the shell and captures its output.
CommandResult run_cardiobo(const std::string& arguments);

/// Runs a command that must fail cleanly: exit ≠ 0, exactly one "cardiobo: error:" line holding
/// every fragment, and @p output (when given) and "<output>.tmp" not created. Returns that line.
std::string expect_clean_failure(const std::string& arguments, const std::vector<std::string>& fragments,
                                 const std::string& output = "");

/// A small heart for the command-line suites: `geometry --nodes 600`, kept unprepared as well as
/// prepared (`prepare` with conductivity.calibrate=false). Tests only read these two files; a test
/// that damages a heart works on a copy.
struct SharedHeart {
  bool ok = false;
  std::string log;        ///< output of the commands, for the failure message
  std::string geometry;   ///< straight from `cardiobo geometry`
  std::string prepared;   ///< the same file after `cardiobo prepare`
  long nodes = 0;
};

/// The shared heart, built at most once per cardiobo executable (see test_support.cpp).
const SharedHeart& shared_prepared_heart();

/// patient1's shape generated at 600 nodes in this process, once: the size the regression tests
/// use, large enough for 2–40% regions of 12–240 nodes, small enough for O(N²) references.
const Heart& small_generated_heart();

}  // namespace cardiobo::test

#include "test_support.hpp"

#include "cardiobo/io/config_reader.hpp"
#include "cardiobo/io/geometry_config.hpp"
#include "cardiobo/io/hdf5.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

namespace cardiobo::test {

namespace fs = std::filesystem;

VaeArchitecture test_vae_architecture(VaeActivation activation, VaeLikelihood likelihood, long inputs, long hidden,
                                      long latent) {
  VaeArchitecture a;
  a.inputs = inputs;
  a.hidden = hidden;
  a.latent = latent;
  a.activation = activation;
  a.likelihood = likelihood;
  return a;
}

FloatMatrixRM random_vae_inputs(long samples, long inputs, std::uint64_t seed) {
  return random_uniform<FloatMatrixRM>(samples, inputs, 0.0f, 1.0f, seed);
}

MaskMatrix random_vae_masks(long samples, long nodes, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  MaskMatrix masks(samples, nodes);
  for (long k = 0; k < masks.size(); ++k) masks.data()[k] = static_cast<std::uint8_t>(rng() % 2);
  return masks;
}

std::vector<double> perturbed_vae_parameters(const VaeArchitecture& architecture, std::uint64_t seed) {
  const std::vector<float> initial = initial_vae_parameters(architecture, seed);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 0.3);
  std::vector<double> p(initial.begin(), initial.end());
  for (double& v : p) v += normal(rng);
  return p;
}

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

namespace {

/// The folder holding this test binary (/proc/self/exe), for a build copied to another machine.
fs::path binary_folder() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : self.parent_path();
}

/// A repository's files are there when its forward-model config is.
bool holds_repository_files(const fs::path& folder) {
  std::error_code ec;
  return !folder.empty() && fs::is_regular_file(folder / "configs" / "simulation.yaml", ec);
}

/// Where the repository files are: $CARDIOBO_SOURCE_DIR when set (and nowhere else then, so that a
/// wrong value is not papered over), else the source folder this binary was built from, else the
/// binary's folder or the one above it (a packed GPU round keeps bin/ inside a copy of the
/// repository files). Empty when none holds them; @p tried lists where it looked.
fs::path find_repository_files(std::string& tried) {
  if (const char* from_environment = std::getenv("CARDIOBO_SOURCE_DIR")) {
    tried = std::string("CARDIOBO_SOURCE_DIR=") + from_environment;
    return holds_repository_files(from_environment) ? fs::path(from_environment) : fs::path();
  }
  const fs::path binary = binary_folder();
  for (const fs::path& candidate : {fs::path(CARDIOBO_SOURCE_DIR), binary, binary.parent_path()}) {
    tried += (tried.empty() ? "" : ", ") + candidate.string();
    if (holds_repository_files(candidate)) return candidate;
  }
  return {};
}

/// The cardiobo executable the command-line tests run: $CARDIOBO_EXECUTABLE when set, else the one
/// built beside this binary's build, else the one in this binary's folder.
std::string find_cardiobo() {
  if (const char* from_environment = std::getenv("CARDIOBO_EXECUTABLE")) return from_environment;
  std::error_code ec;
  if (fs::is_regular_file(CARDIOBO_EXECUTABLE, ec)) return CARDIOBO_EXECUTABLE;
  return (binary_folder() / "cardiobo").string();
}

/// Checks once, before any test, that the repository files can be found: without them a build
/// copied to another machine would fail every test that reads a config, each with its own
/// unrelated-looking error. GoogleTest runs the tests after a failed global set-up, so the binary
/// ends here instead, with one line.
class RepositoryFilesCheck : public ::testing::Environment {
 public:
  void SetUp() override {
    std::string tried;
    if (find_repository_files(tried).empty()) {
      std::fprintf(stderr,
                   "cardiobo tests: the repository files (configs/simulation.yaml) were not found in %s; set "
                   "CARDIOBO_SOURCE_DIR to a copy of the repository\n",
                   tried.c_str());
      std::exit(1);
    }
  }
};

[[maybe_unused]] ::testing::Environment* const repository_files_check =
    ::testing::AddGlobalTestEnvironment(new RepositoryFilesCheck);

}  // namespace

std::string source_path(const std::string& relative) {
  static const fs::path folder = [] {
    std::string tried;
    return find_repository_files(tried);
  }();
  return (folder / relative).string();
}

const std::string& cardiobo_executable() {
  static const std::string path = find_cardiobo();
  return path;
}

CommandResult run_cardiobo(const std::string& arguments) {
  return run_command(cardiobo_executable() + " " + arguments);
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

void write_file(const std::string& path, const std::string& content) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << content;
  out.close();
  EXPECT_FALSE(out.fail()) << "could not write " << path;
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
    const auto size = fs::file_size(cardiobo_executable(), ec);
    const auto time = fs::last_write_time(cardiobo_executable(), ec).time_since_epoch().count();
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

const Heart& small_generated_heart() {
  static const Heart heart = [] {
    GeometryConfig config = read_geometry_config(ConfigNode::load(source_path("configs/hearts/patient1.yaml")), "");
    config.heart.target_nodes = 600;
    return generate_heart(config.heart, config.seed);
  }();
  return heart;
}

}  // namespace cardiobo::test

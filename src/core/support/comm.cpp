#include "cardiobo/support/comm.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <iostream>
#include <string>

#ifdef CARDIOBO_HAVE_MPI
#include <link.h>
#include <mpi.h>

#include <climits>
#include <filesystem>

#include "cardiobo/support/error.hpp"
#endif

namespace cardiobo {

void report_error(const std::string& message, const char* kind) {
  const std::string line = "cardiobo: " + std::string(kind) + ": " + message + "\n";
  std::cerr.flush();
  for (size_t written = 0; written < line.size();) {
    const ssize_t n = ::write(STDERR_FILENO, line.data() + written, line.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;
    written += static_cast<size_t>(n);
  }
}

void report_rank_error(int rank, const std::string& message, const char* kind) {
  report_error("rank " + std::to_string(rank) + ": " + message, kind);
}

std::string srun_launch_problem(const std::vector<std::string>& environment, bool needs_pmix) {
  if (!needs_pmix) return "";
  const auto has = [&environment](const std::string& name) {
    return std::any_of(environment.begin(), environment.end(),
                       [&name](const std::string& entry) { return entry.compare(0, name.size() + 1, name + "=") == 0; });
  };
  // mpirun's ranks inside a job inherit its srun step's variables (mpirun starts its daemons with
  // srun), but they reach mpirun's own PMIx server, which PMIX_RANK tells.
  if (!has("SLURM_STEP_ID") || !has("SLURM_PROCID") || has("PMIX_RANK")) return "";
  return "started by srun without its PMIx plug-in (srun --mpi=none or pmi2, as the site's MpiDefault may be), "
         "which this Open MPI needs to start; run srun --mpi=pmix (jobs/*.slurm: CARDIOBO_SRUN_ARGS=--mpi=pmix; "
         "srun --mpi=list names the plug-ins)";
}

std::string launch_problem() {
  // Not a task of srun: no need to look for the MPI's components.
  if (std::getenv("SLURM_STEP_ID") == nullptr) return "";
  std::vector<std::string> environment;
  for (char** entry = environ; entry != nullptr && *entry != nullptr; ++entry) environment.emplace_back(*entry);
  return srun_launch_problem(environment, mpi_needs_pmix_under_srun());
}

#ifdef CARDIOBO_HAVE_MPI
namespace {
bool mpi_active() {
  int initialised = 0, finalised = 0;
  MPI_Initialized(&initialised);
  MPI_Finalized(&finalised);
  return initialised && !finalised;
}

template <class T>
void gather_to_root(std::vector<T>& values, MPI_Datatype type, int rank, int size) {
  // Every rank learns every count, so that all of them refuse an oversized gather together
  // instead of the others waiting for a root that has given up.
  long long count = static_cast<long long>(values.size());
  std::vector<long long> counts(static_cast<size_t>(size));
  MPI_Allgather(&count, 1, MPI_LONG_LONG, counts.data(), 1, MPI_LONG_LONG, MPI_COMM_WORLD);
  long long total = 0;
  for (long long c : counts) total += c;
  if (total > INT_MAX) {
    throw Error("gather: " + std::to_string(total) + " values exceed the 2^31 - 1 elements MPI counts in");
  }
  std::vector<int> receive_counts(static_cast<size_t>(size)), offsets(static_cast<size_t>(size), 0);
  for (int r = 0; r < size; ++r) {
    receive_counts[static_cast<size_t>(r)] = static_cast<int>(counts[static_cast<size_t>(r)]);
    if (r > 0) offsets[static_cast<size_t>(r)] = offsets[static_cast<size_t>(r) - 1] + receive_counts[static_cast<size_t>(r) - 1];
  }
  std::vector<T> all(rank == 0 ? static_cast<size_t>(total) : 0);
  MPI_Gatherv(values.data(), static_cast<int>(count), type, all.data(), receive_counts.data(), offsets.data(), type, 0,
              MPI_COMM_WORLD);
  values = std::move(all);
}
}  // namespace

std::string mpi_library() {
#if defined(OMPI_MAJOR_VERSION)
  return "Open MPI " + std::to_string(OMPI_MAJOR_VERSION) + "." + std::to_string(OMPI_MINOR_VERSION) + "." +
         std::to_string(OMPI_RELEASE_VERSION);
#elif defined(MPICH_VERSION)
  return std::string("MPICH ") + MPICH_VERSION;
#else
  return "";
#endif
}

#if defined(OMPI_MAJOR_VERSION) && OMPI_MAJOR_VERSION == 4
namespace {
// The folders where Open MPI 4 may keep its components (mca_*.so), looked for from the libmpi.so
// this process loaded, as the loader names it and with its links resolved: <libdir>/openmpi (an
// install from source, Spack) or <libdir>/openmpi/lib/openmpi3 (Debian's, whose libmpi.so lies
// in the system's <libdir> as well as in openmpi/lib).
std::vector<std::filesystem::path> component_folders() {
  std::string loaded;
  dl_iterate_phdr(
      [](dl_phdr_info* object, size_t, void* path) {
        const std::string name = object->dlpi_name != nullptr ? object->dlpi_name : "";
        if (std::filesystem::path(name).filename().string().rfind("libmpi.so", 0) != 0) return 0;
        *static_cast<std::string*>(path) = name;
        return 1;
      },
      &loaded);
  std::vector<std::filesystem::path> folders;
  if (loaded.empty()) return folders;
  std::error_code failed;
  std::vector<std::filesystem::path> library_folders{std::filesystem::path(loaded).parent_path()};
  const std::filesystem::path real = std::filesystem::canonical(loaded, failed);
  if (!failed && real.parent_path() != library_folders[0]) library_folders.push_back(real.parent_path());
  const auto openmpi_folders = [&failed](const std::filesystem::path& in) {
    std::vector<std::filesystem::path> found;
    for (const auto& entry : std::filesystem::directory_iterator(in, failed)) {
      if (entry.path().filename().string().rfind("openmpi", 0) == 0 && entry.is_directory(failed)) {
        found.push_back(entry.path());
      }
    }
    return found;
  };
  for (const auto& library_folder : library_folders) {
    for (const auto& folder : openmpi_folders(library_folder)) {
      folders.push_back(folder);
      for (const auto& inner : openmpi_folders(folder / "lib")) folders.push_back(inner);
    }
  }
  return folders;
}
}  // namespace
#endif

bool mpi_needs_pmix_under_srun() {
#if defined(OMPI_MAJOR_VERSION) && OMPI_MAJOR_VERSION == 4
  // Open MPI 4 picks its process-management client among the components it finds at MPI_Init:
  // ext3x/ext2x (PMIx), or s1/s2 (Slurm's PMI-1/2) where it was built with them.
  std::error_code failed;
  bool found = false;
  for (const auto& folder : component_folders()) {
    if (!std::filesystem::exists(folder / "mca_ess_pmi.so", failed)) continue;
    found = true;
    for (const char* slurm_pmi : {"mca_pmix_s1.so", "mca_pmix_s2.so"}) {
      if (std::filesystem::exists(folder / slurm_pmi, failed)) return false;
    }
  }
  return found;
#else
  return false;
#endif
}

MpiSession::MpiSession(int* argc, char*** argv) {
  if (!mpi_active()) MPI_Init(argc, argv);
}

MpiSession::~MpiSession() {
  if (mpi_active()) MPI_Finalize();
}

int Communicator::local_rank() const {
  if (!mpi_active()) return 0;
  MPI_Comm host;
  MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, rank_, MPI_INFO_NULL, &host);
  int local = 0;
  MPI_Comm_rank(host, &local);
  MPI_Comm_free(&host);
  return local;
}

Communicator Communicator::world() {
  if (!mpi_active()) return Communicator(0, 1);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  return Communicator(rank, size);
}

void Communicator::sum(std::vector<double>& values) const {
  if (size_ > 1) {
    MPI_Allreduce(MPI_IN_PLACE, values.data(), static_cast<int>(values.size()), MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  }
}

void Communicator::broadcast(std::vector<double>& values) const {
  if (size_ > 1) MPI_Bcast(values.data(), static_cast<int>(values.size()), MPI_DOUBLE, 0, MPI_COMM_WORLD);
}

void Communicator::barrier() const {
  if (size_ > 1) MPI_Barrier(MPI_COMM_WORLD);
}

void Communicator::abort(int code) const {
  std::cerr.flush();
  if (mpi_active()) MPI_Abort(MPI_COMM_WORLD, code);
  std::_Exit(code);
}

void Communicator::gather(std::vector<std::uint8_t>& values) const {
  if (size_ > 1) gather_to_root(values, MPI_UINT8_T, rank_, size_);
}
void Communicator::gather(std::vector<std::int32_t>& values) const {
  if (size_ > 1) gather_to_root(values, MPI_INT32_T, rank_, size_);
}
void Communicator::gather(std::vector<double>& values) const {
  if (size_ > 1) gather_to_root(values, MPI_DOUBLE, rank_, size_);
}
#else
std::string mpi_library() { return ""; }
bool mpi_needs_pmix_under_srun() { return false; }
MpiSession::MpiSession(int*, char***) {}
MpiSession::~MpiSession() = default;
Communicator Communicator::world() { return Communicator(0, 1); }
int Communicator::local_rank() const { return 0; }
void Communicator::sum(std::vector<double>&) const {}
void Communicator::broadcast(std::vector<double>&) const {}
void Communicator::barrier() const {}
void Communicator::abort(int code) const {
  std::cerr.flush();
  std::_Exit(code);
}
void Communicator::gather(std::vector<std::uint8_t>&) const {}
void Communicator::gather(std::vector<std::int32_t>&) const {}
void Communicator::gather(std::vector<double>&) const {}
#endif

}  // namespace cardiobo

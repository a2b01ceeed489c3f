#include "cardiobo/support/comm.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <iostream>
#include <string>

#ifdef CARDIOBO_HAVE_MPI
#include <mpi.h>

#include <climits>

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

#include "cardiobo/comm.hpp"

#ifdef CARDIOBO_HAVE_MPI
#include <mpi.h>
#endif

namespace cardiobo {

#ifdef CARDIOBO_HAVE_MPI
namespace {
bool mpi_active() {
  int initialised = 0, finalised = 0;
  MPI_Initialized(&initialised);
  MPI_Finalized(&finalised);
  return initialised && !finalised;
}
}  // namespace

MpiSession::MpiSession(int* argc, char*** argv) {
  if (!mpi_active()) MPI_Init(argc, argv);
}

MpiSession::~MpiSession() {
  if (mpi_active()) MPI_Finalize();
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
#else
MpiSession::MpiSession(int*, char***) {}
MpiSession::~MpiSession() = default;
Communicator Communicator::world() { return Communicator(0, 1); }
void Communicator::sum(std::vector<double>&) const {}
void Communicator::broadcast(std::vector<double>&) const {}
void Communicator::barrier() const {}
#endif

}  // namespace cardiobo

#pragma once
/// @file support/comm.hpp
/// @brief The process group: MPI when built with it (and launched under mpirun), one process
///        otherwise. The rest of cardiobo sees only this wrapper.

#include <cstdint>
#include <string>
#include <vector>

namespace cardiobo {

/// @brief Initialises MPI for the lifetime of the object (when built with MPI); one per process.
class MpiSession {
 public:
  MpiSession(int* argc, char*** argv);
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
};

/// @brief The MPI library cardiobo was built with, from its headers: "Open MPI 4.1.4", "MPICH 4.0.2";
///        "" in a serial build or for another MPI.
std::string mpi_library();

/// @brief True when this Open MPI can start as a task of srun only through srun's PMIx plug-in: an
///        Open MPI 4 whose components (mca_*.so in an openmpi* folder near the libmpi.so loaded)
///        include no client of Slurm's PMI-1 or PMI-2 (mca_pmix_s1, mca_pmix_s2), as Debian's. Started by srun with the plug-in
///        none (Slurm's MpiDefault as shipped) or pmi2, such an MPI_Init prints 20 lines and aborts.
///        False for another MPI, a serial build, or components that cannot be found.
bool mpi_needs_pmix_under_srun();

/// @brief The one-line reason MPI_Init would abort in a process of @p environment ("NAME=value"
///        entries), "" when it would not: a task srun started (SLURM_STEP_ID and SLURM_PROCID set;
///        a batch script itself has no SLURM_STEP_ID) with no PMIx server to reach (no PMIX_RANK),
///        where @p needs_pmix (mpi_needs_pmix_under_srun()).
std::string srun_launch_problem(const std::vector<std::string>& environment, bool needs_pmix);

/// @brief srun_launch_problem of this process, to ask before MpiSession; "" in a serial build.
std::string launch_problem();

/// @brief Prints "cardiobo: @p kind: @p message" to stderr in one write, so that under mpirun the
///        line cannot be interleaved with other output (Open MPI's abort notice) on its way.
void report_error(const std::string& message, const char* kind = "error");

/// @brief report_error with "rank R: " before @p message, for a rank other than 0, which has no
///        console logger (log.cpp).
void report_rank_error(int rank, const std::string& message, const char* kind = "error");

/// @brief Rank and size of the world communicator, and the few collectives cardiobo uses.
class Communicator {
 public:
  /// @brief The world (a single process in a serial build or when MPI is not initialised).
  static Communicator world();
  int rank() const { return rank_; }
  int size() const { return size_; }
  bool is_root() const { return rank_ == 0; }
  /// @brief Sum over ranks, element-wise, result on every rank.
  void sum(std::vector<double>& values) const;
  /// @brief Copies rank 0's @p values to every rank (sizes must already agree).
  void broadcast(std::vector<double>& values) const;
  /// @brief On rank 0, replaces @p values by every rank's values concatenated in rank order (the
  ///        ranks may hold different counts); emptied on the other ranks. Error when the total
  ///        exceeds MPI's 2³¹ − 1 element counts (a serial run has no such limit).
  void gather(std::vector<std::uint8_t>& values) const;
  void gather(std::vector<std::int32_t>& values) const;
  void gather(std::vector<double>& values) const;
  void barrier() const;
  /// @brief This rank's index among the ranks on its own host (MPI_COMM_TYPE_SHARED), in world
  ///        order: what picks a GPU, so that ranks spread over a host's GPUs whatever order the
  ///        launcher placed them in. Collective: every rank must call it. 0 in a serial run.
  int local_rank() const;
  /// @brief Ends every rank of the job at once with exit status @p code (MPI_Abort), for an error
  ///        on one rank that the others, perhaps waiting in a collective, would never hear of.
  ///        In a serial run, exits this process.
  [[noreturn]] void abort(int code) const;

 private:
  Communicator(int rank, int size) : rank_(rank), size_(size) {}
  int rank_ = 0;
  int size_ = 1;
};

}  // namespace cardiobo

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

#pragma once
/// @file forward/rank_shared_simulator.hpp
/// @brief An ensemble simulator spread over MPI ranks (docs/estimate.md, "MPI"): every rank asks
///        for the same fields, each simulates its contiguous share on its own device, and every
///        rank gets the whole result, as if one simulator had run them all.

#include <memory>

#include "cardiobo/forward/backend.hpp"
#include "cardiobo/support/comm.hpp"

namespace cardiobo {

/// @brief Rows [first, first + count) of a batch of @p rows that rank @p rank of @p ranks takes:
///        a balanced contiguous split in rank order, so that gathering in rank order keeps the order.
struct BatchShare {
  long first = 0, count = 0;
};
BatchShare batch_share(long rows, int ranks, int rank);

/// @brief The simulator of @p comm's ranks over @p local (each rank's own; it must outlive the
///        result). Every rank calls run() with the same θ, a collective: rank r simulates the
///        fields batch_share(B, size, r) as one ensemble run, and the ECGs, activation and
///        repolarisation times and snapshots of all come back to every rank in field order. The
///        ranks first compare a checksum of θ and throw Error when they asked for different fields
///        (estimators that diverged). A rank whose share throws prints its error, and every rank
///        throws (ReportedOnAnotherRank on the others). In one process, @p local's own run.
std::unique_ptr<EnsembleSimulator> make_rank_shared_simulator(const Communicator& comm, EnsembleSimulator& local);

}  // namespace cardiobo

// The ensemble simulator over MPI ranks (rank_shared_simulator.hpp): each rank runs its share of
// the fields, then rank 0 gathers the shares in rank order and sends the whole result to every
// rank. The values travel as doubles, which hold every float exactly, so the result has the bits
// of the ranks' own runs.

#include "cardiobo/forward/rank_shared_simulator.hpp"

#include <algorithm>
#include <exception>

#include "cardiobo/support/error.hpp"
#include "cardiobo/support/hash.hpp"

namespace cardiobo {

BatchShare batch_share(long rows, int ranks, int rank) {
  const long base = rows / ranks, extra = rows % ranks;
  BatchShare share;
  share.count = base + (rank < extra ? 1 : 0);
  share.first = rank * base + std::min<long>(rank, extra);
  return share;
}

namespace {

/// A share's result as one message: status (1 ok, 0 failed), the checksum of the whole θ this rank
/// asked for and its field count, then the ECG (count × T × L), the activation and repolarisation
/// times (N × count each) and the snapshots (S × N × count).
std::vector<double> share_message(double theta_checksum, long fields, const SimulationResult& r) {
  std::vector<double> message = {1.0, theta_checksum, static_cast<double>(fields)};
  message.insert(message.end(), r.ecg.begin(), r.ecg.end());
  message.insert(message.end(), r.activation.begin(), r.activation.end());
  message.insert(message.end(), r.repolarisation.begin(), r.repolarisation.end());
  message.insert(message.end(), r.snapshots.begin(), r.snapshots.end());
  return message;
}

/// What rank 0 tells every rank after the gather.
enum Verdict { kAssembled = 1, kShareFailed = 2, kDiverged = 3 };

class RankSharedSimulator final : public EnsembleSimulator {
 public:
  RankSharedSimulator(const Communicator& comm, EnsembleSimulator& local) : comm_(comm), local_(local) {}

  SimulationResult run(const MatrixRM& theta) override {
    // No fields: the local simulator's own error, on every rank alike, before any collective.
    if (comm_.size() == 1 || theta.cols() == 0) return local_.run(theta);
    // 53 bits of the checksum, which a double holds exactly.
    const double checksum =
        static_cast<double>(fnv1a64(theta.data(), static_cast<size_t>(theta.size()) * sizeof(double)) >> 11);
    const BatchShare mine = batch_share(theta.cols(), comm_.size(), comm_.rank());
    SimulationResult own;
    std::vector<double> message;
    try {
      if (mine.count > 0) own = local_.run(theta.middleCols(mine.first, mine.count));
      message = share_message(checksum, theta.cols(), own);
    } catch (const std::exception& e) {
      report_rank_error(comm_.rank(), e.what());
      message = {0.0, checksum, static_cast<double>(theta.cols())};
    }
    comm_.gather(message);
    // header: verdict, the rank it names, samples T, the payload's length. Rank 0 must reach the
    // broadcast whatever happens, or the others would wait for it for ever.
    std::vector<double> header(4, 0.0), payload;
    SimulationResult all;
    if (comm_.is_root()) {
      try {
        header = assemble(theta, checksum, own, message, all);
        if (header[0] == kAssembled) payload = flatten(all);
        header[3] = static_cast<double>(payload.size());
      } catch (const std::exception& e) {
        report_rank_error(0, e.what());
        header = {static_cast<double>(kShareFailed), 0.0, 0.0, 0.0};
      }
    }
    comm_.broadcast(header);
    if (header[0] == kDiverged) {
      throw Error("simulate: rank " + std::to_string(static_cast<long>(header[1])) +
                  " asked for other θ fields than rank 0 (the ranks' estimators diverged)");
    }
    if (header[0] != kAssembled) {
      throw ReportedOnAnotherRank("simulate: rank " + std::to_string(static_cast<long>(header[1])) +
                                  " failed to simulate its share of the fields");
    }
    payload.resize(static_cast<size_t>(header[3]));
    comm_.broadcast(payload);
    if (!comm_.is_root()) all = unflatten(payload, theta, static_cast<long>(header[2]));
    return all;
  }

  std::string description() const override {
    return local_.description() + " × " + std::to_string(comm_.size()) + " ranks";
  }
  NodeStepCost cost_per_node_step(long fields) const override { return local_.cost_per_node_step(fields); }

 private:
  /// Rank 0: the shares of @p message (gathered in rank order) as one result in @p all, with its
  /// own share's sampling (rank 0 always has a share: batch_share gives the first ranks the
  /// remainder). Returns the header: {verdict, the rank it names, samples T, 0}.
  std::vector<double> assemble(const MatrixRM& theta, double checksum, const SimulationResult& own,
                               const std::vector<double>& message, SimulationResult& all) const {
    const long fields = theta.cols(), nodes = theta.rows();
    const long samples = own.samples(), snapshots = static_cast<long>(own.snapshot_times.size());
    all.fields = fields;
    all.nodes = nodes;
    all.leads = own.leads;
    all.sample_times = own.sample_times;
    all.snapshot_times = own.snapshot_times;
    all.ecg.resize(static_cast<size_t>(fields * samples * own.leads));
    all.activation.resize(static_cast<size_t>(nodes * fields));
    all.repolarisation.resize(static_cast<size_t>(nodes * fields));
    all.snapshots.resize(static_cast<size_t>(snapshots * nodes * fields));
    const long per_field = samples * own.leads;
    size_t at = 0;
    for (int r = 0; r < comm_.size(); ++r) {
      const BatchShare share = batch_share(fields, comm_.size(), r);
      if (at + 3 > message.size() || message[at + 1] != checksum || message[at + 2] != static_cast<double>(fields)) {
        return {static_cast<double>(kDiverged), static_cast<double>(r), 0.0, 0.0};
      }
      if (message[at] != 1.0) return {static_cast<double>(kShareFailed), static_cast<double>(r), 0.0, 0.0};
      at += 3;
      if (at + static_cast<size_t>(share.count * (per_field + (2 + snapshots) * nodes)) > message.size()) {
        return {static_cast<double>(kShareFailed), static_cast<double>(r), 0.0, 0.0};
      }
      for (long k = 0; k < share.count * per_field; ++k) {
        all.ecg[static_cast<size_t>(share.first * per_field + k)] = static_cast<float>(message[at++]);
      }
      for (std::vector<float>* times : {&all.activation, &all.repolarisation}) {
        for (long i = 0; i < nodes; ++i) {
          for (long k = 0; k < share.count; ++k) {
            (*times)[static_cast<size_t>(i * fields + share.first + k)] = static_cast<float>(message[at++]);
          }
        }
      }
      for (long s = 0; s < snapshots; ++s) {
        for (long i = 0; i < nodes; ++i) {
          for (long k = 0; k < share.count; ++k) {
            all.snapshots[static_cast<size_t>((s * nodes + i) * fields + share.first + k)] = static_cast<float>(message[at++]);
          }
        }
      }
    }
    return {static_cast<double>(kAssembled), 0.0, static_cast<double>(samples), 0.0};
  }

  /// The whole result as one message: leads, snapshot count, sample times, snapshot times, then
  /// the ECG, activation, repolarisation and snapshots.
  static std::vector<double> flatten(const SimulationResult& r) {
    std::vector<double> payload = {static_cast<double>(r.leads), static_cast<double>(r.snapshot_times.size())};
    payload.insert(payload.end(), r.sample_times.begin(), r.sample_times.end());
    payload.insert(payload.end(), r.snapshot_times.begin(), r.snapshot_times.end());
    payload.insert(payload.end(), r.ecg.begin(), r.ecg.end());
    payload.insert(payload.end(), r.activation.begin(), r.activation.end());
    payload.insert(payload.end(), r.repolarisation.begin(), r.repolarisation.end());
    payload.insert(payload.end(), r.snapshots.begin(), r.snapshots.end());
    return payload;
  }

  static SimulationResult unflatten(const std::vector<double>& payload, const MatrixRM& theta, long samples) {
    SimulationResult r;
    r.fields = theta.cols();
    r.nodes = theta.rows();
    r.leads = static_cast<long>(payload.at(0));
    const long snapshots = static_cast<long>(payload.at(1));
    auto at = payload.begin() + 2;
    const auto take_doubles = [&at](std::vector<double>& out, long count) {
      out.assign(at, at + count);
      at += count;
    };
    const auto take_floats = [&at](std::vector<float>& out, long count) {
      out.resize(static_cast<size_t>(count));
      for (long k = 0; k < count; ++k) out[static_cast<size_t>(k)] = static_cast<float>(*at++);
    };
    take_doubles(r.sample_times, samples);
    take_doubles(r.snapshot_times, snapshots);
    take_floats(r.ecg, r.fields * samples * r.leads);
    take_floats(r.activation, r.nodes * r.fields);
    take_floats(r.repolarisation, r.nodes * r.fields);
    take_floats(r.snapshots, snapshots * r.nodes * r.fields);
    return r;
  }

  Communicator comm_;
  EnsembleSimulator& local_;
};

}  // namespace

std::unique_ptr<EnsembleSimulator> make_rank_shared_simulator(const Communicator& comm, EnsembleSimulator& local) {
  return std::make_unique<RankSharedSimulator>(comm, local);
}

}  // namespace cardiobo

#include "cardiobo/inference/estimate.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <utility>

#include "cardiobo/support/error.hpp"
#include "cardiobo/inference/estimator.hpp"
#include "cardiobo/support/progress.hpp"

namespace cardiobo {

namespace {

/// Values per evaluation on the wire: f, infarct fraction, mean θ, Otsu threshold.
constexpr long kWireValues = 4;

}  // namespace

long default_initial_points(long dimension) { return dimension <= 2 ? 5 : 10; }

BayesOptOptions make_estimate_bayes_opt_options(const EstimateOptions& options, const VaePriors& priors,
                                                long dimension) {
  for (const auto& [name, mixture] : {std::pair<const char*, const GaussianMixture*>{"isotropic", &priors.isotropic},
                                      {"post1", &priors.post1},
                                      {"postk", &priors.postk}}) {
    if (mixture->dimension() != dimension) {
      throw InputError(std::string("estimate: the VAE's ") + name + " prior has dimension " +
                       std::to_string(mixture->dimension()) + ", its latent space " + std::to_string(dimension));
    }
  }
  BayesOptOptions bo;
  bo.box = SearchBox::cube(dimension, -kLatentBoxHalfWidth, kLatentBoxHalfWidth);
  bo.initial_points = options.initial_points > 0 ? options.initial_points : default_initial_points(dimension);
  // The paper draws the initial design from the prior; Post-1 is where the training codes lie
  // (docs/estimate.md, "Initial design"), for every acquisition so that the variants start alike.
  bo.initial_sampler = prior_sampler(priors.post1, bo.box);
  bo.budget = options.budget;
  bo.batch_size = options.batch_size;
  bo.seed = options.seed;
  bo.full_refit_every = options.gp_refit_every;
  bo.hyperparameter_random_starts = options.gp_random_starts;
  bo.noise_variance_min = options.gp_noise_min;
  bo.acquisition.kind = options.acquisition;
  if (options.acquisition == AcquisitionKind::EiPost1) {
    bo.acquisition.prior = std::make_shared<const GaussianMixtureDensity>(priors.post1);
  } else if (options.acquisition == AcquisitionKind::EiPostK) {
    bo.acquisition.prior = std::make_shared<const GaussianMixtureDensity>(priors.postk);
  }
  check_bayes_opt_options(bo, "estimate");
  return bo;
}

void check_measurement_sampling(const Measurement& measurement, const std::string& path, long leads,
                                const std::vector<double>& sample_times_ms) {
  if (measurement.ecg.cols() != leads) {
    throw InputError(path + ": /ecg: " + std::to_string(measurement.ecg.cols()) + " leads, the heart's torso has " +
                     std::to_string(leads) + " electrodes");
  }
  const long samples = static_cast<long>(sample_times_ms.size());
  if (measurement.ecg.rows() != samples) {
    throw InputError(path + ": /times_ms: " + std::to_string(measurement.ecg.rows()) +
                     " samples, the simulation records " + std::to_string(samples) + " (" +
                     std::to_string(sample_times_ms.empty() ? 0.0 : sample_times_ms.back()) +
                     " ms); set time.duration_ms and time.sample_interval_ms to the measurement's");
  }
  // 1e-6 ms is far below any sampling interval and far above the rounding of t·ms_per_unit.
  for (long s = 0; s < samples; ++s) {
    if (std::abs(measurement.times_ms[static_cast<size_t>(s)] - sample_times_ms[static_cast<size_t>(s)]) > 1e-6) {
      throw InputError(path + ": /times_ms: sample " + std::to_string(s) + " is at " +
                       std::to_string(measurement.times_ms[static_cast<size_t>(s)]) + " ms, the simulation's at " +
                       std::to_string(sample_times_ms[static_cast<size_t>(s)]) +
                       " ms; the measurement's sampling must equal the simulation's");
    }
  }
}

LatentObjective::LatentObjective(VaeEngine& decoder, VaeNormalisation normalisation, EnsembleSimulator& simulator,
                                 MatrixRM measured_ecg)
    : decoder_(decoder), normalisation_(normalisation), simulator_(simulator), measured_(std::move(measured_ecg)) {}

MatrixRM LatentObjective::decode(const MatrixRM& z) {
  const auto start = std::chrono::steady_clock::now();
  MatrixRM theta = decode_theta(decoder_, normalisation_, z);
  times_.decode_s += seconds_since(start);
  return theta;
}

double LatentObjective::misfit(const SimulationResult& result, long field) const {
  return ecg_misfit(measured_, result, field);
}

std::vector<LatentEvaluation> LatentObjective::evaluate(const MatrixRM& z, long first, long count) {
  std::vector<LatentEvaluation> out(static_cast<size_t>(count));
  if (count == 0) return out;
  last_batch_theta_ = decode(z);
  const MatrixRM theta = last_batch_theta_.middleCols(first, count);
  const auto start = std::chrono::steady_clock::now();
  const SimulationResult result = simulator_.run(theta);  // this share's fields as one ensemble run
  for (long b = 0; b < count; ++b) {
    out[static_cast<size_t>(b)].value = misfit(result, b);
    out[static_cast<size_t>(b)].theta = summarise_theta(theta.col(b));
  }
  times_.simulation_s += seconds_since(start);
  return out;
}

BatchShare batch_share(long rows, int ranks, int rank) {
  const long base = rows / ranks, extra = rows % ranks;
  BatchShare share;
  share.count = base + (rank < extra ? 1 : 0);
  share.first = rank * base + std::min<long>(rank, extra);
  return share;
}

DistributedObjective::DistributedObjective(Communicator comm, Local local) : comm_(comm), local_(std::move(local)) {}

std::vector<double> DistributedObjective::evaluate_share(const MatrixRM& points, int rank) {
  const BatchShare share = batch_share(points.rows(), comm_.size(), rank);
  // Leading status flag: 1 when this rank's share succeeded.
  std::vector<double> wire(1, 1.0);
  try {
    const std::vector<LatentEvaluation> values = local_(points, share.first, share.count);
    for (const LatentEvaluation& e : values) {
      wire.insert(wire.end(), {e.value, e.theta.infarct_fraction, e.theta.mean_theta, e.theta.threshold});
    }
  } catch (const std::exception& e) {
    if (comm_.size() == 1) throw;
    report_rank_error(rank, e.what());
    wire.assign(1 + kWireValues * share.count, 0.0);
    wire[0] = 0.0;
  }
  return wire;
}

std::vector<LatentEvaluation> DistributedObjective::evaluate(const MatrixRM& points) {
  if (comm_.size() == 1) return local_(points, 0, points.rows());
  std::vector<double> header = {static_cast<double>(points.rows()), static_cast<double>(points.cols())};
  comm_.broadcast(header);
  std::vector<double> flat(points.data(), points.data() + points.size());
  comm_.broadcast(flat);
  std::vector<double> wire = evaluate_share(points, 0);
  comm_.gather(wire);
  std::vector<LatentEvaluation> out;
  size_t at = 0;
  for (int r = 0; r < comm_.size(); ++r) {
    const BatchShare share = batch_share(points.rows(), comm_.size(), r);
    if (wire.at(at) != 1.0) {
      throw ReportedOnAnotherRank("estimate: rank " + std::to_string(r) + " failed to evaluate its share of the batch");
    }
    ++at;
    for (long i = 0; i < share.count; ++i, at += kWireValues) {
      LatentEvaluation e;
      e.value = wire[at];
      e.theta.infarct_fraction = wire[at + 1];
      e.theta.mean_theta = wire[at + 2];
      e.theta.threshold = wire[at + 3];
      out.push_back(e);
    }
  }
  return out;
}

void DistributedObjective::serve() {
  for (;;) {
    std::vector<double> header(2, 0.0);
    comm_.broadcast(header);
    const long rows = static_cast<long>(header[0]), cols = static_cast<long>(header[1]);
    if (rows <= 0) return;  // stop()
    std::vector<double> flat(static_cast<size_t>(rows * cols));
    comm_.broadcast(flat);
    const MatrixRM points = Eigen::Map<const MatrixRM>(flat.data(), rows, cols);
    std::vector<double> wire = evaluate_share(points, comm_.rank());
    comm_.gather(wire);
  }
}

void DistributedObjective::stop() {
  if (stopped_ || comm_.size() == 1) return;
  stopped_ = true;
  std::vector<double> header = {0.0, 0.0};
  comm_.broadcast(header);
}

}  // namespace cardiobo

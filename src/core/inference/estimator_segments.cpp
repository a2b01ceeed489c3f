// FS as an ask/tell estimator (estimator.hpp): one θ per AHA segment, Powell's BOBYQA (NLopt
// LN_BOBYQA, bounded, derivative-free) from the healthy start; or, given an anchor field, one
// offset per segment, or per column of a given basis, added to it (the refinement after BO-VAE).
// NLopt calls its objective and owns the loop, so the optimiser runs on a thread of its own, used
// as a coroutine: the objective hands its θ to ask() and sleeps until tell() brings f. Only one side runs at a time, so the run is as
// deterministic as a plain nlopt::opt::optimize.

#include <nlopt.hpp>

#include <algorithm>
#include <condition_variable>
#include <exception>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <thread>

#include "cardiobo/support/error.hpp"
#include "cardiobo/inference/estimator.hpp"
#include "cardiobo/geometry/infarct.hpp"

namespace cardiobo {

namespace {

/// Thrown through NLopt when the estimator is destroyed before the optimiser finished.
struct Abandoned {};

std::string nlopt_reason(nlopt::result result) {
  switch (result) {
    case nlopt::MAXEVAL_REACHED: return "budget (maxeval)";
    case nlopt::XTOL_REACHED: return "x tolerance";
    case nlopt::FTOL_REACHED: return "f tolerance";
    case nlopt::SUCCESS: return "converged";
    case nlopt::STOPVAL_REACHED: return "stopval";
    case nlopt::MAXTIME_REACHED: return "maxtime";
    default: return "nlopt result " + std::to_string(static_cast<int>(result));
  }
}

class SegmentEstimator final : public Estimator {
 public:
  SegmentEstimator(const Heart& heart, const SegmentSearchOptions& options) : options_(options) {
    std::set<int> present(heart.segment.begin(), heart.segment.end());
    segments_.assign(present.begin(), present.end());
    const bool has_basis = options_.basis.size() > 0;
    if (!has_basis && segments_.size() < 2) {
      throw InputError("fs: the heart has " + std::to_string(segments_.size()) + " segment(s); FS needs at least two");
    }
    if (has_basis && (options_.anchor.size() == 0 || options_.basis.rows() != heart.size() ||
                      !options_.basis.allFinite())) {
      throw InputError("refine: a basis of " + std::to_string(options_.basis.rows()) + " × " +
                       std::to_string(options_.basis.cols()) + " finite values needs an anchor and the heart's " +
                       std::to_string(heart.size()) + " nodes");
    }
    parameters_ = has_basis ? options_.basis.cols() : static_cast<long>(segments_.size());
    if (options_.budget < 2 * parameters_ + 1) {
      throw InputError(std::string(options_.anchor.size() > 0 ? "refine" : "fs") + ": budget " +
                       std::to_string(options_.budget) + " is below BOBYQA's initial design of " +
                       std::to_string(2 * parameters_ + 1) + " evaluations (2p + 1)");
    }
    for (size_t s = 0; s < segments_.size(); ++s) column_of_segment_[segments_[s]] = static_cast<long>(s);
    node_segment_.resize(heart.segment.size());
    for (size_t i = 0; i < heart.segment.size(); ++i) node_segment_[i] = column_of_segment_[heart.segment[i]];
    if (options_.anchor.size() > 0) {
      if (options_.anchor.size() != static_cast<long>(node_segment_.size()) || !options_.anchor.allFinite()) {
        throw InputError("refine: the anchor field has " + std::to_string(options_.anchor.size()) +
                         " values (finite ones expected), the heart " + std::to_string(node_segment_.size()) + " nodes");
      }
      // A node may leave the levels' range only where the anchor already lies outside it, so that
      // the zero offset, BOBYQA's first point, simulates the anchor itself.
      low_ = options_.anchor.cwiseMin(kHealthyTheta);
      high_ = options_.anchor.cwiseMax(kInfarctTheta);
    }
    report_.method = options_.anchor.size() > 0 ? "refine" : "fs";
    report_.budget = options_.budget;
    worker_ = std::thread([this] { optimise(); });
  }

  ~SegmentEstimator() override {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      abandoned_ = true;
    }
    changed_.notify_all();
    worker_.join();
  }

  EstimatorRequest ask() override {
    EstimatorRequest request;
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [this] { return wanted_.has_value() || done_; });
    if (failure_) std::rethrow_exception(failure_);
    if (done_) {
      finished_ = true;
      return request;
    }
    const Eigen::VectorXd& x = *wanted_;
    request.parameters = x.transpose();
    request.theta.resize(static_cast<long>(node_segment_.size()), 1);
    if (options_.basis.size() > 0) {
      request.theta.col(0) = (options_.anchor + options_.basis * x).cwiseMax(low_).cwiseMin(high_);
      asked_ = request;
      return request;
    }
    for (size_t i = 0; i < node_segment_.size(); ++i) {
      const long node = static_cast<long>(i);
      const double segment_value = x(node_segment_[i]);
      request.theta(node, 0) = options_.anchor.size() == 0
                                   ? segment_value
                                   : std::clamp(options_.anchor(node) + segment_value, low_(node), high_(node));
    }
    asked_ = request;
    return request;
  }

  void tell(const Eigen::VectorXd& values) override {
    record(report_, asked_, values);
    std::unique_lock<std::mutex> lock(mutex_);
    wanted_.reset();
    answer_ = values(0);
    changed_.notify_all();
    // Wait for the optimiser's next request (or its end), so it never runs beside the caller.
    changed_.wait(lock, [this] { return wanted_.has_value() || done_; });
    if (done_) finished_ = true;
  }

  const EstimatorReport& report() const override { return report_; }

 private:
  double objective(const std::vector<double>& x) {
    std::unique_lock<std::mutex> lock(mutex_);
    wanted_ = Eigen::Map<const Eigen::VectorXd>(x.data(), static_cast<long>(x.size()));
    changed_.notify_all();
    changed_.wait(lock, [this] { return answer_.has_value() || abandoned_; });
    if (abandoned_) throw Abandoned{};
    const double f = *answer_;
    answer_.reset();
    return -f;  // NLopt minimises the misfit ‖Y_meas − Y‖²
  }

  void optimise() {
    const long p = parameters_;
    std::string reason;
    try {
      nlopt::opt opt(nlopt::LN_BOBYQA, static_cast<unsigned>(p));
      // From the anchor, an offset can take any node of a segment to either level.
      const bool anchored = options_.anchor.size() > 0;
      const double span = kInfarctTheta - kHealthyTheta;
      opt.set_lower_bounds(anchored ? -span : kHealthyTheta);
      opt.set_upper_bounds(anchored ? span : kInfarctTheta);
      opt.set_maxeval(static_cast<int>(options_.budget));
      opt.set_xtol_abs(options_.x_tolerance);
      opt.set_ftol_rel(options_.f_tolerance);
      opt.set_initial_step(options_.initial_step);
      opt.set_min_objective(
          [](unsigned, const double* x, double*, void* self) {
            auto* estimator = static_cast<SegmentEstimator*>(self);
            return estimator->objective(std::vector<double>(x, x + estimator->parameters_));
          },
          this);
      std::vector<double> x(static_cast<size_t>(p), anchored ? 0.0 : kHealthyTheta);
      double misfit = 0.0;
      reason = nlopt_reason(opt.optimize(x, misfit));
    } catch (const nlopt::roundoff_limited&) {
      reason = "roundoff limited";
    } catch (...) {
      // NLopt turns an exception thrown through the objective (Abandoned) into its own failure.
      const std::lock_guard<std::mutex> lock(mutex_);
      if (abandoned_) {
        reason = "abandoned";
      } else {
        failure_ = std::current_exception();
      }
    }
    std::unique_lock<std::mutex> lock(mutex_);
    report_.stop_reason = reason;
    done_ = true;
    changed_.notify_all();
  }

  SegmentSearchOptions options_;
  std::vector<int> segments_;
  long parameters_ = 0;  ///< p: the segments present, or the basis's columns
  std::map<int, long> column_of_segment_;
  std::vector<long> node_segment_;
  Eigen::VectorXd low_, high_;  ///< per node, with an anchor
  EstimatorRequest asked_;
  EstimatorReport report_;

  std::mutex mutex_;
  std::condition_variable changed_;
  std::optional<Eigen::VectorXd> wanted_;
  std::optional<double> answer_;
  bool done_ = false, abandoned_ = false;
  std::exception_ptr failure_;
  std::thread worker_;  ///< last: started once everything above exists
};

}  // namespace

std::unique_ptr<Estimator> make_segment_estimator(const Heart& heart, const SegmentSearchOptions& options) {
  return std::make_unique<SegmentEstimator>(heart, options);
}

}  // namespace cardiobo

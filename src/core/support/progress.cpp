#include "cardiobo/support/progress.hpp"

#include <spdlog/spdlog.h>

namespace cardiobo {

Progress::Progress(std::string label, long total, std::string unit, double interval_s)
    : label_(std::move(label)),
      unit_(std::move(unit)),
      total_(total),
      interval_s_(interval_s),
      start_(std::chrono::steady_clock::now()) {}

void Progress::advance(long count) {
  const long done = done_.fetch_add(count) + count;
  const std::int64_t now_ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - start_).count();
  const auto interval_ns = static_cast<std::int64_t>(interval_s_ * 1e9);
  if (now_ns - last_report_ns_.load(std::memory_order_relaxed) < interval_ns) return;
  std::unique_lock<std::mutex> lock(report_mutex_, std::try_to_lock);
  if (!lock.owns_lock() || now_ns - last_report_ns_.load() < interval_ns) return;
  last_report_ns_.store(now_ns);
  reported_ = true;
  const double elapsed = now_ns * 1e-9;
  const double rate = done / elapsed;
  const double eta = rate > 0.0 ? (total_ - done) / rate : 0.0;
  spdlog::info("{}: {:.0f}% ({}/{} {}), {:.3g} {}/s, ETA {:.0f} s", label_, 100.0 * done / std::max<long>(total_, 1), done,
               total_, unit_, rate, unit_, eta);
}

void Progress::finish() {
  if (!reported_) return;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  spdlog::info("{}: done, {} {} in {:.1f} s ({:.3g} {}/s)", label_, done_.load(), unit_, elapsed, done_.load() / elapsed,
               unit_);
}

}  // namespace cardiobo

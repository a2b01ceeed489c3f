#pragma once
/// @file support/progress.hpp
/// @brief A progress line for long loops: done/total, rate and ETA, logged at most every few
///        seconds (and never for loops that finish quickly). Safe to advance from OpenMP threads.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace cardiobo {

/// @brief Wall seconds since @p start on the steady clock.
inline double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// @brief Reports "label: 42% (420/1000 unit), 85 unit/s, ETA 7 s" through the logger.
class Progress {
 public:
  Progress(std::string label, long total, std::string unit, double interval_s = 5.0);
  /// @brief Counts @p count more items done; logs when the interval has passed.
  void advance(long count = 1);
  /// @brief Logs the final rate when the loop took longer than one interval.
  void finish();

 private:
  std::string label_, unit_;
  long total_;
  double interval_s_;
  std::atomic<long> done_{0};
  std::chrono::steady_clock::time_point start_;
  std::atomic<std::int64_t> last_report_ns_{0};  ///< since start_; read by every thread, written under the mutex
  std::mutex report_mutex_;
  bool reported_ = false;
};

}  // namespace cardiobo

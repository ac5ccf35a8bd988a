// Progress with an ETA on stderr for long work: a redrawn line on a terminal, otherwise a first line after
// kFirstLineSeconds and one line at every 10 % (so logs stay short). When the ETA passes a day, one warning
// line says so (a budget too large, or physics so stiff that a control step takes seconds). Thread-safe:
// actors and the learner may both advance it.
#pragma once

#include <chrono>
#include <cstdint>
#include <mutex>
#include <ostream>
#include <string>

namespace skillspace::reports {

class Progress {
 public:
  // `quiet` prints nothing; `tty` chooses redrawing (default: whether stderr is a terminal).
  Progress(std::string label, std::int64_t total, bool quiet, std::ostream& out, int tty = -1);
  ~Progress();
  void advance(std::int64_t n = 1);
  void set(std::int64_t done);
  void finish();
  std::int64_t done() const;
  // "12.3 s", "4 min 05 s", "1 h 02 min".
  static std::string formatDuration(double seconds);
  static constexpr double kFirstLineSeconds = 3.0;
  static constexpr double kSlowWarningSeconds = 86400.0;

 private:
  void print(bool final_line);
  std::string label_;
  std::int64_t total_, done_ = 0;
  bool quiet_, tty_, finished_ = false, first_printed_ = false, warned_slow_ = false;
  int last_decile_ = 0;
  std::ostream& out_;
  std::chrono::steady_clock::time_point start_, last_draw_;
  mutable std::mutex mutex_;
};

}  // namespace skillspace::reports

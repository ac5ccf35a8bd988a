#include "reports/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

namespace skillspace::reports {

Progress::Progress(std::string label, std::int64_t total, bool quiet, std::ostream& out, int tty)
    : label_(std::move(label)), total_(total > 0 ? total : 1), quiet_(quiet),
      tty_(tty < 0 ? isatty(STDERR_FILENO) != 0 : tty != 0), out_(out),
      start_(std::chrono::steady_clock::now()), last_draw_(start_) {}

Progress::~Progress() { finish(); }

std::int64_t Progress::done() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return done_;
}

void Progress::advance(std::int64_t n) {
  std::lock_guard<std::mutex> lock(mutex_);
  done_ += n;
  print(false);
}

void Progress::set(std::int64_t done) {
  std::lock_guard<std::mutex> lock(mutex_);
  done_ = done;
  print(false);
}

void Progress::finish() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (finished_) return;
  finished_ = true;
  if (done_ < total_) return;  // stopped early (an error): no "100 %" line
  if (tty_ && !quiet_) print(true);
}

std::string Progress::formatDuration(double s) {
  char buf[64];
  if (s < 60) std::snprintf(buf, sizeof buf, "%.1f s", s);
  else if (s < 3600) std::snprintf(buf, sizeof buf, "%d min %02d s", int(s) / 60, int(s) % 60);
  else std::snprintf(buf, sizeof buf, "%d h %02d min", int(s) / 3600, (int(s) % 3600) / 60);
  return buf;
}

void Progress::print(bool final_line) {
  if (quiet_) return;
  const auto now = std::chrono::steady_clock::now();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double frac = std::min(1.0, double(done_) / double(total_));
  const int decile = int(frac * 10 + 1e-9);
  if (tty_) {
    if (!final_line && done_ < total_ && now - last_draw_ < std::chrono::milliseconds(200)) return;
    last_draw_ = now;
  } else {
    const bool first = !first_printed_ && done_ > 0 && elapsed >= kFirstLineSeconds;
    if (decile <= last_decile_ && !first) return;
    last_decile_ = std::max(last_decile_, decile);
  }
  first_printed_ = true;
  const double eta = frac > 0 ? elapsed * (1 - frac) / frac : 0;
  if (!warned_slow_ && done_ > 0 && elapsed >= kFirstLineSeconds && eta > kSlowWarningSeconds) {
    warned_slow_ = true;
    out_ << (tty_ ? "\r\033[K" : "") << label_ << ": warning: at the speed so far the rest takes " << formatDuration(eta)
         << ", over a day: check the budget, or settings that make the physics stiff (a small mass, a large"
         << " stiffness or force bound)\n";
  }
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s: %3d %% (%lld/%lld), elapsed %s, ETA %s", label_.c_str(), int(frac * 100),
                (long long)done_, (long long)total_, formatDuration(elapsed).c_str(), formatDuration(eta).c_str());
  if (tty_) out_ << "\r" << buf << "\033[K" << (done_ >= total_ ? "\n" : "") << std::flush;
  else out_ << buf << "\n" << std::flush;
  if (tty_ && done_ >= total_) finished_ = true;
}

}  // namespace skillspace::reports

// The resources a run needs, estimated before it starts (issue 12): the shape of the point-mass learner's
// environment without building it, and the --max-memory limit (a byte size such as 512M or 8G).
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>

#include "agent/learner_budget.h"
#include "dynamics/point_mass.h"
#include "experiments/config_io.h"

namespace skillspace::experiments {

// The default --max-memory: 4 GiB.
constexpr std::int64_t kDefaultMaxMemoryBytes = std::int64_t(4) << 30;

// The environment shape of a learner on the point mass of `env` (valid: validate() passed).
inline agent::LearnerShape pointMassShape(const dynamics::PointMassConfig& env) {
  const dynamics::TaskLayout layout = dynamics::makeTaskLayout(env);
  agent::LearnerShape s;
  s.observation_size = layout.sequence ? 5 : 4;  // dynamics/point_mass.cpp: x, y, vx, vy (+ the first-goal flag)
  s.action_size = 2;
  s.task_count = static_cast<int>(layout.rewarding.size());
  s.horizon = env.horizon;
  return s;
}

// "1.5G", "512M", "64k", "1000000" (bytes; k, M, G, T are powers of 1024, an optional trailing B or iB).
// Throws ConfigError naming `option` for anything else or a size outside [1M, 1P].
inline std::int64_t parseByteSize(const std::string& text, const std::string& option) {
  auto bad = [&] {
    return ConfigError(option + " \"" + text + "\": expected a size in bytes such as 512M, 8G or 1.5T (k, M, G, T: powers "
                       "of 1024), at least 1M");
  };
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    throw bad();
  }
  if (text.empty() || !(text[0] >= '0' && text[0] <= '9')) throw bad();
  std::string unit = text.substr(used);
  if (unit == "B" || unit.empty()) unit = "";
  else if (unit.size() >= 2 && unit.substr(unit.size() - 2) == "iB") unit.resize(unit.size() - 2);
  else if (unit.size() == 2 && unit[1] == 'B') unit.resize(1);
  double scale = 1;
  if (unit == "k" || unit == "K") scale = 1024.0;
  else if (unit == "M") scale = 1024.0 * 1024;
  else if (unit == "G") scale = 1024.0 * 1024 * 1024;
  else if (unit == "T") scale = 1024.0 * 1024 * 1024 * 1024;
  else if (!unit.empty()) throw bad();
  const double bytes = v * scale;
  if (!(bytes >= 1024.0 * 1024 && bytes <= 1024.0 * 1024 * 1024 * 1024 * 1024)) throw bad();
  return static_cast<std::int64_t>(bytes);
}

// A byte count for messages: "3.2 GiB".
inline std::string formatBytes(std::int64_t bytes) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"};
  double v = static_cast<double>(bytes);
  int u = 0;
  while (v >= 1024 && u < 6) v /= 1024, ++u;
  char buf[48];
  std::snprintf(buf, sizeof buf, u == 0 ? "%.0f %s" : "%.1f %s", v, units[u]);
  return buf;
}

}  // namespace skillspace::experiments

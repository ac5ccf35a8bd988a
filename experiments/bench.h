// `skillspace bench [NAME]`: throughput benchmarks (speed is measured here, never asserted in tests).
#pragma once

#include <ostream>
#include <string>
#include <vector>

namespace skillspace::experiments {

struct BenchOptions {
  bool csv = false;
  int repeats = 5;  // repeated measurements; the median is reported
};

std::vector<std::string> benchNames();
// Runs one benchmark; throws ConfigError for an unknown name.
void runBench(const std::string& name, const BenchOptions& options, std::ostream& out);

}  // namespace skillspace::experiments

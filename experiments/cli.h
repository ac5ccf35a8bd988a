// The `skillspace` command line (CLI11): run, list, report, bench. Exit codes: 0 success, 2 bad input
// (config, arguments, files), 1 any other failure; a broken internal invariant aborts.
#pragma once

#include <string>
#include <vector>

namespace skillspace::experiments {

int runCli(int argc, char** argv);

// Parses a seed list: "0-4", "0,3,7", "0-2,9". Throws ConfigError on anything else.
std::vector<int> parseSeedList(const std::string& text);

}  // namespace skillspace::experiments

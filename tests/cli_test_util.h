// Running the `skillspace` executable from a test: a shell command line, its exit code and its output.
#pragma once

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace skillspace::testing {

struct CliResult {
  int code;            // the exit code; -1 when a signal ended it
  std::string output;  // what the command line printed (redirect stderr into it with 2>&1)
};

// Runs `command` with /bin/sh and collects its stdout.
inline CliResult runCommandLine(const std::string& command) {
  FILE* p = popen(command.c_str(), "r");
  if (!p) return {-1, "popen failed"};
  std::string out;
  std::array<char, 4096> buf;
  while (std::size_t n = fread(buf.data(), 1, buf.size(), p)) out.append(buf.data(), n);
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

}  // namespace skillspace::testing

// Running the `skillspace` executable from a test: a shell command line, its exit code and its output.
#pragma once

#include <sys/wait.h>

#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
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

#ifdef SKILLSPACE_BINARY
// Runs the skillspace binary with `args`, stderr into the output; `env` is prepended to the command line, e.g.
// "SKILLSPACE_STOP_AFTER_CHECKPOINTS=2".
inline CliResult runSkillspace(const std::string& args, const std::string& env = "") {
  return runCommandLine(env + (env.empty() ? "" : " ") + SKILLSPACE_BINARY + " " + args + " 2>&1");
}
#endif

// A fresh path in the temporary directory, <prefix>_<name>_<pid> (removed if it exists).
inline std::filesystem::path freshTempDir(const std::string& prefix, const std::string& name) {
  const std::filesystem::path d = std::filesystem::temp_directory_path() / (prefix + "_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  return d;
}

}  // namespace skillspace::testing

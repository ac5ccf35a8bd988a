#include "reports/process.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <stdexcept>
#include <system_error>

extern char** environ;

namespace skillspace::reports {

namespace fs = std::filesystem;

namespace {

bool isExecutableFile(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec) && ::access(p.c_str(), X_OK) == 0;
}

std::string errnoMessage(int error) { return std::generic_category().message(error); }

}  // namespace

fs::path findExecutable(const std::string& program) {
  if (program.empty()) return {};
  if (program.find('/') != std::string::npos) return isExecutableFile(program) ? fs::path(program) : fs::path();
  const char* env = std::getenv("PATH");
  const std::string path = env ? env : "/bin:/usr/bin";
  for (std::size_t begin = 0;;) {
    const std::size_t end = path.find(':', begin);
    const std::string dir = path.substr(begin, end == std::string::npos ? std::string::npos : end - begin);
    const fs::path candidate = fs::path(dir.empty() ? "." : dir) / program;
    if (isExecutableFile(candidate)) return candidate;
    if (end == std::string::npos) return {};
    begin = end + 1;
  }
}

ProcessResult runProcess(const std::vector<std::string>& argv, const fs::path& working_directory) {
  if (argv.empty()) throw std::invalid_argument("runProcess: no program given");
  const fs::path found = findExecutable(argv[0]);
  if (found.empty())
    throw std::runtime_error("cannot run \"" + argv[0] + "\": " +
                             (argv[0].find('/') == std::string::npos ? "not found on PATH" : "no such executable file"));
  const fs::path exe = fs::absolute(found);  // the child enters working_directory before exec
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);

  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) throw std::runtime_error("cannot run \"" + argv[0] + "\": pipe: " + errnoMessage(errno));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, fds[1], 1);
  posix_spawn_file_actions_adddup2(&actions, fds[1], 2);
  if (!working_directory.empty()) posix_spawn_file_actions_addchdir_np(&actions, working_directory.c_str());
  pid_t pid = -1;
  const int rc = ::posix_spawn(&pid, exe.c_str(), &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(fds[1]);
  if (rc != 0) {
    ::close(fds[0]);
    throw std::runtime_error("cannot run \"" + argv[0] + "\"" +
                             (working_directory.empty() ? "" : " in " + working_directory.string()) + ": " +
                             errnoMessage(rc));
  }

  ProcessResult result;
  char buffer[4096];
  for (;;) {
    const ssize_t n = ::read(fds[0], buffer, sizeof buffer);
    if (n > 0) result.output.append(buffer, static_cast<std::size_t>(n));
    else if (n == 0 || errno != EINTR) break;
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) throw std::runtime_error("waiting for \"" + argv[0] + "\": " + errnoMessage(errno));
  if (WIFEXITED(status)) result.exit_code = WEXITSTATUS(status);
  else if (WIFSIGNALED(status)) result.signal = WTERMSIG(status);
  return result;
}

TemporaryDirectory::TemporaryDirectory(const std::string& prefix) {
  std::string name = (fs::absolute(fs::temp_directory_path()) / (prefix + "-XXXXXX")).string();
  if (!::mkdtemp(name.data())) throw std::runtime_error("cannot create a temporary directory " + name + ": " + errnoMessage(errno));
  path_ = name;
}

TemporaryDirectory::~TemporaryDirectory() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

}  // namespace skillspace::reports

#include "reports/gnuplot.h"

#include <system_error>

#include "reports/atomic_file.h"
#include "reports/process.h"

namespace skillspace::reports {

namespace fs = std::filesystem;

bool gnuplotAvailable(const std::string& gnuplot) { return !findExecutable(gnuplot).empty(); }

void plotToFile(const fs::path& script, const std::string& terminal, const fs::path& output, const std::string& gnuplot) {
  if (!gnuplotAvailable(gnuplot))
    throw GnuplotError("gnuplot (\"" + gnuplot + "\") was not found" +
                       (gnuplot.find('/') == std::string::npos ? " on PATH" : "") +
                       "; install gnuplot (Debian: gnuplot-nox) to draw " + output.string());
  PendingFile pending(output);
  // The temporary's name is ".skillspace-" and letters and digits: nothing to quote for gnuplot.
  const std::string preamble = "set terminal " + terminal + "; set output '" + pending.path().filename().string() + "'";
  ProcessResult r;
  try {
    r = runProcess({gnuplot, "-e", preamble, fs::absolute(script).string()}, output.parent_path());
  } catch (const std::runtime_error& e) {
    throw GnuplotError(e.what());
  }
  std::error_code ec;
  const bool wrote = fs::file_size(pending.path(), ec) > 0 && !ec;
  if (r.exit_code != 0 || !wrote) {
    std::string message = r.output;
    while (!message.empty() && (message.back() == '\n' || message.back() == ' ')) message.pop_back();
    const std::string how = r.signal ? "killed by signal " + std::to_string(r.signal)
                            : r.exit_code != 0 ? "exit " + std::to_string(r.exit_code)
                                               : "no output written";
    throw GnuplotError("gnuplot failed (" + how + ") on " + script.string() + " drawing " + output.string() +
                       (message.empty() ? "" : ":\n" + message));
  }
  pending.commit();
}

}  // namespace skillspace::reports

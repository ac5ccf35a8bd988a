// The one place that starts gnuplot (reports/figures.cpp for a run's figures, dynamics/render.cpp for
// scene pictures): no shell, an argument vector (reports/process.h), the output written under a temporary
// name beside its target and renamed, gnuplot's error output captured into the exception's message.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>

namespace skillspace::reports {

// gnuplot is missing, could not be started, failed on its script, or wrote nothing.
class GnuplotError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Whether the executable `gnuplot` can be found (a name without '/' is looked up on $PATH; no shell).
bool gnuplotAvailable(const std::string& gnuplot = "gnuplot");

// Draws `output`: runs `gnuplot -e "set terminal TERMINAL; set output 'TEMPORARY'" SCRIPT` in output's
// directory, so relative file names in the script (a run's CSV files) are read from there. TEMPORARY is a
// reports::PendingFile beside `output` (reports/atomic_file.h), renamed onto `output` once gnuplot exits 0
// having written something; on any failure `output` is untouched and the temporary removed. Throws
// GnuplotError, naming the script and holding gnuplot's own error output; std::runtime_error when the
// temporary cannot be created or renamed (e.g. output's directory is missing or not writable).
void plotToFile(const std::filesystem::path& script, const std::string& terminal, const std::filesystem::path& output,
                const std::string& gnuplot = "gnuplot");

}  // namespace skillspace::reports

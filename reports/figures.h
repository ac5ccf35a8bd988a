// Figures drawn by gnuplot from a run's CSV files, in PNG (pngcairo) and SVG. Figures are optional at
// run time: CSV always, figures when gnuplot exists (scripts/install-deps.sh installs gnuplot-nox).
// Each figure keeps its gnuplot script beside it (<stem>.gp), so a reader can restyle it.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "reports/gnuplot.h"  // gnuplotAvailable(), GnuplotError

namespace skillspace::reports {

// Writes <dir>/<stem>.gp holding `body` (gnuplot commands without `set terminal`/`set output`; the CSV
// files are read relative to `dir`) and renders <stem>.png and <stem>.svg, each file written atomically
// (reports/gnuplot.h: gnuplot starts without a shell, so `dir` may hold any character). Returns the files
// written (relative to dir); an empty list when gnuplot is missing. Throws GnuplotError, holding
// gnuplot's error output, when gnuplot fails.
std::vector<std::string> renderFigure(const std::filesystem::path& dir, const std::string& stem,
                                      const std::string& body, int width = 800, int height = 600);

}  // namespace skillspace::reports

// Pictures of the manipulation scenes (the tasks of section 6.2): a top view (x–y)
// and a side view (x–z) side by side, drawn headless by gnuplot (pngcairo) from a scene's state: the arm's
// links as a polyline through the joint origins, the fingers, the block, the active obstacles (walls,
// L-wall, table), the rail, the spring or string, and the goal; optionally a rollout's block and
// end-effector paths. The renderer writes a gnuplot script with inline data blocks into a private
// temporary directory and runs gnuplot on it without a shell (reports/gnuplot.h); the PNG is written
// beside its target under a temporary name and renamed, so no existing file is overwritten but the
// target itself, and a failure leaves every file as it was.
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "dynamics/arm.h"

namespace skillspace::dynamics {

class ManipulationScene;

// User-facing failures: an unknown scene name, an output path that is empty, a directory or not a regular
// file, an unwritable directory, gnuplot missing. gnuplot failing on the script is a reports::GnuplotError
// (reports/gnuplot.h), which is not the user's input.
class RenderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct RenderOptions {
  // The arm's joint angles (rad; default: the home pose) and the block's centre (default: the task's
  // start). Used by renderScene only; renderState draws the scene's current state.
  std::optional<std::array<double, kArmDofs>> arm_q;
  std::optional<Eigen::Vector3d> block_position;
  std::vector<Eigen::Vector3d> block_path;         // a rollout's block centres (m), drawn as a dashed line
  std::vector<Eigen::Vector3d> end_effector_path;  // a rollout's end-effector positions (m)
  std::string title;                               // default: the scene name
  int width = 1400, height = 650;                  // pixels
  std::string gnuplot = "gnuplot";                 // the executable (PATH lookup when it has no '/')
  bool keep_script = false;                        // also write the script to FILE.gp next to FILE.png
};

// Whether the gnuplot executable can be found (a name is looked up on PATH).
bool isGnuplotAvailable(const std::string& gnuplot = "gnuplot");

// Builds the scene (one of getSceneNames()), places the arm and block per `options`, and writes the PNG
// (creating its directory). Throws RenderError naming the known scenes for an unknown name, and for the
// other user-facing failures above; reports::GnuplotError when gnuplot fails.
void renderScene(const std::string& scene, const std::filesystem::path& png_path, const RenderOptions& options = {});

// Draws the current state of `env` (its current task) into png_path.
void renderState(const ManipulationScene& env, const std::filesystem::path& png_path, const RenderOptions& options = {});

}  // namespace skillspace::dynamics

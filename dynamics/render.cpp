// Scene pictures via gnuplot. See render.h.
#include "dynamics/render.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "dynamics/scene.h"
#include "reports/atomic_file.h"
#include "reports/gnuplot.h"
#include "reports/process.h"

namespace skillspace::dynamics {

namespace fs = std::filesystem;
using SimTK::Transform;
using SimTK::Vec3;

bool isGnuplotAvailable(const std::string& gnuplot) { return reports::gnuplotAvailable(gnuplot); }

namespace {

std::string quoteGnuplot(const std::string& s) {
  std::string q = "\"";
  for (char c : s) q += c == '\n' ? std::string("\\n") : (c == '"' || c == '\\') ? std::string("\\") + c : std::string(1, c);
  return q + "\"";
}

// Polylines in ground coordinates; an empty entry breaks the line (a blank line in gnuplot data).
struct Layer {
  std::string name;   // data block name
  std::string title;  // legend entry ("" = none)
  std::string style;  // gnuplot "with ..." clause
  std::vector<std::vector<Vec3>> lines;
};

void addBoxEdges(const Transform& X_GC, const Vec3& half, Layer* layer) {
  std::array<Vec3, 8> corner;
  for (int k = 0; k < 8; ++k)
    corner[k] = X_GC * Vec3((k & 1 ? 1 : -1) * half[0], (k & 2 ? 1 : -1) * half[1], (k & 4 ? 1 : -1) * half[2]);
  for (int a = 0; a < 8; ++a)
    for (int bit = 1; bit < 8; bit <<= 1)
      if (!(a & bit)) layer->lines.push_back({corner[a], corner[a | bit]});
}

// A zigzag from a to b (the spring), offset sideways in the horizontal plane.
std::vector<Vec3> makeZigzag(const Vec3& a, const Vec3& b) {
  const Vec3 d = b - a;
  Vec3 side(-d[1], d[0], 0);
  side = side.norm() > 1e-9 ? side / side.norm() : Vec3(0, 1, 0);
  std::vector<Vec3> pts{a};
  const int n = 12;
  for (int i = 1; i < n; ++i) pts.push_back(a + d * (double(i) / n) + side * ((i % 2 ? 1 : -1) * 0.012));
  pts.push_back(b);
  return pts;
}

std::vector<Vec3> toVec3(const std::vector<Eigen::Vector3d>& path) {
  std::vector<Vec3> out;
  for (const auto& p : path) out.emplace_back(p[0], p[1], p[2]);
  return out;
}

// Refuses, before anything is drawn, an output path that names no file or not a plain file (an empty
// path, a directory, /dev/null: renaming the finished PNG onto it would fail or replace something that is
// not a picture), and a missing gnuplot.
void checkRequest(const fs::path& png_path, const RenderOptions& options) {
  if (png_path.empty()) throw RenderError("render: the output file name is empty; give a PNG file such as scene.png");
  std::error_code ec;
  if (!png_path.has_filename() || fs::is_directory(png_path, ec))
    throw RenderError("render: " + png_path.string() + " is a directory; give a file in it, such as " +
                      (png_path / "scene.png").string());
  if (fs::exists(fs::symlink_status(png_path, ec)) && !fs::is_regular_file(fs::symlink_status(png_path, ec)))
    throw RenderError("render: " + png_path.string() + " exists and is not a regular file; give a PNG file name");
  if (options.keep_script && fs::path(png_path).replace_extension(".gp") == png_path)
    throw RenderError("render: " + png_path.string() + " would be both the picture and its kept script; give a .png name");
  if (!isGnuplotAvailable(options.gnuplot))
    throw RenderError("render: gnuplot (\"" + options.gnuplot +
                      "\") was not found on PATH; install gnuplot (Debian: gnuplot-nox) to draw scenes");
}

}  // namespace

void renderState(const ManipulationScene& env, const fs::path& png_path, const RenderOptions& options) {
  checkRequest(png_path, options);
  const SceneConfig& c = env.getConfig();
  const SceneTask& task = env.getTask(env.task());
  const ArmModel& arm = env.getArm();
  const SimTK::State& s = env.getState();
  env.getSystem().realize(s, SimTK::Stage::Position);

  std::vector<Layer> layers;
  // Obstacles (walls, L-wall legs, table) of the current task.
  Layer walls{"walls", "obstacles", "lines lw 2 lc rgb '#555555'", {}};
  Layer table{"table", "table", "lines lw 2 lc rgb '#a0522d'", {}};
  for (int b : task.boxes) {
    const StaticBox& box = env.getBoxes()[b];
    addBoxEdges(box.X_GC, box.half, box.name == "table" ? &table : &walls);
  }
  if (!walls.lines.empty()) layers.push_back(walls);
  if (!table.lines.empty()) layers.push_back(table);
  if (task.rail) {
    Layer rail{"rail", env.isRailEngaged() ? "rail (engaged)" : "rail (released)",
               "lines lw 3 dt 2 lc rgb '#000000'", {}};
    const Vec3 foot(c.rail_x, c.centre_y, 0.0);
    rail.lines.push_back({foot, foot + Vec3(0, 0, c.table_height + 2 * c.block_half)});
    layers.push_back(rail);
  }
  // Horizontal circles: the goal region, the spawn ring (l-wall, push-to-goal), the string's reach.
  const auto makeCircle = [](const Vec3& centre, double r) {
    std::vector<Vec3> circle;
    for (int i = 0; i <= 64; ++i) {
      const double a = 2 * M_PI * i / 64;
      circle.push_back(centre + r * Vec3(std::cos(a), std::sin(a), 0));
    }
    return circle;
  };
  if (task.ring_start)
    layers.push_back({"ring", "spawn ring", "lines lw 1 dt 2 lc rgb '#999999'",
                      {makeCircle(Vec3(c.centre_x, c.centre_y, task.start[2]), c.ring_radius)}});
  if (task.string)
    layers.push_back({"reach", "string length", "lines lw 1 dt 2 lc rgb '#ff8c00'",
                      {makeCircle(task.anchor, c.string_length)}});
  layers.push_back({"goal", "goal", "lines lw 2 dt 3 lc rgb '#00a000'", {makeCircle(task.goal, c.goal_radius)}});
  const Transform X_GK = env.getBlockTransform();
  if (task.spring) {
    layers.push_back({"spring", "spring", "lines lw 2 lc rgb '#8000c0'", {makeZigzag(task.anchor, X_GK.p())}});
  }
  if (task.string) {
    layers.push_back({"string", "string", "lines lw 2 lc rgb '#ff8c00'", {{task.anchor, X_GK.p()}}});
  }
  if (task.spring || task.string) {
    layers.push_back({"anchor", "", "points pt 7 ps 1.2 lc rgb '#8000c0'", {{task.anchor}}});
  }
  // Rollout paths.
  if (!options.block_path.empty())
    layers.push_back({"block_path", "block path", "lines lw 2 dt 2 lc rgb '#d00000'", {toVec3(options.block_path)}});
  if (!options.end_effector_path.empty())
    layers.push_back({"ee_path", "end-effector path", "lines lw 1.5 dt 4 lc rgb '#0050d0'",
                      {toVec3(options.end_effector_path)}});
  // The block.
  {
    Layer block{"block", "block", "lines lw 2.5 lc rgb '#d00000'", {}};
    addBoxEdges(X_GK, Vec3(c.block_half), &block);
    layers.push_back(block);
  }
  // The arm: base → joint origins → palm; each finger hinge → middle sphere → tip sphere.
  {
    Layer links{"arm", "arm", "linespoints lw 4 pt 7 ps 0.9 lc rgb '#1f3fbf'", {}};
    std::vector<Vec3> chain{Vec3(0)};
    for (int j = 0; j < kArmJoints; ++j) chain.push_back(arm.joints[j].getBodyOriginLocation(s));
    const ArmSphere& palm = arm.spheres.at(0);
    const Vec3 p_palm = env.getSystem().getMatterSubsystem().getMobilizedBody(palm.body).findStationLocationInGround(
        s, palm.p_BS);
    chain.push_back(p_palm);
    links.lines.push_back(chain);
    layers.push_back(links);
    Layer fingers{"fingers", "fingers", "lines lw 2.5 lc rgb '#4f8fff'", {}};
    for (int f = 0; f < kFingerJoints; ++f) {
      std::vector<Vec3> finger{p_palm, arm.joints[kArmJoints + f].getBodyOriginLocation(s)};
      for (int k = 0; k < 2; ++k) {
        const ArmSphere& sp = arm.spheres.at(1 + 2 * f + k);
        finger.push_back(
            env.getSystem().getMatterSubsystem().getMobilizedBody(sp.body).findStationLocationInGround(s, sp.p_BS));
      }
      fingers.lines.push_back(finger);
    }
    layers.push_back(fingers);
    layers.push_back({"ee", "end effector", "points pt 6 ps 1.5 lw 2 lc rgb '#000080'",
                      {{env.getEndEffectorPosition()}}});
  }

  // Bounds over everything drawn (and the floor around the workspace), equal aspect in both views.
  Vec3 lo(-0.1, -0.35, 0.0), hi(0.8, 0.35, 0.3);
  for (const auto& l : layers)
    for (const auto& line : l.lines)
      for (const auto& p : line)
        for (int i = 0; i < 3; ++i) lo[i] = std::min(lo[i], p[i]), hi[i] = std::max(hi[i], p[i]);
  const double m = 0.05;
  lo -= Vec3(m), hi += Vec3(m);
  lo[2] = std::min(lo[2] + m, -0.02);

  std::ostringstream gp;
  gp.precision(6);
  for (const auto& l : layers) {
    gp << "$" << l.name << " << EOD\n";
    for (const auto& line : l.lines) {
      for (const auto& p : line) gp << p[0] << ' ' << p[1] << ' ' << p[2] << '\n';
      gp << '\n';
    }
    gp << "EOD\n";
  }
  const std::string title = options.title.empty() ? task.scene : options.title;
  gp << "set multiplot layout 1,2 title " << quoteGnuplot(title) << " font 'Sans,14'\n";
  gp << "set grid lc rgb '#dddddd'\nset size ratio -1\n";
  const auto plot = [&](const char* ycol, bool key) {
    gp << (key ? "set key outside below horizontal\n" : "unset key\n");
    gp << "plot ";
    for (std::size_t i = 0; i < layers.size(); ++i) {
      const Layer& l = layers[i];
      gp << (i ? ", \\\n     " : "") << "$" << l.name << " using 1:" << ycol << " with " << l.style
         << (key && !l.title.empty() ? " title " + quoteGnuplot(l.title) : std::string(" notitle"));
    }
    gp << "\n";
  };
  gp << "set title 'top view'\nset xlabel 'x (m)'\nset ylabel 'y (m)'\n";
  gp << "set xrange [" << lo[0] << ":" << hi[0] << "]\nset yrange [" << lo[1] << ":" << hi[1] << "]\n";
  plot("2", true);
  gp << "set title 'side view'\nset xlabel 'x (m)'\nset ylabel 'z (m)'\n";
  gp << "set yrange [" << lo[2] << ":" << hi[2] << "]\n";
  gp << "set arrow 1 from " << lo[0] << ",0 to " << hi[0] << ",0 nohead lw 2 lc rgb '#000000'\n";
  plot("3", false);
  gp << "unset multiplot\nset output\n";

  // The script is scratch (a private directory, removed on return); the PNG is written beside png_path
  // under a temporary name and renamed (reports/gnuplot.h), so a failure leaves every existing file as it was.
  const std::string terminal =
      "pngcairo size " + std::to_string(options.width) + "," + std::to_string(options.height) + " enhanced font 'Sans,11'";
  try {
    std::error_code ec;
    if (png_path.has_parent_path()) fs::create_directories(png_path.parent_path(), ec);
    reports::TemporaryDirectory scratch("skillspace-render");
    const fs::path script = scratch.path() / "scene.gp";
    reports::writeFileAtomic(script, gp.str());
    reports::plotToFile(script, terminal, png_path, options.gnuplot);
    if (options.keep_script)
      reports::writeFileAtomic(fs::path(png_path).replace_extension(".gp"),
                               "# skillspace scene picture: top view (x-y) and side view (x-z). Draw it with\n"
                               "#   gnuplot -e \"set terminal " + terminal + "; set output '" +
                                   png_path.filename().string() + "'\" " +
                                   fs::path(png_path).replace_extension(".gp").filename().string() + "\n" +
                                   gp.str());
  } catch (const reports::GnuplotError&) {
    throw;  // not the user's input: the CLI's exit 1
  } catch (const std::runtime_error& e) {
    throw RenderError(std::string("render: ") + e.what());
  }
}

void renderScene(const std::string& scene, const fs::path& png_path, const RenderOptions& options) {
  const auto& names = getSceneNames();
  if (std::find(names.begin(), names.end(), scene) == names.end()) {
    std::string known;
    for (const auto& n : names) known += (known.empty() ? "" : ", ") + n;
    throw RenderError("render: unknown scene \"" + scene + "\"; known scenes: " + known);
  }
  SceneConfig config;
  config.task_set = scene;
  ManipulationScene env(config);
  const SceneTask& task = env.getTask(0);
  Vec3 p = task.start;
  if (options.block_position) p = Vec3((*options.block_position)[0], (*options.block_position)[1], (*options.block_position)[2]);
  env.resetTo(0, options.arm_q ? *options.arm_q : getHomePose(), Transform(p));
  renderState(env, png_path, options);
}

}  // namespace skillspace::dynamics

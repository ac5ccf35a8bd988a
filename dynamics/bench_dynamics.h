// Speed of the manipulation scenes: control steps per second at the control rate with
// random torques and with a scripted contact-heavy motion (the fingers pressing the block), and the reset
// time, in thread CPU time (per core; the machine is shared). Speed is measured here, never asserted in
// tests (docs/DESIGN.md, "Conventions").
#pragma once

#include <string>
#include <vector>

#include "dynamics/scene.h"

namespace skillspace::dynamics {

struct DynamicsBenchRow {
  std::string scene;
  std::string motion;              // "random" | "press"
  double control_steps_per_s = 0;
  double reset_us = 0;             // one reset: the median of 5 batches of 40 (thread CPU time)
  double internal_steps_per_control_step = 0;
  long simulation_errors = 0;
};

// Every scene of getSceneNames() (or only `scenes` if non-empty), `steps` control steps per motion.
std::vector<DynamicsBenchRow> runDynamicsBench(const SceneConfig& base = SceneConfig(), int steps = 400,
                                               const std::vector<std::string>& scenes = {});
// CSV with the columns scene,motion,control_steps_per_s,reset_us.
std::string formatDynamicsBenchCsv(const std::vector<DynamicsBenchRow>& rows);

// The press motion's first state: the block between the open fingers of the home pose (tests, renders).
SimTK::Transform calcBlockInHandPose(const ManipulationScene& env, const std::array<double, kArmDofs>& q);

}  // namespace skillspace::dynamics

// Scripted solvers for the manipulation tasks of section 6.2 (no learning):
// end-effector inverse kinematics with NLopt and a gravity-compensated PD joint controller that push the
// block to the goal (push-to-goal) and grasp and lift it (lift). They show the pre-training tasks are
// solvable in our physics and serve as tests.
//   IK:   min_q |p_GE(q) − p*|² + w_a |R_GH(q) a_H − a*|² + λ |q − q_seed|²,   q ∈ [q_low, q_high]
//         (a_H the hand axis that points down in the home pose, a* = −z when hand_down; BOBYQA on joints 1–6)
//   PD:   τ = τ_g(q) + M(q) [K_p (q_d − q) + K_d (q̇_d − q̇)]   (arm joints; τ_g from ManipulationScene,
//         M the mass matrix: a computed-torque PD whose gains are accelerations),
//         fingers: a constant torque (open < 0, close > 0); all clipped by the scene.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "dynamics/scene.h"

namespace skillspace::dynamics {

struct IkOptions {
  double axis_weight = 0.02;         // m² per squared unit-axis error (w_a)
  double regularization = 1e-4;      // m²/rad² toward the seed (λ)
  double position_tolerance = 1e-3;  // m: converged when |p_GE − p*| ≤ this
  int max_evaluations = 4000;
  bool hand_down = true;             // w_a = 0 when false
  void validate() const;             // throws std::invalid_argument naming the field
};

struct IkResult {
  std::array<double, kArmDofs> q{};  // the fingers keep the seed's angles
  double position_error = 0;         // m
  double axis_error = 0;             // |R_GH a_H − a*|
  int evaluations = 0;
  bool converged = false;
};

// Joint angles that put the end effector at p_target (fingers unchanged from q_seed). No side effects
// on env's episode state (a scratch state is used).
IkResult solveEndEffectorIk(const ManipulationScene& env, const SimTK::Vec3& p_target,
                            const std::array<double, kArmDofs>& q_seed, const IkOptions& options = {});

struct PdGains {
  // Acceleration gains (the torque is M(q) times the PD acceleration): ω = 8 rad/s, ζ = 1; K_d Δt = 0.8 at
  // 20 Hz keeps the zero-order-hold loop stable.
  std::array<double, kArmJoints> kp = {64, 64, 64, 64, 64, 64};  // 1/s²
  std::array<double, kArmJoints> kd = {16, 16, 16, 16, 16, 16};  // 1/s
};

// τ for the current state of env: inertia-scaled PD toward (q_d, q̇_d) plus gravity compensation; the
// fingers get finger_torque.
Eigen::VectorXd calcPdTorques(const ManipulationScene& env, const std::array<double, kArmDofs>& q_desired,
                              const std::array<double, kArmDofs>& u_desired, double finger_torque,
                              const PdGains& gains = {});

// One segment of a script: move the end effector to p_GE in `duration` seconds along a straight line
// (smoothstep profile, IK at every control step), applying finger_torque to the fingers.
struct ScriptSegment {
  SimTK::Vec3 p_GE;
  double duration = 1.0;      // s
  double finger_torque = 0;   // N m
};

struct ScriptResult {
  std::vector<Eigen::Vector3d> block_path, end_effector_path;  // one entry per control step
  double max_ik_error = 0;          // m, worst IK residual over the segments
  double max_tracking_error = 0;    // m, worst |p_GE − p*| after a control step (p* the commanded point)
  double final_goal_distance = 0;   // m, block to goal in the plane (push) or 3-D (table tasks)
  double max_block_rise = 0;        // m, the block's largest height above its start
  double final_block_rise = 0;      // m
  int steps = 0;
  bool truncated = false;           // the episode ended (horizon or numerical failure) before the script
  int pushes = 0;                   // runScriptedPush: how many push scripts were run
};

// Runs a script on env from its current state (call reset/resetTo first; the scene's horizon must cover
// the script: ScriptResult::truncated says it did not).
ScriptResult runScript(ManipulationScene& env, const std::vector<ScriptSegment>& script, const IkOptions& ik = {},
                       const PdGains& gains = {});

// The push script: behind the block on the line goal → block, lower, push until the block's centre is at
// the goal, retreat. For push-to-goal (and table-push: the hand works at the table's height).
std::vector<ScriptSegment> makePushScript(const ManipulationScene& env);
// The same toward any point in the plane (the block's height is kept).
std::vector<ScriptSegment> makePushScript(const ManipulationScene& env, const SimTK::Vec3& target);
// Pushes (makePushScript + runScript), re-planning from the block's new position while it is farther than
// half the goal radius from the goal, at most max_pushes times.
ScriptResult runScriptedPush(ManipulationScene& env, int max_pushes = 3, const IkOptions& ik = {},
                             const PdGains& gains = {});
// l-wall: the goal sits inside an L (legs north and east of it), so a block spawned on the ring north or
// east of the goal is first pushed along the ring (chords of ≤ 45°, each re-planned until the block is
// within 3 cm of its waypoint) to the opening at entry_deg (the ring angle about the goal, 225° = south-
// west), then pushed straight in (runScriptedPush).
ScriptResult runScriptedLWallPush(ManipulationScene& env, double entry_deg = 225.0, const IkOptions& ik = {},
                                  const PdGains& gains = {});
// spring-wall: the string (anchored at the start, shorter than the start–goal distance) pulls the block
// back from the goal with more than static friction can hold, so the block is grasped, lifted over the
// wall, carried to the goal and held there just above the floor, string_lead beyond the goal (away from
// the anchor) to make up for the PD's lag under the string's pull. Run it with runScript.
std::vector<ScriptSegment> makeSpringWallScript(const ManipulationScene& env, double string_lead = 0.045,
                                                double hold_s = 1.0);
// rail-push: grasp the block on its rail, lift it along the rail (the rail lets go at table height), carry
// it over the table-top centre, lower it, open, retreat. The rail is 3 cm from the table's edge: a fully
// open finger (tip 7.5 cm from the hand axis) would land on the table, so the hand approaches with the
// fingers nearly hanging (approach_finger_torque, a small opening torque against gravity) and rolled by
// 90°, which keeps every finger tip within half its radius of the table edge.
std::vector<ScriptSegment> makeRailPushScript(const ManipulationScene& env, double approach_finger_torque = -0.01);
// Rolls the hand by 90° in joint space (1.5 s + 1 s hold), then runs makeRailPushScript.
ScriptResult runScriptedRailPush(ManipulationScene& env, double approach_finger_torque = -0.01,
                                 const IkOptions& ik = {}, const PdGains& gains = {});
// The lift script: open, above the block, descend around it, close, wait, lift by lift_height + 5 cm, hold.
std::vector<ScriptSegment> makeLiftScript(const ManipulationScene& env, double hold_s = 1.0);

}  // namespace skillspace::dynamics

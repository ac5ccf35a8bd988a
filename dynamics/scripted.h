// Scripted solvers for the manipulation tasks of section 6.2 (no learning):
// end-effector inverse kinematics with NLopt and a gravity-compensated PD joint controller that push the
// block (push-to-goal, table-push, l-wall), grasp and lift it (lift, rail-lift), grasp, carry and hold it
// (spring-to-goal, wall-to-goal, spring-wall) or carry it off its rail onto the table (rail-push). They show
// the tasks are solvable in our physics, serve as tests, and runScriptedEpisode gives the studies a
// reference return and success rate on the learner's episodes.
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

// One segment of a script: move the end effector to p1 in `duration` seconds along a straight line
// (smoothstep profile, IK at every control step), applying finger_torque to the fingers.
// The segment's end point p1 is p_GE in ground (kGround), or p_GE as an offset from the block's centre b:
// b at every control step (kFollowBlock: approaching a block that may move, e.g. one that creeps on the
// floor) or b when the segment begins (kBlockAtStart: closing on it or lifting it from where it is).
enum class SegmentTarget { kGround, kFollowBlock, kBlockAtStart };
struct ScriptSegment {
  SimTK::Vec3 p_GE;
  double duration = 1.0;      // s
  double finger_torque = 0;   // N m
  SegmentTarget target = SegmentTarget::kGround;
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
  bool failed = false;              // ... by a numerical failure (env.isFailed()), not the horizon
  int pushes = 0;                   // runScriptedPush: how many push scripts were run
  double reward_sum = 0;            // Σ of env.step's rewards over the steps
  Eigen::VectorXd last_observation; // the last step's observation (env.observe() if no step was taken)
  // The last commanded joint angles (arm; fingers as measured at the script's start) and finger torque,
  // which runScriptedEpisode holds until the horizon.
  std::array<double, kArmDofs> q_desired_end{};
  double finger_torque_end = 0;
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
// Grasp, carry and hold: open above the block, descend around it, close, lift its bottom 4 cm over the
// highest obstacle of the scene (4 cm above the floor without one), carry it to the goal, lower it to just
// above the floor and hold it there (the episode ends with the block in the hand, which also keeps the
// reach term of a goal-shaped reward). A spring or string anchored at the start pulls the block back
// toward the anchor, with F = k |g − a| (spring, rest length 0) or F = k_s (|g − a| − L)⁺ (string) at the
// goal g, more than static friction can hold (μ_s m g ≈ 0.98 N; spring-to-goal 1.2 N, spring-wall 1.8 N),
// so a released block would slide back. The PD lags behind that pull, so the hand aims
// lead = lead_per_newton · F beyond the goal, away from the anchor (spring-wall: 0.025 m/N · 1.8 N = 4.5 cm;
// wall-to-goal: F = 0, no lead). Used for spring-to-goal, wall-to-goal and spring-wall; run it with runScript.
std::vector<ScriptSegment> makeCarryScript(const ManipulationScene& env, double lead_per_newton = 0.025,
                                           double hold_s = 1.0);
// The pull of the task's spring and string on a block resting at its goal (N; 0 without either).
double calcAnchorPullAtGoal(const ManipulationScene& env, int task);
// rail-push: grasp the block on its rail, lift it along the rail (the rail lets go at table height), carry
// it over the table-top centre, lower it, open, retreat. The rail is 3 cm from the table's edge: a fully
// open finger (tip 7.5 cm from the hand axis) would land on the table, so the hand approaches with the
// fingers nearly hanging (approach_finger_torque, a small opening torque against gravity) and rolled by
// 90°, which keeps every finger tip within half its radius of the table edge.
std::vector<ScriptSegment> makeRailPushScript(const ManipulationScene& env, double approach_finger_torque = -0.01);
// Rolls the hand by 90° in joint space (1.5 s + 1 s hold), then runs makeRailPushScript.
ScriptResult runScriptedRailPush(ManipulationScene& env, double approach_finger_torque = -0.01,
                                 const IkOptions& ik = {}, const PdGains& gains = {});
// The lift script: open, above the block, descend around it, close, wait, lift by lift_height + 5 cm, hold
// (no hold segment when hold_s <= 0). For lift, and for rail-lift: the block slides up its rail and the
// rail lets go at table height (h = table_height, rail-lift's threshold), so the hand carries it on
// another 5 cm above h_lift = 0.1 m as a free block (rail-lift has no table; the rail-push roll is not needed).
std::vector<ScriptSegment> makeLiftScript(const ManipulationScene& env, double hold_s = 1.0);

// One scripted episode of a task, for the studies' "scripted reference".
struct ScriptedEpisode {
  double episode_return = 0;  // Σ of the scene's rewards over the whole episode (the scene's horizon)
  bool success = false;       // env.isSuccess(task, last observation)
  int steps = 0;              // control steps taken (== the horizon unless the episode was truncated)
  bool truncated_early = false;  // a numerical failure ended the episode before the horizon
};
// Resets env to `task` with `rng` (env.reset(task, rng): the same start distribution the learner sees),
// runs that task's scene's scripted solver, then holds the final pose (PD + gravity compensation, same
// finger torque) until the scene's horizon, so the return is comparable to a learned policy's return
// over the same episode length.
//   push-to-goal, table-push: runScriptedPush        l-wall: runScriptedLWallPush
//   lift, rail-lift: makeLiftScript                   rail-push: runScriptedRailPush
//   spring-to-goal, wall-to-goal, spring-wall: makeCarryScript
// A script longer than the horizon is cut by it (the hold phase is then empty); dynamics/README.md gives
// each script's length against the default 200 steps. Throws std::invalid_argument for a task outside
// [0, env.spec().task_count).
ScriptedEpisode runScriptedEpisode(ManipulationScene& env, int task, Rng& rng);

}  // namespace skillspace::dynamics

// Scripted solvers: NLopt IK + gravity-compensated PD (section 6.2). See scripted.h.
#include "dynamics/scripted.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <nlopt.hpp>

namespace skillspace::dynamics {

using SimTK::Rotation;
using SimTK::Vec3;

void IkOptions::validate() const {
  if (!(axis_weight >= 0)) throw std::invalid_argument("ik.axis_weight must be >= 0");
  if (!(regularization >= 0)) throw std::invalid_argument("ik.regularization must be >= 0");
  if (!(position_tolerance > 0)) throw std::invalid_argument("ik.position_tolerance must be > 0");
  if (max_evaluations < 1) throw std::invalid_argument("ik.max_evaluations must be >= 1");
}

namespace {

struct IkProblem {
  const ManipulationScene* env;
  Vec3 target;
  Vec3 a_H;                       // the hand axis that points down in the home pose
  Vec3 a_star{0, 0, -1};
  double w_a, lambda;
  std::array<double, kArmDofs> seed, q;
  int evaluations = 0;

  double evaluate(const std::vector<double>& x, Vec3* p_out = nullptr, double* axis_out = nullptr) {
    for (int j = 0; j < kArmJoints; ++j) q[j] = x[j];
    Vec3 p;
    Rotation R;
    env->calcForwardKinematics(q, &p, &R);
    ++evaluations;
    const double axis_err = (R * a_H - a_star).norm();
    double reg = 0;
    for (int j = 0; j < kArmJoints; ++j) reg += (x[j] - seed[j]) * (x[j] - seed[j]);
    if (p_out) *p_out = p;
    if (axis_out) *axis_out = axis_err;
    // f = |p − p*|² + w_a |R a_H − a*|² + λ |q − q_seed|²
    return (p - target).normSqr() + w_a * axis_err * axis_err + lambda * reg;
  }
};

double evaluateIk(unsigned, const double* x, double*, void* data) {
  auto* pb = static_cast<IkProblem*>(data);
  return pb->evaluate(std::vector<double>(x, x + kArmJoints));
}

}  // namespace

IkResult solveEndEffectorIk(const ManipulationScene& env, const Vec3& p_target, const std::array<double, kArmDofs>& q_seed,
                            const IkOptions& options) {
  options.validate();
  const ArmModel& arm = env.getArm();
  IkProblem pb{&env, p_target, Vec3(0), Vec3(0, 0, -1), options.hand_down ? options.axis_weight : 0.0,
               options.regularization, q_seed, q_seed};
  Rotation R_home;
  env.calcForwardKinematics(getHomePose(), nullptr, &R_home);
  // a_H = R_homeᵀ (0, 0, −1): minus the third row of R_home
  pb.a_H = Vec3(-R_home[2][0], -R_home[2][1], -R_home[2][2]);

  std::vector<double> lo(kArmJoints), hi(kArmJoints), x(kArmJoints);
  for (int j = 0; j < kArmJoints; ++j) {
    // 2° inside the limits, so the stops never act at the solution.
    const double margin = 2.0 * M_PI / 180.0;
    lo[j] = arm.q_low[j] + margin, hi[j] = arm.q_high[j] - margin;
    x[j] = std::clamp(q_seed[j], lo[j], hi[j]);
  }
  IkResult best;
  double best_f = HUGE_VAL;
  // Two tolerances: first a full solve; if the residual is still large (a poor seed), restart from the
  // home pose once.
  for (int attempt = 0; attempt < 2; ++attempt) {
    nlopt::opt opt(nlopt::LN_BOBYQA, kArmJoints);
    opt.set_lower_bounds(lo);
    opt.set_upper_bounds(hi);
    opt.set_min_objective(evaluateIk, &pb);
    opt.set_xtol_abs(1e-7);
    opt.set_ftol_abs(1e-12);
    opt.set_maxeval(options.max_evaluations);
    opt.set_initial_step(0.1);
    double f = 0;
    try {
      opt.optimize(x, f);
    } catch (const nlopt::roundoff_limited&) {
      // the best point so far is in x
    }
    Vec3 p;
    double axis_err = 0;
    f = pb.evaluate(x, &p, &axis_err);
    if (f < best_f) {
      best_f = f;
      best.q = q_seed;
      for (int j = 0; j < kArmJoints; ++j) best.q[j] = x[j];
      best.position_error = (p - p_target).norm();
      best.axis_error = axis_err;
    }
    if (best.position_error <= options.position_tolerance) break;
    const auto home = getHomePose();
    for (int j = 0; j < kArmJoints; ++j) x[j] = std::clamp(home[j], lo[j], hi[j]);
  }
  best.evaluations = pb.evaluations;
  best.converged = best.position_error <= options.position_tolerance;
  return best;
}

Eigen::VectorXd calcPdTorques(const ManipulationScene& env, const std::array<double, kArmDofs>& q_desired,
                              const std::array<double, kArmDofs>& u_desired, double finger_torque,
                              const PdGains& gains) {
  const Eigen::VectorXd o = env.observe();
  const auto tau_g = env.calcGravityCompensation();
  const SimTK::State& s = env.getState();
  const auto& matter = env.getSystem().getMatterSubsystem();
  const ArmModel& arm = env.getArm();
  // q̈* = K_p (q_d − q) + K_d (q̇_d − q̇);  τ = τ_g + M(q) q̈*   (arm joints; fingers' q̈* = 0)
  SimTK::Vector a(s.getNU(), 0.0), Ma;
  for (int j = 0; j < kArmJoints; ++j)
    arm.joints[j].updOneFromUPartition(s, 0, a) =
        gains.kp[j] * (q_desired[j] - o[kObsArmQ + j]) + gains.kd[j] * (u_desired[j] - o[kObsArmU + j]);
  env.getSystem().realize(s, SimTK::Stage::Position);
  matter.multiplyByM(s, a, Ma);
  Eigen::VectorXd tau(kArmDofs);
  for (int j = 0; j < kArmJoints; ++j) tau[j] = tau_g[j] + arm.joints[j].getOneFromUPartition(s, 0, Ma);
  for (int f = 0; f < kFingerJoints; ++f) tau[kArmJoints + f] = finger_torque;
  const auto& lim = env.getConfig().arm.torque_limits;
  for (int j = 0; j < kArmDofs; ++j) tau[j] = std::clamp(tau[j], -lim[j], lim[j]);
  return tau;
}

namespace {
// Books one env.step into r: its reward into the sum, its observation as the last one, and whether it
// ended the episode (the horizon, or a numerical failure: env.isFailed()).
void recordStep(const ManipulationScene& env, const StepResult& step, ScriptResult* r) {
  ++r->steps;
  r->reward_sum += step.reward;
  r->last_observation = step.observation;
  r->truncated = step.truncated;
  r->failed = env.isFailed();
}

// The arm's joint angles and the fingers' angles of an observation, as a PD target.
std::array<double, kArmDofs> getJointAngles(const Eigen::VectorXd& o) {
  std::array<double, kArmDofs> q{};
  for (int j = 0; j < kArmJoints; ++j) q[j] = o[kObsArmQ + j];
  for (int f = 0; f < kFingerJoints; ++f) q[kArmJoints + f] = o[kObsFingerQ + f];
  return q;
}
}  // namespace

ScriptResult runScript(ManipulationScene& env, const std::vector<ScriptSegment>& script, const IkOptions& ik,
                       const PdGains& gains) {
  ScriptResult r;
  const double dt = env.getConfig().control_period;
  Eigen::VectorXd o = env.observe();
  std::array<double, kArmDofs> q0 = getJointAngles(o);
  r.last_observation = o;
  r.q_desired_end = q0;
  const double z0 = o[kObsBlockPosition + 2];
  const auto record = [&](const Eigen::VectorXd& obs) {
    r.block_path.push_back(obs.segment<3>(kObsBlockPosition));
    r.end_effector_path.push_back(obs.segment<3>(kObsEndEffector));
    r.max_block_rise = std::max(r.max_block_rise, obs[kObsBlockPosition + 2] - z0);
  };
  record(o);
  Vec3 p0 = env.getEndEffectorPosition();
  for (const ScriptSegment& seg : script) {
    const int n = std::max(1, static_cast<int>(std::lround(seg.duration / dt)));
    const Vec3 b_start = env.getBlockTransform().p();
    Vec3 p1 = seg.p_GE;
    for (int k = 1; k <= n; ++k) {
      if (seg.target == SegmentTarget::kBlockAtStart) p1 = b_start + seg.p_GE;
      if (seg.target == SegmentTarget::kFollowBlock) p1 = env.getBlockTransform().p() + seg.p_GE;
      // Straight end-effector line with a smoothstep profile: p*(τ) = p0 + s(τ)(p1 − p0), s = 3τ² − 2τ³;
      // q_d = IK(p*) warm-started at the previous q_d, q̇_d = (q_d − q_d,prev)/Δt.
      const double t = static_cast<double>(k) / n;
      const double s = t * t * (3 - 2 * t);
      const Vec3 p_star = p0 + s * (p1 - p0);
      const IkResult sol = solveEndEffectorIk(env, p_star, q0, ik);
      r.max_ik_error = std::max(r.max_ik_error, sol.position_error);
      std::array<double, kArmDofs> ud{};
      for (int j = 0; j < kArmJoints; ++j) ud[j] = (sol.q[j] - q0[j]) / dt;
      q0 = sol.q;
      r.q_desired_end = sol.q, r.finger_torque_end = seg.finger_torque;
      const StepResult step = env.step(calcPdTorques(env, sol.q, ud, seg.finger_torque, gains));
      recordStep(env, step, &r);
      record(step.observation);
      const Eigen::Vector3d e = step.observation.segment<3>(kObsEndEffector);
      r.max_tracking_error = std::max(r.max_tracking_error, (e - Eigen::Vector3d(p_star[0], p_star[1], p_star[2])).norm());
      if (step.truncated) break;  // the horizon or a numerical failure
    }
    if (r.truncated) break;
    p0 = p1;
  }
  o = env.observe();
  const Eigen::Vector3d b = o.segment<3>(kObsBlockPosition), g = o.segment<3>(kObsGoal);
  const SceneTask& task = env.getTask(env.task());
  const bool planar = task.reward != SceneReward::kRailPush && task.scene != "table-push";
  r.final_goal_distance = planar ? (b - g).head<2>().norm() : (b - g).norm();
  r.final_block_rise = b[2] - z0;
  return r;
}

std::vector<ScriptSegment> makePushScript(const ManipulationScene& env) {
  const Eigen::VectorXd o = env.observe();
  return makePushScript(env, Vec3(o[kObsGoal], o[kObsGoal + 1], o[kObsGoal + 2]));
}

std::vector<ScriptSegment> makePushScript(const ManipulationScene& env, const Vec3& target) {
  const Eigen::VectorXd o = env.observe();
  const Vec3 b(o[kObsBlockPosition], o[kObsBlockPosition + 1], o[kObsBlockPosition + 2]);
  const Vec3 g(target[0], target[1], b[2]);
  const double h = env.getConfig().block_half;
  Vec3 d = g - b;
  d[2] = 0;
  const double dist = d.norm();
  d = dist > 1e-9 ? d / dist : Vec3(1, 0, 0);
  const double z_work = b[2] + 0.01;      // the hand's end effector just above the block's centre
  const double standoff = h + 0.05;       // behind the block's rear face
  const double contact = h + 0.015;       // the fingers' reach in front of the end effector
  const Vec3 behind = b - d * standoff;
  return {
      {behind + Vec3(0, 0, 0.12), 1.5, 0.5},            // above, behind the block, fingers closed
      {Vec3(behind[0], behind[1], z_work), 1.0, 0.5},   // lower
      {g - d * contact + Vec3(0, 0, z_work - g[2]), std::max(1.0, 10.0 * dist), 0.5},  // push (~10 cm/s)
      {g - d * (contact + 0.03) + Vec3(0, 0, z_work - g[2] + 0.1), 1.0, 0.5},         // retreat
  };
}

std::vector<ScriptSegment> makeLiftScript(const ManipulationScene& env, double hold_s) {
  const double lift = env.getConfig().lift_height + 0.05;
  // Offsets from the block's centre (SegmentTarget): follow it while approaching, then from where it is.
  std::vector<ScriptSegment> script = {
      {Vec3(0, 0, 0.15), 1.5, -0.3, SegmentTarget::kFollowBlock},   // above the block, fingers open
      {Vec3(0, 0, 0.0), 1.5, -0.3, SegmentTarget::kFollowBlock},    // descend around it
      {Vec3(0, 0, 0.0), 1.0, 0.8, SegmentTarget::kBlockAtStart},    // close
      {Vec3(0, 0, lift), 2.0, 0.8, SegmentTarget::kBlockAtStart},   // lift
  };
  if (hold_s > 0) script.push_back({Vec3(0, 0, 0.0), hold_s, 0.8, SegmentTarget::kBlockAtStart});  // hold
  return script;
}

double calcAnchorPullAtGoal(const ManipulationScene& env, int task) {
  const SceneConfig& c = env.getConfig();
  const SceneTask& t = env.getTask(task);
  Vec3 d = t.goal - t.anchor;
  d[2] = 0;
  const double l = d.norm();
  double pull = 0;
  if (t.spring) pull += c.spring_stiffness * l;                                     // F = k |g − a|
  if (t.string) pull += c.string_stiffness * std::max(0.0, l - c.string_length);  // F = k_s (|g − a| − L)⁺
  return pull;
}

std::vector<ScriptSegment> makeCarryScript(const ManipulationScene& env, double lead_per_newton, double hold_s) {
  const SceneConfig& c = env.getConfig();
  const SceneTask& task = env.getTask(env.task());
  const Eigen::VectorXd o = env.observe();
  const Vec3 b(o[kObsBlockPosition], o[kObsBlockPosition + 1], o[kObsBlockPosition + 2]);
  const Vec3 g(o[kObsGoal], o[kObsGoal + 1], o[kObsGoal + 2]);
  // Aim lead = lead_per_newton · F beyond the goal, away from the anchor: the PD lags behind the pull.
  Vec3 away = g - task.anchor;
  away[2] = 0;
  const double lead = lead_per_newton * calcAnchorPullAtGoal(env, env.task());
  const Vec3 aim = away.norm() > 1e-9 ? g + lead * away / away.norm() : g;
  double top = 0;  // the highest obstacle (the floor without one)
  for (int i : task.boxes) {
    const StaticBox& box = env.getBoxes()[i];
    top = std::max(top, box.X_GC.p()[2] + box.half[2]);
  }
  const double carry_z = top + c.block_half + 0.04;  // the block's bottom 4 cm above the obstacle
  // Approach and grasp relative to the block (SegmentTarget): a block resting on the floor may creep.
  std::vector<ScriptSegment> script = {
      {Vec3(0, 0, 0.15), 1.5, -0.3, SegmentTarget::kFollowBlock},         // above the block, fingers open
      {Vec3(0, 0, 0), 1.5, -0.3, SegmentTarget::kFollowBlock},            // descend around it
      {Vec3(0, 0, 0), 1.0, 0.8, SegmentTarget::kBlockAtStart},            // close
      {Vec3(0, 0, carry_z - b[2]), 1.5, 0.8, SegmentTarget::kBlockAtStart},  // lift
      {Vec3(aim[0], aim[1], carry_z), 2.5, 0.8},           // carry (over the wall)
      {Vec3(aim[0], aim[1], g[2] + 0.003), 1.5, 0.8},      // lower to just above the floor
  };
  if (hold_s > 0) script.push_back({Vec3(aim[0], aim[1], g[2] + 0.003), hold_s, 0.8});  // hold against the pull
  return script;
}

std::vector<ScriptSegment> makeRailPushScript(const ManipulationScene& env, double approach_finger_torque) {
  const SceneConfig& c = env.getConfig();
  const Eigen::VectorXd o = env.observe();
  const Vec3 b(o[kObsBlockPosition], o[kObsBlockPosition + 1], o[kObsBlockPosition + 2]);
  const Vec3 g(o[kObsGoal], o[kObsGoal + 1], o[kObsGoal + 2]);
  const double carry_z = c.table_height + c.block_half + 0.04;  // the block's bottom 4 cm above the table
  const double f = approach_finger_torque;
  return {
      {b + Vec3(0, 0, 0.15), 1.5, f},                // above the block on the rail
      {b, 1.5, f},                                   // descend around it, beside the table
      {b, 1.0, 0.8},                                 // close
      {Vec3(b[0], b[1], carry_z), 2.0, 0.8},         // lift along the rail (released at table height)
      {Vec3(g[0], g[1], carry_z), 2.0, 0.8},         // carry over the table-top centre
      {g + Vec3(0, 0, 0.01), 1.0, 0.8},              // lower to 1 cm above the resting height
      {g + Vec3(0, 0, 0.01), 0.5, -0.3},             // open: the block drops onto the table
      {g + Vec3(0, 0, 0.15), 1.5, -0.3},             // retreat
  };
}

}  // namespace skillspace::dynamics

namespace skillspace::dynamics {

namespace {
// Appends a script's paths and worst errors to a total.
void appendScriptResult(const ScriptResult& r, ScriptResult* total) {
  total->block_path.insert(total->block_path.end(), r.block_path.begin(), r.block_path.end());
  total->end_effector_path.insert(total->end_effector_path.end(), r.end_effector_path.begin(), r.end_effector_path.end());
  total->max_ik_error = std::max(total->max_ik_error, r.max_ik_error);
  total->max_tracking_error = std::max(total->max_tracking_error, r.max_tracking_error);
  total->max_block_rise = std::max(total->max_block_rise, r.max_block_rise);
  total->final_goal_distance = r.final_goal_distance;
  total->final_block_rise = r.final_block_rise;
  total->steps += r.steps;
  total->truncated = r.truncated;
  total->failed = r.failed;
  total->pushes += r.pushes;
  total->reward_sum += r.reward_sum;
  total->last_observation = r.last_observation;
  total->q_desired_end = r.q_desired_end;
  total->finger_torque_end = r.finger_torque_end;
}

// Pushes toward target until distance(result of the last push) ≤ accept, at most max_pushes times.
template <class Distance>
ScriptResult pushToward(ManipulationScene& env, const Vec3& target, double accept, int max_pushes, const IkOptions& ik,
                        const PdGains& gains, Distance distance) {
  ScriptResult total;
  for (int k = 0; k < max_pushes; ++k) {
    // Closed loop at the level of pushes: re-plan from where the block is now.
    ScriptResult r = runScript(env, makePushScript(env, target), ik, gains);
    r.pushes = 1;
    appendScriptResult(r, &total);
    if (distance(r) <= accept || r.truncated) break;
  }
  return total;
}
}  // namespace

ScriptResult runScriptedPush(ManipulationScene& env, int max_pushes, const IkOptions& ik, const PdGains& gains) {
  const Eigen::VectorXd o = env.observe();
  return pushToward(env, Vec3(o[kObsGoal], o[kObsGoal + 1], o[kObsGoal + 2]), 0.5 * env.getConfig().goal_radius,
                    max_pushes, ik, gains, [](const ScriptResult& r) { return r.final_goal_distance; });
}

ScriptResult runScriptedRailPush(ManipulationScene& env, double approach_finger_torque, const IkOptions& ik,
                                 const PdGains& gains) {
  // Roll the hand by 90° (joint 6, in joint space: IK keeps the roll near its seed) so that no finger
  // points at the table: smoothstep over 1.5 s, then 1 s holding, fingers open. The hand's roll inertia
  // (~1e-3 kg m²) is so small that its joint damping (c = 0.1 N m s/rad) swamps the inertia-scaled PD
  // (time constant c/(K_p I) ≈ 2 s), so the roll joint gets the damping's feed-forward c q̇_d and a
  // stiffness of 0.5 N m/rad on top (first-order decay K/c = 5 s⁻¹, stable at 20 Hz: 1 − K Δt/c = 0.75).
  const double dt = env.getConfig().control_period, c5 = env.getConfig().arm.damping[5], k5 = 0.5;
  const Eigen::VectorXd o = env.observe();
  std::array<double, kArmDofs> q0 = getJointAngles(o), qd{}, ud{};
  const int n = static_cast<int>(std::lround(1.5 / dt)), hold = static_cast<int>(std::lround(1.0 / dt));
  ScriptResult total;
  for (int k = 1; k <= n + hold && !total.truncated; ++k) {
    const double t = std::min(1.0, static_cast<double>(k) / n), ds = 6 * t * (1 - t) / n;  // s = 3t² − 2t³
    qd = q0, ud = {};
    qd[5] = q0[5] + 0.5 * M_PI * t * t * (3 - 2 * t);
    ud[5] = 0.5 * M_PI * ds / dt;
    Eigen::VectorXd tau = calcPdTorques(env, qd, ud, -0.3, gains);
    const double lim = env.getConfig().arm.torque_limits[5];
    tau[5] = std::clamp(tau[5] + c5 * ud[5] + k5 * (qd[5] - env.observe()[kObsArmQ + 5]), -lim, lim);
    recordStep(env, env.step(tau), &total);
    total.q_desired_end = qd, total.finger_torque_end = -0.3;
  }
  if (!total.truncated)
    appendScriptResult(runScript(env, makeRailPushScript(env, approach_finger_torque), ik, gains), &total);
  return total;
}

ScriptResult runScriptedLWallPush(ManipulationScene& env, double entry_deg, const IkOptions& ik, const PdGains& gains) {
  const SceneConfig& c = env.getConfig();
  const Vec3 g = env.getTask(env.task()).goal;
  ScriptResult total;
  for (int leg = 0; leg < 8 && !total.truncated; ++leg) {
    const Vec3 b = env.getBlockTransform().p();
    const double a = std::atan2(b[1] - g[1], b[0] - g[0]) * 180.0 / M_PI;
    const double diff = std::remainder(entry_deg - a, 360.0);  // (−180, 180]
    if (std::abs(diff) <= 20.0) break;                        // in the opening: push straight in
    // Along the ring, at most 45° per leg (a chord clear of the walls), toward the opening.
    const double next = (a + std::copysign(std::min(45.0, std::abs(diff)), diff)) * M_PI / 180.0;
    const Vec3 w(g[0] + c.ring_radius * std::cos(next), g[1] + c.ring_radius * std::sin(next), b[2]);
    const auto planar_distance = [&env, &w](const ScriptResult&) {
      const Vec3 p = env.getBlockTransform().p();
      return std::hypot(p[0] - w[0], p[1] - w[1]);
    };
    appendScriptResult(pushToward(env, w, 0.03, 2, ik, gains, planar_distance), &total);
  }
  if (!total.truncated) appendScriptResult(runScriptedPush(env, 5, ik, gains), &total);
  return total;
}

}  // namespace skillspace::dynamics

namespace skillspace::dynamics {

ScriptedEpisode runScriptedEpisode(ManipulationScene& env, int task, Rng& rng) {
  const int task_count = env.spec().task_count;
  if (task < 0 || task >= task_count)
    throw std::invalid_argument("runScriptedEpisode: task " + std::to_string(task) + " is outside [0, " +
                                std::to_string(task_count) + ") of task set \"" + env.getConfig().task_set + "\"");
  env.reset(task, rng);
  const std::string& scene = env.getTask(task).scene;
  ScriptResult r;
  if (scene == "push-to-goal" || scene == "table-push") {
    r = runScriptedPush(env);
  } else if (scene == "lift" || scene == "rail-lift") {
    r = runScript(env, makeLiftScript(env, 0.0));
  } else if (scene == "rail-push") {
    r = runScriptedRailPush(env);
  } else if (scene == "spring-to-goal" || scene == "wall-to-goal" || scene == "spring-wall" || scene == "l-wall") {
    r = runScript(env, makeCarryScript(env, 0.025, 0.0));
  } else {
    throw std::logic_error("runScriptedEpisode: no scripted solver for scene \"" + scene + "\"");
  }
  // Hold the last commanded pose until the horizon: τ = τ_g + M [K_p (q_d − q) − K_d q̇], same finger torque.
  if (r.last_observation.size() == 0) r.last_observation = env.observe();
  const std::array<double, kArmDofs> zero{};
  while (!r.truncated) recordStep(env, env.step(calcPdTorques(env, r.q_desired_end, zero, r.finger_torque_end)), &r);
  ScriptedEpisode episode;
  episode.episode_return = r.reward_sum;
  episode.steps = r.steps;
  episode.truncated_early = r.failed;
  episode.success = env.isSuccess(task, r.last_observation);
  return episode;
}

}  // namespace skillspace::dynamics

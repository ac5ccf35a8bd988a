// The manipulation scenes of section 6.2 (appendix A.7.1) from one parametrized builder: the Jaco-like
// arm (dynamics/arm.h), a block on a Free mobilizer, and per task a subset of: a spring and a tension-only
// string anchored at the block's start, finite walls, an L-shaped wall, a table, and a vertical rail
// (Constraint::PointOnLine + ConstantOrientation) released when the block reaches table height.
// Scenes (pre-training):  spring-to-goal, wall-to-goal, push-to-goal, lift, rail-lift, table-push
//        (transfer):      spring-wall, l-wall, rail-push
// Task sets (EnvSpec.task_count tasks; the task id selects the scene, all tasks share one system):
//   pretrain-spring-wall = {spring-to-goal, wall-to-goal}     → transfer spring-wall
//   pretrain-l-wall      = {push-to-goal, lift}               → transfer l-wall
//   pretrain-rail-push   = {rail-lift, table-push}            → transfer rail-push
//   any scene name       = that scene alone (T = 1)
//
// Observation (34, identical in every scene; indices are kObs* below):
//   [0,6) arm joint angles q1..q6 (rad)      [6,12) arm joint rates (rad/s)
//   [12,15) finger angles (rad)              [15,18) finger rates (rad/s)
//   [18,21) end-effector position p_GE (m)   [21,24) block position p_GK (m)
//   [24,28) block quaternion (w, x, y, z)    [28,31) block linear velocity v_GK (m/s)
//   [31,34) goal position (m)
// Action (9): joint torques (N m), arm joints then fingers, clipped to ±ArmConfig::torque_limits.
//
// Rewards, d = block-to-goal distance in the plane (3-D for table-push and rail-push), e = |p_GE − p_GK|,
// h = block height above its rest height, ρ = goal_radius:
//   goal-shaped (spring-to-goal, wall-to-goal, push-to-goal, table-push):
//        r = 1[d ≤ ρ] + 0.5 (1 − tanh(10 d)) + 0.1 (1 − tanh(10 e))
//   lift-shaped (lift, rail-lift):  r = min(h/h_lift, 1) + 1[h ≥ h_lift] + 0.1 (1 − tanh(10 e))
//   sparse (spring-wall, l-wall):   r = 1[d ≤ ρ]
//   rail-push (lightly shaped):     r = 1[d ≤ ρ] + 0.2 (1 − tanh(10 d)),  goal = the table-top centre
// Episodes never end early (terminal = false); the horizon or a numerical failure truncates them.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "dynamics/arm.h"
#include "dynamics/manipulation_contact.h"
#include "dynamics/simbody_environment.h"

namespace skillspace::dynamics {

constexpr int kObsSize = 34;
constexpr int kObsArmQ = 0, kObsArmU = 6, kObsFingerQ = 12, kObsFingerU = 15, kObsEndEffector = 18,
              kObsBlockPosition = 21, kObsBlockQuaternion = 24, kObsBlockVelocity = 28, kObsGoal = 31;

// The nine scene names, pre-training first.
const std::vector<std::string>& getSceneNames();
// The scenes of a task set, in task-id order (throws std::invalid_argument for an unknown name).
std::vector<std::string> getTaskSetScenes(const std::string& task_set);

struct SceneConfig {
  std::string task_set = "pretrain-spring-wall";
  double control_period = 0.05;   // s (20 Hz)
  int horizon = 200;              // control steps per episode
  Integrator integrator = Integrator::kSemiExplicitEuler;  // makeIntegrator (dynamics/simbody_environment.h)
  double accuracy = 1e-3;         // error-controlled integrators
  double physics_step = 0.001;    // s: the fixed step, or the maximum step (error-controlled)
  double gravity = 9.81;          // m/s²
  double gravity_tilt_deg = 0.0;  // tilts gravity about x: a floor tilted by this angle (creep validation)
  bool lossless = false;          // no damping, friction, contact or stop dissipation (validation)
  bool track_energy = false;      // integrate the dissipated power (a z state) for energy balances
  bool reset_in_place = true;     // semi-explicit Euler: reset rewrites the integrator's state (no initialize)
  double block_half = 0.025;      // m, half the cube's side
  double block_mass = 0.1;        // kg
  double centre_x = 0.5;          // m, the workspace centre (goal of push-to-goal and l-wall)
  double centre_y = 0.0;
  double goal_radius = 0.05;      // m, ρ
  double lift_height = 0.1;       // m, h_lift
  double spring_stiffness = 5.0;  // N/m, rest length 0, anchored at the block's start
  double string_stiffness = 20.0; // N/m, tension only
  double string_length = 0.15;    // m, slack below it
  double table_height = 0.1;      // m; the rail releases when the block's bottom reaches it
  double rail_x = 0.45;           // m, the rail beside the table
  double start_noise = 0.01;      // m, std of the block's start; the arm's joints get start_noise rad
  double ring_radius = 0.18;      // m, l-wall and push-to-goal spawn ring around the centre
  double table_spawn_half_width = 0.06;  // m, table-push: the block spawns in this square around the table-top
                                         // centre, outside the goal region (validate: goal_radius below it)
  ArmConfig arm;
  ContactConfig contact;

  template <class V>
  void visit(V& v) {
    v.field("task_set", task_set,
            {"pretrain-spring-wall", "pretrain-l-wall", "pretrain-rail-push", "spring-to-goal", "wall-to-goal",
             "push-to-goal", "lift", "rail-lift", "table-push", "spring-wall", "l-wall", "rail-push"});
    v.field("control_period", control_period, 1e-3, 1.0);
    v.field("horizon", horizon, 1, 100000);
    v.field("integrator", integrator);
    v.field("accuracy", accuracy, 1e-14, 1e-1);
    v.field("physics_step", physics_step, 1e-6, 1.0);
    v.field("gravity", gravity, 0.0, 100.0);
    v.field("gravity_tilt_deg", gravity_tilt_deg, -90.0, 90.0);
    v.field("lossless", lossless);
    v.field("track_energy", track_energy);
    v.field("reset_in_place", reset_in_place);
    v.field("block_half", block_half, 0.005, 0.1);
    v.field("block_mass", block_mass, 1e-3, 10.0);
    v.field("centre_x", centre_x, 0.2, 0.9);
    v.field("centre_y", centre_y, -0.5, 0.5);
    v.field("goal_radius", goal_radius, 1e-3, 0.5);
    v.field("lift_height", lift_height, 1e-3, 0.5);
    v.field("spring_stiffness", spring_stiffness, 0.0, 1e4);
    v.field("string_stiffness", string_stiffness, 0.0, 1e5);
    v.field("string_length", string_length, 0.0, 1.0);
    v.field("table_height", table_height, 0.01, 0.5);
    v.field("rail_x", rail_x, 0.2, 0.9);
    v.field("start_noise", start_noise, 0.0, 0.1);
    v.field("ring_radius", ring_radius, 0.0, 0.4);
    v.field("table_spawn_half_width", table_spawn_half_width, 0.005, 0.2);
    arm.visit(v);
    contact.visit(v);
  }
  void validate() const;
};

// What one task's scene contains (the builder's description; also used by the renderer).
// A task's reward (dynamics/README.md, "Observation, action, rewards"): goal-shaped, lift-shaped, sparse, rail-push.
enum class SceneReward { kGoalShaped, kLiftShaped, kSparse, kRailPush };
SKILLSPACE_CHOICES(SceneReward, {SceneReward::kGoalShaped, "goal-shaped"}, {SceneReward::kLiftShaped, "lift-shaped"},
                   {SceneReward::kSparse, "sparse"}, {SceneReward::kRailPush, "rail-push"})

struct SceneTask {
  std::string scene;
  SceneReward reward = SceneReward::kGoalShaped;
  std::vector<int> boxes;           // indices into ManipulationScene::getBoxes()
  bool spring = false, string = false, rail = false;
  SimTK::Vec3 start;                // block centre at rest (before noise)
  SimTK::Vec3 goal;                 // the observation's goal position
  SimTK::Vec3 anchor;               // spring/string anchor (the start), on the floor plane at block height
  bool ring_start = false;          // spawn on the ring around the centre instead of at `start`
  bool on_table = false;            // block spawned on the table top
};

// step() is SimbodyEnvironment's (dynamics/simbody_environment.h): torques clipped and counted, a
// Simbody exception (also from the rail's release) or a non-finite state truncates the episode and sets
// isFailed(); the next reset then runs a full Integrator::initialize.
class ManipulationScene final : public SimbodyEnvironment {
 public:
  explicit ManipulationScene(const SceneConfig& config);
  ~ManipulationScene() override;

  // Starts task `task` with noise: start_noise (rad) on the arm's joints and, on the block, start_noise (m),
  // a random angle on the spawn ring, or (table-push) a random place in the table's ±table_spawn_half_width
  // square outside the goal region, so that no episode starts solved (a rail's block: none).
  Eigen::VectorXd reset(int task, Rng& rng) override;
  std::unique_ptr<Environment> clone() const override;
  // Starts an episode with a given arm pose (u = 0) and block pose (at rest).
  Eigen::VectorXd resetTo(int task, const std::array<double, kArmDofs>& q, const SimTK::Transform& X_GK);
  const SceneConfig& getConfig() const;
  const SceneTask& getTask(int task) const;
  const std::vector<StaticBox>& getBoxes() const;
  const ArmModel& getArm() const;
  const SimTK::State& getState() const;       // the current state, realized to Velocity at least
  const SimTK::MultibodySystem& getSystem() const;
  const ManipulationContact& getContact() const;
  const SimTK::Integrator& getIntegrator() const;  // step counts for benchmarks
  Eigen::VectorXd observe() const;
  double calcReward(int task, const Eigen::VectorXd& observation) const;
  // The task is solved in this observation: the block inside the goal region (d ≤ ρ: spring-to-goal,
  // wall-to-goal, push-to-goal, table-push and the transfer tasks) or lifted to h ≥ h_lift (lift; rail-lift:
  // the release height). The studies judge an episode by its last observation.
  bool isSuccess(int task, const Eigen::VectorXd& observation) const;
  SimTK::Transform getBlockTransform() const;
  SimTK::Vec3 getEndEffectorPosition() const;
  bool isRailEngaged() const;
  // Kinetic + potential energy (gravity, spring, string, contact, stops) of the current state.
  double calcEnergy() const;
  // ∫ P_diss dt since the episode's start (track_energy only; 0 otherwise).
  double getDissipatedEnergy() const;
  // Joint torques that hold the arm still against gravity at the current q (the block excluded).
  std::array<double, kArmDofs> calcGravityCompensation() const;
  // End-effector position and hand rotation for joint angles q (a scratch state; no side effects).
  void calcForwardKinematics(const std::array<double, kArmDofs>& q, SimTK::Vec3* p_GE, SimTK::Rotation* R_GH) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace skillspace::dynamics

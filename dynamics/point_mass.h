// The didactic point-mass world of the paper's section 6.1 and appendix A.6: a force-controlled body in
// the plane, rewarded for being inside goal regions. Simbody model: one body on a Translation mobilizer
// (its z coordinate stays 0: nothing acts along z), a bounded 2-D force (Force::DiscreteForces), linear
// damping on x and y, and an optional soft arena wall (a stiff linear spring beyond |x|, |y| > arena).
// Dynamics: m dv/dt = F − c v (+ wall force).
//
// Accuracy (tests/point_mass_test.cpp): at integrator accuracy 1e-12 the trajectory is within 1e-9 m
// of the closed form after 100 control steps, and within 1e-8 of SUNDIALS CVODE; the production
// setting (RK-Merson, accuracy 1e-6, physics_step = control_period = 0.1 s) stays within 1e-5 m.
//
// Default layout (measured with `skillspace run pointmass-random --seeds 0-2 --set episodes=400`):
// goals 0.8 m from the start, radius 0.3 m; uniformly random forces end a step inside a given goal
// in about 4-5 % of episodes (17 % for "any of the four" in multigoal). reports/README.md has the table.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "dynamics/simbody_environment.h"

namespace skillspace::dynamics {

// The task sets of docs/DESIGN.md's studies. Directions index `directions_deg`.
//   multigoal       T = 1, reward inside any of the four goals
//   duplicate       T = 4, goals (0, 1, 0, 2): tasks 1 and 3 (1-based) are identical
//   two-goal        T = 2, goals right (0°) and left (180°)
//   four-directions T = 4, one goal per direction
//   diagonal        T = 1, one goal at `diagonal_deg` (between two learned directions)
//   sequence        T = 1, reach goal `sequence_first`, then goal `sequence_second`; the observation
//                   appends a "first goal reached" flag
// How the reward varies inside a goal region (PointMassConfig::goal_reward_profile).
enum class GoalRewardProfile { kFlat, kCone };
SKILLSPACE_CHOICES(GoalRewardProfile, {GoalRewardProfile::kFlat, "flat"}, {GoalRewardProfile::kCone, "cone"})
// The soft arena wall's shape (PointMassConfig::arena_shape).
enum class ArenaShape { kSquare, kCircle, kDiamond };
SKILLSPACE_CHOICES(ArenaShape, {ArenaShape::kSquare, "square"}, {ArenaShape::kCircle, "circle"},
                   {ArenaShape::kDiamond, "diamond"})
// The set of forces the actuator can apply (PointMassConfig::force_limit).
enum class ForceLimit { kBox, kDisk };
SKILLSPACE_CHOICES(ForceLimit, {ForceLimit::kBox, "box"}, {ForceLimit::kDisk, "disk"})

struct PointMassConfig {
  std::string task_set = "multigoal";
  double mass = 1.0;              // kg
  double damping = 1.0;           // N s/m, on x and y
  double force_bound = 1.0;       // N, each component clipped to [−bound, bound]
  // "box": the force is the clipped action, so a diagonal push is √2 times as strong as one along an axis;
  // "disk": the clipped action is then scaled down to |F| ≤ force_bound, the same bound in every direction
  // (counters().clipped_steps counts the per-component clipping only).
  ForceLimit force_limit = ForceLimit::kBox;
  double control_period = 0.1;    // s per step
  int horizon = 50;               // steps per episode
  Integrator integrator = Integrator::kRkMerson;  // makeIntegrator (dynamics/simbody_environment.h)
  double accuracy = 1e-6;         // relative accuracy of the error-controlled integrator
  double physics_step = 0.1;      // s: maximum (rk-merson) or fixed (semi-explicit-euler) step
  double goal_distance = 0.8;     // m from the start to each goal centre
  double goal_radius = 0.3;       // m
  std::vector<double> directions_deg = {0.0, 90.0, 180.0, 270.0};
  double diagonal_deg = 45.0;
  int sequence_first = 0;         // index into directions_deg
  int sequence_second = 1;
  double sequence_first_reward = 1.0;  // paid once, on first entering the first goal
  double goal_reward = 1.0;       // per step inside a rewarding goal region
  // How the reward varies inside a goal region (d = distance to the goal's centre, ρ = goal_radius):
  //   "flat": goal_reward for d ≤ ρ;   "cone": goal_reward (1 − d/ρ) for d ≤ ρ, highest at the centre.
  // Outside every rewarding goal the reward is 0 either way (the paper's Fig. 2 and 5 draw reward contours
  // inside the goal regions and none outside).
  GoalRewardProfile goal_reward_profile = GoalRewardProfile::kFlat;
  // The soft wall: "square" pushes back on each axis beyond |x|, |y| > arena_half_width; "circle" pushes back
  // radially beyond |p| > arena_half_width (the circle's radius), so no direction has a corner to go to;
  // "diamond" pushes back beyond |x| + |y| > arena_half_width, the square turned by 45°, whose corners lie on the
  // axes at arena_half_width (where the four directions' goals are).
  ArenaShape arena_shape = ArenaShape::kSquare;
  double arena_half_width = 1.5;  // m; the soft wall acts beyond it
  double wall_stiffness = 100.0;  // N/m; 0 disables the wall
  double start_noise = 0.01;      // m, std of the start position

  template <class V>
  void visit(V& v) {
    v.field("task_set", task_set,
            {"multigoal", "duplicate", "two-goal", "four-directions", "diagonal", "sequence"});
    v.field("mass", mass, 1e-3, 1e3);
    v.field("damping", damping, 0.0, 1e3);
    v.field("force_bound", force_bound, 1e-6, 1e3);
    v.field("force_limit", force_limit);
    v.field("control_period", control_period, 1e-4, 10.0);
    v.field("horizon", horizon, 1, 100000);
    v.field("integrator", integrator);
    v.field("accuracy", accuracy, 1e-14, 1e-1);
    v.field("physics_step", physics_step, 1e-6, 10.0);
    v.field("goal_distance", goal_distance, 0.0, 1e3);
    v.field("goal_radius", goal_radius, 1e-6, 1e3);
    v.field("directions_deg", directions_deg, -360.0, 360.0);
    v.field("diagonal_deg", diagonal_deg, -360.0, 360.0);
    v.field("sequence_first", sequence_first, 0, 63);
    v.field("sequence_second", sequence_second, 0, 63);
    v.field("sequence_first_reward", sequence_first_reward, -1e6, 1e6);
    v.field("goal_reward", goal_reward, -1e6, 1e6);
    v.field("goal_reward_profile", goal_reward_profile);
    v.field("arena_shape", arena_shape);
    v.field("arena_half_width", arena_half_width, 1e-3, 1e6);
    v.field("wall_stiffness", wall_stiffness, 0.0, 1e9);
    v.field("start_noise", start_noise, 0.0, 10.0);
  }
  // Cross-field checks; throws std::invalid_argument naming the key.
  void validate() const;
};

struct Goal {
  double x = 0, y = 0;
};

// The goals of a task set, and which of them pay reward for each task.
struct TaskLayout {
  std::vector<Goal> goals;                 // every goal region drawn in figures
  std::vector<std::vector<int>> rewarding; // rewarding[t]: indices into goals paying reward in task t
  bool sequence = false;                   // the sequence task: first rewarding[0][0], then [0][1]
};
TaskLayout makeTaskLayout(const PointMassConfig& config);

// step() is SimbodyEnvironment's (dynamics/simbody_environment.h): forces clipped to ±force_bound and
// counted, a Simbody exception or a non-finite state truncates the episode and sets isFailed().
class PointMass final : public SimbodyEnvironment {
 public:
  explicit PointMass(const PointMassConfig& config);
  ~PointMass() override;

  // Starts at rest near the origin (start_noise).
  Eigen::VectorXd reset(int task, Rng& rng) override;
  std::unique_ptr<Environment> clone() const override;
  // Starts an episode at a given position and velocity (tests and scripted rollouts).
  Eigen::VectorXd resetTo(int task, const Eigen::Vector2d& p, const Eigen::Vector2d& v);
  Eigen::Vector2d getPosition() const;
  Eigen::Vector2d getVelocity() const;
  double getTime() const;
  const PointMassConfig& getConfig() const;
  const TaskLayout& getLayout() const;
  // The reward function r_t(s) for a position (and the sequence flag), without stepping.
  double calcReward(int task, const Eigen::Vector2d& p, bool first_reached) const;
  // calcReward at next_observation's position, for every task set but sequence (whose once-paid bonus for the
  // first goal depends on the episode, not on the observation): false there, and for a task out of range.
  bool taskReward(int task, const Eigen::Ref<const Eigen::VectorXd>& next_observation, double& reward) const override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace skillspace::dynamics

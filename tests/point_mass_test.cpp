// The Simbody point mass against the closed-form solution of m dv/dt = F − c v and against a SUNDIALS
// CVODE integration of the same ODE; rewards and task sets.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <utility>
#include <vector>

#include "dynamics/point_mass.h"

using skillspace::Rng;
using skillspace::dynamics::GoalRewardProfile;
using skillspace::dynamics::PointMass;
using skillspace::dynamics::PointMassConfig;
using skillspace::dynamics::StepResult;

namespace {

// Closed form over one control period with constant force F:
//   v(t) = F/c + (v0 − F/c) e^{−ct/m},  x(t) = x0 + (F/c) t + (v0 − F/c)(m/c)(1 − e^{−ct/m}).
void closedFormStep(double m, double c, double F, double dt, double& x, double& v) {
  const double vinf = F / c, e = std::exp(-c * dt / m);
  x = x + vinf * dt + (v - vinf) * (m / c) * (1 - e);
  v = vinf + (v - vinf) * e;
}

// Piecewise-constant forces for 100 steps, deterministic and inside the bound.
Eigen::Vector2d forceAt(int k) { return {0.9 * std::sin(0.37 * k), 0.8 * std::cos(0.23 * k + 1.0)}; }

PointMassConfig freeConfig() {
  PointMassConfig c;
  c.task_set = "four-directions";
  c.mass = 1.7;
  c.damping = 0.6;
  c.wall_stiffness = 0;  // no wall: the ODE is linear
  c.horizon = 1000;
  return c;
}

double maxErrorAgainstClosedForm(const PointMassConfig& c, int steps) {
  PointMass env(c);
  env.resetTo(0, {0.1, -0.2}, {0.3, 0.05});
  double x[2] = {0.1, -0.2}, v[2] = {0.3, 0.05}, err = 0;
  for (int k = 0; k < steps; ++k) {
    const Eigen::Vector2d f = forceAt(k);
    env.step(f);
    for (int i = 0; i < 2; ++i) closedFormStep(c.mass, c.damping, f[i], c.control_period, x[i], v[i]);
    err = std::max(err, std::hypot(env.getPosition()[0] - x[0], env.getPosition()[1] - x[1]));
  }
  return err;
}

// The mass coasting from `start` at `velocity` without damping or actions for `steps` control periods: the
// largest distance from the origin it reaches, and its velocity at the end.
struct Coast {
  double max_radius = 0;
  Eigen::Vector2d final_velocity;
};
Coast coast(const PointMassConfig& c, const Eigen::Vector2d& start, const Eigen::Vector2d& velocity, int steps) {
  PointMass env(c);
  env.resetTo(0, start, velocity);
  Coast out;
  for (int k = 0; k < steps; ++k) {
    const auto o = env.step(Eigen::Vector2d::Zero()).observation;
    out.max_radius = std::max(out.max_radius, std::hypot(o[0], o[1]));
  }
  out.final_velocity = env.getVelocity();
  return out;
}

}  // namespace

TEST(PointMass, MatchesClosedFormWithinOneNanometreAtTightAccuracy) {
  PointMassConfig c = freeConfig();
  c.accuracy = 1e-12;
  c.physics_step = 0.01;
  EXPECT_LE(maxErrorAgainstClosedForm(c, 100), 1e-9);
}

TEST(PointMass, ProductionIntegratorStaysWithinItsDocumentedBound) {
  // point_mass.h documents it: the default (RK-Merson, accuracy 1e-6, step = control period) stays within
  // 1e-5 m of the closed form over 100 control steps.
  PointMassConfig c = freeConfig();
  const PointMassConfig defaults;
  c.accuracy = defaults.accuracy;
  c.physics_step = defaults.physics_step;
  EXPECT_LE(maxErrorAgainstClosedForm(c, 100), 1e-5);
}

// Every integrator env.integrator names (dynamics/simbody_environment.h) follows the closed form: the
// error-controlled ones at accuracy 1e-8, semi-explicit Euler (first order) with 1 ms steps.
TEST(PointMass, EveryIntegratorFollowsTheClosedForm) {
  using skillspace::dynamics::Integrator;
  for (const auto& [integrator, bound] : {std::pair{Integrator::kRkMerson, 1e-6}, std::pair{Integrator::kRk3, 1e-6},
                                          std::pair{Integrator::kCpodes, 1e-5},
                                          std::pair{Integrator::kSemiExplicitEuler, 5e-3}}) {
    PointMassConfig c = freeConfig();
    c.integrator = integrator;
    c.accuracy = 1e-8;
    c.physics_step = integrator == Integrator::kSemiExplicitEuler ? 1e-3 : 0.01;
    EXPECT_LE(maxErrorAgainstClosedForm(c, 100), bound) << skillspace::toString(integrator);
  }
}

TEST(PointMass, MatchesSundialsCvodeOnTheSameOde) {
  // CVODE runs in its own process (tests/tools/cvode_point_mass.cpp says why).
  PointMassConfig c = freeConfig();
  c.accuracy = 1e-12;
  c.physics_step = 0.01;
  PointMass env(c);
  env.resetTo(0, {0.1, -0.2}, {0.3, 0.05});
  const int steps = 100;
  const std::string input = ::testing::TempDir() + "cvode_input.txt";
  {
    std::ofstream in(input);
    in.precision(17);
    in << c.mass << " " << c.damping << " " << c.control_period << " " << steps << " 0.1 -0.2 0.3 0.05\n";
    for (int k = 0; k < steps; ++k) in << forceAt(k)[0] << " " << forceAt(k)[1] << "\n";
  }
  FILE* p = popen((std::string(SKILLSPACE_CVODE_REFERENCE) + " < " + input).c_str(), "r");
  ASSERT_NE(p, nullptr);
  double err = 0;
  int lines = 0;
  for (int k = 0; k < steps; ++k) {
    double s[4];
    if (std::fscanf(p, "%lf %lf %lf %lf", &s[0], &s[1], &s[2], &s[3]) != 4) break;
    ++lines;
    env.step(forceAt(k));
    err = std::max(err, std::hypot(env.getPosition()[0] - s[0], env.getPosition()[1] - s[1]));
    err = std::max(err, std::hypot(env.getVelocity()[0] - s[2], env.getVelocity()[1] - s[3]));
  }
  ASSERT_EQ(pclose(p), 0);
  ASSERT_EQ(lines, steps);
  EXPECT_LE(err, 1e-8);
}

TEST(PointMass, SpecDescribesEachTaskSet) {
  struct Expect { const char* set; int tasks, obs; };
  for (const Expect e : {Expect{"multigoal", 1, 4}, Expect{"duplicate", 4, 4}, Expect{"two-goal", 2, 4},
                         Expect{"four-directions", 4, 4}, Expect{"diagonal", 1, 4}, Expect{"sequence", 1, 5}}) {
    PointMassConfig c;
    c.task_set = e.set;
    PointMass env(c);
    EXPECT_EQ(env.spec().task_count, e.tasks) << e.set;
    EXPECT_EQ(env.spec().observation_size, e.obs) << e.set;
    EXPECT_EQ(env.spec().action_size, 2);
    EXPECT_EQ(env.spec().action_high[0], c.force_bound);
    EXPECT_EQ(env.spec().horizon, c.horizon);
  }
}

TEST(PointMass, RewardIsPaidOnlyInsideTheTasksGoal) {
  PointMassConfig c;
  c.task_set = "duplicate";
  PointMass env(c);
  const double d = c.goal_distance;
  const Eigen::Vector2d right(d, 0), up(0, d), left(-d, 0), origin(0, 0);
  // Tasks 0 and 2 share the right goal; task 1 is up, task 3 left.
  EXPECT_EQ(env.calcReward(0, right, false), 1.0);
  EXPECT_EQ(env.calcReward(2, right, false), 1.0);
  EXPECT_EQ(env.calcReward(1, right, false), 0.0);
  EXPECT_EQ(env.calcReward(1, up, false), 1.0);
  EXPECT_EQ(env.calcReward(3, left, false), 1.0);
  EXPECT_EQ(env.calcReward(3, up, false), 0.0);
  for (int t = 0; t < 4; ++t) EXPECT_EQ(env.calcReward(t, origin, false), 0.0);
  // Just inside and just outside the radius.
  EXPECT_EQ(env.calcReward(0, {d + 0.99 * c.goal_radius, 0}, false), 1.0);
  EXPECT_EQ(env.calcReward(0, {d + 1.01 * c.goal_radius, 0}, false), 0.0);
}

TEST(PointMass, MultigoalRewardsAllFourGoals) {
  PointMassConfig c;
  PointMass env(c);
  const double d = c.goal_distance;
  for (const Eigen::Vector2d p : {Eigen::Vector2d(d, 0), Eigen::Vector2d(0, d), Eigen::Vector2d(-d, 0), Eigen::Vector2d(0, -d)})
    EXPECT_EQ(env.calcReward(0, p, false), 1.0);
  EXPECT_EQ(env.calcReward(0, {d, d}, false), 0.0);
}

// goal_reward_profile = "cone": goal_reward (1 − d/ρ) inside a goal, 0 outside; the step pays the same.
TEST(PointMass, ConeRewardFallsLinearlyFromTheGoalCentreToItsEdge) {
  PointMassConfig c;
  c.goal_reward_profile = GoalRewardProfile::kCone;
  c.goal_reward = 2.0;
  PointMass env(c);
  const double d = c.goal_distance, rho = c.goal_radius;
  for (const Eigen::Vector2d g : {Eigen::Vector2d(d, 0), Eigen::Vector2d(0, d), Eigen::Vector2d(-d, 0), Eigen::Vector2d(0, -d)}) {
    EXPECT_DOUBLE_EQ(env.calcReward(0, g, false), 2.0);
    for (double f : {0.25, 0.5, 0.9}) {
      const Eigen::Vector2d off = g + f * rho * Eigen::Vector2d(0.6, -0.8);
      EXPECT_NEAR(env.calcReward(0, off, false), 2.0 * (1.0 - f), 1e-12) << "at " << f << " of the radius";
    }
    EXPECT_EQ(env.calcReward(0, g + 1.01 * rho * Eigen::Vector2d(1, 0), false), 0.0);
  }
  EXPECT_EQ(env.calcReward(0, {0, 0}, false), 0.0);
  // The step's reward is the cone's at the new position.
  env.resetTo(0, {d + 0.5 * rho, 0}, {0, 0});
  const auto r = env.step(Eigen::Vector2d::Zero());
  EXPECT_NEAR(r.reward, env.calcReward(0, r.observation.head<2>(), false), 1e-12);
  EXPECT_GT(r.reward, 0.0);
  EXPECT_LT(r.reward, 2.0);
  // The sequence task's second goal pays the cone too.
  PointMassConfig sc = c;
  sc.task_set = "sequence";
  PointMass seq(sc);
  EXPECT_NEAR(seq.calcReward(0, {0.5 * rho, d}, true), 2.0 * 0.5, 1e-12);
  // The flat profile (the default) pays goal_reward anywhere inside.
  c.goal_reward_profile = GoalRewardProfile::kFlat;
  PointMass flat(c);
  EXPECT_EQ(flat.calcReward(0, {d + 0.9 * rho, 0}, false), 2.0);
}

// taskReward (the replay's relabelling, replay.relabel_fraction) pays each task what a step of that task ending at
// the same observation pays: two environments driven by the same forces, one per task, give the same positions.
TEST(PointMass, TaskRewardIsWhatEachTasksStepPaysAtTheSameObservation) {
  PointMassConfig c;
  c.task_set = "duplicate";
  PointMass a(c), b(c);
  const double d = c.goal_distance;
  int paid[4] = {0, 0, 0, 0};
  // straight lines through the right goal (tasks 0 and 2), the up goal (task 1) and the left goal (task 3)
  const std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> lines = {
      {{0, 0}, {2, 0}}, {{-0.6, d}, {2, 0}}, {{-d, -0.6}, {0, 2}}};
  for (const auto& [start, force] : lines) {
    for (int other = 0; other < 4; ++other) {
      a.resetTo(0, start, {0, 0});
      b.resetTo(other, start, {0, 0});
      for (int k = 0; k < 40; ++k) {
        const auto ra = a.step(force), rb = b.step(force);
        ASSERT_TRUE((ra.observation.array() == rb.observation.array()).all());
        double r = -1;
        ASSERT_TRUE(a.taskReward(other, ra.observation, r));
        EXPECT_EQ(r, rb.reward) << "task " << other << " step " << k;
        ASSERT_TRUE(a.taskReward(0, ra.observation, r));
        EXPECT_EQ(r, ra.reward);
        paid[other] += rb.reward > 0;
      }
    }
  }
  EXPECT_GT(paid[0], 0);
  EXPECT_GT(paid[1], 0);
  EXPECT_GT(paid[3], 0);
  EXPECT_EQ(paid[0], paid[2]);  // tasks 0 and 2 are one task
  double r = 7;
  EXPECT_FALSE(a.taskReward(4, Eigen::VectorXd::Zero(4), r));   // no task 4
  EXPECT_FALSE(a.taskReward(0, Eigen::VectorXd::Zero(3), r));   // not an observation
  PointMassConfig sc = c;
  sc.task_set = "sequence";
  EXPECT_FALSE(PointMass(sc).taskReward(0, Eigen::VectorXd::Zero(5), r));  // its bonus depends on the episode
  EXPECT_EQ(r, 7);
}

TEST(PointMass, SequencePaysTheSecondGoalOnlyAfterTheFirst) {
  PointMassConfig c;
  c.task_set = "sequence";
  c.damping = 0;
  c.wall_stiffness = 0;
  PointMass env(c);
  const double d = c.goal_distance;
  // Start inside the second goal (up) at rest: no reward, the flag stays 0.
  env.resetTo(0, {0, d}, {0, 0});
  auto r = env.step(Eigen::Vector2d::Zero());
  EXPECT_EQ(r.reward, 0.0);
  EXPECT_EQ(r.observation[4], 0.0);
  // Start inside the first goal (right): the one-off first reward, the flag becomes 1.
  env.resetTo(0, {d, 0}, {0, 0});
  r = env.step(Eigen::Vector2d::Zero());
  EXPECT_EQ(r.reward, c.sequence_first_reward);
  EXPECT_EQ(r.observation[4], 1.0);
  r = env.step(Eigen::Vector2d::Zero());
  EXPECT_EQ(r.reward, 0.0);  // paid once
  EXPECT_EQ(env.calcReward(0, {0, d}, true), c.goal_reward);
  EXPECT_EQ(env.calcReward(0, {0, d}, false), 0.0);
}

TEST(PointMass, EpisodeTruncatesAtTheHorizon) {
  PointMassConfig c;
  c.horizon = 7;
  PointMass env(c);
  Rng rng(3);
  env.reset(0, rng);
  for (int k = 1; k <= 7; ++k) {
    const auto r = env.step(Eigen::Vector2d(0.1, 0.1));
    EXPECT_EQ(r.truncated, k == 7);
    EXPECT_FALSE(r.terminal);
    if (k == 7) EXPECT_EQ(r.truncation_reason, "horizon");
  }
}

TEST(PointMass, OutOfBoundActionsAreClippedAndCounted) {
  PointMassConfig c = freeConfig();
  c.damping = 0;
  c.accuracy = 1e-12;
  c.physics_step = 0.01;
  PointMass env(c);
  env.resetTo(0, {0, 0}, {0, 0});
  env.step(Eigen::Vector2d(50.0, std::nan("")));  // clipped to (bound, 0)
  EXPECT_EQ(env.counters().clipped_steps, 1);
  // x = F t² / (2 m) with F = the bound.
  EXPECT_NEAR(env.getPosition()[0], c.force_bound * 0.01 / (2 * c.mass), 1e-10);
  EXPECT_NEAR(env.getPosition()[1], 0.0, 1e-12);
  env.step(Eigen::Vector2d(0.5, 0.5));
  EXPECT_EQ(env.counters().clipped_steps, 1);
}

// env.force_limit = "disk": a force beyond |F| = bound is scaled back onto the circle, along its own direction;
// one inside it, or the same action under "box", is applied as it is. One undamped step from rest:
// x = F t² / (2 m) per component.
TEST(PointMass, DiskForceLimitBoundsTheForceInEveryDirection) {
  PointMassConfig c = freeConfig();
  c.damping = 0;
  c.accuracy = 1e-12;
  c.physics_step = 0.01;
  const double t = c.control_period, per_newton = t * t / (2 * c.mass);
  const auto endpoint = [&](skillspace::dynamics::ForceLimit limit, const Eigen::Vector2d& action) {
    PointMassConfig cc = c;
    cc.force_limit = limit;
    PointMass env(cc);
    env.resetTo(0, {0, 0}, {0, 0});
    env.step(action);
    return Eigen::Vector2d(env.getPosition()[0], env.getPosition()[1]);
  };
  using skillspace::dynamics::ForceLimit;
  const Eigen::Vector2d diagonal(1.0, 1.0), slanted(3.0, -0.5), inside(0.6, 0.6), axis(1.0, 0.0);
  // Box: the diagonal push is (1, 1) N, √2 N in all.
  EXPECT_NEAR(endpoint(ForceLimit::kBox, diagonal)[0], per_newton, 1e-10);
  // Disk: (1, 1)/√2 N; (3, −0.5) is clipped to the box's (1, −0.5) first, then scaled to norm 1.
  const Eigen::Vector2d d = endpoint(ForceLimit::kDisk, diagonal);
  EXPECT_NEAR(d[0], per_newton / std::sqrt(2.0), 1e-10);
  EXPECT_NEAR(d[1], per_newton / std::sqrt(2.0), 1e-10);
  const Eigen::Vector2d s = endpoint(ForceLimit::kDisk, slanted);
  const double n = std::hypot(1.0, 0.5);
  EXPECT_NEAR(s[0], per_newton / n, 1e-10);
  EXPECT_NEAR(s[1], -0.5 * per_newton / n, 1e-10);
  for (const Eigen::Vector2d& a : {inside, axis}) {
    const Eigen::Vector2d disk = endpoint(ForceLimit::kDisk, a), box = endpoint(ForceLimit::kBox, a);
    EXPECT_NEAR(disk[0], a[0] * per_newton, 1e-10);
    EXPECT_NEAR(disk[1], a[1] * per_newton, 1e-10);
    EXPECT_EQ(disk, box);
  }
}

TEST(PointMass, ArenaWallPushesBack) {
  PointMassConfig c;
  c.damping = 0;
  c.horizon = 100;
  PointMass env(c);
  env.resetTo(0, {c.arena_half_width - 0.01, 0}, {1.0, 0});
  double max_x = 0;
  for (int k = 0; k < 30; ++k) max_x = std::max(max_x, env.step(Eigen::Vector2d::Zero()).observation[0]);
  // Energy: ½ m v² = ½ k p² → penetration p = v √(m/k).
  EXPECT_NEAR(max_x, c.arena_half_width + 1.0 * std::sqrt(c.mass / c.wall_stiffness), 0.02);
  EXPECT_LT(env.getVelocity()[0], 0.0);
}

// The circular wall acts radially: moving out along the diagonal at 1 m/s, the mass stops at the radius plus
// v √(m/k) (as on an axis) and comes back along the diagonal. The square wall of the same half width leaves this
// path alone until |x| = |y| = w, so the same start passes r = 1.2 w. One second (10 steps) is enough to come
// back from the wall and too short to cross the arena.
TEST(PointMass, CircularArenaWallPushesBackRadially) {
  PointMassConfig c;
  c.damping = 0;
  c.horizon = 100;
  c.arena_shape = skillspace::dynamics::ArenaShape::kCircle;
  const double w = c.arena_half_width, d = 1.0 / std::sqrt(2.0);
  const Eigen::Vector2d start = (w - 0.01) * Eigen::Vector2d(d, d), out(d, d);
  const Coast circle = coast(c, start, out, 10);
  EXPECT_NEAR(circle.max_radius, w + std::sqrt(c.mass / c.wall_stiffness), 0.02);
  EXPECT_LT(circle.final_velocity[0], 0.0);
  EXPECT_NEAR(circle.final_velocity[0], circle.final_velocity[1], 1e-9);  // radial: it stays on the diagonal
  c.arena_shape = skillspace::dynamics::ArenaShape::kSquare;
  EXPECT_GT(coast(c, start, out, 10).max_radius, 1.2 * w);
}

// The diamond wall |x| + |y| = w: moving out along the diagonal at 1 m/s, the mass meets the edge head-on at
// radius w/√2 and stops v √(m/k) beyond it; moving out along an axis it meets the corner at w, where the wall's
// stiffness along the axis is k/2 (two edges at 45°), so it stops v √(2m/k) beyond it, and on the axis. One
// second (10 steps) is enough to come back from the wall and too short to cross the 2.1 m to the far edge.
TEST(PointMass, DiamondArenaWallHasItsCornersOnTheAxes) {
  PointMassConfig c;
  c.damping = 0;
  c.horizon = 100;
  c.arena_shape = skillspace::dynamics::ArenaShape::kDiamond;
  const double w = c.arena_half_width, d = 1.0 / std::sqrt(2.0), r0 = w * d - 0.01;
  const Coast diagonal = coast(c, r0 * Eigen::Vector2d(d, d), {d, d}, 10);
  EXPECT_NEAR(diagonal.max_radius, w * d + std::sqrt(c.mass / c.wall_stiffness), 0.02);
  EXPECT_LT(diagonal.final_velocity[0], 0.0);
  EXPECT_NEAR(diagonal.final_velocity[0], diagonal.final_velocity[1], 1e-9);
  const Coast axis = coast(c, {w - 0.01, 0}, {1, 0}, 10);
  EXPECT_NEAR(axis.max_radius, w + std::sqrt(2 * c.mass / c.wall_stiffness), 0.02);
  EXPECT_LT(axis.final_velocity[0], 0.0);
  EXPECT_EQ(axis.final_velocity[1], 0.0);
}

// A blow-up: the arena wall at 1e9 N/m under fixed 0.1 s steps of semi-explicit Euler (h² k/m = 1e7, far
// beyond the explicit stability limit 4) multiplies the penetration by ~1e7 a step until it overflows. The
// step that sees the non-finite state truncates the episode, counts it once and marks it failed; the
// failed episode stays truncated without integrating the state again, and the next reset clears it.
TEST(PointMass, NonFiniteStateTruncatesTheEpisodeAndFailsItUntilTheNextReset) {
  PointMassConfig c;
  c.integrator = skillspace::dynamics::Integrator::kSemiExplicitEuler, c.wall_stiffness = 1e9, c.horizon = 1000;
  PointMass env(c);
  env.resetTo(0, {c.arena_half_width + 0.5, 0}, {0, 0});  // 0.5 m into the wall
  StepResult r;
  int steps = 0;
  while (!r.truncated && steps < c.horizon) {
    r = env.step(Eigen::Vector2d::Zero());
    ++steps;
  }
  ASSERT_TRUE(r.truncated);
  // The diverging state passes ±kMaxAbsObservation before it overflows (dynamics/simbody_environment.h)
  EXPECT_EQ(r.truncation_reason, "state-out-of-bounds");
  EXPECT_LT(steps, 100);
  EXPECT_TRUE(env.isFailed());
  EXPECT_TRUE(r.observation.isZero());
  EXPECT_EQ(env.counters().non_finite_states, 1);
  EXPECT_EQ(env.counters().simulation_errors, 0);
  EXPECT_EQ(env.counters().steps, steps);

  const StepResult again = env.step(Eigen::Vector2d::Zero());
  EXPECT_TRUE(again.truncated);
  EXPECT_EQ(again.truncation_reason, "simulation-error");
  EXPECT_TRUE(again.observation.isZero());
  EXPECT_EQ(env.counters().steps, steps);  // not integrated, not counted again
  EXPECT_EQ(env.counters().non_finite_states, 1);

  Rng rng(1);
  env.reset(0, rng);
  EXPECT_FALSE(env.isFailed());
  const StepResult next = env.step(Eigen::Vector2d(0.5, 0.5));
  EXPECT_FALSE(next.truncated);
  EXPECT_TRUE(next.observation.allFinite());
  EXPECT_EQ(env.counters().non_finite_states, 1);
}

TEST(PointMass, ResetIsReproducibleForTheSameSeed) {
  PointMass a{PointMassConfig{}}, b{PointMassConfig{}};
  Rng r1(42), r2(42);
  EXPECT_EQ(a.reset(0, r1), b.reset(0, r2));
  EXPECT_EQ(a.step(Eigen::Vector2d(0.3, -0.2)).observation, b.step(Eigen::Vector2d(0.3, -0.2)).observation);
}

TEST(PointMassConfig, ValidateNamesTheBadKey) {
  PointMassConfig c;
  c.task_set = "sequence";
  c.sequence_first = 7;
  try {
    c.validate();
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("sequence_first"), std::string::npos) << e.what();
  }
}

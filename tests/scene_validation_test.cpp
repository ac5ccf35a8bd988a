// Validation of the manipulation scenes: energy, spring, string, rail, creep, grasp, observation
// layout, robustness. E_ref = total mass × g × reach + the largest kinetic energy of the run.
#include <gtest/gtest.h>

#include <cmath>

#include "dynamics/bench_dynamics.h"
#include "dynamics/scene.h"

namespace skillspace::dynamics {
namespace {

// An arm pose that keeps the hand well away from the block at (0.5, ±0.12) and the floor.
std::array<double, kArmDofs> getFarPose() { return {2.5, 0.3, 0.6, 0.0, 0.5, 0.0, 0.3, 0.3, 0.3}; }

double calcKinetic(const ManipulationScene& env) {
  const SimTK::State& s = env.getState();
  env.getSystem().realize(s, SimTK::Stage::Velocity);
  return env.getSystem().calcKineticEnergy(s);
}

double calcEnergyRef(const ManipulationScene& env, double max_ke) {
  const auto& c = env.getConfig();
  return (env.getArm().total_mass + c.block_mass) * c.gravity * env.getArm().reach + max_ke;
}

TEST(SceneObservation, IndicesMatchTheDocumentedLayout) {
  SceneConfig c;
  c.task_set = "push-to-goal";
  ManipulationScene env(c);
  const auto q = getFarPose();
  const SimTK::Transform X_GK(SimTK::Vec3(0.4, 0.1, 0.025));
  const Eigen::VectorXd o = env.resetTo(0, q, X_GK);
  ASSERT_EQ(o.size(), kObsSize);
  for (int j = 0; j < kArmJoints; ++j) EXPECT_DOUBLE_EQ(o[kObsArmQ + j], q[j]);
  for (int j = 0; j < kFingerJoints; ++j) EXPECT_DOUBLE_EQ(o[kObsFingerQ + j], q[kArmJoints + j]);
  for (int j = 0; j < 6; ++j) EXPECT_NEAR(o[kObsArmU + j], 0.0, 1e-9);
  const SimTK::Vec3 p_GE = env.getEndEffectorPosition();
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(o[kObsEndEffector + i], p_GE[i], 1e-12);
    EXPECT_NEAR(o[kObsBlockPosition + i], X_GK.p()[i], 1e-9);
    EXPECT_NEAR(o[kObsBlockVelocity + i], 0.0, 1e-9);
    EXPECT_NEAR(o[kObsGoal + i], env.getTask(0).goal[i], 1e-12);
  }
  EXPECT_NEAR(o[kObsBlockQuaternion], 1.0, 1e-12);  // w first
  EXPECT_EQ(env.spec().action_size, kArmDofs);
  EXPECT_EQ(kObsGoal + 3, kObsSize);
}

TEST(SceneSuccess, GoalTasksNeedTheBlockInsideTheGoalAndLiftTasksItsHeight) {
  SceneConfig c;
  c.task_set = "pretrain-l-wall";  // push-to-goal (goal-shaped), lift (lift-shaped)
  ManipulationScene env(c);
  const double rest = c.block_half;
  const SimTK::Vec3 goal = env.getTask(0).goal;
  Eigen::VectorXd o = env.resetTo(0, getFarPose(), SimTK::Transform(SimTK::Vec3(goal[0], goal[1], rest)));
  const auto at = [&](const Eigen::Vector3d& p) {
    Eigen::VectorXd x = o;
    x.segment<3>(kObsBlockPosition) = p;
    return x;
  };
  const Eigen::Vector3d g(goal[0], goal[1], rest);
  EXPECT_TRUE(env.isSuccess(0, at(g + Eigen::Vector3d(0.99 * c.goal_radius, 0, 0))));
  EXPECT_FALSE(env.isSuccess(0, at(g + Eigen::Vector3d(1.01 * c.goal_radius, 0, 0))));
  // push-to-goal measures in the plane: a block above the goal is inside it
  EXPECT_TRUE(env.isSuccess(0, at(g + Eigen::Vector3d(0, 0, 0.3))));
  // success agrees with the reward's indicator (the 1[d ≤ ρ] term is the jump at ρ)
  const double inside = env.calcReward(0, at(g + Eigen::Vector3d(0.999 * c.goal_radius, 0, 0)));
  const double outside = env.calcReward(0, at(g + Eigen::Vector3d(1.001 * c.goal_radius, 0, 0)));
  EXPECT_GT(inside - outside, 0.9);

  o = env.resetTo(1, getFarPose(), SimTK::Transform(SimTK::Vec3(0.5, 0.0, rest)));
  const Eigen::Vector3d floor(0.5, 0.0, rest);
  EXPECT_FALSE(env.isSuccess(1, at(floor)));
  EXPECT_FALSE(env.isSuccess(1, at(floor + Eigen::Vector3d(0, 0, 0.99 * c.lift_height))));
  EXPECT_TRUE(env.isSuccess(1, at(floor + Eigen::Vector3d(0, 0, 1.01 * c.lift_height))));
}

TEST(SceneTaskSets, PreTrainingPairsAndTransferScenesHaveTheRightTaskCounts) {
  EXPECT_EQ(getTaskSetScenes("pretrain-spring-wall"), (std::vector<std::string>{"spring-to-goal", "wall-to-goal"}));
  EXPECT_EQ(getTaskSetScenes("pretrain-l-wall"), (std::vector<std::string>{"push-to-goal", "lift"}));
  EXPECT_EQ(getTaskSetScenes("pretrain-rail-push"), (std::vector<std::string>{"rail-lift", "table-push"}));
  EXPECT_EQ(getSceneNames().size(), 9u);
  EXPECT_THROW(getTaskSetScenes("nope"), std::invalid_argument);
}

// table-push: the block spawns on the table top in the ±table_spawn_half_width square around the goal (the
// table-top centre) but outside the goal region, so no episode starts solved. Uniform on the whole square, as
// before this check, about 55 % of the starts (π ρ² / (2w)², ρ = 5 cm, w = 6 cm) lay inside the goal.
TEST(SceneReset, TablePushNeverStartsInsideTheGoalAndFillsTheSquareAroundIt) {
  SceneConfig c;
  c.task_set = "pretrain-rail-push";  // rail-lift (task 0), table-push (task 1)
  ManipulationScene env(c);
  const SimTK::Vec3 goal = env.getTask(1).goal;
  Rng rng(7);
  int quadrant[4] = {0, 0, 0, 0}, far = 0;
  for (int k = 0; k < 200; ++k) {
    const Eigen::VectorXd o = env.reset(1, rng);
    const Eigen::Vector3d p = o.segment<3>(kObsBlockPosition);
    const double dx = p[0] - goal[0], dy = p[1] - goal[1];
    EXPECT_GT(std::hypot(dx, dy), c.goal_radius) << "reset " << k;
    EXPECT_FALSE(env.isSuccess(1, o)) << "reset " << k;
    EXPECT_LE(std::max(std::abs(dx), std::abs(dy)), c.table_spawn_half_width + 1e-9) << "reset " << k;
    EXPECT_NEAR(p[2], goal[2], 1e-6) << "reset " << k;  // on the table top
    ++quadrant[(dx > 0) + 2 * (dy > 0)];
    far += std::hypot(dx, dy) > 0.5 * (c.goal_radius + std::sqrt(2.0) * c.table_spawn_half_width);
  }
  for (int q = 0; q < 4; ++q) EXPECT_GT(quadrant[q], 20) << "quadrant " << q;
  EXPECT_GT(far, 10);  // the corners of the square are reached, not only a ring just outside the goal
}

TEST(SceneConfigCheck, TablePushSpawnSquareMustLeaveRoomOutsideTheGoalAndStayOnTheTable) {
  SceneConfig c;
  c.task_set = "table-push";
  c.goal_radius = 0.07;  // the spawn square (±6 cm) lies inside the goal disc but for its corners
  try {
    c.validate();
    FAIL() << "a goal wider than the spawn square was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("env.table_spawn_half_width"), std::string::npos) << e.what();
  }
  c.goal_radius = 0.05;
  c.table_spawn_half_width = 0.09;  // with the 2.5 cm half-block, over the table's 10 cm half-depth
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c.table_spawn_half_width = 0.06;
  EXPECT_NO_THROW(c.validate());
  c.task_set = "push-to-goal";  // no table: the spawn square is not used
  c.goal_radius = 0.07;
  EXPECT_NO_THROW(c.validate());
}

TEST(SceneEnergy, LosslessVariantConservesEnergy) {
  SceneConfig c;
  c.task_set = "push-to-goal";
  c.lossless = true;
  c.integrator = skillspace::dynamics::Integrator::kRkMerson;
  c.accuracy = 1e-9;
  c.physics_step = 0.01;
  c.control_period = 0.1;
  ManipulationScene env(c);
  // The arm swings from a raised pose without reaching its stops or the floor in 2 s? It may touch the
  // floor: lossless contact is elastic, so energy is conserved either way.
  env.resetTo(0, {0.0, 0.4, 0.4, 0.3, 0.4, 0.0, 0.3, 0.3, 0.3}, SimTK::Transform(SimTK::Vec3(0.5, 0.3, 0.025)));
  const double e0 = env.calcEnergy();
  double max_ke = 0, max_err = 0;
  for (int k = 0; k < 20; ++k) {
    env.step(Eigen::VectorXd::Zero(kArmDofs));
    max_ke = std::max(max_ke, calcKinetic(env));
    max_err = std::max(max_err, std::abs(env.calcEnergy() - e0));
  }
  const double e_ref = calcEnergyRef(env, max_ke);
  RecordProperty("relative_energy_error", std::to_string(max_err / e_ref));
  EXPECT_LE(max_err, 1e-5 * e_ref) << "max |ΔE| " << max_err << " E_ref " << e_ref;
  EXPECT_EQ(env.counters().simulation_errors, 0);
}

TEST(SceneEnergy, DissipationIsAccountedFor) {
  SceneConfig c;
  c.task_set = "push-to-goal";
  c.integrator = skillspace::dynamics::Integrator::kRkMerson;
  c.accuracy = 1e-6;
  c.physics_step = 0.005;
  c.track_energy = true;
  ManipulationScene env(c);
  // Zero torques: the arm falls onto the floor near the block (damping, stops, contact, friction).
  env.resetTo(0, getHomePose(), SimTK::Transform(SimTK::Vec3(0.45, 0.0, 0.03)));
  const double e0 = env.calcEnergy();
  double max_ke = 0, max_err = 0;
  for (int k = 0; k < 40; ++k) {
    env.step(Eigen::VectorXd::Zero(kArmDofs));
    max_ke = std::max(max_ke, calcKinetic(env));
    max_err = std::max(max_err, std::abs(env.calcEnergy() + env.getDissipatedEnergy() - e0));
  }
  const double e_ref = calcEnergyRef(env, max_ke);
  EXPECT_GT(env.getDissipatedEnergy(), 0.01 * e_ref);  // something was dissipated
  EXPECT_LE(max_err, 1e-3 * e_ref) << "max |E + E_diss − E0| " << max_err << " E_ref " << e_ref;
}

// The block alone on a frictionless floor (lossless), displaced d from the spring's anchor:
// y(t) = d cos(ω t), v(t) = −d ω sin(ω t), ω² = k/m (Hooke).
TEST(SceneSpring, ObeysHookesLaw) {
  SceneConfig c;
  c.task_set = "spring-to-goal";
  c.lossless = true;
  c.integrator = skillspace::dynamics::Integrator::kRkMerson;
  c.accuracy = 1e-8;
  ManipulationScene env(c);
  const SimTK::Vec3 anchor = env.getTask(0).anchor;
  const double d = 0.1;
  env.resetTo(0, getFarPose(), SimTK::Transform(anchor + SimTK::Vec3(0, d, 0)));
  const double w = std::sqrt(c.spring_stiffness / c.block_mass);
  for (int k = 1; k <= 4; ++k) {
    const Eigen::VectorXd o = env.step(Eigen::VectorXd::Zero(kArmDofs)).observation;
    const double t = k * c.control_period;
    EXPECT_NEAR(o[kObsBlockPosition + 1] - anchor[1], d * std::cos(w * t), 2e-4) << "t " << t;
    EXPECT_NEAR(o[kObsBlockVelocity + 1], -d * w * std::sin(w * t), 2e-3) << "t " << t;
  }
}

TEST(SceneString, PullsOnlyBeyondItsLengthAndNeverPushes) {
  SceneConfig c;
  c.task_set = "spring-wall";
  c.lossless = true;
  c.integrator = skillspace::dynamics::Integrator::kRkMerson;
  c.accuracy = 1e-8;
  ManipulationScene env(c);
  const SimTK::Vec3 anchor = env.getTask(0).anchor;
  // Slack: inside the string's length the block stays at rest.
  env.resetTo(0, getFarPose(), SimTK::Transform(anchor + SimTK::Vec3(-0.1, 0, 0)));
  Eigen::VectorXd o = env.step(Eigen::VectorXd::Zero(kArmDofs)).observation;
  EXPECT_NEAR(o[kObsBlockVelocity + 0], 0.0, 1e-6);
  EXPECT_NEAR(o[kObsBlockVelocity + 1], 0.0, 1e-6);
  // Taut: pulled back towards the anchor, a = −k (ℓ − L)/m at the start.
  const double l = c.string_length + 0.05;
  env.resetTo(0, getFarPose(), SimTK::Transform(anchor + SimTK::Vec3(-l, 0, 0)));
  o = env.step(Eigen::VectorXd::Zero(kArmDofs)).observation;
  const double a = c.string_stiffness * (l - c.string_length) / c.block_mass;
  EXPECT_GT(o[kObsBlockVelocity + 0], 0.0);  // towards the anchor (+x)
  EXPECT_NEAR(o[kObsBlockVelocity + 0], a * c.control_period, 0.1 * a * c.control_period);
}

TEST(SceneRail, HoldsXAndYAndReleasesAtTableHeight) {
  SceneConfig c;
  c.task_set = "rail-lift";
  ManipulationScene env(c);
  Rng rng(3);
  env.reset(0, rng);
  ASSERT_TRUE(env.isRailEngaged());
  // The falling arm knocks about; the block stays on the rail.
  for (int k = 0; k < 30; ++k) {
    const Eigen::VectorXd o = env.step(Eigen::VectorXd::Zero(kArmDofs)).observation;
    EXPECT_NEAR(o[kObsBlockPosition + 0], c.rail_x, 1e-4);
    EXPECT_NEAR(o[kObsBlockPosition + 1], c.centre_y, 1e-4);
  }
  // At table height the rail lets go.
  env.resetTo(0, getFarPose(),
              SimTK::Transform(SimTK::Vec3(c.rail_x, c.centre_y, c.table_height + c.block_half + 0.02)));
  ASSERT_TRUE(env.isRailEngaged());
  env.step(Eigen::VectorXd::Zero(kArmDofs));
  EXPECT_FALSE(env.isRailEngaged());
  // Released, it falls and the rail no longer holds it: it lands on the floor below.
  for (int k = 0; k < 10; ++k) env.step(Eigen::VectorXd::Zero(kArmDofs));
  EXPECT_LT(env.getBlockTransform().p()[2], c.block_half + 0.005);
  EXPECT_EQ(env.counters().simulation_errors, 0);
}

// Regularized friction creeps: v_creep ≈ v_tr tanθ / (2 μ_s) on a 10° slope.
TEST(SceneFriction, BlockOnTiltedTableCreepsLessThan5mmIn2s) {
  SceneConfig c;
  c.task_set = "push-to-goal";
  c.gravity_tilt_deg = 10.0;
  c.contact.mu_static = 1.0;
  ManipulationScene env(c);
  env.resetTo(0, getFarPose(), SimTK::Transform(SimTK::Vec3(0.5, 0.0, 0.025)));
  for (int k = 0; k < 10; ++k) env.step(Eigen::VectorXd::Zero(kArmDofs));  // settle 0.5 s
  const SimTK::Vec3 p0 = env.getBlockTransform().p();
  for (int k = 0; k < 40; ++k) env.step(Eigen::VectorXd::Zero(kArmDofs));
  const double creep = (env.getBlockTransform().p() - p0).norm();
  RecordProperty("creep_m", std::to_string(creep));
  EXPECT_LT(creep, 5e-3) << "transition velocity " << c.contact.transition_velocity;
}

// A block released at rest on the floor (or the table top) stays put: nothing pushes it, so static friction
// must hold it. Before stiction the regularized friction's explicit 1 ms update was unstable at rest and
// round-off grew into a rocking walk at some positions (y = 0.0743: +16 mm in 2 s; manipulation_contact.h).
// The arm holds its home pose (gravity compensation), the hand 20 cm above the floor.
TEST(SceneFriction, BlockAtRestStaysPutAtAGridOfFloorPositions) {
  const auto hold = [](const ManipulationScene& env) {
    const auto tau = env.calcGravityCompensation();
    return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(tau.data(), kArmDofs));
  };
  const auto measure = [&](ManipulationScene& env, const SimTK::Transform& X_GK) {
    env.resetTo(0, getHomePose(), X_GK);
    for (int k = 0; k < 40; ++k) env.step(hold(env));  // 2 s
    return (env.getBlockTransform().p() - X_GK.p()).norm();
  };
  SceneConfig c;
  c.task_set = "push-to-goal";
  ManipulationScene env(c);
  double worst = 0;
  for (double x : {0.42, 0.58})
    for (double y : {-0.0743, -0.05, 0.0, 0.0123, 0.05, 0.0743, 0.0968}) {
      const double moved = measure(env, SimTK::Transform(SimTK::Vec3(x, y, c.block_half)));
      worst = std::max(worst, moved);
      EXPECT_LT(moved, 1e-3) << "block at (" << x << ", " << y << ") moved " << 1e3 * moved << " mm in 2 s";
    }
  // Turned 30° about z, and on the table top (block points vs a static box).
  const SimTK::Rotation yaw(30 * M_PI / 180, SimTK::ZAxis);
  const double turned = measure(env, SimTK::Transform(yaw, SimTK::Vec3(0.5, 0.0743, c.block_half)));
  EXPECT_LT(turned, 1e-3) << "turned block moved " << 1e3 * turned << " mm in 2 s";
  SceneConfig t = c;
  t.task_set = "table-push";
  ManipulationScene table(t);
  for (double y : {-0.05, 0.0743}) {
    SimTK::Vec3 p = table.getTask(0).start;
    p[1] = y;
    const double moved = measure(table, SimTK::Transform(p));
    worst = std::max(worst, moved);
    EXPECT_LT(moved, 1e-3) << "block on the table at y = " << y << " moved " << 1e3 * moved << " mm in 2 s";
  }
  RecordProperty("worst_moved_m", std::to_string(std::max(worst, turned)));
}

TEST(SceneRobustness, ClipsBadActionsAndTruncatesNumericalFailures) {
  SceneConfig c;
  c.task_set = "lift";
  ManipulationScene env(c);
  Rng rng(5);
  env.reset(0, rng);
  Eigen::VectorXd a = Eigen::VectorXd::Constant(kArmDofs, 1e9);
  a[0] = std::nan("");
  const StepResult r = env.step(a);
  EXPECT_EQ(env.counters().clipped_steps, 1);
  EXPECT_TRUE(r.observation.allFinite());
  // A step far too large for the contact stiffness blows up: truncated and counted, the run goes on.
  SceneConfig bad = c;
  bad.physics_step = bad.control_period;
  bad.contact.stiffness = 1e7;
  ManipulationScene unstable(bad);
  unstable.reset(0, rng);
  bool truncated = false;
  for (int k = 0; k < 100 && !truncated; ++k) {
    Eigen::VectorXd t = Eigen::VectorXd::Map(unstable.spec().action_high.data(), kArmDofs);
    const StepResult s = unstable.step(k % 2 ? t : (-t).eval());
    if (s.truncated) {
      truncated = true;
      EXPECT_TRUE(s.truncation_reason == "simulation-error" || s.truncation_reason == "non-finite-state" ||
                  s.truncation_reason == "state-out-of-bounds")
          << s.truncation_reason;
    }
  }
  EXPECT_TRUE(truncated);
  EXPECT_EQ(unstable.counters().simulation_errors + unstable.counters().non_finite_states, 1);
  EXPECT_NO_THROW(unstable.reset(0, rng));
}

// Reset in place (the default: the integrator's own state is rewritten, no Integrator::initialize) gives
// the same episodes as a full initialize, across task switches, a released rail and its re-engagement.
TEST(SceneReset, InPlaceResetGivesTheSameEpisodesAsAFullInitialize) {
  SceneConfig c;
  c.task_set = "pretrain-rail-push";  // rail-lift (rail, no table) and table-push (table, no rail)
  SceneConfig full = c;
  full.reset_in_place = false;
  ManipulationScene fast(c), slow(full);
  Rng rng_fast(11), rng_slow(11), act_fast(12), act_slow(12);
  double max_diff = 0;
  // Steps both scenes with the same random torques and compares the observations.
  const auto run = [&](int steps) {
    std::uniform_real_distribution<double> u(-1, 1);
    for (int k = 0; k < steps; ++k) {
      Eigen::VectorXd a(kArmDofs), b(kArmDofs);
      const auto ga = fast.calcGravityCompensation(), gb = slow.calcGravityCompensation();
      for (int j = 0; j < kArmDofs; ++j) {
        a[j] = ga[j] + 0.3 * fast.spec().action_high[j] * u(act_fast);
        b[j] = gb[j] + 0.3 * slow.spec().action_high[j] * u(act_slow);
      }
      const StepResult ra = fast.step(a), rb = slow.step(b);
      ASSERT_EQ(ra.truncated, rb.truncated);
      max_diff = std::max(max_diff, (ra.observation - rb.observation).lpNorm<Eigen::Infinity>());
    }
  };
  const auto& cfg = fast.getConfig();
  const SimTK::Transform high(SimTK::Vec3(cfg.rail_x, cfg.centre_y, cfg.table_height + cfg.block_half + 0.02));
  for (ManipulationScene* env : {&fast, &slow}) env->resetTo(0, getFarPose(), high);
  run(5);
  ASSERT_FALSE(fast.isRailEngaged());  // released at the first step
  ASSERT_FALSE(slow.isRailEngaged());
  const int tasks[] = {1, 0, 0, 1};
  for (int t : tasks) {
    const Eigen::VectorXd oa = fast.reset(t, rng_fast), ob = slow.reset(t, rng_slow);
    max_diff = std::max(max_diff, (oa - ob).lpNorm<Eigen::Infinity>());
    EXPECT_EQ(fast.isRailEngaged(), t == 0);
    EXPECT_EQ(fast.getIntegrator().getNumStepsTaken(), 0);
    run(20);
    if (t == 0) {  // the rail is on again after the release
      EXPECT_NEAR(fast.getBlockTransform().p()[0], cfg.rail_x, 1e-4);
      EXPECT_NEAR(fast.getBlockTransform().p()[1], cfg.centre_y, 1e-4);
    }
  }
  RecordProperty("max_observation_difference", std::to_string(max_diff));
  EXPECT_LE(max_diff, 1e-9);
  EXPECT_EQ(fast.counters().simulation_errors, 0);
}

// calcGravityCompensation holds the arm still (two poses in turn: its scratch state follows the scene's).
TEST(SceneGravityCompensation, HoldsTheArmStillInTwoPoses) {
  SceneConfig c;
  c.task_set = "push-to-goal";
  ManipulationScene env(c);
  const std::array<double, kArmDofs> poses[] = {getFarPose(), {-2.2, 0.6, 1.2, 0.4, -0.6, 0.3, 0.2, 0.4, 0.1}};
  for (const auto& q : poses) {
    env.resetTo(0, q, SimTK::Transform(SimTK::Vec3(0.5, 0.3, 0.025)));
    for (int k = 0; k < 2; ++k) {
      const auto g = env.calcGravityCompensation();
      const Eigen::VectorXd o = env.step(Eigen::Map<const Eigen::VectorXd>(g.data(), kArmDofs)).observation;
      for (int j = 0; j < kArmJoints; ++j) EXPECT_NEAR(o[kObsArmU + j], 0.0, 1e-6) << "joint " << j;
      for (int j = 0; j < kFingerJoints; ++j) EXPECT_NEAR(o[kObsFingerU + j], 0.0, 1e-6) << "finger " << j;
    }
  }
}

TEST(SceneConfigCheck, ValidateNamesTheKey) {
  SceneConfig c;
  c.arm.torque_limits = {1.0};
  try {
    c.validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("env.arm.torque_limits"), std::string::npos);
  }
}

}  // namespace
}  // namespace skillspace::dynamics

// Scripted solvers (dynamics/scripted.h): NLopt IK reaches a reachable target, the scripted push
// ends inside the goal region (push-to-goal, table-push, l-wall), the rail-push script places the block at
// the table-top centre, the spring-wall script holds it in the goal region, the scripted lift raises the
// block above the lift threshold, and a grasped block slips < 5 mm in 2 s.
#include <gtest/gtest.h>

#include <cmath>

#include "dynamics/scripted.h"

namespace skillspace::dynamics {
namespace {

SceneConfig makeConfig(const std::string& scene) {
  SceneConfig c;
  c.task_set = scene;
  c.horizon = 100000;  // the scripts run longer than an RL episode
  return c;
}

TEST(ScriptedIk, ReachesAReachableTargetWithinTolerance) {
  ManipulationScene env(makeConfig("lift"));
  env.resetTo(0, getHomePose(), SimTK::Transform(SimTK::Vec3(0.5, 0.3, 0.025)));
  // A target known to be reachable: the forward kinematics of another pose.
  const std::array<double, kArmDofs> q_true = {0.4, 0.7, 1.6, 0.2, 0.9, -0.3, 0, 0, 0};
  SimTK::Vec3 p_target;
  env.calcForwardKinematics(q_true, &p_target, nullptr);
  IkOptions o;
  o.hand_down = false;
  const IkResult r = solveEndEffectorIk(env, p_target, getHomePose(), o);
  EXPECT_TRUE(r.converged);
  EXPECT_LE(r.position_error, 1e-3) << "evaluations " << r.evaluations;
  SimTK::Vec3 p;
  env.calcForwardKinematics(r.q, &p, nullptr);
  EXPECT_NEAR((p - p_target).norm(), r.position_error, 1e-12);
  for (int j = 0; j < kArmJoints; ++j) {
    EXPECT_GE(r.q[j], env.getArm().q_low[j]);
    EXPECT_LE(r.q[j], env.getArm().q_high[j]);
  }
  // With the hand pointing down, a point above the table centre.
  const IkResult down = solveEndEffectorIk(env, SimTK::Vec3(0.45, 0.1, 0.1), getHomePose());
  EXPECT_LE(down.position_error, 1e-3);
  EXPECT_LE(down.axis_error, 0.05);
}

TEST(ScriptedPush, EndsInsideTheGoalRegionFromFourSidesOfTheRing) {
  ManipulationScene env(makeConfig("push-to-goal"));
  const auto& c = env.getConfig();
  for (double deg : {0.0, 90.0, 180.0, 270.0}) {
    const double a = deg * M_PI / 180.0;
    env.resetTo(0, getHomePose(),
                SimTK::Transform(SimTK::Vec3(c.centre_x + c.ring_radius * std::cos(a),
                                             c.centre_y + c.ring_radius * std::sin(a), c.block_half)));
    const ScriptResult r = runScriptedPush(env);
    RecordProperty("final_goal_distance_" + std::to_string(static_cast<int>(deg)), std::to_string(r.final_goal_distance));
    EXPECT_FALSE(r.truncated);
    EXPECT_EQ(env.counters().simulation_errors, 0);
    EXPECT_LE(r.final_goal_distance, c.goal_radius) << "start angle " << deg << "°, pushes " << r.pushes;
    EXPECT_GT(env.calcReward(0, env.observe()), 1.0);  // the goal indicator is on
  }
}

// table-push: the block spawns on the table top within ±6 cm of its centre (the goal, 3-D distance); the
// same push script works at the table's height, and the block stays on the table.
TEST(ScriptedTablePush, EndsInsideTheGoalRegionFromFourCornersOfTheSpawnSquare) {
  ManipulationScene env(makeConfig("table-push"));
  const auto& c = env.getConfig();
  const SimTK::Vec3 goal = env.getTask(0).goal;
  for (const auto& [dx, dy] : {std::pair{0.06, 0.06}, {-0.06, 0.06}, {0.06, -0.06}, {-0.06, -0.06}}) {
    env.resetTo(0, getHomePose(), SimTK::Transform(goal + SimTK::Vec3(dx, dy, 0)));
    const ScriptResult r = runScriptedPush(env);
    EXPECT_FALSE(r.truncated);
    EXPECT_EQ(env.counters().simulation_errors, 0);
    EXPECT_LE(r.final_goal_distance, c.goal_radius) << "start offset " << dx << ", " << dy << ", pushes " << r.pushes;
    EXPECT_NEAR(env.getBlockTransform().p()[2], goal[2], 2e-3);  // still on the table top
    EXPECT_GT(env.calcReward(0, env.observe()), 1.0);
  }
}

// l-wall (transfer): the goal inside an L (legs north and east); from the ring north-east (45°, the
// corner) and north (90°), where the walls block the straight push, the block is pushed around and in.
TEST(ScriptedLWallPush, EndsInsideTheGoalRegionAroundTheWalls) {
  ManipulationScene env(makeConfig("l-wall"));
  const auto& c = env.getConfig();
  const SimTK::Vec3 goal = env.getTask(0).goal;
  for (double deg : {45.0, 90.0}) {
    const double a = deg * M_PI / 180.0;
    env.resetTo(0, getHomePose(),
                SimTK::Transform(goal + SimTK::Vec3(c.ring_radius * std::cos(a), c.ring_radius * std::sin(a), 0)));
    const ScriptResult r = runScriptedLWallPush(env);
    EXPECT_FALSE(r.truncated);
    EXPECT_EQ(env.counters().simulation_errors, 0);
    EXPECT_LE(r.final_goal_distance, c.goal_radius) << "start angle " << deg << "°, pushes " << r.pushes;
    EXPECT_DOUBLE_EQ(env.calcReward(0, env.observe()), 1.0);  // sparse: inside the goal region
  }
}

// rail-push (transfer): grasped on its rail, lifted until the rail lets go at table height, carried onto
// the table and released at the table-top centre (the goal; 3-D distance).
TEST(ScriptedRailPush, LiftsTheBlockOffTheRailOntoTheTableTopCentre) {
  ManipulationScene env(makeConfig("rail-push"));
  const auto& c = env.getConfig();
  env.resetTo(0, getHomePose(), SimTK::Transform(env.getTask(0).start));
  ASSERT_TRUE(env.isRailEngaged());
  const ScriptResult r = runScriptedRailPush(env);
  EXPECT_FALSE(r.truncated);
  EXPECT_EQ(env.counters().simulation_errors, 0);
  EXPECT_FALSE(env.isRailEngaged());  // released at table height
  EXPECT_LE(r.final_goal_distance, c.goal_radius) << "max tracking error " << r.max_tracking_error;
  EXPECT_NEAR(env.getBlockTransform().p()[2], env.getTask(0).goal[2], 2e-3);  // resting on the table top
  EXPECT_GT(env.calcReward(0, env.observe()), 1.0);
}

// spring-wall (transfer): carried over the wall against the string and held inside the goal region.
TEST(ScriptedSpringWall, CarriesTheBlockOverTheWallAndHoldsItInTheGoalRegion) {
  ManipulationScene env(makeConfig("spring-wall"));
  const auto& c = env.getConfig();
  env.resetTo(0, getHomePose(), SimTK::Transform(env.getTask(0).start));
  const ScriptResult r = runScript(env, makeCarryScript(env));
  EXPECT_FALSE(r.truncated);
  EXPECT_EQ(env.counters().simulation_errors, 0);
  EXPECT_GT(r.max_block_rise, 0.08);  // over the wall (8 cm high)
  EXPECT_LE(r.final_goal_distance, c.goal_radius) << "max tracking error " << r.max_tracking_error;
  EXPECT_DOUBLE_EQ(env.calcReward(0, env.observe()), 1.0);  // sparse: inside the goal region
}

TEST(ScriptedLift, RaisesTheBlockAboveTheLiftThresholdAndTheGraspSlipsLessThan5mmIn2s) {
  ManipulationScene env(makeConfig("lift"));
  const auto& c = env.getConfig();
  env.resetTo(0, getHomePose(), SimTK::Transform(env.getTask(0).start));
  const ScriptResult r = runScript(env, makeLiftScript(env, 0.5));
  EXPECT_FALSE(r.truncated);
  EXPECT_GE(r.final_block_rise, c.lift_height) << "max rise " << r.max_block_rise;
  EXPECT_GE(env.calcReward(0, env.observe()), 2.0);  // min(h/h_lift, 1) + 1[h ≥ h_lift]

  // Grasp slip: the block's position in the hand frame over 2 s of holding still.
  const auto calcBlockInHand = [&] {
    const SimTK::Transform X_GH = env.getArm().hand.getBodyTransform(env.getState());
    return ~X_GH * env.getBlockTransform().p();
  };
  const SimTK::Vec3 p_HK0 = calcBlockInHand();
  const SimTK::Vec3 p_hold = env.getEndEffectorPosition();
  const ScriptResult hold = runScript(env, {{p_hold, 2.0, makeLiftScript(env).back().finger_torque}});
  EXPECT_FALSE(hold.truncated);
  const double slip = (calcBlockInHand() - p_HK0).norm();
  RecordProperty("grasp_slip_m", std::to_string(slip));
  std::printf("grasp slip over 2 s: %.3f mm; block rise %.3f m\n", 1e3 * slip, hold.final_block_rise + r.final_block_rise);
  EXPECT_LT(slip, 0.005);
  EXPECT_GE(env.observe()[kObsBlockPosition + 2] - c.block_half, c.lift_height);
}

}  // namespace
}  // namespace skillspace::dynamics

namespace skillspace::dynamics {
namespace {

// runScriptedEpisode's return against an independent replay: the same reset (a fresh scene, the same
// seed), the same lift script, then the hold, with the rewards summed here from env.step. Horizon 150:
// the lift script's 120 steps and 30 steps of holding; horizon 60: the script cut by the horizon.
TEST(ScriptedEpisode, ReturnIsTheSumOfTheStepRewardsOverTheHorizon) {
  for (int horizon : {150, 60}) {
    SceneConfig c;
    c.task_set = "lift";
    c.horizon = horizon;
    ManipulationScene env(c), replay(c);
    Rng rng(7), rng_replay(7);
    const ScriptedEpisode e = runScriptedEpisode(env, 0, rng);

    replay.reset(0, rng_replay);
    const std::vector<ScriptSegment> script = makeLiftScript(replay, 0.0);
    double expected = 0;
    int steps = 0;
    StepResult last;
    Eigen::VectorXd o = replay.observe();
    std::array<double, kArmDofs> q_prev{};
    for (int j = 0; j < kArmJoints; ++j) q_prev[j] = o[kObsArmQ + j];
    SimTK::Vec3 p0 = replay.getEndEffectorPosition();
    double finger = 0;
    for (const ScriptSegment& seg : script) {  // runScript's line, smoothstep and IK, stepped here
      const int n = static_cast<int>(std::lround(seg.duration / c.control_period));
      const SimTK::Vec3 b_start = replay.getBlockTransform().p();
      SimTK::Vec3 p1 = seg.p_GE;
      for (int k = 1; k <= n && !last.truncated; ++k) {
        if (seg.target != SegmentTarget::kGround)  // an offset from the block: now, or at the segment's start
          p1 = seg.p_GE + (seg.target == SegmentTarget::kFollowBlock ? replay.getBlockTransform().p() : b_start);
        const double t = static_cast<double>(k) / n;
        const IkResult sol = solveEndEffectorIk(replay, p0 + t * t * (3 - 2 * t) * (p1 - p0), q_prev);
        std::array<double, kArmDofs> ud{};
        for (int j = 0; j < kArmJoints; ++j) ud[j] = (sol.q[j] - q_prev[j]) / c.control_period;
        q_prev = sol.q, finger = seg.finger_torque;
        last = replay.step(calcPdTorques(replay, sol.q, ud, finger));
        expected += last.reward, ++steps;
      }
      p0 = p1;
    }
    while (!last.truncated) {  // hold
      last = replay.step(calcPdTorques(replay, q_prev, {}, finger));
      expected += last.reward, ++steps;
    }
    EXPECT_EQ(steps, horizon);
    EXPECT_EQ(e.steps, horizon);
    EXPECT_FALSE(e.truncated_early);
    EXPECT_NEAR(e.episode_return, expected, 1e-9 * std::max(1.0, std::abs(expected))) << "horizon " << horizon;
    EXPECT_EQ(e.success, replay.isSuccess(0, last.observation));
    // Lifted by 0.15 m after 120 steps and held: a success; cut at 60 steps (mid-descent): not one.
    EXPECT_EQ(e.success, horizon == 150) << "horizon " << horizon;
    // The lift-shaped reward's range, r ∈ [0, 2.1] per step.
    EXPECT_GT(e.episode_return, 0.0);
    EXPECT_LE(e.episode_return, 2.1 * horizon);
  }
}

TEST(ScriptedEpisode, RejectsATaskOutsideTheTaskSetNamingIt) {
  SceneConfig c;
  c.task_set = "pretrain-rail-push";  // T = 2
  ManipulationScene env(c);
  Rng rng(1);
  for (int task : {-1, 2}) {
    try {
      runScriptedEpisode(env, task, rng);
      ADD_FAILURE() << "task " << task << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("task " + std::to_string(task)), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("pretrain-rail-push"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace skillspace::dynamics

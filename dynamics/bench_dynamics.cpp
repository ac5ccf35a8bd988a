// The manipulation-scene speed bench. See bench_dynamics.h.
#include "dynamics/bench_dynamics.h"

#include <time.h>

#include <algorithm>
#include <cstdio>
#include <sstream>

namespace skillspace::dynamics {

SimTK::Transform calcBlockInHandPose(const ManipulationScene& env, const std::array<double, kArmDofs>& q) {
  SimTK::Vec3 p_GE;
  env.calcForwardKinematics(q, &p_GE, nullptr);
  return SimTK::Transform(p_GE);
}

namespace {
// This thread's CPU time (s): the machine is shared, so wall time would count other processes' work.
double getThreadCpuSeconds() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}
}  // namespace

std::vector<DynamicsBenchRow> runDynamicsBench(const SceneConfig& base, int steps,
                                               const std::vector<std::string>& scenes) {
  std::vector<DynamicsBenchRow> rows;
  for (const std::string& name : scenes.empty() ? getSceneNames() : scenes) {
    SceneConfig c = base;
    c.task_set = name;
    ManipulationScene env(c);
    Rng rng(7);
    for (const char* motion : {"random", "press"}) {
      DynamicsBenchRow row;
      row.scene = name, row.motion = motion;
      const bool press = row.motion == "press";
      // Reset time: the median of 5 batches of 40 resets (thread CPU time).
      std::vector<double> batches;
      for (int b = 0; b < 5; ++b) {
        const double t0 = getThreadCpuSeconds();
        for (int i = 0; i < 40; ++i) env.reset(0, rng);
        batches.push_back(1e6 * (getThreadCpuSeconds() - t0) / 40);
      }
      std::sort(batches.begin(), batches.end());
      row.reset_us = batches[2];

      std::uniform_real_distribution<double> u(-1, 1);
      const auto home = getHomePose();
      auto startEpisode = [&] {
        if (press) env.resetTo(0, home, calcBlockInHandPose(env, home));
        else env.reset(0, rng);
      };
      startEpisode();
      long internal = 0;
      const double t0 = getThreadCpuSeconds();
      Eigen::VectorXd a(kArmDofs);
      for (int k = 0; k < steps; ++k) {
        const auto g = env.calcGravityCompensation();
        const Eigen::VectorXd o = env.observe();
        for (int j = 0; j < kArmDofs; ++j) {
          const double bound = env.spec().action_high[j];
          if (press) {
            // Hold the home pose (PD + gravity) and squeeze: thumb twice the fingers' torque.
            a[j] = j < kArmJoints ? g[j] + 20 * (home[j] - o[kObsArmQ + j]) - 2 * o[kObsArmU + j]
                                  : (j == kArmJoints ? 0.6 : 0.3) * bound;
          } else {
            a[j] = g[j] + 0.3 * bound * u(rng);
          }
        }
        const StepResult r = env.step(a);
        if (r.truncated) {
          internal += env.getIntegrator().getNumStepsTaken();
          startEpisode();
        }
      }
      internal += env.getIntegrator().getNumStepsTaken();
      const double s = getThreadCpuSeconds() - t0;
      row.control_steps_per_s = steps / s;
      row.internal_steps_per_control_step = static_cast<double>(internal) / steps;
      row.simulation_errors = env.counters().simulation_errors;
      rows.push_back(row);
    }
  }
  return rows;
}

std::string formatDynamicsBenchCsv(const std::vector<DynamicsBenchRow>& rows) {
  std::ostringstream out;
  out << "scene,motion,control_steps_per_s,reset_us\n";
  char buf[256];
  for (const auto& r : rows) {
    std::snprintf(buf, sizeof buf, "%s,%s,%.1f,%.2f\n", r.scene.c_str(), r.motion.c_str(), r.control_steps_per_s,
                  r.reset_us);
    out << buf;
  }
  return out.str();
}

}  // namespace skillspace::dynamics

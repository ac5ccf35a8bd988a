// The scenes survive the torques a learner applies: every joint at one of its torque limits (bang-bang, the
// sign redrawn every 1, 5 or 20 control steps), on every scene, never fails the integration. With the joint
// stops' old dissipation (arm.stop_dissipation = 0.05 s/rad) every such episode ended in a simulation error
// within 0.1–3 s ("Inertia matrix contains a NaN"); dynamics/README.md, "Joint stops".
#include <gtest/gtest.h>

#include <random>

#include "dynamics/scene.h"

namespace skillspace::dynamics {
namespace {

TEST(SceneRobustness, BangBangTorquesAtTheLimitsNeverFailTheIntegration) {
  for (const std::string& scene : getSceneNames()) {
    SCOPED_TRACE(scene);
    SceneConfig c;
    c.task_set = scene;
    ManipulationScene env(c);
    const EnvSpec spec = env.spec();
    Rng rng(11);
    std::bernoulli_distribution coin(0.5);
    for (int hold : {1, 5, 20}) {
      env.reset(0, rng);
      Eigen::VectorXd a(spec.action_size);
      for (int t = 0; t < spec.horizon; ++t) {
        if (t % hold == 0)
          for (int j = 0; j < a.size(); ++j) a[j] = coin(rng) ? spec.action_high[j] : spec.action_low[j];
        const StepResult r = env.step(a);
        ASSERT_FALSE(env.isFailed()) << "hold " << hold << ", step " << t << ": " << env.getLastError();
        if (r.terminal || r.truncated) break;
      }
    }
    EXPECT_EQ(env.counters().simulation_errors, 0);
    EXPECT_EQ(env.counters().non_finite_states, 0);
  }
}

}  // namespace
}  // namespace skillspace::dynamics

// runScriptedEpisode (dynamics/scripted.h) in all nine scenes at the default SceneConfig (horizon 200
// control steps = 10 s at 20 Hz), from env.reset's start distribution: every scene's scripted solver
// reaches success (env.isSuccess on the last observation) on at least all but one of the seeds, and each
// episode runs to the horizon without a numerical failure. Seeds per scene: SKILLSPACE_SCRIPTED_SEEDS
// (default 3; dynamics/README.md's table was measured with 10). Prints per scene the success rate, the
// mean return and the wall time per episode.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "dynamics/scripted.h"

namespace skillspace::dynamics {
namespace {

int getSeedCount() {
  const char* s = std::getenv("SKILLSPACE_SCRIPTED_SEEDS");
  return s ? std::max(1, std::atoi(s)) : 3;
}

class ScriptedEpisodeInEveryScene : public testing::TestWithParam<std::string> {};

TEST_P(ScriptedEpisodeInEveryScene, ReachesSuccessToTheHorizon) {
  SceneConfig config;
  config.task_set = GetParam();
  ManipulationScene env(config);
  const int seeds = getSeedCount();
  int successes = 0;
  double return_sum = 0, seconds = 0;
  for (int seed = 0; seed < seeds; ++seed) {
    Rng rng(1000 + seed);
    const auto t0 = std::chrono::steady_clock::now();
    const ScriptedEpisode e = runScriptedEpisode(env, 0, rng);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_FALSE(e.truncated_early) << "seed " << seed << ": " << env.getLastError();
    EXPECT_EQ(e.steps, config.horizon) << "seed " << seed;
    // An episode return is at most horizon · r_max; goal-shaped r ≤ 1.6, lift-shaped ≤ 2.1, sparse ≤ 1.
    EXPECT_GE(e.episode_return, 0.0);
    EXPECT_LE(e.episode_return, 2.1 * config.horizon);
    successes += e.success ? 1 : 0;
    return_sum += e.episode_return;
    std::printf("%-15s seed %d: success %d, return %.2f\n", GetParam().c_str(), seed, e.success ? 1 : 0,
                e.episode_return);
  }
  const double rate = static_cast<double>(successes) / seeds;
  std::printf("%-15s success %d/%d, mean return %.2f, %.2f s per episode\n", GetParam().c_str(), successes, seeds,
              return_sum / seeds, seconds / seeds);
  RecordProperty("success_rate", std::to_string(rate));
  RecordProperty("mean_return", std::to_string(return_sum / seeds));
  EXPECT_GE(successes, seeds - 1) << "success rate " << rate;
}

INSTANTIATE_TEST_SUITE_P(AllScenes, ScriptedEpisodeInEveryScene, testing::ValuesIn(getSceneNames()),
                         [](const testing::TestParamInfo<std::string>& info) {
                           std::string name = info.param;
                           for (char& ch : name)
                             if (ch == '-') ch = '_';
                           return name;
                         });

}  // namespace
}  // namespace skillspace::dynamics

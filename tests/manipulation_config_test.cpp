// The manipulation studies' configs and numbers without running them (experiments/manipulation.h,
// manipulation_transfer.h, versatility.h): the [env] section round trip (its arm.* and contact.* keys), the
// pre-trainings a transfer needs, the versatility geometry, the refused inputs.
#include <gtest/gtest.h>

#include <set>

#include "reports/atomic_file.h"

#include "experiments/config_io.h"
#include "experiments/study.h"
#include "experiments/manipulation.h"
#include "experiments/manipulation_transfer.h"
#include "experiments/versatility.h"

namespace skillspace::experiments {
namespace {

template <class C>
C readText(const std::string& text) {
  C c;
  readConfig(parseToml(text, "test"), c);
  return c;
}

TEST(ManipulationConfig, TheResolvedConfigReadsBackToItselfWithTheArmAndContactKeys) {
  ManipulationPretrainConfig c;
  c.env.arm.link_radius = 0.025;
  const std::string text = writeConfig(c);
  ASSERT_NE(text.find("arm.link_radius = 0.025"), std::string::npos) << text;
  ManipulationPretrainConfig back = readText<ManipulationPretrainConfig>(text);
  EXPECT_EQ(writeConfig(back), text);
  EXPECT_EQ(back.env.arm.link_radius, 0.025);
}

TEST(ManipulationConfig, TheDefaultAndSmokeConfigsAreValidAndTheirResolvedFormReadsBack) {
  for (const std::string name : {"manipulation-pretrain", "manipulation-transfer", "versatility"}) {
    auto study = makeStudy(name);
    ASSERT_NO_THROW(study->configure(parseToml(defaultConfigText(name), name))) << name;
    const std::string resolved = study->resolvedConfig();
    study->configure(parseToml(resolved, name + " resolved"));
    EXPECT_EQ(study->resolvedConfig(), resolved) << name;
    const std::string smoke = std::string(SKILLSPACE_SOURCE_DIR) + "/experiments/configs/" + name + "-smoke.toml";
    EXPECT_NO_THROW(study->configure(parseToml(reports::readFile(smoke), smoke))) << smoke;
  }
  // the default learner is Table 1's (the paper preset)
  ManipulationPretrainConfig c;
  readConfig(parseToml(defaultConfigText("manipulation-pretrain"), "default"), c);
  EXPECT_EQ(c.pretrain.learner.alpha1, 1e-4);
  EXPECT_EQ(c.pretrain.learner.alpha2, 1e-5);
  EXPECT_EQ(c.pretrain.learner.replay.capacity, 100000);
  EXPECT_EQ(c.pretrain.learner.critic.hidden, (std::vector<int>{200, 200}));
}

TEST(ManipulationConfig, ADottedOverrideReachesTheArmAndAnUnknownArmKeyIsRefused) {
  toml::table t = parseToml("study = \"manipulation-pretrain\"\n", "test");
  applyOverride(t, "env.arm.link_radius=0.03");
  applyOverride(t, "env.contact.mu_static=1.2");
  ManipulationPretrainConfig c;
  readConfig(t, c);
  EXPECT_EQ(c.env.arm.link_radius, 0.03);
  EXPECT_EQ(c.env.contact.mu_static, 1.2);
  applyOverride(t, "env.arm.no_such_key=1");
  try {
    readConfig(t, c);
    FAIL() << "env.arm.no_such_key was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("env.arm.no_such_key"), std::string::npos) << e.what();
  }
}

TEST(ManipulationConfig, BadValuesAreRefusedNamingTheKey) {
  auto refused = [](const std::string& text, const std::string& needle) {
    try {
      readText<ManipulationTransferConfig>(text);
      ADD_FAILURE() << text << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  refused("tasks = []", "tasks");
  refused("tasks = [\"lift\"]", "tasks");
  refused("[env]\ntask_set = \"l-wall\"", "env.task_set");
  refused("[env]\nhorizon = 0", "horizon");
  refused("[pretrain.learner.replay]\ncapacity = 10", "pretrain.learner.replay.capacity");
  EXPECT_THROW(readText<ManipulationPretrainConfig>("variants = [\"flat\"]"), ConfigError);
  EXPECT_THROW(readText<VersatilityConfig>("variants = [\"task-id\"]"), ConfigError);
  EXPECT_THROW(readText<VersatilityConfig>("block_start = [0.5, 0.0, 0.1]"), ConfigError);
}

TEST(ManipulationConfig, ATransferNeedsOnePretrainingPerTaskVariantAndSeed) {
  auto c = readText<ManipulationTransferConfig>(
      "tasks = [\"l-wall\", \"rail-push\"]\nmethods = [\"embedding\", \"nlopt-search\", \"flat\", \"task-id\"]");
  const auto jobs = c.pretrainJobs({0, 3});
  // per seed and task: embedding (shared by nlopt-search) and task-id; flat needs none
  EXPECT_EQ(jobs.size(), 2u * 2u * 2u);
  std::set<std::string> names;
  for (const auto& j : jobs) names.insert(pretrainUnitName(j));
  EXPECT_EQ(names.size(), jobs.size());
  EXPECT_TRUE(names.count("pretrain-rail-push-task-id-seed3"));
  EXPECT_EQ(pretrainCheckpoint(jobs.front()), "checkpoints/l-wall-embedding-seed0.ckpt");
}

TEST(ManipulationConfig, AMissingPretrainDirectoryIsRefusedNamingTheKeyAndTheFix) {
  try {
    checkPretrainDirectory("/nonexistent/pretrain", {{ManipulationPair::kLWall, agent::Variant::kEmbedding, 0}},
                           dynamics::SceneConfig{}, "pretrain_dir");
    FAIL();
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("pretrain_dir = \"/nonexistent/pretrain\""), std::string::npos) << m;
    EXPECT_NE(m.find("skillspace run manipulation-pretrain"), std::string::npos) << m;
  }
}

TEST(Versatility, TheHullAreaAndPairwiseDistanceOfKnownPoints) {
  using P = Eigen::Vector2d;
  EXPECT_DOUBLE_EQ(convexHullArea({P(0, 0), P(1, 0), P(1, 1), P(0, 1), P(0.5, 0.5), P(0.2, 0.9)}), 1.0);
  EXPECT_DOUBLE_EQ(convexHullArea({P(0, 0), P(2, 0), P(0, 3)}), 3.0);
  EXPECT_DOUBLE_EQ(convexHullArea({P(0, 0), P(1, 1), P(2, 2), P(3, 3)}), 0.0);  // collinear
  EXPECT_DOUBLE_EQ(convexHullArea({P(0, 0), P(1, 1)}), 0.0);
  EXPECT_DOUBLE_EQ(meanPairwiseDistance({P(0, 0), P(3, 4), P(0, 4)}), (5.0 + 4.0 + 3.0) / 3.0);
  EXPECT_DOUBLE_EQ(meanPairwiseDistance({P(1, 1)}), 0.0);
}

TEST(Versatility, EpisodeSeedsDifferPerRolloutAndSeedAndAreSharedByTheVariants) {
  std::set<std::uint64_t> s;
  for (int seed = 0; seed < 3; ++seed)
    for (int r = 0; r < 20; ++r) s.insert(versatilityEpisodeSeed(seed, r));
  EXPECT_EQ(s.size(), 60u);
  EXPECT_EQ(versatilityEpisodeSeed(2, 7), versatilityEpisodeSeed(2, 7));
  EXPECT_NE(versatilityEpisodeSeed(0, 0), finalEpisodeSeed(0, 0, 0));
}

}  // namespace
}  // namespace skillspace::experiments

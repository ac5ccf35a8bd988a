// A test-sized regression of the embedding fixes on four-directions (the pre-training of pointmass-transfer): with the
// shipped config (experiments/configs/pointmass-transfer.toml, [pretrain]) the Gaussian embedding stays
// anchored, max_t,k |μ_t,k| < 3, and no embedding parameter sits at a clamp bound.
//
// It fails on the config before the embedding fixes (embedding learning rate 1e-3, no prior anchor, clamps whose
// gradient is zero outside their bounds): that run reaches max |μ| = 3.45 at update 1,500 and 4.4 at
// update 1,900 (four-directions, seed 0, env_steps 20000; experiments/RESULTS.md, "Making the embedding learn").
#include <gtest/gtest.h>

#include "agent/trainer.h"
#include "dynamics/point_mass.h"
#include "experiments/pointmass_transfer.h"
#include "shipped_config_util.h"

namespace skillspace {
namespace {

TEST(EmbeddingRegression, FourDirectionsKeepsTheGaussianMeansAnchoredAndNoParameterAtABound) {
  const auto c = test::shippedConfig<experiments::PointMassTransferConfig>("pointmass-transfer");
  dynamics::PointMassConfig env_config = c.env;
  env_config.task_set = "four-directions";
  dynamics::PointMass env(env_config);
  agent::LearnerConfig lc = c.pretrain;
  lc.variant = skillspace::agent::Variant::kEmbedding;
  ASSERT_EQ(lc.embedding.family, skillspace::agent::Family::kGaussian);
  agent::Trainer trainer(env.spec(), lc, 0);
  // 5,000 steps: (5000 − 1000 warm-up) × replay_ratio updates (2,000 at the old 0.5, 4,000 at today's 1.0), past
  // the 1,500 where the old config crosses 3
  double max_mu = 0;
  int at_bound = 0;
  trainer.train(env, 5000, [&](const agent::TrainMetrics& m) {
    max_mu = std::max(max_mu, m.embedding.max_abs_mean.maxCoeff());
    at_bound = std::max(at_bound, int(m.embedding.at_bound.sum()));
  });
  ASSERT_GE(trainer.learner().updates(), 1900);
  const agent::EmbeddingDiagnostics d = trainer.learner().embeddingDiagnostics();
  EXPECT_LT(max_mu, 3.0) << "the largest |μ| seen over training";
  EXPECT_EQ(at_bound, 0) << "embedding parameters at a clamp bound at some report";
  EXPECT_EQ(d.at_bound.sum(), 0);
  EXPECT_TRUE(d.entropy.allFinite());
}

}  // namespace
}  // namespace skillspace

// Tests of the skill-embedding learner's update (agent/skill_learner.h): every gradient of the update against
// central finite differences in double (critic loss; actor loss through Q into the policy and the embedding,
// with the entropy terms; inference loss; the Concrete path), and learning a 1-D reach with a known answer.
#include "agent/skill_learner.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <functional>

#include "agent/trainer.h"

namespace skillspace::agent {
namespace {

dynamics::EnvSpec toySpec(int S, int A, int T) {
  dynamics::EnvSpec spec;
  spec.name = "toy";
  spec.observation_size = S;
  spec.action_size = A;
  spec.action_low = Eigen::VectorXd::Constant(A, -2.0);
  spec.action_high = Eigen::VectorXd::Constant(A, 2.0);
  spec.task_count = T;
  spec.horizon = 6;
  return spec;
}

// A replay with random episodes (some terminal, some truncated) of random lengths.
void fillReplay(ReplayBuffer& replay, int S, int A, int Z, int T, bool bernoulli, Rng& rng) {
  std::normal_distribution<float> n(0, 1);
  for (int e = 0; e < 12; ++e) {
    Episode ep;
    const int L = 2 + e % 5;
    ep.task = e % T;
    ep.observations = Eigen::MatrixXf::NullaryExpr(S, L, [&] { return n(rng); });
    ep.actions = Eigen::MatrixXf::NullaryExpr(A, L, [&] { return n(rng); });
    ep.rewards = Eigen::VectorXf::NullaryExpr(L, [&] { return n(rng); });
    ep.log_b_u = Eigen::VectorXf::NullaryExpr(L, [&] { return -1.0f + 0.5f * n(rng); });
    ep.z = Eigen::MatrixXf::NullaryExpr(Z, 1, [&] { return bernoulli ? (n(rng) > 0 ? 1.0f : 0.0f) : n(rng); });
    ep.log_b_z = Eigen::VectorXf::Constant(1, -1.0f);
    ep.final_observation = Eigen::VectorXf::NullaryExpr(S, [&] { return n(rng); });
    ep.end = e % 3 == 0 ? EpisodeEnd::kTerminal : EpisodeEnd::kTruncated;
    replay.add(std::move(ep));
  }
}

enum class Loss { kCritic, kActor, kInference, kEmbedding };

double lossOf(const UpdateStats& s, Loss which) {
  switch (which) {
    case Loss::kCritic: return s.critic_loss;
    case Loss::kActor: return -s.actor_objective;
    case Loss::kInference: return -s.inference_log_likelihood;
    case Loss::kEmbedding: return -s.embedding_objective;
  }
  return 0;
}

// max |analytic − central difference| / max(‖analytic‖∞, ‖fd‖∞) over every parameter of net.
double gradientError(SkillLearnerT<double>& learner, Mlp<double>& net, Loss which, const ReplayBatch& batch,
                     const UpdateNoise<double>& noise) {
  learner.computeGradients(batch, noise);
  const Eigen::VectorXd analytic = net.grads();
  Eigen::VectorXd fd(analytic.size());
  const double h = 1e-6;
  for (Eigen::Index i = 0; i < fd.size(); ++i) {
    const double p = net.params()[i];
    net.params()[i] = p + h;
    const double lp = lossOf(learner.computeGradients(batch, noise), which);
    net.params()[i] = p - h;
    const double lm = lossOf(learner.computeGradients(batch, noise), which);
    net.params()[i] = p;
    fd[i] = (lp - lm) / (2 * h);
  }
  const double scale = std::max(analytic.cwiseAbs().maxCoeff(), fd.cwiseAbs().maxCoeff());
  EXPECT_GT(scale, 1e-8) << "a zero gradient checks nothing";
  return (analytic - fd).cwiseAbs().maxCoeff() / scale;
}

struct GradFixture {
  LearnerConfig config;
  dynamics::EnvSpec spec = toySpec(3, 2, 2);
  std::unique_ptr<SkillLearnerT<double>> learner;
  ReplayBatch batch;
  UpdateNoise<double> noise;

  explicit GradFixture(const std::string& family, const std::string& variant = "embedding",
                       const std::function<void(LearnerConfig&)>& adjust = {}) {
    config.variant = parseChoice<Variant>(variant, "variant");
    config.embedding.family = parseChoice<Family>(family, "family");
    config.embedding.z_size = 2;
    config.embedding.straight_through = false;  // the smooth Concrete surrogate, so differences exist
    config.embedding.temperature = 0.7;
    config.policy.hidden = {7, 6};
    config.critic.hidden = {8, 5};
    config.inference.hidden = {6, 5};
    config.inference.history = 2;
    config.batch_size = 3;
    config.retrace.sequence_length = 4;
    config.retrace.action_samples = 2;
    config.alpha1 = 0.3;
    config.alpha2 = 0.2;
    config.alpha3 = 0.25;
    if (adjust) adjust(config);
    learner = std::make_unique<SkillLearnerT<double>>(spec, config, 11);
    Rng rng(5);
    const int Z = learner->zSize();
    ReplayBuffer replay(3, 2, Z);
    fillReplay(replay, 3, 2, Z, 2, family == "bernoulli", rng);
    replay.sample(config.batch_size, config.retrace.sequence_length, config.inference.history, rng, batch);
    learner->drawNoise(batch, noise);
  }
};

// Zeroes the critic's output layer, so that Q ≡ 0 and only the actor objective's other terms remain.
void zeroCriticOutput(GradFixture& f) {
  auto& critic = f.learner->criticNet();
  critic.weights(critic.layerCount() - 1).setZero();
  critic.bias(critic.layerCount() - 1).setZero();
}

// mean_t KL(N(μ_t, σ_t) ‖ N(0, I)) in closed form, from the fixture's 2-dimensional Gaussian embedding
// ([μ; log σ] per task).
double meanGaussianPriorKl(const GradFixture& f) {
  const Eigen::MatrixXd p = f.learner->embeddingParams();
  double kl = 0;
  for (int t = 0; t < p.cols(); ++t)
    for (int k = 0; k < 2; ++k) {
      const double mu = p(k, t), ls = p(2 + k, t);
      kl += -ls + 0.5 * (std::exp(2 * ls) + mu * mu) - 0.5;
    }
  return kl / p.cols();
}

TEST(SkillLearnerGradients, CriticLossMatchesFiniteDifferences) {
  GradFixture f("gaussian");
  EXPECT_LE(gradientError(*f.learner, f.learner->criticNet(), Loss::kCritic, f.batch, f.noise), 1e-5);
}

TEST(SkillLearnerGradients, ActorLossThroughQIntoPolicyMatchesFiniteDifferences) {
  GradFixture f("gaussian");
  EXPECT_LE(gradientError(*f.learner, f.learner->policyNet(), Loss::kActor, f.batch, f.noise), 1e-5);
}

TEST(SkillLearnerGradients, ActorLossIntoGaussianEmbeddingWithEntropyMatchesFiniteDifferences) {
  GradFixture f("gaussian");
  EXPECT_LE(gradientError(*f.learner, f.learner->embeddingNet(), Loss::kActor, f.batch, f.noise), 1e-5);
}

TEST(SkillLearnerGradients, EntropyTermsAloneMatchFiniteDifferences) {
  // With the critic's output layer zeroed Q ≡ 0: only α3 H[π] and α1 H[p(z|t)] remain.
  GradFixture f("gaussian");
  zeroCriticOutput(f);
  EXPECT_LE(gradientError(*f.learner, f.learner->policyNet(), Loss::kActor, f.batch, f.noise), 1e-5);
  EXPECT_LE(gradientError(*f.learner, f.learner->embeddingNet(), Loss::kActor, f.batch, f.noise), 1e-5);
}

TEST(SkillLearnerGradients, InferenceLossMatchesFiniteDifferences) {
  GradFixture g("gaussian");
  EXPECT_LE(gradientError(*g.learner, g.learner->inferenceNet(), Loss::kInference, g.batch, g.noise), 1e-5);
  GradFixture b("bernoulli");
  EXPECT_LE(gradientError(*b.learner, b.learner->inferenceNet(), Loss::kInference, b.batch, b.noise), 1e-5);
}

TEST(SkillLearnerGradients, ConcretePathIntoBernoulliEmbeddingMatchesFiniteDifferences) {
  GradFixture f("bernoulli");
  EXPECT_LE(gradientError(*f.learner, f.learner->embeddingNet(), Loss::kActor, f.batch, f.noise), 1e-5);
  EXPECT_LE(gradientError(*f.learner, f.learner->policyNet(), Loss::kActor, f.batch, f.noise), 1e-5);
}

TEST(SkillLearnerGradients, TaskIdAndFlatVariantsMatchFiniteDifferences) {
  GradFixture t("gaussian", "task-id");
  EXPECT_EQ(t.learner->zSize(), 0);
  EXPECT_EQ(t.learner->latentSize(), 2);
  EXPECT_LE(gradientError(*t.learner, t.learner->policyNet(), Loss::kActor, t.batch, t.noise), 1e-5);
  EXPECT_LE(gradientError(*t.learner, t.learner->criticNet(), Loss::kCritic, t.batch, t.noise), 1e-5);
}

TEST(SkillLearnerGradients, PriorKlAnchorIntoBothEmbeddingsMatchesFiniteDifferences) {
  // −β mean_t KL(p(z|t) ‖ prior) in the actor objective (LearnerConfig::prior_kl), with Q ≡ 0 so that the
  // anchor and the entropies are all there is, and then with the critic.
  for (const std::string family : {"gaussian", "bernoulli"}) {
    GradFixture f(family, "embedding", [](LearnerConfig& c) { c.prior_kl = 0.6; });
    EXPECT_LE(gradientError(*f.learner, f.learner->embeddingNet(), Loss::kActor, f.batch, f.noise), 1e-5) << family;
    zeroCriticOutput(f);
    EXPECT_LE(gradientError(*f.learner, f.learner->embeddingNet(), Loss::kActor, f.batch, f.noise), 1e-5) << family;
  }
}

TEST(SkillLearnerGradients, PriorKlAnchorPullsTheGaussianMeanToZeroAndItsObjectiveIsTheClosedForm) {
  // With Q ≡ 0, α1 = α3 = 0: −J = β mean_t KL(N(μ_t, σ_t) ‖ N(0, I)), and its gradient in μ_t is β μ_t / T.
  GradFixture f("gaussian", "embedding", [](LearnerConfig& c) {
    c.prior_kl = 0.5;
    c.alpha1 = 0;
    c.alpha3 = 0;
  });
  zeroCriticOutput(f);
  const double kl = meanGaussianPriorKl(f);
  const UpdateStats s = f.learner->computeGradients(f.batch, f.noise);
  EXPECT_NEAR(-s.actor_objective, 0.5 * kl, 1e-12);
  EXPECT_GT(kl, 0.1) << "the initial means are not at the prior";
}

TEST(SkillLearnerGradients, PriorKlScheduleSetsTheAnchorEachUpdatePays) {
  // prior_kl ramped from 0 over 2 updates: with Q ≡ 0 and α1 = α3 = 0 the actor objective is −β_k mean_t KL,
  // so it is 0 at the first update, and the full anchor's closed form once the ramp is over.
  GradFixture f("gaussian", "embedding", [](LearnerConfig& c) {
    c.prior_kl = 0.5;
    c.prior_kl_start = 0;
    c.prior_kl_anneal_updates = 2;
    c.alpha1 = 0;
    c.alpha3 = 0;
  });
  zeroCriticOutput(f);
  UpdateStats s = f.learner->computeGradients(f.batch, f.noise);
  EXPECT_EQ(s.actor_objective, 0.0);
  EXPECT_EQ(f.learner->embeddingNet().grads().norm(), 0.0) << "β = 0 at update 0: nothing moves φ";
  EXPECT_GT(meanGaussianPriorKl(f), 0.1) << "the initial means are not at the prior";
  for (int k = 0; k < 3; ++k) f.learner->update(f.batch);  // updates 0, 1, 2: the ramp is over
  zeroCriticOutput(f);  // the updates trained the critic: Q ≡ 0 again
  s = f.learner->computeGradients(f.batch, f.noise);
  EXPECT_NEAR(-s.actor_objective, 0.5 * meanGaussianPriorKl(f), 1e-12);
}

TEST(LearnerConfig, PriorKlScheduleGoesLinearlyFromItsStartToPriorKl) {
  LearnerConfig c;
  c.prior_kl = 3.0;
  c.prior_kl_start = 0.0;
  c.prior_kl_anneal_updates = 1000;
  EXPECT_DOUBLE_EQ(c.priorKlAt(0), 0.0);
  EXPECT_DOUBLE_EQ(c.priorKlAt(250), 0.75);
  EXPECT_DOUBLE_EQ(c.priorKlAt(1000), 3.0);
  EXPECT_DOUBLE_EQ(c.priorKlAt(50000), 3.0);
  c.prior_kl_anneal_updates = 0;
  EXPECT_DOUBLE_EQ(c.priorKlAt(0), 3.0);
}

TEST(SkillLearnerGradients, ActorAtTheReplayZMatchesFiniteDifferencesOfBothObjectives) {
  // actor_z = replay: θ ascends the objective at the replay's stored z, φ the one at a fresh z.
  for (const std::string family : {"gaussian", "bernoulli"}) {
    GradFixture f(family, "embedding", [](LearnerConfig& c) { c.actor_z = ActorZ::kReplay; });
    EXPECT_LE(gradientError(*f.learner, f.learner->policyNet(), Loss::kActor, f.batch, f.noise), 1e-5) << family;
    EXPECT_LE(gradientError(*f.learner, f.learner->embeddingNet(), Loss::kEmbedding, f.batch, f.noise), 1e-5) << family;
    // the two objectives differ (the stored z is not the fresh one), and the fresh one is the default's
    GradFixture g(family);
    const UpdateStats sf = f.learner->computeGradients(f.batch, f.noise);
    const UpdateStats sg = g.learner->computeGradients(g.batch, g.noise);
    EXPECT_NE(sf.actor_objective, sf.embedding_objective) << family;
    EXPECT_DOUBLE_EQ(sf.embedding_objective, sg.actor_objective) << family;
  }
}

TEST(SkillLearner, MutualInformationRewardSubtractsAlpha2LogPFromTheAugmentedReward) {
  // r̂ = r + α2 (log q − log p(z|t)) + α3 H[π] against r̂ = r + α2 log q + α3 H[π]: on the same batch and
  // networks the mean r̂ differs by exactly −α2 mean log p(z|t).
  for (const std::string family : {"gaussian", "bernoulli"}) {
    GradFixture a(family);
    GradFixture b(family, "embedding", [](LearnerConfig& c) { c.inference_reward = InferenceReward::kMutualInformation; });
    const UpdateStats sa = a.learner->computeGradients(a.batch, a.noise);
    const UpdateStats sb = b.learner->computeGradients(b.batch, b.noise);
    EXPECT_EQ(sa.embedding_log_prob, sb.embedding_log_prob) << family;
    EXPECT_LT(sa.embedding_log_prob, -0.1) << family;  // a non-trivial term
    // r̂ is stored in float (the Retrace buffers): agreement to float rounding
    EXPECT_NEAR(sb.mean_r_hat - sa.mean_r_hat, -0.2 * sa.embedding_log_prob, 1e-6) << family;
    EXPECT_NE(sa.critic_loss, sb.critic_loss) << family;  // the targets changed
  }
}

TEST(SkillLearnerGradients, InferenceLossWithInputNoiseMatchesFiniteDifferences) {
  // inference.input_noise: q's input is [s^H; a] + σ ε_q with the update's fixed ε_q, so eq. 6 stays a
  // smooth function of ψ that the central differences can check.
  for (const std::string family : {"gaussian", "bernoulli"}) {
    GradFixture f(family, "embedding", [](LearnerConfig& c) { c.inference.input_noise = 0.3; });
    ASSERT_EQ(f.noise.eps_q.rows(), f.learner->inferenceNet().inputSize()) << family;
    EXPECT_LE(gradientError(*f.learner, f.learner->inferenceNet(), Loss::kInference, f.batch, f.noise), 1e-5) << family;
  }
}

TEST(SkillLearner, InferenceInputNoiseIsQsInputShiftedByTheDrawnNoise) {
  // The learner with input_noise σ sees what a noise-free learner sees on a batch whose s^H and a are shifted
  // by σ ε_q: the same log q and the same gradient into ψ (to the float rounding of the shifted batch).
  // Without the noise (input_noise 0) nothing is drawn, and log q differs.
  for (const std::string family : {"gaussian", "bernoulli"}) {
    GradFixture a(family, "embedding", [](LearnerConfig& c) { c.inference.input_noise = 0.3; });
    GradFixture b(family);
    EXPECT_EQ(b.noise.eps_q.size(), 0) << family;
    EXPECT_EQ(a.noise.eps_z, b.noise.eps_z) << family;  // drawn after the others: their draws are unchanged
    const Eigen::MatrixXd shift = 0.3 * a.noise.eps_q;
    const Eigen::Index hs = b.batch.s_history.rows();
    const UpdateStats before = b.learner->computeGradients(b.batch, b.noise);
    b.batch.s_history += shift.topRows(hs).cast<float>();
    b.batch.u += shift.bottomRows(shift.rows() - hs).cast<float>();
    const UpdateStats sa = a.learner->computeGradients(a.batch, a.noise);
    const UpdateStats sb = b.learner->computeGradients(b.batch, b.noise);
    EXPECT_GT(std::abs(sa.inference_log_likelihood - before.inference_log_likelihood), 1e-3) << family;
    EXPECT_NEAR(sa.inference_log_likelihood, sb.inference_log_likelihood, 1e-5) << family;
    const Eigen::VectorXd ga = a.learner->inferenceNet().grads(), gb = b.learner->inferenceNet().grads();
    EXPECT_LE((ga - gb).cwiseAbs().maxCoeff(), 1e-5 * ga.cwiseAbs().maxCoeff()) << family;
  }
}

TEST(SkillLearner, InferenceWithoutTheActionReadsTheStatesAlone) {
  // inference.reads_action = false: q's input is s^H alone (S (H + 1) rows), so log q and ψ's gradient do not
  // change when the batch's actions do, while the default q on [s^H; a] does change. Eq. 6's gradient still
  // matches the central differences.
  for (const std::string family : {"gaussian", "bernoulli"}) {
    GradFixture a(family, "embedding", [](LearnerConfig& c) { c.inference.reads_action = false; });
    GradFixture b(family);
    const Eigen::Index hs = a.batch.s_history.rows();
    EXPECT_EQ(a.learner->inferenceNet().inputSize(), hs) << family;
    EXPECT_EQ(b.learner->inferenceNet().inputSize(), hs + a.batch.u.rows()) << family;
    EXPECT_LE(gradientError(*a.learner, a.learner->inferenceNet(), Loss::kInference, a.batch, a.noise), 1e-5) << family;
    const UpdateStats a0 = a.learner->computeGradients(a.batch, a.noise);
    const Eigen::VectorXd ga0 = a.learner->inferenceNet().grads();
    const UpdateStats b0 = b.learner->computeGradients(b.batch, b.noise);
    a.batch.u.array() += 0.7f;
    b.batch.u.array() += 0.7f;
    const UpdateStats a1 = a.learner->computeGradients(a.batch, a.noise);
    const UpdateStats b1 = b.learner->computeGradients(b.batch, b.noise);
    EXPECT_EQ(a1.inference_log_likelihood, a0.inference_log_likelihood) << family;
    EXPECT_EQ(a.learner->inferenceNet().grads(), ga0) << family;
    EXPECT_GT(std::abs(b1.inference_log_likelihood - b0.inference_log_likelihood), 1e-4) << family;
  }
}

TEST(SkillLearner, CondInitScaleMultipliesOnlyThePoliciesFirstWeightsFromZOrT) {
  // policy.cond_init_scale = 3: the first layer's weights from z (task-id: from one-hot t) start 3× the plain
  // init's, drawn from the same stream; the weights from s, every other layer and every other network do not move.
  for (const std::string variant : {"embedding", "task-id"}) {
    GradFixture a("gaussian", variant, [](LearnerConfig& c) { c.policy.cond_init_scale = 3.0; });
    GradFixture b("gaussian", variant);
    const auto& pa = a.learner->policyNet();
    const auto& pb = b.learner->policyNet();
    const int S = 3, cond = 2;  // the toy spec: 3 state rows; z_size 2, or T = 2 tasks
    ASSERT_EQ(pa.weights(0).cols(), S + cond) << variant;
    EXPECT_EQ(pa.weights(0).leftCols(S), pb.weights(0).leftCols(S)) << variant;
    const Eigen::MatrixXd ratio = pa.weights(0).rightCols(cond).array() / pb.weights(0).rightCols(cond).array();
    EXPECT_LE((ratio.array() - 3.0).abs().maxCoeff(), 1e-12) << variant;
    EXPECT_GT(pb.weights(0).rightCols(cond).cwiseAbs().minCoeff(), 0.0) << variant;
    for (int l = 1; l < pa.layerCount(); ++l) EXPECT_EQ(pa.weights(l), pb.weights(l)) << variant << " layer " << l;
    for (int l = 0; l < pa.layerCount(); ++l) EXPECT_EQ(pa.bias(l), pb.bias(l)) << variant << " layer " << l;
    EXPECT_EQ(a.learner->criticNet().params(), b.learner->criticNet().params()) << variant;
  }
}

TEST(SkillLearner, PerTaskEmbeddingTableHoldsTheSharedBiasAtZero) {
  // embedding.shared_bias = false: the init folds the bias into each task's column (the same per-task parameters
  // as the shared-bias init), the bias's gradient is 0 where the shared bias gets the sum of the tasks' columns'
  // (one-hot inputs), the columns' gradients are the shared-bias learner's, and after Adam steps the bias is
  // still 0.
  for (const std::string family : {"gaussian", "bernoulli"}) {
    // log σ starts at −0.3, so the Gaussian's bias is not 0 at init and the fold is seen
    GradFixture shared(family, "embedding", [](LearnerConfig& c) { c.embedding.init_log_std = -0.3; });
    GradFixture table(family, "embedding", [](LearnerConfig& c) {
      c.embedding.init_log_std = -0.3;
      c.embedding.shared_bias = false;
    });
    auto& es = shared.learner->embeddingNet();
    auto& et = table.learner->embeddingNet();
    const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(es.inputSize(), es.inputSize());
    EXPECT_LE((es.forward(I) - et.forward(I)).cwiseAbs().maxCoeff(), 1e-15) << family;
    EXPECT_TRUE(et.bias(0).isZero()) << family;
    if (family == "gaussian") {
      EXPECT_GT(es.bias(0).cwiseAbs().maxCoeff(), 0.1);
    }
    shared.learner->computeGradients(shared.batch, shared.noise);
    table.learner->computeGradients(table.batch, table.noise);
    const Eigen::MatrixXd gw = es.weightGrad(0);
    EXPECT_GT(gw.cwiseAbs().maxCoeff(), 1e-8) << family << ": the embedding must get a gradient";
    EXPECT_LE((es.biasGrad(0) - gw.rowwise().sum()).cwiseAbs().maxCoeff(), 1e-12) << family;
    EXPECT_LE((et.weightGrad(0) - gw).cwiseAbs().maxCoeff(), 1e-12) << family;
    EXPECT_TRUE(et.biasGrad(0).isZero()) << family;
    table.learner->applyGradients();
    for (int k = 0; k < 3; ++k) table.learner->update(table.batch);
    EXPECT_TRUE(et.bias(0).isZero()) << family;
    EXPECT_GT((et.forward(I) - es.forward(I)).cwiseAbs().maxCoeff(), 1e-8) << family << ": the table must move";
  }
}

TEST(SkillLearner, FitInferenceTakesOneAdamStepOfEq6OnQAlone) {
  // fitInference: the returned mean log q is the update's (before its step), ψ moves by one Adam step on eq. 6's
  // gradient (the one computeGradients gives), and no other network moves.
  for (const std::string family : {"gaussian", "bernoulli"}) {
    GradFixture a(family), b(family);
    const Eigen::VectorXd policy0 = a.learner->policyNet().params(), critic0 = a.learner->criticNet().params(),
                          embedding0 = a.learner->embeddingNet().params();
    const double log_q = a.learner->fitInference(a.batch);
    const UpdateStats stats = b.learner->computeGradients(b.batch, b.noise);
    EXPECT_NEAR(log_q, stats.inference_log_likelihood, 1e-12) << family;
    Eigen::VectorXd psi = b.learner->inferenceNet().params();
    Adam<double> adam(psi.size(), {b.config.inference.learning_rate});
    adam.step(psi, b.learner->inferenceNet().grads());
    EXPECT_GT((psi - b.learner->inferenceNet().params()).cwiseAbs().maxCoeff(), 1e-6) << family << ": ψ must move";
    EXPECT_LE((a.learner->inferenceNet().params() - psi).cwiseAbs().maxCoeff(), 1e-12) << family;
    EXPECT_EQ(a.learner->policyNet().params(), policy0) << family;
    EXPECT_EQ(a.learner->criticNet().params(), critic0) << family;
    EXPECT_EQ(a.learner->embeddingNet().params(), embedding0) << family;
    EXPECT_EQ(a.learner->updates(), 0) << family;
  }
}

TEST(SkillLearner, AQBatchTakesEq6AndLeavesEveryOtherGradientOnTheUpdatesBatch) {
  // inference.recent_transitions (recent_weight 1): computeGradients(batch, noise, &q_batch) gives the critic,
  // policy and embedding gradients of computeGradients(batch, noise), q's gradient of computeGradients(q_batch,
  // noise) and the reward's mean log q of `batch`. The two batches differ, so a mix-up fails.
  for (const std::string family : {"gaussian", "bernoulli"}) {
    GradFixture f(family, "embedding", [](LearnerConfig& c) { c.inference.input_noise = 0.1; });
    ReplayBuffer replay(3, 2, f.learner->zSize());
    Rng rng(77);
    fillReplay(replay, 3, 2, f.learner->zSize(), 2, family == "bernoulli", rng);
    ReplayBatch q_batch;
    replay.sample(f.config.batch_size, f.config.retrace.sequence_length, f.config.inference.history, rng, q_batch);
    ASSERT_NE(q_batch.z, f.batch.z);
    const UpdateStats own = f.learner->computeGradients(f.batch, f.noise);
    const Eigen::VectorXd critic = f.learner->criticNet().grads(), policy = f.learner->policyNet().grads(),
                          embedding = f.learner->embeddingNet().grads(), q_own = f.learner->inferenceNet().grads();
    f.learner->computeGradients(q_batch, f.noise);
    const Eigen::VectorXd q_other = f.learner->inferenceNet().grads();
    ASSERT_GT((q_other - q_own).cwiseAbs().maxCoeff(), 1e-6) << family;
    const UpdateStats mixed = f.learner->computeGradients(f.batch, f.noise, &q_batch);
    EXPECT_EQ(mixed.inference_log_likelihood, own.inference_log_likelihood) << family;
    EXPECT_EQ(mixed.critic_loss, own.critic_loss) << family;
    EXPECT_EQ(f.learner->criticNet().grads(), critic) << family;
    EXPECT_EQ(f.learner->policyNet().grads(), policy) << family;
    EXPECT_EQ(f.learner->embeddingNet().grads(), embedding) << family;
    EXPECT_LE((f.learner->inferenceNet().grads() - q_other).cwiseAbs().maxCoeff(), 1e-12) << family;
    // inference.recent_weight = 0.3: q's gradient is 0.3 of the recent batch's and 0.7 of the update's batch's
    GradFixture g(family, "embedding", [](LearnerConfig& c) {
      c.inference.input_noise = 0.1;
      c.inference.recent_weight = 0.3;
    });
    g.learner->computeGradients(g.batch, g.noise, &q_batch);
    EXPECT_LE((g.learner->inferenceNet().grads() - (0.3 * q_other + 0.7 * q_own)).cwiseAbs().maxCoeff(), 1e-12)
        << family;
    EXPECT_EQ(g.learner->criticNet().grads(), critic) << family;
  }
}

// The fresh-q probe's premise (experiments/didactic.h, probe_rollouts): a q fitted by fitInference to episodes
// whose states show z infers z far below the task-mean predictor's σ-scaled error √(2/π) ≈ 0.798, and to episodes
// whose states show the task but not z it does about as well as that predictor, and no better.
double probeScaledError(bool states_show_z) {
  const int S = 2, A = 1, T = 2, L = 10;
  dynamics::EnvSpec spec = toySpec(S, A, T);
  spec.horizon = L;
  LearnerConfig c;
  c.embedding.z_size = 2;
  c.inference.hidden = {32, 32};
  c.inference.history = 0;
  c.inference.learning_rate = 3e-3;
  c.batch_size = 16;
  c.retrace.sequence_length = 5;
  SkillLearner q(spec, c, 3);
  const double sigma = 0.5;
  Rng rng(9);
  std::normal_distribution<float> n(0, 1);
  auto episode = [&](int task) {
    Episode ep;
    ep.task = task;
    const Eigen::VectorXf z = Eigen::VectorXf::NullaryExpr(2, [&] { return float((task ? 1 : -1) + sigma * n(rng)); });
    ep.z = z;
    ep.observations = Eigen::MatrixXf::NullaryExpr(S, L, [&] { return 0.05f * n(rng); });
    // the states show z, or only the task (q has no other access to t), as a skill that ignores z would
    if (states_show_z) ep.observations.colwise() += z;
    else ep.observations.colwise() += Eigen::VectorXf::Constant(S, task ? 1.0f : -1.0f);
    ep.actions = Eigen::MatrixXf::NullaryExpr(A, L, [&] { return n(rng); });
    ep.rewards = Eigen::VectorXf::Zero(L);
    ep.log_b_u = Eigen::VectorXf::Zero(L);
    ep.log_b_z = Eigen::VectorXf::Zero(1);
    ep.final_observation = ep.observations.col(L - 1);
    return ep;
  };
  ReplayBuffer fit_set(S, A, 2, 400 * L);
  for (int e = 0; e < 400; ++e) fit_set.add(episode(e % T));
  ReplayBatch batch;
  for (int u = 0; u < 3000; ++u) {
    fit_set.sample(c.batch_size, c.retrace.sequence_length, 0, rng, batch);
    q.fitInference(batch);
  }
  double sum = 0;
  int count = 0;
  for (int e = 0; e < 200; ++e) {  // held-out episodes
    const Episode ep = episode(e % T);
    for (int i = 0; i < L; ++i, ++count)
      sum += (q.inferenceMean(ep.observations.col(i), ep.actions.col(i)) - ep.z.col(0)).cwiseAbs().sum() / (2 * sigma);
  }
  return sum / count;
}

TEST(SkillLearner, AFreshQReadsZWhereTheStatesShowItAndOnlyTheTaskMeanWhereTheyDoNot) {
  EXPECT_LT(probeScaledError(true), 0.3);
  const double blind = probeScaledError(false);
  EXPECT_GT(blind, 0.798 - 0.06);
  EXPECT_LT(blind, 0.798 + 0.15);
}

TEST(LearnerConfig, InputNoiseRampGoesLinearlyFromZeroToInputNoise) {
  InferenceConfig c;
  c.input_noise = 0.2;
  EXPECT_DOUBLE_EQ(c.inputNoiseAt(0), 0.2);  // no ramp: the full noise from the first update
  c.input_noise_ramp_updates = 100;
  EXPECT_DOUBLE_EQ(c.inputNoiseAt(0), 0.0);
  EXPECT_DOUBLE_EQ(c.inputNoiseAt(25), 0.05);
  EXPECT_DOUBLE_EQ(c.inputNoiseAt(100), 0.2);
  EXPECT_DOUBLE_EQ(c.inputNoiseAt(1000), 0.2);
}

TEST(SkillLearner, RampedInputNoiseStartsAtZeroInTheUpdate) {
  // At update 0 of a ramp q sees the noise-free input: log q equals the noise-free learner's on the same batch,
  // while the unramped noise changes it.
  for (const std::string family : {"gaussian", "bernoulli"}) {
    GradFixture ramped(family, "embedding", [](LearnerConfig& c) {
      c.inference.input_noise = 0.3;
      c.inference.input_noise_ramp_updates = 10;
    });
    GradFixture full(family, "embedding", [](LearnerConfig& c) { c.inference.input_noise = 0.3; });
    GradFixture none(family);
    const double lr = ramped.learner->computeGradients(ramped.batch, ramped.noise).inference_log_likelihood;
    const double lf = full.learner->computeGradients(full.batch, full.noise).inference_log_likelihood;
    const double ln = none.learner->computeGradients(none.batch, none.noise).inference_log_likelihood;
    EXPECT_EQ(lr, ln) << family;
    EXPECT_GT(std::abs(lf - ln), 1e-3) << family;
  }
}

TEST(LearnerConfig, Alpha2ScheduleGoesLinearlyFromItsStartToAlpha2) {
  LearnerConfig c;
  c.alpha2 = 0.1;
  c.alpha2_start = 1.0;
  c.alpha2_anneal_updates = 100;
  EXPECT_DOUBLE_EQ(c.alpha2At(0), 1.0);
  EXPECT_DOUBLE_EQ(c.alpha2At(50), 0.55);
  EXPECT_DOUBLE_EQ(c.alpha2At(100), 0.1);
  EXPECT_DOUBLE_EQ(c.alpha2At(1000), 0.1);
  c.variant = Variant::kNoKl;
  EXPECT_EQ(c.alpha2At(0), 0.0);
  c.variant = Variant::kEmbedding;
  c.alpha2_anneal_updates = 0;
  EXPECT_DOUBLE_EQ(c.alpha2At(0), 0.1);
}

TEST(SkillLearner, UpdateReportsTheAlpha2ItUsedUnderTheSchedule) {
  GradFixture f("gaussian", "embedding", [](LearnerConfig& c) {
    c.alpha2_start = 2.0;
    c.alpha2_anneal_updates = 4;
  });
  std::vector<double> used;
  for (int k = 0; k < 5; ++k) used.push_back(f.learner->update(f.batch).alpha2);
  // α2 = 0.2 after the schedule; 2.0, 1.55, 1.1, 0.65 before
  EXPECT_NEAR(used[0], 2.0, 1e-12);
  EXPECT_NEAR(used[1], 1.55, 1e-12);
  EXPECT_NEAR(used[4], 0.2, 1e-12);
}

TEST(SkillLearner, FlatVariantRejectsSeveralTasks) {
  LearnerConfig c;
  c.variant = Variant::kFlat;
  EXPECT_THROW(SkillLearner(toySpec(3, 2, 2), c, 1), std::invalid_argument);
}

TEST(SkillLearner, NonFiniteBatchSkipsTheUpdateAndCountsIt) {
  LearnerConfig c;
  c.policy.hidden = {8};
  c.critic.hidden = {8};
  c.inference.hidden = {8};
  c.batch_size = 2;
  c.retrace.sequence_length = 2;
  SkillLearner learner(toySpec(3, 2, 2), c, 3);
  Rng rng(1);
  ReplayBuffer replay(3, 2, learner.zSize());
  fillReplay(replay, 3, 2, learner.zSize(), 2, false, rng);
  ReplayBatch batch;
  replay.sample(2, 2, c.inference.history, rng, batch);
  batch.r.setConstant(NAN);
  const Eigen::VectorXf before = learner.policyNet().params();
  EXPECT_TRUE(learner.update(batch).skipped);
  EXPECT_EQ(learner.skippedUpdates(), 1);
  EXPECT_EQ(learner.updates(), 0);
  EXPECT_TRUE((learner.policyNet().params().array() == before.array()).all());
}

// --- relabelling (replay.relabel_fraction, SkillLearner::relabel) ---

// A reward that tells tasks and steps apart: 10 t' plus the next observation's first coordinate.
bool toyTaskReward(int task, const Eigen::Ref<const Eigen::VectorXd>& next, double& r) {
  r = 10.0 * task + next[0];
  return true;
}

TEST(SkillLearnerRelabel, FractionZeroLeavesTheBatchAndTheLearnersRandomStreamAlone) {
  GradFixture f("gaussian"), g("gaussian");
  const ReplayBatch before = f.batch;
  EXPECT_EQ(f.learner->relabel(f.batch, toyTaskReward), 0);
  EXPECT_TRUE((f.batch.task.array() == before.task.array()).all());
  EXPECT_TRUE((f.batch.r.array() == before.r.array()).all());
  EXPECT_TRUE((f.batch.z.array() == before.z.array()).all());
  EXPECT_TRUE((f.batch.relabelled.array() == 0).all());
  // the next noise is what a learner that never relabelled draws
  UpdateNoise<double> nf, ng;
  f.learner->drawNoise(f.batch, nf);
  g.learner->drawNoise(g.batch, ng);
  EXPECT_TRUE((nf.eps_a.array() == ng.eps_a.array()).all());
}

TEST(SkillLearnerRelabel, ARelabelledSequenceTakesAnotherTaskItsRewardAndAFreshZ) {
  for (const std::string family : {"gaussian", "bernoulli"}) {
    GradFixture f(family, "embedding", [](LearnerConfig& c) { c.replay.relabel_fraction = 1.0; });
    const ReplayBatch before = f.batch;
    const int N = f.batch.sequence_length;
    ASSERT_EQ(f.learner->relabel(f.batch, toyTaskReward), f.batch.batch_size) << family;
    for (int b = 0; b < f.batch.batch_size; ++b) {
      const int to = f.batch.task[b * N];
      EXPECT_NE(to, before.task[b * N]) << family << " sequence " << b;  // two tasks: the other one
      const Eigen::VectorXf z = f.batch.z.col(b * N);
      EXPECT_NEAR(f.batch.log_b_z[b * N], f.learner->latentLogProb(to, z.cast<double>()), 1e-5) << family;
      for (int j = 0; j < N; ++j) {
        const int i = b * N + j;
        EXPECT_EQ(f.batch.task[i], to);
        EXPECT_EQ(f.batch.relabelled[i], 1.0f);
        EXPECT_TRUE((f.batch.z.col(i).array() == z.array()).all());
        EXPECT_TRUE((f.batch.s.col(i).array() == before.s.col(i).array()).all());
        EXPECT_TRUE((f.batch.u.col(i).array() == before.u.col(i).array()).all());
        EXPECT_EQ(f.batch.log_b_u[i], before.log_b_u[i]);
        if (f.batch.valid[i] > 0)
          EXPECT_FLOAT_EQ(f.batch.r[i], static_cast<float>(10.0 * to + before.s_next(0, i))) << family << " column " << i;
        else
          EXPECT_EQ(f.batch.r[i], before.r[i]);  // padding keeps its 0
      }
    }
  }
  // A task-id learner relabels the task alone (it has no z).
  GradFixture t("gaussian", "task-id", [](LearnerConfig& c) { c.replay.relabel_fraction = 1.0; });
  const ReplayBatch before = t.batch;
  t.learner->relabel(t.batch, toyTaskReward);
  EXPECT_TRUE((t.batch.task.array() != before.task.array()).all());
}

// A three-task learner (z of 2 dimensions) relabelling 40 sequences of N steps per batch, and its replay.
LearnerConfig threeTaskRelabelConfig(int N, double fraction) {
  LearnerConfig c;
  c.embedding.z_size = 2;
  c.batch_size = 40;
  c.retrace.sequence_length = N;
  c.replay.relabel_fraction = fraction;
  return c;
}
void fillThreeTaskReplay(ReplayBuffer& replay, Rng& rng) { fillReplay(replay, 3, 2, 2, 3, false, rng); }

TEST(SkillLearnerRelabel, TheNewTaskIsUniformOverTheOthersAndTheFractionHolds) {
  const LearnerConfig c = threeTaskRelabelConfig(2, 0.25);
  SkillLearnerT<double> learner(toySpec(3, 2, 3), c, 3);
  Rng rng(9);
  ReplayBuffer replay(3, 2, 2);
  fillThreeTaskReplay(replay, rng);
  int relabelled = 0, sequences = 0;
  int moved[3][3] = {};
  ReplayBatch batch;
  for (int k = 0; k < 100; ++k) {
    replay.sample(c.batch_size, c.retrace.sequence_length, 0, rng, batch);
    const Eigen::VectorXi from = batch.task;
    relabelled += learner.relabel(batch, toyTaskReward);
    sequences += c.batch_size;
    for (int b = 0; b < c.batch_size; ++b)
      if (batch.relabelled[2 * b] > 0) ++moved[from[2 * b]][batch.task[2 * b]];
  }
  EXPECT_NEAR(double(relabelled) / sequences, 0.25, 0.03);  // 4,000 draws: σ ≈ 0.007
  for (int a = 0; a < 3; ++a) {
    EXPECT_EQ(moved[a][a], 0);
    const int b = (a + 1) % 3, d = (a + 2) % 3, n = moved[a][b] + moved[a][d];
    ASSERT_GT(n, 100);
    EXPECT_NEAR(double(moved[a][b]) / n, 0.5, 0.12) << "from task " << a;
  }
}

// relabel_to = rewarded: a sequence goes to another task only if some valid step of it pays that task.
TEST(SkillLearnerRelabel, RewardedRelabelsASequenceOnlyToATaskThatSomeOfItsStepsPay) {
  LearnerConfig c = threeTaskRelabelConfig(3, 1.0);
  c.replay.relabel_to = RelabelTo::kRewarded;
  SkillLearnerT<double> learner(toySpec(3, 2, 3), c, 3);
  Rng rng(4);
  ReplayBuffer replay(3, 2, 2);
  fillThreeTaskReplay(replay, rng);
  // only task 1 pays, and only where the next observation's first coordinate is above 0.5
  auto pays = [](int task, const Eigen::Ref<const Eigen::VectorXd>& next, double& r) {
    r = task == 1 && next[0] > 0.5 ? 1.0 : 0.0;
    return true;
  };
  int moved = 0, kept_paid = 0;
  ReplayBatch batch;
  for (int k = 0; k < 20; ++k) {
    replay.sample(c.batch_size, c.retrace.sequence_length, 0, rng, batch);
    const ReplayBatch before = batch;
    learner.relabel(batch, pays);
    for (int b = 0; b < c.batch_size; ++b) {
      const int i0 = 3 * b;
      bool paid = false;
      for (int j = 0; j < 3; ++j) paid |= before.valid[i0 + j] > 0 && before.s_next(0, i0 + j) > 0.5f;
      const bool should = paid && before.task[i0] != 1;
      EXPECT_EQ(batch.relabelled[i0] > 0, should) << "sequence " << b;
      EXPECT_EQ(batch.task[i0], should ? 1 : before.task[i0]);
      if (should) {
        ++moved;
        float sum = 0;
        for (int j = 0; j < 3; ++j) sum += batch.r[i0 + j];
        EXPECT_GT(sum, 0.0f);
      } else {
        kept_paid += paid;
        EXPECT_EQ(batch.r[i0], before.r[i0]);
      }
    }
  }
  EXPECT_GT(moved, 20);
  EXPECT_GT(kept_paid, 0);  // task 1's own paid sequences stay task 1's
}

TEST(SkillLearnerRelabel, ARewardTheSceneCannotGiveIsAnErrorNamingTheKey) {
  GradFixture f("gaussian", "embedding", [](LearnerConfig& c) { c.replay.relabel_fraction = 1.0; });
  try {
    f.learner->relabel(f.batch, [](int, const Eigen::Ref<const Eigen::VectorXd>&, double&) { return false; });
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("replay.relabel_fraction"), std::string::npos) << e.what();
  }
}

// Eq. 6 is not fitted on relabelled columns: q's gradient ignores their z, and (the check that this test can fail)
// the same columns not marked relabelled do move it.
TEST(SkillLearnerRelabel, QIsNotFittedOnRelabelledColumns) {
  GradFixture f("gaussian");
  const int N = f.batch.sequence_length;
  ReplayBatch marked = f.batch;
  for (int j = 0; j < N; ++j) marked.relabelled[j] = 1.0f;  // sequence 0
  ReplayBatch shifted = marked;
  for (int j = 0; j < N; ++j) shifted.z.col(j).array() += 0.7f;
  ReplayBatch unmarked = shifted;
  unmarked.relabelled.setZero();
  ASSERT_GT(f.batch.valid.head(N).sum(), 0);
  auto qGrad = [&](const ReplayBatch& b) {
    f.learner->computeGradients(b, f.noise);
    return Eigen::VectorXd(f.learner->inferenceNet().grads());
  };
  const Eigen::VectorXd g_marked = qGrad(marked), g_shifted = qGrad(shifted), g_unmarked = qGrad(unmarked);
  EXPECT_LT((g_marked - g_shifted).cwiseAbs().maxCoeff(), 1e-12 * (1 + g_marked.cwiseAbs().maxCoeff()));
  EXPECT_GT((g_unmarked - g_shifted).cwiseAbs().maxCoeff(), 1e-6 * g_marked.cwiseAbs().maxCoeff());
  // and the mean log q it reports is over the remaining columns: eq. 6's loss, whose gradient this is
  const double err = gradientError(*f.learner, f.learner->inferenceNet(), Loss::kInference, shifted, f.noise);
  EXPECT_LT(err, 1e-5);
}


// A 1-D reach: one step per episode, reward −(a − 0.6)², so the optimal mean action is 0.6 for any entropy
// weight (the entropy bonus does not depend on the mean).
class Reach1D final : public dynamics::Environment {
 public:
  Reach1D() {
    spec_.name = "reach1d";
    spec_.observation_size = 1;
    spec_.action_size = 1;
    spec_.action_low = Eigen::VectorXd::Constant(1, -1.0);
    spec_.action_high = Eigen::VectorXd::Constant(1, 1.0);
    spec_.task_count = 1;
    spec_.horizon = 1;
  }
  const dynamics::EnvSpec& spec() const override { return spec_; }
  Eigen::VectorXd reset(int, Rng&) override { return Eigen::VectorXd::Zero(1); }
  dynamics::StepResult step(const Eigen::VectorXd& a) override {
    const double u = std::clamp(a[0], -1.0, 1.0);
    ++counters_.steps;
    dynamics::StepResult r;
    r.observation = Eigen::VectorXd::Zero(1);
    r.reward = -(u - 0.6) * (u - 0.6);
    r.terminal = true;
    return r;
  }
  std::unique_ptr<dynamics::Environment> clone() const override { return std::make_unique<Reach1D>(); }
  const dynamics::EnvCounters& counters() const override { return counters_; }
  int task() const override { return 0; }

 private:
  dynamics::EnvSpec spec_;
  dynamics::EnvCounters counters_;
};

TEST(SkillLearner, FlatLearnerFindsTheOptimalMeanActionOfA1DReach) {
  LearnerConfig c;
  c.variant = Variant::kFlat;
  c.policy.hidden = {32, 32};
  c.critic.hidden = {64, 64};
  c.policy.learning_rate = c.critic.learning_rate = 1e-3;
  c.retrace.sequence_length = 1;
  c.batch_size = 32;
  c.alpha3 = 1e-3;
  c.critic.target_period = 20;
  c.trainer.warmup_steps = 200;
  c.trainer.replay_ratio = 1.0;
  Trainer trainer(Reach1D().spec(), c, 7);
  Reach1D env;
  const auto t0 = std::chrono::steady_clock::now();
  trainer.train(env, 6000);
  Eigen::VectorXf mean(1), log_std(1);
  trainer.learner().policyDistribution(Eigen::VectorXf::Zero(1), Eigen::VectorXf(), mean, log_std);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("reach: mean action %.3f (optimum 0.6), log std %.2f, %.1f s\n", mean[0], log_std[0], seconds);
  EXPECT_NEAR(mean[0], 0.6, 0.1);
}

}  // namespace
}  // namespace skillspace::agent

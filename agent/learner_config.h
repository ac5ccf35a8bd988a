// Configuration of the skill-embedding learner (paper sections 3-4, appendix A.2-A.5, Table 1; docs/DESIGN.md
// "The algorithm"). Plain structs with the defaults at the declaration; `visit` lists every key (see
// experiments/config_io.h), `validate()` throws std::invalid_argument naming the key.
// Keys, relative to the section the study puts LearnerConfig under (usually `learner`):
//   variant, alpha1..3, batch_size, seed_offset,
//   embedding.*, policy.*, critic.*, inference.*, retrace.*, replay.*, actor.*, trainer.*
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "agent/config_check.h"
#include "agent/distributions.h"
#include "agent/replay_buffer.h"
#include "agent/retrace.h"
#include "dynamics/choice.h"

namespace skillspace::agent {

// The choices of the learner's config, each an enum with its TOML names (dynamics/choice.h).
// variant: embedding (the method); no-kl (α2 = 0, q_ψ trained as a probe only); task-id (policy on
// one-hot t, no z); flat (one task, no t and no z: the from-scratch baseline).
enum class Variant { kEmbedding, kNoKl, kTaskId, kFlat };
// embedding.family: gaussian (mean, log-std) | bernoulli (d_z logits, binary Concrete).
enum class Family { kGaussian, kBernoulli };
// inference_reward, actor_z and bound_gradient: see LearnerConfig.
enum class InferenceReward { kLogQ, kMutualInformation };
enum class ActorZ { kFresh, kReplay };
// bound_gradient: BoundGradient of agent/distributions.h.

SKILLSPACE_CHOICES(Variant, {Variant::kEmbedding, "embedding"}, {Variant::kNoKl, "no-kl"}, {Variant::kTaskId, "task-id"},
                   {Variant::kFlat, "flat"})
SKILLSPACE_CHOICES(Family, {Family::kGaussian, "gaussian"}, {Family::kBernoulli, "bernoulli"})
SKILLSPACE_CHOICES(InferenceReward, {InferenceReward::kLogQ, "log-q"},
                   {InferenceReward::kMutualInformation, "mutual-information"})
SKILLSPACE_CHOICES(ActorZ, {ActorZ::kFresh, "fresh"}, {ActorZ::kReplay, "replay"})
SKILLSPACE_CHOICES(BoundGradient, {BoundGradient::kInward, "inward"}, {BoundGradient::kZero, "zero"})

namespace detail {
inline void requireHidden(const std::vector<int>& h, const char* key) {
  for (int n : h)
    if (n < 1 || n > 4096)
      throw std::invalid_argument(std::string("config: ") + key + " entries must be in [1, 4096], got " +
                                  std::to_string(n));
}
}  // namespace detail

// embedding.*: p_φ(z|t), a linear map from one-hot(t) to the distribution parameters.
struct EmbeddingConfig {
  Family family = Family::kGaussian;  // gaussian (mean, log-std) | bernoulli (d_z logits, binary Concrete)
  int z_size = 3;                   // d_z (docs/DESIGN.md: 3 for both families)
  double learning_rate = 1e-4;      // Table 1
  double log_std_min = -5.0;        // docs/DESIGN.md: Gaussian log-std clamped to [-5, 2]
  double log_std_max = 2.0;
  double init_log_std = 0.0;        // Gaussian: log σ of every task at initialization (0: σ = 1, the prior's)
  double init_mean_scale = 1.0;     // Gaussian: the initial means are this times a Glorot-random map of one-hot(t)
                                    // (1: the old init; 0: every task starts at the prior's mean 0)
  bool shared_bias = true;          // true: the linear map's bias, shared by every task, moves all tasks' parameters
                                    // alike; false: a per-task table (each task's parameters are its own column
                                    // of the map, the bias stays 0)
  double temperature = 0.5;         // τ of the binary Concrete relaxation
  double logit_bound = 10.0;        // Bernoulli logits clamped to ±bound (saturation, docs/DESIGN.md pitfalls)
  bool straight_through = true;     // networks see hard z (true) or the relaxed z̃ (false: a smooth
                                    // surrogate, used by the gradient check of the Concrete path)
  template <class V>
  void visit(V& v) {
    v.field("family", family);
    v.field("z_size", z_size, 1, 64);
    v.field("learning_rate", learning_rate, 1e-12, 1.0);  // > 0: Adam refuses 0
    v.field("log_std_min", log_std_min, -20.0, 20.0);
    v.field("log_std_max", log_std_max, -20.0, 20.0);
    v.field("init_log_std", init_log_std, -20.0, 20.0);
    v.field("init_mean_scale", init_mean_scale, 0.0, 100.0);
    v.field("shared_bias", shared_bias);
    v.field("temperature", temperature, 1e-3, 100.0);
    v.field("logit_bound", logit_bound, 1e-3, 1e3);
    v.field("straight_through", straight_through);
  }
  void validate() const {
    if (!(log_std_min < log_std_max))
      throw std::invalid_argument("config: embedding.log_std_min must be below embedding.log_std_max");
    if (!(init_log_std > log_std_min && init_log_std < log_std_max))
      throw std::invalid_argument("config: embedding.init_log_std must lie strictly between embedding.log_std_min and "
                                  "embedding.log_std_max, got " + std::to_string(init_log_std));
  }
};

// policy.*: π_θ(a|s,z), MLP on [s, z] with a diagonal Gaussian head; mean = center + half_range·tanh(·).
struct PolicyConfig {
  std::vector<int> hidden = {100, 100};  // Table 1
  double learning_rate = 1e-4;
  double log_std_min = -5.0;  // the upper clamp is log(half the action range) (docs/DESIGN.md)
  double init_log_std = -0.5;  // bias of the raw log-std head at init (inside the clamp, below log(bound))
  // The first layer's initial weights from z (task-id: from one-hot t) are multiplied by this, so that the codes'
  // initial actions differ by more than the state's share (1: the plain He init). Only the start changes.
  double cond_init_scale = 1.0;
  template <class V>
  void visit(V& v) {
    v.field("hidden", hidden, 1, 4096);
    v.field("learning_rate", learning_rate, 1e-12, 1.0);  // > 0: Adam refuses 0
    v.field("log_std_min", log_std_min, -20.0, 5.0);
    v.field("init_log_std", init_log_std, -20.0, 5.0);
    v.field("cond_init_scale", cond_init_scale, 0.0, 100.0);
  }
  void validate() const { detail::requireHidden(hidden, "policy.hidden"); }
};

// critic.*: Q_ω(s,a;z,t), MLP on [s, a, z, one-hot t], with a target copy ω'.
struct CriticConfig {
  std::vector<int> hidden = {200, 200};  // Table 1
  double learning_rate = 1e-4;
  int target_period = 100;  // updates between copies ω' ← ω
  template <class V>
  void visit(V& v) {
    v.field("hidden", hidden, 1, 4096);
    v.field("learning_rate", learning_rate, 1e-12, 1.0);  // > 0: Adam refuses 0
    v.field("target_period", target_period, 1, 1000000);
  }
  void validate() const { detail::requireHidden(hidden, "critic.hidden"); }
};

// inference.*: q_ψ(z|a, s^H), MLP on [s_{i-H}, ..., s_i, a_i]; never sees t.
struct InferenceConfig {
  std::vector<int> hidden = {100, 100};  // Table 1
  double learning_rate = 1e-4;
  int history = 3;            // H
  // true: q reads [s^H; a_i], the paper's q_ψ(z|a, s^H) of eq. 3. false: q reads the segment of states s^H
  // alone, as in the paper's Fig. 1 ("a segment of states is collected and fed into the inference
  // network"), so that z is inferred from where the skill goes, not from the action that produced it.
  bool reads_action = true;
  double log_std_min = -5.0;  // docs/DESIGN.md: [-5, 2]
  double log_std_max = 2.0;
  // Standard deviation of Gaussian noise added to q's input [s^H; a] (or s^H), in the inputs' own units, wherever the
  // learner evaluates q (the α2 reward and eq. 6), drawn afresh each update. 0: the paper's q. A positive
  // value makes q a coarse observer: z must change behaviour by more than the noise to be inferred, instead
  // of by action nuances that a noise-free q reads (experiments/RESULTS.md, "multigoal: what q reads").
  double input_noise = 0.0;
  // The noise rises linearly from 0 to input_noise over the first input_noise_ramp_updates learner updates
  // (0: input_noise from the first update), so that a noise-free q can first tell the skills apart.
  int input_noise_ramp_updates = 0;
  // 0: eq. 6 is fitted on the update's batch, drawn over the whole replay (the paper). K > 0: on a second batch of
  // the same shape whose starts are drawn over the last K stored transitions only, so that q follows the current
  // skills instead of the whole run's history (the fresh-q probe's finding, experiments/RESULTS.md "two-goal: a q
  // fitted afresh to the final policy"). The α2 reward still scores the update's batch with the same q.
  int recent_transitions = 0;
  // With recent_transitions > 0: eq. 6's loss is recent_weight × the recent batch's + (1 − recent_weight) × the
  // update's batch's. 1 fits q to the recent transitions alone; below 1 q also stays fitted to the older replay
  // that the α2 reward scores (RESULTS.md, "two-goal: q fitted to the recent transitions").
  double recent_weight = 1.0;
  // Rows of q's input for observations of S and actions of A entries: [s_{i-H}; ...; s_i; a_i], or the states
  // alone without reads_action. The learner, its memory estimate and its size check all use this.
  std::int64_t inputSize(std::int64_t S, std::int64_t A) const { return S * (history + 1) + (reads_action ? A : 0); }
  // The σ of input_noise after `updates` learner updates (the ramp above).
  double inputNoiseAt(long long updates) const {
    if (input_noise_ramp_updates <= 0 || updates >= input_noise_ramp_updates) return input_noise;
    return input_noise * static_cast<double>(updates) / input_noise_ramp_updates;
  }
  template <class V>
  void visit(V& v) {
    v.field("hidden", hidden, 1, 4096);
    v.field("learning_rate", learning_rate, 1e-12, 1.0);  // > 0: Adam refuses 0
    v.field("history", history, 0, 100);
    v.field("reads_action", reads_action);
    v.field("log_std_min", log_std_min, -20.0, 20.0);
    v.field("log_std_max", log_std_max, -20.0, 20.0);
    v.field("input_noise", input_noise, 0.0, 1e3);
    v.field("input_noise_ramp_updates", input_noise_ramp_updates, 0, 1000000000);
    v.field("recent_transitions", recent_transitions, 0, 100000000);
    v.field("recent_weight", recent_weight, 0.0, 1.0);
  }
  void validate() const {
    detail::requireHidden(hidden, "inference.hidden");
    if (!(log_std_min < log_std_max))
      throw std::invalid_argument("config: inference.log_std_min must be below inference.log_std_max");
  }
};

// actor.*: acting threads.
struct ActorConfig {
  int threads = 1;         // actor threads in threaded mode (ignored when trainer.deterministic)
  int param_refresh = 10;  // learner updates between parameter snapshots for the actors
  template <class V>
  void visit(V& v) {
    v.field("threads", threads, 1, 256);
    v.field("param_refresh", param_refresh, 1, 1000000);
  }
  void validate() const {}
};

// trainer.*: the collect/update schedule.
struct TrainerConfig {
  bool deterministic = true;   // one thread, fixed schedule, bit-identical per seed; false: actor threads
  double replay_ratio = 0.25;  // learner updates per environment step (held whatever the thread count)
  int warmup_steps = 1000;     // environment steps collected before the first update
  int metrics_period = 100;    // updates between metrics reports (K)
  int max_lag_steps = 2000;    // threaded: actors wait when they run this many steps ahead of the ratio
  template <class V>
  void visit(V& v) {
    v.field("deterministic", deterministic);
    v.field("replay_ratio", replay_ratio, 1e-6, 1e4);
    v.field("warmup_steps", warmup_steps, 0, 100000000);
    v.field("metrics_period", metrics_period, 1, 100000000);
    v.field("max_lag_steps", max_lag_steps, 1, 100000000);
  }
  void validate() const {}
};

struct LearnerConfig {
  Variant variant = Variant::kEmbedding;  // the enum's comment above
  double alpha1 = 1e-4;  // weight of H[p_φ(z|t)]           (Table 1, manipulation)
  double alpha2 = 1e-5;  // weight of log q_ψ(z|a,s^H) in r̂ (eq. 3)
  double alpha3 = 1e-4;  // weight of H[π_θ(·|s,z)] in r̂ and the actor objective
  int batch_size = 32;   // B sequences per update (each retrace.sequence_length steps)
  // The fixes that made the embedding learn (experiments/RESULTS.md, "Making the embedding learn"); each keeps the old
  // behaviour reachable:
  // - prior_kl: β of −β mean_t KL(p_φ(z|t) ‖ prior) in the actor objective, prior N(0, I) (Gaussian) or
  //   Bernoulli(½) per bit. For a Gaussian it adds the pull μ → 0 that H[p(z|t)] lacks and anchors σ at 1;
  //   for a Bernoulli it equals −β (d ln 2 − H), a larger α1. 0: the paper's objective.
  double prior_kl = 0.0;
  // - prior_kl schedule: β goes linearly from prior_kl_start to prior_kl over the first prior_kl_anneal_updates
  //   learner updates (0: constant β). A ramp from 0 keeps the tasks' initial spread (embedding.init_mean_scale)
  //   while the policy is still learning to read z, where a constant anchor pulls every task to N(0, I) first.
  double prior_kl_start = 0.0;
  int prior_kl_anneal_updates = 0;
  // - inference_reward: log-q, r̂ = r + α2 log q_ψ(z|a,s^H) + α3 H[π] (eq. 3); mutual-information,
  //   r̂ = r + α2 (log q_ψ(z|a,s^H) − log p_φ(z|t)) + α3 H[π], the per-step form of the bound of eq. 2 (the
  //   −log p(z|t) pays H[p(z|t)] at every step, like the cross-entropy it is paired with).
  InferenceReward inference_reward = InferenceReward::kLogQ;
  // - α2 schedule: α2 goes linearly from alpha2_start to alpha2 over the first alpha2_anneal_updates learner
  //   updates (0: constant α2).
  double alpha2_start = 0.0;
  int alpha2_anneal_updates = 0;
  // - bound_gradient: how every clamp (policy, embedding and inference log σ, Bernoulli logits) passes
  //   gradients outside its bounds. inward: a gradient whose descent step points back inside passes (a
  //   parameter beyond a bound can come back); zero: the clamp's own derivative, 0 outside (it is trapped).
  BoundGradient bound_gradient = BoundGradient::kInward;
  // - actor_z: the z of the actor loss (eq. 5). fresh: z ~ p_φ(z|t) drawn anew on the replayed states, for θ
  //   and φ; replay: θ's gradient at the replay's stored z (the z those states were visited under), φ's at a
  //   fresh z (one more policy and critic pass).
  ActorZ actor_z = ActorZ::kFresh;

  EmbeddingConfig embedding;
  PolicyConfig policy;
  CriticConfig critic;
  InferenceConfig inference;
  RetraceConfig retrace;
  ReplayConfig replay;
  ActorConfig actor;
  TrainerConfig trainer;

  bool hasLatent() const { return variant == Variant::kEmbedding || variant == Variant::kNoKl; }
  // α2 after `updates` learner updates (the schedule above; 0 for every variant but embedding).
  double alpha2At(long long updates) const {
    if (variant != Variant::kEmbedding) return 0.0;
    return linearRamp(alpha2_start, alpha2, alpha2_anneal_updates, updates);
  }
  // β of prior_kl after `updates` learner updates (the schedule above).
  double priorKlAt(long long updates) const {
    return linearRamp(prior_kl_start, prior_kl, prior_kl_anneal_updates, updates);
  }
  // `start` at 0 updates to `end` at `n` updates, linearly, and `end` from then on (and always when n <= 0).
  static double linearRamp(double start, double end, int n, long long updates) {
    if (n <= 0 || updates >= n) return end;
    const double f = static_cast<double>(updates) / n;
    return start + (end - start) * f;
  }

  template <class V>
  void visit(V& v) {
    v.field("variant", variant);
    v.field("alpha1", alpha1, 0.0, 1e6);
    v.field("alpha2", alpha2, 0.0, 1e6);
    v.field("alpha3", alpha3, 0.0, 1e6);
    v.field("batch_size", batch_size, 1, 4096);
    v.field("prior_kl", prior_kl, 0.0, 1e6);
    v.field("prior_kl_start", prior_kl_start, 0.0, 1e6);
    v.field("prior_kl_anneal_updates", prior_kl_anneal_updates, 0, 1000000000);
    v.field("inference_reward", inference_reward);
    v.field("alpha2_start", alpha2_start, 0.0, 1e6);
    v.field("alpha2_anneal_updates", alpha2_anneal_updates, 0, 1000000000);
    v.field("bound_gradient", bound_gradient);
    v.field("actor_z", actor_z);
    v.section("embedding", embedding);
    v.section("policy", policy);
    v.section("critic", critic);
    v.section("inference", inference);
    v.section("retrace", retrace);
    v.section("replay", replay);
    v.section("actor", actor);
    v.section("trainer", trainer);
  }
  void validate() const {
    checkConfigRanges(*this, "");  // every key's range as visit declares it, the sections' too
    embedding.validate();
    policy.validate();
    critic.validate();
    inference.validate();
    retrace.validate();
    replay.validate();
  }
};

}  // namespace skillspace::agent

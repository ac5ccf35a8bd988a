// Transfer over the learned embedding (paper section 5, Fig. 4; docs/DESIGN.md "Transfer", "Beyond the paper").
// The skill policy π_θ(a|s,z) is frozen; a new task is solved by a high-level Gaussian policy f_ϑ(z|x) on
// the new task's observation x, learned by the SAME learner machinery (a `flat` SkillLearner + Trainer) on
// a wrapped environment whose action is z:
//   TransferEnvironment: action u ∈ [-1, 1]^d mapped to z in a box (z = centre + half-width ⊙ u), held
//   K_h = transfer.hold_steps low-level steps; at each
//   the frozen π_θ samples a ~ π(·|s_low, z), s_low = the observation π_θ was pre-trained on (an explicit,
//   checked index map from x); high-level reward r^h = Σ_{K_h steps} r; the high-level learner discounts
//   with γ^{K_h} (retrace.gamma of transfer.learner is γ of ONE low-level step; the run sets γ^{K_h}), and
//   its r̂^h = r^h + α3^h H[f(·|x)] (flat variant: no inference term). Retrace's c is computed on decision
//   steps only, because the high-level replay holds decision steps only. transfer.learner.trainer's
//   warmup_steps and replay_ratio count LOW-level steps (like env_steps): the run gives the high-level
//   Trainer ceil(warmup_steps / K_h) decision steps of warm-up and replay_ratio·K_h updates per decision.
// Methods (transfer.method):
//   embedding     over a checkpoint pre-trained with variant embedding; box = marginal mean ± box_sigmas σ
//   no-kl         the same over a checkpoint pre-trained with variant no-kl
//   task-id       a continuous task vector c ∈ [task_vector_low, task_vector_high]^T (default [0, 1]^T) fed to
//                 the frozen task-id policy (pre-trained on one-hot t) in place of one-hot(t)
//   flat          from scratch: a flat learner on the new task's raw actions, no checkpoint
//   nlopt-search  no learning: agent/embedding_search.h finds a constant z (or a z sequence, each held
//                 nlopt_search.hold_steps) maximizing the mean return of the frozen policy; over an
//                 embedding / no-kl checkpoint (box as above) or a task-id one (box as task-id)
// Frozen means frozen: every network of the pre-trained learner is copied once and never updated
// (tests/transfer_test.cpp compares the weights bit for bit).
//
// Usage:
//   TransferConfig tc;  tc.method = TransferMethod::kEmbedding;  tc.checkpoint = "pre/checkpoint.bin";
//   TransferRun run(tc, new_task_env, seed);           // refuses a checkpoint that does not fit the task
//   TransferResult res = run.run([](const TransferCurvePoint& p) { ... });
//   // or in chunks, checkpointed between them (a killed run loses at most one chunk):
//   if (saved) run.restore(*saved);
//   while (!run.runUntil(run.lowLevelSteps() + period, on_point)) save(run.checkpoint());
//   TransferResult res = run.result();
//   TransferTrace tr = run.traceEpisode(rng);          // z per low-level step, observations, rewards
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "agent/checkpoint.h"
#include "agent/embedding_search.h"
#include "agent/learner_config.h"
#include "agent/mlp.h"
#include "agent/skill_learner.h"
#include "agent/trainer.h"
#include "dynamics/environment.h"

namespace skillspace::agent {

// The transfer methods above.
enum class TransferMethod { kEmbedding, kNoKl, kTaskId, kFlat, kNloptSearch };

SKILLSPACE_CHOICES(TransferMethod, {TransferMethod::kEmbedding, "embedding"}, {TransferMethod::kNoKl, "no-kl"},
                   {TransferMethod::kTaskId, "task-id"}, {TransferMethod::kFlat, "flat"},
                   {TransferMethod::kNloptSearch, "nlopt-search"})

// The variant a method's pre-trained learner has (nlopt-search: embedding; flat: none, kFlat).
inline Variant pretrainVariant(TransferMethod m) {
  switch (m) {
    case TransferMethod::kEmbedding:
    case TransferMethod::kNloptSearch: return Variant::kEmbedding;
    case TransferMethod::kNoKl: return Variant::kNoKl;
    case TransferMethod::kTaskId: return Variant::kTaskId;
    case TransferMethod::kFlat: break;
  }
  return Variant::kFlat;
}

// transfer.* keys.
struct TransferConfig {
  TransferMethod method = TransferMethod::kEmbedding;  // embedding | no-kl | task-id | flat | nlopt-search
  std::string checkpoint;            // the pre-trained learner checkpoint (all methods but flat)
  int hold_steps = 1;                // K_h: low-level steps each high-level z is held
  double box_sigmas = 3.0;           // embedding/no-kl: z ∈ marginal mean ± box_sigmas·σ per dimension
  double task_vector_low = 0.0;      // task-id: the continuous task vector's box [low, high]^T
  double task_vector_high = 1.0;
  // Indices of the new task's observation that form the frozen policy's observation (its pre-training
  // size, in order). Empty: the first S_pre entries (the point-mass sequence task appends its flag last,
  // so the prefix drops it); refused if the new observation is shorter.
  std::vector<int> skill_observation;
  int env_steps = 20000;             // training budget in LOW-level environment steps
  int eval_period = 2000;            // low-level steps between evaluations (a learning-curve point)
  int eval_episodes = 10;            // episodes per evaluation
  bool eval_mean_action = true;      // evaluate with the high-level policy's mean z (the frozen policy samples)
  LearnerConfig learner;             // the high-level (or, for flat, the from-scratch) learner; variant
                                     // is forced to flat, retrace.gamma is the low-level γ, and
                                     // trainer.warmup_steps / replay_ratio count low-level steps
  EmbeddingSearchConfig nlopt_search;

  TransferConfig() {
    learner.variant = Variant::kFlat;
    learner.alpha3 = 1e-2;  // α3^h
  }

  template <class V>
  void visit(V& v) {
    v.field("method", method);
    v.field("checkpoint", checkpoint);
    v.field("hold_steps", hold_steps, 1, 100000);
    v.field("box_sigmas", box_sigmas, 1e-3, 100.0);
    v.field("task_vector_low", task_vector_low, -1e3, 1e3);
    v.field("task_vector_high", task_vector_high, -1e3, 1e3);
    v.field("skill_observation", skill_observation, 0, 100000);
    v.field("env_steps", env_steps, 1, 2000000000);
    v.field("eval_period", eval_period, 1, 2000000000);
    v.field("eval_episodes", eval_episodes, 1, 1000000);
    v.field("eval_mean_action", eval_mean_action);
    v.section("learner", learner);
    v.section("nlopt_search", nlopt_search);
  }
  void validate() const;
};

// The frozen skill policy π_θ(a|s,c): a copy of the pre-trained policy network and its head (bounded mean,
// clamped log-std). Sampling draws from the passed Rng. Copyable (one copy per environment clone).
class FrozenSkill {
 public:
  explicit FrozenSkill(const SkillLearner& learner);
  int observationSize() const { return S_; }  // the pre-training observation size
  int actionSize() const { return A_; }
  int latentSize() const { return cond_; }
  // a ~ π(·|s, c) (or the mean); s has observationSize() entries, c latentSize().
  Eigen::VectorXd act(const Eigen::VectorXd& s, const Eigen::VectorXf& c, Rng& rng, bool mean_action);
  const Eigen::VectorXf& params() const { return policy_.params(); }

 private:
  int S_, A_, cond_;
  float ls_lo_, ls_hi_;
  Eigen::VectorXf center_, half_;
  Mlp<float> policy_;
  Eigen::MatrixXf x_, mean_, log_std_, eps_, u_;
};

// The frozen policy's observation from the new task's: x → s_low = x[indices].
struct ObservationMap {
  std::vector<int> indices;
  Eigen::VectorXd apply(const Eigen::VectorXd& x) const;
};
// Checks (std::invalid_argument naming the sizes) and resolves transfer.skill_observation.
ObservationMap makeObservationMap(const std::vector<int>& configured, int new_observation_size,
                                  int skill_observation_size);

// The box of the high-level action for a frozen learner: embedding/no-kl (Gaussian) the marginal
// p(z) = (1/T) Σ_t p(z|t) mean ± sigmas·σ (moments of the mixture); Bernoulli [0, 1]^d; task-id
// [task_low, task_high]^T.
EmbeddingBox transferBox(const SkillLearner& frozen, double sigmas, double task_low = 0.0, double task_high = 1.0);

// One low-level step of a transfer episode (traces for plots).
struct TransferTrace {
  Eigen::MatrixXd z;             // latent size × steps: the z (or task vector) acted on at each low-level step
  Eigen::MatrixXd observations;  // new-task observation size × steps: x_j before the step
  Eigen::VectorXd rewards;       // r_j
  double episode_return = 0;
};

// The high-level MDP: action = z (clipped to the box), held hold_steps low-level steps of `base`, rewards
// summed. Its observation is the new task's full observation x; the frozen policy sees map(x).
// The learner sees the box normalized: its action u ∈ [-1, 1]^d, z = centre + half-width ⊙ u. The box of a
// Gaussian embedding spans tens of units per dimension and differs between dimensions; raw z as the
// critic's input and one log-σ bound (log of the widest half-range) for every dimension made the
// high-level learner drift to the box's faces (measured: RESULTS.md, "High-level transfer").
class TransferEnvironment final : public dynamics::Environment {
 public:
  TransferEnvironment(const dynamics::Environment& base, FrozenSkill skill, ObservationMap map, EmbeddingBox box,
                      int hold_steps);
  const dynamics::EnvSpec& spec() const override { return spec_; }
  Eigen::VectorXd reset(int task, Rng& rng) override;  // draws the frozen policy's seed from rng
  dynamics::StepResult step(const Eigen::VectorXd& u) override;  // u ∈ [-1, 1]^d (clipped, counted)
  // z = centre + half-width ⊙ clip(u, -1, 1), and its inverse (a degenerate dimension maps to u = 0).
  Eigen::VectorXd latentFromAction(const Eigen::VectorXd& u) const;
  Eigen::VectorXd actionFromLatent(const Eigen::VectorXd& z) const;
  std::unique_ptr<Environment> clone() const override;  // shares the low-level step counter
  const dynamics::EnvCounters& counters() const override { return counters_; }
  int task() const override { return base_->task(); }

  // Low-level steps taken by this environment and its clones (the learning curve's x axis); set when a
  // transfer run is restored from a checkpoint (the clones share the counter).
  std::int64_t lowLevelSteps() const { return low_steps_->load(); }
  void setLowLevelSteps(std::int64_t steps) { low_steps_->store(steps); }
  const FrozenSkill& skill() const { return skill_; }
  // Record every low-level step of the episodes from now on (cleared at reset).
  void setRecording(bool on) { recording_ = on; }
  const TransferTrace& trace() const { return trace_; }

 private:
  std::unique_ptr<dynamics::Environment> base_;
  FrozenSkill skill_;
  ObservationMap map_;
  EmbeddingBox box_;
  Eigen::VectorXd center_, half_;
  int hold_;
  dynamics::EnvSpec spec_;
  dynamics::EnvCounters counters_;
  std::shared_ptr<std::atomic<std::int64_t>> low_steps_;
  Rng skill_rng_;
  Eigen::VectorXd obs_;
  bool recording_ = false;
  TransferTrace trace_;
};

// A point of the learning curve.
struct TransferCurvePoint {
  std::int64_t env_steps = 0;  // LOW-level environment steps of training (nlopt-search: of the search)
  double return_mean = 0;      // mean undiscounted episode return (nlopt-search: best so far, search seeds)
};
using TransferCurveCallback = std::function<void(const TransferCurvePoint&)>;

struct TransferResult {
  std::vector<TransferCurvePoint> curve;
  std::optional<EmbeddingSearchResult> search;  // nlopt-search
  double final_return = 0;                      // the last evaluation (nlopt-search: fresh_return)
};

// Mean return of the frozen policy on `env` (task `task`) acting with a constant z or a sequence (x = S·d
// numbers, z_k = x.segment(k·d, d), each held `hold` steps, the last to the episode's end), one episode per
// seed (Rng(seed) for reset and actions). The nlopt-search objective. `steps` (optional) counts the
// low-level steps taken.
double frozenReturn(dynamics::Environment& env, FrozenSkill& skill, const ObservationMap& map,
                    const Eigen::VectorXd& x, int hold, const EpisodeSeeds& seeds, bool mean_action = false,
                    int task = 0, std::int64_t* steps = nullptr);

class TransferRun {
 public:
  // Loads config.checkpoint (not for flat) and checks it against the new task: observation (through the
  // map), action size and bounds, the method's variant; refused with std::invalid_argument /
  // CheckpointError naming which. new_task is cloned.
  TransferRun(const TransferConfig& config, const dynamics::Environment& new_task, std::uint64_t seed);
  // The same with a pre-trained learner in memory (copied; tests and in-process studies).
  TransferRun(const TransferConfig& config, const dynamics::Environment& new_task, const SkillLearner& pretrained,
              std::uint64_t seed);
  ~TransferRun();

  // Trains (or searches) for config.env_steps low-level steps, evaluating every eval_period (and at 0):
  // runUntil(the budget), then result(). After restore() it continues from the restored state; once
  // finished it returns the result again.
  TransferResult run(const TransferCurveCallback& on_point = {}, const ProgressCallback& on_progress = {});

  // The run in chunks (a study checkpoints between them). Trains on to the end of the first episode at
  // which lowLevelSteps() reaches `until` (at most to the budget), evaluating at each eval_period boundary
  // on the way (the first call evaluates at 0 first); on_point sees the new curve points only. Returns
  // finished(). Chunks change nothing: the boundaries fall at episode ends, as the evaluations do, so the
  // episodes, updates and evaluations are those of one run() (tests/transfer_test.cpp). nlopt-search: the
  // whole search in the first call (its state is inside NLopt).
  bool runUntil(std::int64_t until, const TransferCurveCallback& on_point = {},
                const ProgressCallback& on_progress = {});
  bool finished() const { return finished_; }
  // Low-level training steps so far (nlopt-search: 0).
  std::int64_t lowLevelSteps() const { return lowSteps(); }
  // The curve so far, the search (nlopt-search, once finished) and the last evaluation.
  const TransferResult& result() const { return result_; }

  // The run's whole state between two runUntil calls, for a mid-run checkpoint: the high-level (or flat)
  // Trainer with its replay (agent/learner_checkpoint.h; in deterministic mode the restored run continues
  // bit for bit) and the sections
  //   transfer/method        the method (restore refuses another)
  //   transfer/low_steps     low-level training steps        transfer/next_eval  the next evaluation boundary
  //   transfer/started       1 once the evaluation at 0 ran  transfer/finished   1 after the last evaluation
  //   transfer/rng           the run's RNG                   transfer/eval_rng   the evaluation RNG
  //   transfer/curve         the curve so far, 2 × points (low-level steps, mean return; doubles, exact)
  //   transfer/final_return  the last evaluation (1 × 1)
  // Not for nlopt-search (checkpointable() false: NLopt keeps its optimizer state internally, so such a
  // run restarts from its start). checkpoint() throws std::logic_error for it.
  bool checkpointable() const { return config_.method != TransferMethod::kNloptSearch; }
  Checkpoint checkpoint();
  // Restores a checkpoint() into a run built with the same config, new task, pre-trained learner and seed
  // (CheckpointError for a checkpoint of another method or shape; std::logic_error for nlopt-search).
  void restore(const Checkpoint& checkpoint);
  // One evaluation episode of the high-level policy (mean z if config.eval_mean_action) on the new task,
  // recorded per low-level step. nlopt-search: the best z found (after run()). flat: z is empty.
  TransferTrace traceEpisode(Rng& rng);
  // Mean return of config.eval_episodes evaluation episodes drawn from rng.
  double evaluate(Rng& rng);

  const TransferConfig& config() const { return config_; }
  // The high-level (or flat) trainer; null for nlopt-search.
  Trainer* trainer() { return trainer_.get(); }
  // The frozen pre-trained learner (null for flat); never updated.
  const SkillLearner* pretrained() const { return pretrained_.get(); }
  const EmbeddingBox& box() const { return box_; }

 private:
  void setUp(const dynamics::Environment& new_task, std::uint64_t seed);
  std::int64_t lowSteps() const;
  void emit(std::int64_t steps, double ret, const TransferCurveCallback& on_point);
  void runSearch(const TransferCurveCallback& on_point, const ProgressCallback& on_progress);

  TransferConfig config_;
  std::unique_ptr<SkillLearner> pretrained_;
  std::unique_ptr<dynamics::Environment> new_task_;
  std::unique_ptr<TransferEnvironment> train_env_, eval_env_;
  std::unique_ptr<Trainer> trainer_;
  ObservationMap map_;
  EmbeddingBox box_;
  Rng rng_;
  std::optional<EmbeddingSearchResult> search_;
  // the chunked run's state (checkpoint / restore)
  Rng eval_rng_;
  TransferResult result_;
  std::int64_t next_eval_ = 0;
  bool started_ = false, finished_ = false;
};

}  // namespace skillspace::agent

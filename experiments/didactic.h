// The didactic point-mass studies of the paper's section 6.1 and appendix A.6:
//   multigoal        Fig. 2 left/middle: T = 1, four goals, sparse reward; variants bernoulli, gaussian.
//                    Claim: Bernoulli z covers 4 of 4 goals, Gaussian z 2 of 4.
//   duplicate-tasks  Fig. 2 right: T = 4, tasks 1 and 3 identical. Claim: KL(t1‖t3) → ≈ 0, others large.
//   two-goal         Fig. 5: T = 2, goals left and right, 3-D Gaussian z; variants regularized (α2 > 0) and
//                    unregularized (α2 = 0, q_ψ trained as a probe). Claim: lower inference error with.
// One runner: train the skill-embedding learner per variant and seed (agent/trainer.h), evaluate the
// returns every `eval_period` environment steps, record the KL matrix between task embeddings at every
// metrics report, then roll out `eval_rollouts` sampled z per task for trajectories, goal coverage and
// the inference error. CSV columns: reports/README.md.
#pragma once

#include <array>
#include <cstdint>
#include <iterator>
#include <memory>
#include <optional>

#include "agent/learner_config.h"
#include "agent/replay_buffer.h"
#include "agent/skill_learner.h"
#include "analysis/embedding_kl.h"
#include "dynamics/point_mass.h"
#include "experiments/study.h"

namespace skillspace::experiments {

// A didactic study's variants: bernoulli | gaussian set learner.embedding.family; regularized |
// unregularized set learner.variant embedding | no-kl; embedding runs the learner section as written.
enum class DidacticVariant { kBernoulli, kGaussian, kRegularized, kUnregularized, kEmbedding };

SKILLSPACE_CHOICES(DidacticVariant, {DidacticVariant::kBernoulli, "bernoulli"}, {DidacticVariant::kGaussian, "gaussian"},
                   {DidacticVariant::kRegularized, "regularized"}, {DidacticVariant::kUnregularized, "unregularized"},
                   {DidacticVariant::kEmbedding, "embedding"})

struct DidacticConfig {
  std::string study = "multigoal";
  std::vector<int> seeds = {0, 1, 2};
  // bernoulli | gaussian: learner.embedding.family; regularized | unregularized: learner.variant
  // embedding | no-kl; embedding: the learner section as written.
  std::vector<DidacticVariant> variants = {DidacticVariant::kBernoulli, DidacticVariant::kGaussian};
  int env_steps = 20000;       // training budget per run (environment steps)
  int eval_period = 5000;      // environment steps between evaluations
  int eval_episodes = 10;      // per task and evaluation (z ~ p(z|t), sampled actions)
  int eval_rollouts = 20;      // final rollouts per task for trajectories, coverage, inference error
  bool mean_action_rollouts = true;  // final rollouts act with the policy mean, so the path shows the skill z
  // The fresh-q probe (off at 0): after training, a new inference network q (the learner's architecture and
  // learning rate, its own initialization) is fitted by eq. 6 to probe_rollouts rollouts per task of the final
  // policy, for probe_updates updates, and evaluated beside the learner's own q on eval_rollouts further
  // rollouts per task (inference_probe.csv). Both sets act with sampled actions, the actions q is trained on.
  // A fresh q reads only what the final behaviour tells about z; the learner's q was fitted to the whole run's
  // replay.
  // probe_q_input: "learner", the fresh q reads what the learner's q reads (inference.reads_action); "states",
  // the segment of states s^H alone, so that it must read z from where the skill goes.
  // probe_fit_set: "rollouts", the fresh q is fitted to probe_rollouts new rollouts per task; "replay", to the
  // learner's replay as the run left it (the data the learner's q was fitted to), to tell what the replay holds
  // from how the learner's q got there. Within a run both q's are scored on the same held-out rollouts; these are
  // drawn after the fit, so they differ between the two fit sets of one seed.
  static constexpr std::int64_t kMaxProbeTransitions = 10000000;  // probeFitTransitions's bound (validate)
  // The rollouts fit set's size: probe_rollouts whole episodes per task.
  std::int64_t probeFitTransitions(std::int64_t tasks, std::int64_t horizon) const {
    return std::int64_t(probe_rollouts) * tasks * horizon;
  }
  int probe_rollouts = 0;
  int probe_updates = 10000;
  std::string probe_q_input = "learner";
  std::string probe_fit_set = "rollouts";
  double coverage_min_fraction = 0.05;  // analysis/goal_coverage.h
  double skill_kl_threshold = 0.5;      // analysis/embedding_kl.h: tasks with symmetric KL below are one skill
  dynamics::PointMassConfig env;
  agent::LearnerConfig learner;
  // [learner_<variant>] (optional): the keys in which that variant's learner differs from [learner], for
  // the settings one family needs and the other does not (multigoal: the α2 schedule, RESULTS.md). Indexed
  // by the variant's place in DidacticVariantNames.
  std::array<std::optional<agent::LearnerConfig>, std::size(DidacticVariantNames)> variant_learner;

  template <class V>
  void visit(V& v) {
    v.field("study", study, {"multigoal", "duplicate-tasks", "two-goal"});
    v.field("seeds", seeds, 0, 1000000);
    v.field("variants", variants);
    v.field("env_steps", env_steps, 1, 100000000);
    v.field("eval_period", eval_period, 1, 100000000);
    v.field("eval_episodes", eval_episodes, 1, 100000);
    v.field("eval_rollouts", eval_rollouts, 1, 100000);
    v.field("mean_action_rollouts", mean_action_rollouts);
    v.field("probe_rollouts", probe_rollouts, 0, 100000);
    v.field("probe_updates", probe_updates, 1, 100000000);
    v.field("probe_q_input", probe_q_input, {"learner", "states"});
    v.field("probe_fit_set", probe_fit_set, {"rollouts", "replay"});
    v.field("coverage_min_fraction", coverage_min_fraction, 0.0, 1.0);
    v.field("skill_kl_threshold", skill_kl_threshold, 0.0, 1e9);
    v.section("env", env);
    v.section("learner", learner);
    for (std::size_t i = 0; i < variant_learner.size(); ++i)
      v.overlay(variantLearnerKey(DidacticVariantNames[i].value), learner, variant_learner[i]);
  }
  // "learner_<variant>": the key of a variant's learner overrides.
  static const char* variantLearnerKey(DidacticVariant variant);
  void validate() const;
  // The learner config of one variant.
  agent::LearnerConfig learnerFor(DidacticVariant variant) const;
  // The variants' names, as the CSV column `variant` holds them.
  std::vector<std::string> variantNames() const {
    std::vector<std::string> names;
    for (DidacticVariant v : variants) names.push_back(toString(v));
    return names;
  }
};

std::unique_ptr<Study> makeDidacticStudy(const std::string& name);

// Shared with the manipulation studies (experiments/manipulation.h):
// The parameters of p_φ(z|t) of a learner with a latent, for analysis/embedding_kl.h.
analysis::EmbeddingParams embeddingParamsOf(const agent::SkillLearner& learner);
// The inference error (analysis/inference_error.h) along an episode acted with one z held: per step, raw and in
// units of σ of p(z|t) of the episode's task. Empty for a learner without a latent.
struct EpisodeInferenceError {
  std::vector<double> raw, scaled;
};
EpisodeInferenceError episodeInferenceError(const agent::SkillLearner& learner, const agent::Episode& episode);
// The same with the inference network of `q_source` (e.g. a probe's) and σ_t of `learner`'s embedding.
EpisodeInferenceError episodeInferenceError(const agent::SkillLearner& q_source, const agent::SkillLearner& learner,
                                            const agent::Episode& episode);

}  // namespace skillspace::experiments

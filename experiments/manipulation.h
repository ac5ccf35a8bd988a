// The manipulation studies of the paper's section 6.2 (Fig. 3 right, Fig. 4, appendix A.7) and what they
// share: the three skill pairs, the pre-training of one learner per pair × variant × seed (a unit of
// experiments/unit_runner.h) with its checkpoint, and the pre-trained learners read back from a
// manipulation-pretrain run directory.
//   manipulation-pretrain  (manipulation_pretrain.cpp) each pair pre-trained jointly, T = 2, with the variants
//                          embedding, no-kl (α2 = 0, q_ψ a probe) and task-id: returns, success rates, KL,
//                          inference error, the learners in checkpoints/
//   manipulation-transfer  (manipulation_transfer.h) spring-wall, l-wall, rail-push from their pair's learners,
//                          Fig. 4's methods
//   versatility            (versatility.h) Fig. 3 right: the pretrain-l-wall learners in push-to-goal with z from
//                          the marginal over the two tasks, embedding against no-kl
// The pairs (dynamics/scene.h):
//   spring-wall  pretrain-spring-wall = {spring-to-goal, wall-to-goal}  → transfer scene spring-wall
//   l-wall       pretrain-l-wall      = {push-to-goal, lift}            → transfer scene l-wall
//   rail-push    pretrain-rail-push   = {rail-lift, table-push}         → transfer scene rail-push
// Success (ManipulationScene::isSuccess) is judged on an episode's last observation: the block inside the goal
// region (lift, rail-lift: lifted to the target height).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "agent/learner_budget.h"
#include "agent/learner_config.h"
#include "agent/skill_learner.h"
#include "dynamics/scene.h"
#include "experiments/study.h"
#include "experiments/unit_runner.h"
#include "reports/atomic_file.h"

namespace skillspace::experiments {

enum class ManipulationPair { kSpringWall, kLWall, kRailPush };
SKILLSPACE_CHOICES(ManipulationPair, {ManipulationPair::kSpringWall, "spring-wall"}, {ManipulationPair::kLWall, "l-wall"},
                   {ManipulationPair::kRailPush, "rail-push"})

// "pretrain-<pair>": the task set the pair is pre-trained on. The transfer scene has the pair's own name.
std::string pretrainTaskSet(ManipulationPair pair);

// The learner shape of a scene (34 observations, 9 torques, T tasks, the horizon) without building it.
agent::LearnerShape sceneShape(const dynamics::SceneConfig& env, int task_count);
// env with task_set replaced, validated; a message names the key under `section` ("env").
dynamics::SceneConfig sceneFor(const dynamics::SceneConfig& env, const std::string& task_set);

// An episode's success: ManipulationScene::isSuccess on its last observation. A failed episode (a simulation
// error or a non-finite state, dynamics/simbody_environment.cpp) ends with the zero observation, which is no real
// state (its block quaternion is 0) and would put the block "at" the zero goal: it counts as a failure.
bool isFailureObservation(const Eigen::VectorXd& observation);
bool episodeSucceeded(const dynamics::ManipulationScene& scene, int task, const Eigen::VectorXd& last);

// The pre-training budget and learner: the top-level keys of manipulation-pretrain, the [pretrain] section of
// manipulation-transfer and versatility (used there when pretrain_dir is empty).
struct PretrainSettings {
  int env_steps = 40000;       // environment steps of each pre-training unit
  int eval_period = 10000;     // steps between evaluations; a unit checkpoint at each (--resume)
  int eval_episodes = 5;       // per task and evaluation (z ~ p(z|t), sampled actions)
  int final_episodes = 20;     // per task after training, on fixed episode seeds: success.csv
  int inference_rollouts = 5;  // per task after training: inference_error.csv (embedding, no-kl)
  agent::LearnerConfig learner;  // variant replaced per unit

  template <class V>
  void visit(V& v) {
    v.field("env_steps", env_steps, 1, 1000000000);
    v.field("eval_period", eval_period, 1, 1000000000);
    v.field("eval_episodes", eval_episodes, 1, 100000);
    v.field("final_episodes", final_episodes, 1, 100000);
    v.field("inference_rollouts", inference_rollouts, 0, 100000);
    v.section("learner", learner);
  }
  // Each variant's learner fits each pair's scene (agent/learner_budget.h); `section` prefixes the keys.
  void check(const dynamics::SceneConfig& env, const std::vector<ManipulationPair>& pairs,
             const std::vector<agent::Variant>& variants, const std::string& section) const;
  // Bytes of one pre-training unit's learner with its replay, and of a kept learner without it.
  std::int64_t unitBytes(const dynamics::SceneConfig& env) const;
  std::int64_t keptBytes(const dynamics::SceneConfig& env) const;
};

// Refuses an env.task_set other than the default: each unit of the manipulation studies sets its own.
void checkTaskSetUnset(const dynamics::SceneConfig& env);

// Study `manipulation-pretrain`: one learner per seed × pair × variant, each pair's two tasks jointly.
struct ManipulationPretrainConfig {
  std::string study = "manipulation-pretrain";
  std::vector<int> seeds = {0};
  std::vector<ManipulationPair> pairs = {ManipulationPair::kSpringWall, ManipulationPair::kLWall,
                                         ManipulationPair::kRailPush};
  std::vector<agent::Variant> variants = {agent::Variant::kEmbedding, agent::Variant::kNoKl, agent::Variant::kTaskId};
  double target_success = 0.5;  // summary.md: a task counts as learned at this mean final success rate
  bool scripted_reference = true;  // the scripted solvers on the final evaluation's episode seeds (success.csv)
  PretrainSettings pretrain;    // its keys at the top level: env_steps, ..., [learner]
  dynamics::SceneConfig env;    // task_set: each pair's own (env.task_set refused)

  template <class V>
  void visit(V& v) {
    v.field("study", study, {"manipulation-pretrain"});
    v.field("seeds", seeds, 0, 1000000);
    v.field("pairs", pairs);
    v.field("variants", variants);
    v.field("target_success", target_success, 0.0, 1.0);
    v.field("scripted_reference", scripted_reference);
    pretrain.visit(v);
    v.section("env", env);
  }
  void validate() const;
};
// The config of a manipulation-pretrain run directory (ConfigError naming the file).
ManipulationPretrainConfig readPretrainConfig(const std::filesystem::path& dir);

// The seed of episode `episode` of `task` in the final evaluation of a pre-training seed: the same episodes
// (block and arm start) for every variant, and for the scripted reference.
std::uint64_t finalEpisodeSeed(int seed, int task, int episode);

// One pre-training: a pair, a variant (embedding, no-kl, task-id) and a seed.
struct PretrainJob {
  ManipulationPair pair;
  agent::Variant variant;
  int seed;
  bool operator<(const PretrainJob& o) const {
    return std::tie(pair, variant, seed) < std::tie(o.pair, o.variant, o.seed);
  }
};
// "pretrain-<pair>-<variant>-seed<s>" and "checkpoints/<pair>-<variant>-seed<s>.ckpt" (relative to a run).
std::string pretrainUnitName(const PretrainJob& job);
std::string pretrainCheckpoint(const PretrainJob& job);

// The CSV files of the pre-training units (reports/README.md): returns.csv, success.csv, kl.csv,
// inference_error.csv, training.csv.
const CsvSchema& pretrainSchema();
const std::vector<std::string>& pretrainTextColumns();  // the string columns of those files

// Refuses (ConfigError naming the problem and the fix) a manipulation-pretrain run directory that cannot give
// the learners of `jobs`: missing, not finished (manifest status), of another study, run under another [env]
// (every key but task_set must match `env`), or without a readable, uncorrupted checkpoint per job. `key` names
// the config key that gave the directory. Reads only.
void checkPretrainDirectory(const std::filesystem::path& dir, const std::vector<PretrainJob>& jobs,
                            const dynamics::SceneConfig& env, const std::string& key);

// The pre-trained learners a run uses: pre-trained here, as units of the run (source empty), or read from the
// checkpoints/ of a manipulation-pretrain run directory. Usage:
//   Pretraining pre(name(), settings, env, jobs, source);
//   pre.addUnits(specs);                 // before the UnitRunner: this run's pre-training units
//   UnitRunner runner(ctx, ..., specs);
//   pre.load(runner, ctx);               // the finished units' and the source's learners (corrupt: ConfigError)
//   pre.run(runner, ctx);                // the unfinished pre-training units, up to --jobs at once
//   const agent::SkillLearner& l = pre.learner({pair, variant, seed});
class Pretraining {
 public:
  Pretraining(std::string study, const PretrainSettings& settings, const dynamics::SceneConfig& env,
              std::vector<PretrainJob> jobs, std::filesystem::path source);
  void addUnits(std::vector<UnitSpec>& specs);
  void load(const UnitRunner& runner, RunContext& ctx);
  void run(UnitRunner& runner, const RunContext& ctx);
  const agent::SkillLearner& learner(const PretrainJob& job) const;
  const std::vector<std::size_t>& units() const { return units_; }

 private:
  std::string study_;
  const PretrainSettings& settings_;
  const dynamics::SceneConfig& env_;
  std::vector<PretrainJob> jobs_;
  std::filesystem::path source_;
  std::vector<std::size_t> units_;  // this run's pre-training units (indices into the runner's), per job
  std::map<PretrainJob, std::unique_ptr<agent::SkillLearner>> learners_;
};

// "pretrain_dir" made absolute (so that config.toml names it wherever the run is resumed or reported from).
std::string absolutePretrainDir(const std::string& dir);

// The config of the run in `dir` (its config.toml), for a report (std::runtime_error naming the file).
template <class Config>
Config readRunConfig(const std::filesystem::path& dir) {
  Config c;
  try {
    readConfig(parseToml(reports::readFile(dir / "config.toml"), (dir / "config.toml").string()), c);
  } catch (const ConfigError& e) {
    throw std::runtime_error(e.what());
  }
  return c;
}

// What manipulation-transfer and versatility share: a Config with pretrain_dir, pretrain, env, seeds and
// pretrainJobs(seeds). The learners come from pretrain_dir (checked in configure, before anything is written)
// or are pre-trained first, as units of the run, with [pretrain] (then the run has the pre-training's CSVs and
// checkpoints/ too).
template <class Config>
class PretrainedStudy : public ConfiguredStudy<Config> {
 public:
  void configure(const toml::table& table) override {
    Config c;
    readConfig(table, c);
    c.pretrain_dir = absolutePretrainDir(c.pretrain_dir);
    if (!c.pretrain_dir.empty()) checkPretrainDirectory(c.pretrain_dir, c.pretrainJobs(c.seeds), c.env, "pretrain_dir");
    this->config_ = c;
  }

 protected:
  // The run: the pre-trainings (when pretrain_dir is ""), then the study's own units `own` (a second phase, up to
  // --jobs at once), work(unit, k, pretrained) for own[k]; then the CSVs of `schema` and the report.
  void runAfterPretraining(RunContext& ctx, CsvSchema schema, const std::vector<UnitSpec>& own,
                           const std::function<void(Unit&, std::size_t, const Pretraining&)>& work) {
    const Config& c = this->config();
    if (c.pretrain_dir.empty()) schema.insert(schema.end(), pretrainSchema().begin(), pretrainSchema().end());
    Pretraining pre(this->name(), c.pretrain, c.env, c.pretrainJobs(ctx.seeds), c.pretrain_dir);
    std::vector<UnitSpec> specs;
    pre.addUnits(specs);
    const std::size_t first = specs.size();
    std::vector<std::size_t> which;
    for (const auto& u : own) {
      which.push_back(specs.size());
      specs.push_back(u);
    }
    UnitRunner runner(ctx, this->name(), schema, this->resolvedConfig(), specs);
    pre.load(runner, ctx);
    pre.run(runner, ctx);
    runner.run([&](Unit& unit) { work(unit, unit.index() - first, pre); }, which);
    runner.writeCsvs();
    if (!ctx.quiet) *ctx.log << this->name() << ": CSVs written; now summary.md and the figures\n";
    for (const auto& f : this->report(ctx.dir, *ctx.log)) ctx.outputs.push_back(f);
  }
};

std::unique_ptr<Study> makeManipulationPretrainStudy();

}  // namespace skillspace::experiments

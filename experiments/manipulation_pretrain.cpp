// Study `manipulation-pretrain` and the pre-training the three manipulation studies share
// (experiments/manipulation.h).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ostream>
#include <set>
#include <sstream>

#include "agent/learner_checkpoint.h"
#include "agent/trainer.h"
#include "dynamics/scripted.h"
#include "analysis/aggregate.h"
#include "analysis/embedding_kl.h"
#include "experiments/claims.h"
#include "experiments/didactic.h"
#include "experiments/manipulation.h"
#include "reports/atomic_file.h"
#include "reports/csv.h"
#include "reports/figures.h"

namespace skillspace::experiments {

namespace fs = std::filesystem;

std::string pretrainTaskSet(ManipulationPair pair) { return std::string("pretrain-") + toString(pair); }

agent::LearnerShape sceneShape(const dynamics::SceneConfig& env, int task_count) {
  agent::LearnerShape s;
  s.observation_size = dynamics::kObsSize;
  s.action_size = dynamics::kArmDofs;
  s.task_count = task_count;
  s.horizon = env.horizon;
  return s;
}

dynamics::SceneConfig sceneFor(const dynamics::SceneConfig& env, const std::string& task_set) {
  dynamics::SceneConfig e = env;
  e.task_set = task_set;
  try {
    e.validate();
  } catch (const std::invalid_argument& err) {
    throw ConfigError(joinKeyPath("env", err.what()) + " (for task_set \"" + task_set + "\")");
  }
  return e;
}

bool isFailureObservation(const Eigen::VectorXd& o) {
  return o.segment(dynamics::kObsBlockQuaternion, 4).norm() < 0.5;
}
bool episodeSucceeded(const dynamics::ManipulationScene& scene, int task, const Eigen::VectorXd& last) {
  return !isFailureObservation(last) && scene.isSuccess(task, last);
}

void PretrainSettings::check(const dynamics::SceneConfig& env, const std::vector<ManipulationPair>& pairs,
                             const std::vector<agent::Variant>& variants, const std::string& section) const {
  for (const auto v : variants)
    if (v == agent::Variant::kFlat)
      throw std::invalid_argument("variants: \"flat\" is no pre-training variant (one task, no t); use embedding, no-kl or "
                                  "task-id (flat is a transfer method of manipulation-transfer)");
  for (const auto pair : pairs) {
    const dynamics::SceneConfig e = sceneFor(env, pretrainTaskSet(pair));
    for (const auto v : variants) {
      agent::LearnerConfig lc = learner;
      lc.variant = v;
      agent::checkLearnerFits(lc, sceneShape(e, 2), section + "learner", "env.horizon");
    }
  }
}

std::int64_t PretrainSettings::unitBytes(const dynamics::SceneConfig& env) const {
  return agent::estimateLearnerBytes(learner, sceneShape(env, 2));
}
std::int64_t PretrainSettings::keptBytes(const dynamics::SceneConfig& env) const {
  agent::LearnerConfig lc = learner;
  lc.replay.capacity = 0;
  return agent::estimateLearnerBytes(lc, sceneShape(env, 2));
}

void ManipulationPretrainConfig::validate() const {
  if (seeds.empty()) throw std::invalid_argument("seeds must hold at least one seed, got []");
  if (pairs.empty()) throw std::invalid_argument("pairs must name at least one pair, got []");
  if (variants.empty()) throw std::invalid_argument("variants must name at least one variant, got []");
  checkTaskSetUnset(env);
  pretrain.check(env, pairs, variants, "");
}

void checkTaskSetUnset(const dynamics::SceneConfig& env) {
  if (env.task_set != dynamics::SceneConfig{}.task_set)
    throw std::invalid_argument("env.task_set = \"" + env.task_set + "\": the manipulation studies choose each unit's task "
                                "set themselves (pairs, tasks); remove env.task_set");
}

std::uint64_t finalEpisodeSeed(int seed, int task, int episode) {
  // splitmix64 of the three numbers: distinct, well mixed seeds
  std::uint64_t x = (std::uint64_t(std::uint32_t(seed)) << 32) ^ (std::uint64_t(std::uint32_t(task)) << 20) ^
                    std::uint64_t(std::uint32_t(episode)) ^ 0x6d616e6970756c61ull;
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

std::string pretrainUnitName(const PretrainJob& j) {
  return std::string("pretrain-") + toString(j.pair) + "-" + toString(j.variant) + "-seed" + std::to_string(j.seed);
}
std::string pretrainCheckpoint(const PretrainJob& j) {
  return std::string("checkpoints/") + toString(j.pair) + "-" + toString(j.variant) + "-seed" + std::to_string(j.seed) +
         ".ckpt";
}

const CsvSchema& pretrainSchema() {
  static const CsvSchema schema = {
      {"returns.csv",
       {"study", "pair", "variant", "seed", "env_steps", "task", "scene", "return_mean", "return_std", "success_rate"}},
      {"success.csv",
       {"study", "pair", "variant", "seed", "task", "scene", "episodes", "return_mean", "success_rate", "failed_fraction"}},
      {"kl.csv", {"study", "pair", "variant", "seed", "update", "task_i", "task_j", "kl"}},
      {"inference_error.csv",
       {"study", "pair", "variant", "seed", "task", "rollout", "step", "abs_error", "abs_error_scaled"}},
      {"training.csv",
       {"study", "pair", "variant", "seed", "update", "env_steps", "wall_time_s", "critic_loss", "mean_abs_q", "mean_c",
        "inference_log_likelihood", "embedding_log_prob", "clipped_fraction", "skipped_updates"}}};
  return schema;
}
const std::vector<std::string>& pretrainTextColumns() {
  static const std::vector<std::string> text = {"study", "pair", "variant", "scene"};
  return text;
}

std::string absolutePretrainDir(const std::string& dir) {
  if (dir.empty()) return dir;
  return fs::absolute(fs::path(dir)).lexically_normal().string();
}

// --- reading a manipulation-pretrain run directory --------------------------------------------------

ManipulationPretrainConfig readPretrainConfig(const fs::path& dir) {
  ManipulationPretrainConfig c;
  const fs::path path = dir / "config.toml";
  std::string text;
  try {
    text = reports::readFile(path);
  } catch (const std::runtime_error& e) {
    throw ConfigError(e.what());
  }
  readConfig(parseToml(text, path.string()), c);
  return c;
}

namespace {

std::string sceneText(dynamics::SceneConfig e) {
  e.task_set = dynamics::SceneConfig{}.task_set;
  return writeConfig(e);
}

template <class T>
std::string listOf(const std::vector<T>& v) {
  std::string s;
  for (const auto& x : v) {
    std::ostringstream o;
    if constexpr (std::is_same_v<T, int>) o << x;
    else o << '"' << toString(x) << '"';
    s += (s.empty() ? "" : ", ") + o.str();
  }
  return "[" + s + "]";
}

}  // namespace

void checkPretrainDirectory(const fs::path& dir, const std::vector<PretrainJob>& jobs, const dynamics::SceneConfig& env,
                            const std::string& key) {
  const std::string where = key + " = \"" + dir.string() + "\"";
  const std::string fix = "; run `skillspace run manipulation-pretrain --out DIR` and name DIR in " + key +
                          ", or set " + key + " = \"\" to pre-train in this run";
  if (!fs::is_directory(dir)) throw ConfigError(where + ": no such directory" + fix);
  if (!fs::exists(dir / "manifest.json") || !fs::exists(dir / "config.toml"))
    throw ConfigError(where + ": no manifest.json or config.toml in it, so it holds no run" + fix);
  const reports::RunManifest m = readRunManifest(dir);
  if (m.study != "manipulation-pretrain")
    throw ConfigError(where + " holds a run of " + m.study + ", not of manipulation-pretrain" + fix);
  if (m.status != "success")
    throw ConfigError(where + ": its run is not finished (manifest.json says \"" + m.status +
                      "\"); finish it with `skillspace run --resume " + dir.string() + "`, or name another directory");
  const ManipulationPretrainConfig pc = readPretrainConfig(dir);
  const std::string here = sceneText(env), there = sceneText(pc.env);
  if (here != there) {
    std::istringstream a(here), b(there);
    std::string la, lb;
    while (std::getline(a, la) && std::getline(b, lb) && la == lb) {
    }
    throw ConfigError(where + " was pre-trained under another [env]: there `" + lb + "`, here `" + la +
                      "`; the skills must act in the scenes they learned. Use the same env.* keys as that run, or " +
                      "pre-train again");
  }
  for (const auto& j : jobs) {
    const bool has = std::count(pc.pairs.begin(), pc.pairs.end(), j.pair) &&
                     std::count(pc.variants.begin(), pc.variants.end(), j.variant) &&
                     std::count(pc.seeds.begin(), pc.seeds.end(), j.seed);
    if (!has)
      throw ConfigError(where + " has no pre-training of pair " + toString(j.pair) + ", variant " + toString(j.variant) +
                        ", seed " + std::to_string(j.seed) + " (it ran pairs = " + listOf(pc.pairs) + ", variants = " +
                        listOf(pc.variants) + ", seeds = " + listOf(pc.seeds) + "); pre-train it, or run this study " +
                        "with the seeds, tasks and methods that directory has");
    const fs::path ck = dir / pretrainCheckpoint(j);
    if (!fs::is_regular_file(ck))
      throw ConfigError(where + ": " + ck.string() + " is missing; pre-train again (skillspace run manipulation-pretrain)");
    try {
      agent::Checkpoint::read(ck.string());
    } catch (const agent::CheckpointError& e) {
      throw ConfigError(where + ": " + e.what() + "; the file is left as it is: pre-train again");
    }
  }
}

// --- the pre-training units --------------------------------------------------------------------------

namespace {

// One pre-training unit: trains the pair's learner, evaluates it every eval_period steps (a checkpoint at each
// boundary but the last), then the final success rates, the inference error, and the learner into `path`.
void pretrainUnit(const std::string& study, const PretrainSettings& s, const dynamics::SceneConfig& env_config,
                  const PretrainJob& job, Unit& unit, const fs::path& path) {
  const dynamics::SceneConfig ec = sceneFor(env_config, pretrainTaskSet(job.pair));
  dynamics::ManipulationScene env(ec), eval_env(ec);
  const int T = env.spec().task_count;
  agent::LearnerConfig lc = s.learner;
  lc.variant = job.variant;
  agent::Trainer trainer(env.spec(), unit.learnerConfig(lc), static_cast<std::uint64_t>(job.seed));
  Rng eval_rng(static_cast<std::uint64_t>(job.seed) * 7919u + 100u * static_cast<unsigned>(job.pair) +
               10u * static_cast<unsigned>(job.variant) + 3u);
  const std::string pair = toString(job.pair), variant = toString(job.variant);
  const long long seed = job.seed;
  UnitRows& out = unit.rows();
  auto success = [&](int task, const agent::Episode& ep) {
    return episodeSucceeded(eval_env, task, ep.final_observation.cast<double>()) ? 1.0 : 0.0;
  };
  auto evaluate = [&](std::int64_t steps) {
    for (int task = 0; task < T; ++task) {
      std::vector<double> r;
      double wins = 0;
      for (int e = 0; e < s.eval_episodes; ++e) {
        const agent::EpisodeResult res = trainer.runEpisode(eval_env, task, eval_rng);
        r.push_back(res.episode_return);
        wins += success(task, res.episode);
      }
      const auto a = analysis::aggregate(r);
      out.row("returns.csv", {study, pair, variant, seed, (long long)steps, (long long)task, eval_env.getTask(task).scene,
                              a.mean, a.std, wins / s.eval_episodes});
    }
  };
  auto on_metrics = [&](const agent::TrainMetrics& m) {
    out.row("training.csv", {study, pair, variant, seed, (long long)m.updates, (long long)m.env_steps, m.wall_time_s,
                             m.critic_loss, m.mean_abs_q, m.mean_c, m.inference_log_likelihood, m.embedding_log_prob,
                             m.clipped_fraction, (long long)m.skipped_updates});
    if (m.embedding.entropy.size() == 0) return;
    const Eigen::MatrixXd K = analysis::calcKlMatrix(embeddingParamsOf(trainer.learner()));
    for (int i = 0; i < K.rows(); ++i)
      for (int j = 0; j < K.cols(); ++j)
        if (i != j) out.row("kl.csv", {study, pair, variant, seed, (long long)m.updates, (long long)i, (long long)j, K(i, j)});
  };
  if (!unit.saved()) evaluate(0);
  trainInChunks(unit, trainer, env, eval_rng, {s.env_steps, s.eval_period, on_metrics, evaluate});

  // The final success rate per task on fixed episode seeds (the same episodes for every variant).
  for (int task = 0; task < T; ++task) {
    std::vector<double> r;
    double wins = 0, failed = 0;
    for (int e = 0; e < s.final_episodes; ++e) {
      // The episode's start comes from its seed alone, as the scripted reference's (env.reset(task, rng) first):
      // z is drawn from a stream of its own and passed in.
      Rng rng(finalEpisodeSeed(job.seed, task, e)), z_rng(finalEpisodeSeed(job.seed, task, e) ^ 0x5a5a5a5a5a5a5a5aull);
      agent::ActOptions opt;
      if (trainer.learner().config().hasLatent()) opt.latent = trainer.learner().sampleLatent(task, z_rng);
      const agent::EpisodeResult res = trainer.runEpisode(eval_env, task, rng, opt);
      r.push_back(res.episode_return);
      wins += success(task, res.episode);
      failed += isFailureObservation(res.episode.final_observation.cast<double>());
    }
    out.row("success.csv", {study, pair, variant, seed, (long long)task, eval_env.getTask(task).scene,
                            (long long)s.final_episodes, analysis::aggregate(r).mean, wins / s.final_episodes,
                            failed / s.final_episodes});
  }
  // The inference error along rollouts with z ~ p(z|t) held (sampled actions: the behaviour q_ψ learned from).
  if (trainer.learner().config().hasLatent()) {
    int rollout = 0;
    for (int task = 0; task < T; ++task)
      for (int k = 0; k < s.inference_rollouts; ++k, ++rollout) {
        const agent::EpisodeResult res = trainer.runEpisode(eval_env, task, eval_rng);
        const EpisodeInferenceError e = episodeInferenceError(trainer.learner(), res.episode);
        for (std::size_t i = 0; i < e.raw.size(); ++i)
          out.row("inference_error.csv", {study, pair, variant, seed, (long long)task, (long long)rollout, (long long)i,
                                          e.raw[i], e.scaled[i]});
      }
  }
  agent::saveTrainerCheckpoint(trainer, path, false);
}

// The scripted reference of a pair (dynamics/scripted.h runScriptedEpisode): per task, the final evaluation's
// episodes (the same seeds, so the same starts), as success.csv rows of variant "scripted".
void scriptedUnit(const std::string& study, const PretrainSettings& s, const dynamics::SceneConfig& env_config,
                  ManipulationPair pair, Unit& unit) {
  dynamics::ManipulationScene env(sceneFor(env_config, pretrainTaskSet(pair)));
  for (int task = 0; task < env.spec().task_count; ++task) {
    std::vector<double> r;
    double wins = 0, failed = 0;
    for (int e = 0; e < s.final_episodes; ++e) {
      Rng rng(finalEpisodeSeed(unit.seed(), task, e));
      const dynamics::ScriptedEpisode ep = dynamics::runScriptedEpisode(env, task, rng);
      r.push_back(ep.episode_return);
      wins += ep.success && !ep.truncated_early;  // a numerical failure ends on the zero observation
      failed += ep.truncated_early;
      unit.progress(std::int64_t(task * s.final_episodes + e + 1) * env.spec().horizon);
    }
    unit.rows().row("success.csv", {study, toString(pair), "scripted", (long long)unit.seed(), (long long)task,
                                    env.getTask(task).scene, (long long)s.final_episodes, analysis::aggregate(r).mean,
                                    wins / s.final_episodes, failed / s.final_episodes});
  }
}

}  // namespace

Pretraining::Pretraining(std::string study, const PretrainSettings& settings, const dynamics::SceneConfig& env,
                         std::vector<PretrainJob> jobs, fs::path source)
    : study_(std::move(study)), settings_(settings), env_(env), jobs_(std::move(jobs)), source_(std::move(source)) {}

void Pretraining::addUnits(std::vector<UnitSpec>& specs) {
  if (!source_.empty()) return;
  for (const auto& j : jobs_) {
    units_.push_back(specs.size());
    specs.push_back({pretrainUnitName(j), j.seed, settings_.env_steps});
  }
}

void Pretraining::load(const UnitRunner& runner, RunContext& ctx) {
  for (std::size_t k = 0; k < jobs_.size(); ++k) {
    const PretrainJob& j = jobs_[k];
    learners_[j] = nullptr;
    const bool here = source_.empty();
    if (here) ctx.outputs.push_back(pretrainCheckpoint(j));
    if (here && !runner.isDone(units_[k])) continue;  // filled when its unit finishes
    const fs::path path = (here ? ctx.dir : source_) / pretrainCheckpoint(j);
    try {
      learners_[j] = agent::loadSkillLearner(path);
    } catch (const agent::CheckpointError& e) {
      if (!here) throw ConfigError("pretrain_dir: " + std::string(e.what()) + "; the file is left as it is: pre-train again");
      throw ConfigError(std::string("--resume: ") + e.what() + "; the file is left as it is: delete it and units/" +
                        pretrainUnitName(j) + ".ckpt to rerun that pre-training, or rerun the study with --force");
    }
  }
  if (source_.empty()) fs::create_directories(ctx.dir / "checkpoints");
}

void Pretraining::run(UnitRunner& runner, const RunContext& ctx) {
  if (units_.empty()) return;
  runner.run(
      [&](Unit& unit) {
        const std::size_t k = std::find(units_.begin(), units_.end(), unit.index()) - units_.begin();
        const PretrainJob& job = jobs_.at(k);
        const fs::path path = ctx.dir / pretrainCheckpoint(job);
        pretrainUnit(study_, settings_, env_, job, unit, path);
        learners_.at(job) = agent::loadSkillLearner(path);  // its own slot, made by load()
      },
      units_);
}

const agent::SkillLearner& Pretraining::learner(const PretrainJob& job) const {
  const auto it = learners_.find(job);
  if (it == learners_.end() || !it->second) throw std::logic_error("Pretraining: no learner for " + pretrainUnitName(job));
  return *it->second;
}

// --- the study ---------------------------------------------------------------------------------------

namespace {

double num(const std::string& s) { return std::stod(s); }

std::string perSeedList(const std::vector<double>& x, int precision) {
  std::ostringstream s;
  s.precision(precision);
  s << std::fixed;
  for (std::size_t i = 0; i < x.size(); ++i) s << (i ? ", " : "") << x[i];
  return s.str();
}

// The variants' names, then "scripted" when the scripted reference ran.
std::vector<std::string> variantsAndScripted(const ManipulationPretrainConfig& c) {
  std::vector<std::string> v;
  for (const auto variant : c.variants) v.push_back(toString(variant));
  if (c.scripted_reference) v.push_back("scripted");
  return v;
}

class ManipulationPretrain final : public ConfiguredStudy<ManipulationPretrainConfig> {
 public:
  std::string name() const override { return "manipulation-pretrain"; }
  std::string description() const override {
    return "section 6.2: pre-train each skill pair (T = 2) with the variants embedding, no-kl and task-id";
  }

  std::int64_t estimateMemoryBytes(int jobs) const override {
    const auto& c = config_;
    const std::int64_t units = std::int64_t(c.seeds.size() * c.pairs.size() * c.variants.size());
    const std::int64_t at_once = std::max<std::int64_t>(1, std::min<std::int64_t>(jobs, units));
    const double total = double(c.pretrain.unitBytes(c.env)) * double(at_once) + double(c.pretrain.keptBytes(c.env)) * double(units);
    return total > 9e18 ? INT64_MAX : static_cast<std::int64_t>(total);
  }

  // One unit per seed × pair × variant (pretrain-<pair>-<variant>-seed<s>), checkpointed at every evaluation.
  void run(RunContext& ctx) override {
    const auto& c = config_;
    std::vector<PretrainJob> jobs;
    for (int seed : ctx.seeds)
      for (const auto pair : c.pairs)
        for (const auto variant : c.variants) jobs.push_back({pair, variant, seed});
    Pretraining pre(name(), c.pretrain, c.env, jobs, "");
    std::vector<UnitSpec> specs;
    pre.addUnits(specs);
    // The scripted reference per seed × pair (not checkpointed: seconds), "scripted-<pair>-seed<s>".
    std::vector<std::size_t> scripted;
    std::vector<ManipulationPair> scripted_pair;
    if (c.scripted_reference)
      for (int seed : ctx.seeds)
        for (const auto pair : c.pairs) {
          scripted.push_back(specs.size());
          scripted_pair.push_back(pair);
          specs.push_back({std::string("scripted-") + toString(pair) + "-seed" + std::to_string(seed), seed,
                           std::int64_t(2) * c.pretrain.final_episodes * c.env.horizon});
        }
    UnitRunner runner(ctx, name(), pretrainSchema(), resolvedConfig(), specs);
    pre.load(runner, ctx);
    pre.run(runner, ctx);
    runner.run(
        [&](Unit& unit) {
          const std::size_t k = std::find(scripted.begin(), scripted.end(), unit.index()) - scripted.begin();
          scriptedUnit(name(), c.pretrain, c.env, scripted_pair.at(k), unit);
        },
        scripted);
    runner.writeCsvs();
    if (!ctx.quiet) *ctx.log << name() << ": CSVs written; now summary.md and the figures\n";
    for (const auto& f : report(ctx.dir, *ctx.log)) ctx.outputs.push_back(f);
  }

  std::vector<std::string> report(const fs::path& dir, std::ostream&) override {
    const auto c = readRunConfig<ManipulationPretrainConfig>(dir);
    for (const auto& [file, header] : pretrainSchema()) reports::readCsvChecked(dir / file, header, pretrainTextColumns());
    std::ostringstream md;
    md << "# " << name() << "\n\n" << description() << ".\n\n"
       << "Generated by `skillspace report` from the CSV files of this directory (columns: reports/README.md). Means\n"
       << "over seeds with the 95 % CI of the mean (Student's t; none with one seed), and the per-seed values.\n\n";
    writeSuccessTable(dir, c, md);
    writeKlAndInference(dir, c, md);
    writeCost(dir, md);
    reports::writeFileAtomic(dir / "summary.md", md.str());
    std::vector<std::string> written = {"summary.md"};
    writeFigures(dir, c, written);
    return written;
  }

 private:
  static void writeSuccessTable(const fs::path& dir, const ManipulationPretrainConfig& c, std::ostream& md) {
    const auto t = reports::readCsv(dir / "success.csv");
    const auto cp = t.column("pair"), cv = t.column("variant"), ct = t.column("task"), cn = t.column("scene"),
               cr = t.column("return_mean"), cx = t.column("success_rate"), cf = t.column("failed_fraction");
    md << "## Final success rate per task\n\n"
       << "success.csv: " << c.pretrain.final_episodes << " episodes per task after training, on the same episode seeds "
       << "for every variant\n(finalEpisodeSeed), z ~ p(z|t), sampled actions. Success = the block inside the goal\n"
       << "region at the episode's end (lift, rail-lift: lifted to the target height), ManipulationScene::isSuccess. A\n"
       << "task counts as learned here when the mean success rate is ≥ " << c.target_success << " (`target_success`).\n"
       << "*Failed*: the fraction of those episodes a simulation error ended (they count as unsuccessful). *scripted*:\n"
       << "the scene's scripted solver (dynamics/scripted.h, runScriptedEpisode) on the same episode seeds (the same\n"
       << "block and arm starts), the reference for \"learned\".\n\n"
       << "| pair | task | variant | success rate (95 % CI) | per seed | return (95 % CI) | failed | learned | n |\n"
       << "|---|---|---|---|---|---|---|---|---|\n";
    for (const auto pair : c.pairs) {
      const std::string p = toString(pair);
      for (int task = 0; task < 2; ++task)
        for (const std::string& v : variantsAndScripted(c)) {
          std::vector<double> succ, ret, failed;
          std::string scene;
          for (const auto& r : t.rows)
            if (r[cp] == p && r[cv] == v && int(num(r[ct])) == task) {
              succ.push_back(num(r[cx]));
              ret.push_back(num(r[cr]));
              failed.push_back(num(r[cf]));
              scene = r[cn];
            }
          if (succ.empty()) continue;
          const auto a = analysis::aggregate(succ);
          md << "| " << p << " | " << scene << " | " << v << " | " << fmtMeanCi(succ, 2) << " | " << perSeedList(succ, 2) << " | "
             << fmtMeanCi(ret, 1) << " | " << fmtMeanCi(failed, 2) << " | " << (a.mean >= c.target_success ? "yes" : "**no**")
             << " | " << a.n << " |\n";
        }
    }
  }

  static void writeKlAndInference(const fs::path& dir, const ManipulationPretrainConfig& c, std::ostream& md) {
    const auto kl = reports::readCsv(dir / "kl.csv");
    const auto ie = reports::readCsv(dir / "inference_error.csv");
    md << "\n## The embedding: KL(p(z|t1) ‖ p(z|t2)) and the inference error\n\n"
       << "KL at the last metrics report (kl.csv); the inference error |E_q[z|a,s^H] − z| (raw, and in units of σ of\n"
       << "p(z|t)) is the mean over the steps of " << c.pretrain.inference_rollouts
       << " rollouts per task (inference_error.csv). task-id has no z.\n\n"
       << "| pair | variant | final KL(t1‖t2) (95 % CI) | per seed | inference error raw | σ-scaled | n |\n"
       << "|---|---|---|---|---|---|---|\n";
    for (const auto pair : c.pairs)
      for (const auto variant : c.variants) {
        if (variant == agent::Variant::kTaskId) continue;
        const std::string p = toString(pair), v = toString(variant);
        PerSeed<std::pair<double, double>> last;  // seed -> (update, KL(t1‖t2)), in seed order
        for (const auto& r : kl.rows)
          if (r[kl.column("pair")] == p && r[kl.column("variant")] == v && r[kl.column("task_i")] == "0") {
            auto& l = last[r[kl.column("seed")]];
            if (num(r[kl.column("update")]) >= l.first) l = {num(r[kl.column("update")]), num(r[kl.column("kl")])};
          }
        std::vector<double> k;
        for (const auto& [s, l] : last) k.push_back(l.second);
        PerSeed<std::pair<double, int>> raw, scaled;
        for (const auto& r : ie.rows)
          if (r[ie.column("pair")] == p && r[ie.column("variant")] == v) {
            auto& a = raw[r[ie.column("seed")]];
            a.first += num(r[ie.column("abs_error")]), a.second += 1;
            auto& b = scaled[r[ie.column("seed")]];
            b.first += num(r[ie.column("abs_error_scaled")]), b.second += 1;
          }
        std::vector<double> er, es;
        for (const auto& [s, a] : raw) er.push_back(a.first / a.second);
        for (const auto& [s, a] : scaled) es.push_back(a.first / a.second);
        if (k.empty() && er.empty()) continue;
        md << "| " << p << " | " << v << " | " << fmtMeanCi(k, 3) << " | " << perSeedList(k, 3) << " | "
           << fmtMeanCi(er, 3) << " | "
           << fmtMeanCi(es, 3) << " | " << k.size() << " |\n";
      }
  }

  // The cost of each unit's training (the Trainer's wall time: acting and learning, without the evaluations).
  static void writeCost(const fs::path& dir, std::ostream& md) {
    const auto t = reports::readCsv(dir / "training.csv");
    std::map<std::tuple<std::string, std::string, std::string>, std::vector<std::string>> last;
    for (const auto& r : t.rows) last[{r[t.column("pair")], r[t.column("variant")], r[t.column("seed")]}] = r;
    md << "\n## Cost of each unit's training\n\n"
       << "training.csv's last report per unit: wall time since the Trainer was built (acting and learning; the\n"
       << "evaluations not included; with --jobs > 1 the units share the cores).\n\n"
       << "| pair | variant | seed | env steps | updates | wall s | env steps/s | updates/s |\n|---|---|---|---|---|---|---|---|\n";
    char buf[256];
    for (const auto& [key, r] : last) {
      const double steps = num(r[t.column("env_steps")]), updates = num(r[t.column("update")]),
                   wall = num(r[t.column("wall_time_s")]);
      std::snprintf(buf, sizeof buf, "| %s | %s | %s | %.0f | %.0f | %.1f | %.0f | %.0f |\n", std::get<0>(key).c_str(),
                    std::get<1>(key).c_str(), std::get<2>(key).c_str(), steps, updates, wall, wall > 0 ? steps / wall : NAN,
                    wall > 0 ? updates / wall : NAN);
      md << buf;
    }
  }

  static void writeFigures(const fs::path& dir, const ManipulationPretrainConfig& c, std::vector<std::string>& written) {
    const CsvSchema& schema = pretrainSchema();
    auto col = [&](const std::string& file, const std::string& column) { return std::to_string(csvColumn(schema, file, column)); };
    const std::string R = "returns.csv";
    for (const auto pair : c.pairs) {
      const std::string p = toString(pair);
      for (const char* what : {"return_mean", "success_rate"}) {
        std::ostringstream g;
        g << "set key outside right\nset termoption noenhanced\nset title 'manipulation-pretrain, " << p << ": "
          << (std::string(what) == "return_mean" ? "evaluation return" : "evaluation success rate")
          << " per task (mean over seeds)'\nset xlabel 'environment steps'\nset ylabel '"
          << (std::string(what) == "return_mean" ? "return" : "success rate") << "'\nplot ";
        int i = 0;
        for (const auto variant : c.variants)
          for (int task = 0; task < 2; ++task, ++i) {
            const std::string v = toString(variant);
            g << (i ? ", " : "") << "'" << R << "' skip 1 using " << col(R, "env_steps") << ":(strcol(" << col(R, "pair")
              << ") eq '" << p << "' && strcol(" << col(R, "variant") << ") eq '" << v << "' && $" << col(R, "task")
              << " == " << task << " ? $" << col(R, what) << " : 1/0) smooth unique with linespoints lc " << i + 1
              << " title '" << v << ", task " << task + 1 << "'";
          }
        g << "\n";
        const std::string stem = std::string(what) == "return_mean" ? "returns_" : "success_";
        for (const auto& f : reports::renderFigure(dir, stem + p, g.str(), 900, 600)) written.push_back(f);
      }
    }
    const std::string K = "kl.csv";
    if (reports::readCsv(dir / K).rows.empty()) return;
    std::ostringstream g;
    g << "set key top left\nset termoption noenhanced\nset logscale y\nset title 'KL(p(z|t1) || p(z|t2)) over training "
         "(mean over seeds)'\nset xlabel 'learner updates'\nset ylabel 'KL'\nplot ";
    int i = 0;
    for (const auto pair : c.pairs)
      for (const auto variant : c.variants) {
        if (variant == agent::Variant::kTaskId) continue;
        const std::string p = toString(pair), v = toString(variant);
        g << (i++ ? ", " : "") << "'" << K << "' skip 1 using " << col(K, "update") << ":(strcol(" << col(K, "pair")
          << ") eq '" << p << "' && strcol(" << col(K, "variant") << ") eq '" << v << "' && $" << col(K, "task_i")
          << " == 0 ? $" << col(K, "kl") << " + 1e-6 : 1/0) smooth unique with lines lw 2 title '" << p << ", " << v << "'";
      }
    g << "\n";
    for (const auto& f : reports::renderFigure(dir, "kl", g.str())) written.push_back(f);
  }
};

}  // namespace

std::unique_ptr<Study> makeManipulationPretrainStudy() { return std::make_unique<ManipulationPretrain>(); }

}  // namespace skillspace::experiments

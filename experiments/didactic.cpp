#include "experiments/didactic.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <map>
#include <ostream>
#include <set>
#include <sstream>

#include "agent/learner_budget.h"
#include "agent/learner_checkpoint.h"
#include "agent/trainer.h"
#include "analysis/aggregate.h"
#include "analysis/embedding_kl.h"
#include "analysis/goal_coverage.h"
#include "analysis/inference_error.h"
#include "experiments/claims.h"
#include "experiments/resources.h"
#include "experiments/unit_runner.h"
#include "reports/atomic_file.h"
#include "reports/csv.h"
#include "reports/figures.h"
#include "reports/progress.h"

namespace skillspace::experiments {

void DidacticConfig::validate() const {
  if (seeds.empty()) throw std::invalid_argument("seeds must hold at least one seed, got []");
  if (variants.empty()) throw std::invalid_argument("variants must name at least one variant, got []");
  for (const auto& v : variants) learnerFor(v).validate();
  // The rules across sections (agent/learner_budget.h): the replay holds an episode, the batch fits.
  const agent::LearnerShape shape = pointMassShape(env);
  for (const auto& v : variants) agent::checkLearnerFits(learnerFor(v), shape, "learner", "env.horizon");
  const std::int64_t probe_transitions = probeFitTransitions(shape.task_count, shape.horizon);
  if (probe_transitions > kMaxProbeTransitions)
    throw std::invalid_argument("probe_rollouts x tasks x env.horizon must be at most " +
                                std::to_string(kMaxProbeTransitions) + " transitions, got " +
                                std::to_string(probe_transitions) + ": lower probe_rollouts");
}

namespace {
std::size_t variantIndex(DidacticVariant variant) {
  for (std::size_t i = 0; i < std::size(DidacticVariantNames); ++i)
    if (DidacticVariantNames[i].value == variant) return i;
  throw std::logic_error("variantIndex: a variant outside DidacticVariantNames");
}
}  // namespace

const char* DidacticConfig::variantLearnerKey(DidacticVariant variant) {
  static const auto keys = [] {
    std::array<std::string, std::size(DidacticVariantNames)> k;
    for (std::size_t i = 0; i < k.size(); ++i) k[i] = std::string("learner_") + DidacticVariantNames[i].name;
    return k;
  }();
  return keys[variantIndex(variant)].c_str();
}

agent::LearnerConfig DidacticConfig::learnerFor(DidacticVariant variant) const {
  const auto& own = variant_learner[variantIndex(variant)];
  agent::LearnerConfig c = own ? *own : learner;
  switch (variant) {
    case DidacticVariant::kBernoulli: c.embedding.family = agent::Family::kBernoulli; break;
    case DidacticVariant::kGaussian: c.embedding.family = agent::Family::kGaussian; break;
    case DidacticVariant::kRegularized: c.variant = agent::Variant::kEmbedding; break;
    case DidacticVariant::kUnregularized: c.variant = agent::Variant::kNoKl; break;
    case DidacticVariant::kEmbedding: break;
  }
  return c;
}

analysis::EmbeddingParams embeddingParamsOf(const agent::SkillLearner& learner) {
  analysis::EmbeddingParams p;
  p.family = learner.config().embedding.family;
  const Eigen::MatrixXd m = learner.embeddingParams().cast<double>();
  const int d = learner.zSize();
  if (p.family == agent::Family::kGaussian) {
    p.mean = m.topRows(d);
    p.log_std = m.bottomRows(d);
  } else {
    p.logits = m;
  }
  return p;
}

namespace {
// The history segment [s_{i−H}; …; s_i] of an episode, padded at the start by repeating s_0 (as the replay).
Eigen::VectorXf historySegment(const Eigen::MatrixXf& obs, int i, int H) {
  const int S = static_cast<int>(obs.rows());
  Eigen::VectorXf h(S * (H + 1));
  for (int k = 0; k <= H; ++k) h.segment(k * S, S) = obs.col(std::max(0, i - H + k));
  return h;
}
}  // namespace

EpisodeInferenceError episodeInferenceError(const agent::SkillLearner& learner, const agent::Episode& ep) {
  return episodeInferenceError(learner, learner, ep);
}

EpisodeInferenceError episodeInferenceError(const agent::SkillLearner& q_source, const agent::SkillLearner& learner,
                                            const agent::Episode& ep) {
  EpisodeInferenceError e;
  if (!learner.config().hasLatent() || ep.z.size() == 0) return e;
  // σ_t per dimension: the embedding's standard deviation for the episode's task (Gaussian σ, Bernoulli √(p(1−p)))
  const Eigen::VectorXd sigma_t = analysis::calcEmbeddingStd(embeddingParamsOf(learner)).col(ep.task);
  const int H = q_source.config().inference.history, steps = ep.length();
  const Eigen::VectorXd z = ep.z.col(0).cast<double>();
  Eigen::MatrixXd inferred(z.size(), steps);
  for (int i = 0; i < steps; ++i)
    inferred.col(i) = q_source.inferenceMean(historySegment(ep.observations, i, H), ep.actions.col(i)).cast<double>();
  e.raw = analysis::calcInferenceError(inferred, z);
  e.scaled = analysis::calcInferenceError(inferred, z, sigma_t);
  return e;
}

namespace {

// The CSV files of a didactic run (reports/README.md); trajectories.csv has one z column per dimension.
// inference_probe.csv only with the fresh-q probe (probe_rollouts > 0).
CsvSchema didacticSchema(int dz, bool probe) {
  std::vector<std::string> traj_header = {"study", "variant", "seed", "task", "rollout"};
  for (int k = 0; k < dz; ++k) traj_header.push_back("z" + std::to_string(k));
  for (const char* h : {"t", "x", "y"}) traj_header.push_back(h);
  CsvSchema schema = {
      {"returns.csv", {"study", "variant", "seed", "env_steps", "task", "return_mean", "return_std"}},
      {"kl.csv", {"study", "variant", "seed", "update", "task_i", "task_j", "kl"}},
      {"inference_error.csv", {"study", "variant", "seed", "task", "rollout", "step", "abs_error", "abs_error_scaled"}},
      {"trajectories.csv", traj_header},
      {"coverage.csv", {"study", "variant", "seed", "goal", "fraction"}},
      {"evaluation.csv", {"study", "variant", "seed", "env_steps", "task", "distinct_z", "goals_covered"}},
      {"embedding.csv", {"study", "variant", "seed", "update", "task", "entropy", "max_abs_mean", "params_at_bound"}},
      {"training.csv",
       {"study", "variant", "seed", "update", "env_steps", "wall_time_s", "critic_loss", "mean_abs_q", "mean_c",
        "inference_log_likelihood", "clipped_fraction", "skipped_updates", "embedding_entropy_mean",
        "embedding_log_prob", "mutual_information", "alpha2", "max_abs_mean", "params_at_bound",
        "policy_log_std_at_bound", "inference_log_std_at_bound"}}};
  if (probe)
    schema.push_back({"inference_probe.csv",
                      {"study", "variant", "seed", "task", "rollout", "step", "q", "abs_error", "abs_error_scaled"}});
  return schema;
}

// What the three didactic studies share: the units (variant × seed), their training, evaluations and final
// rollouts, and the report's common rows and figures. Each study (below) adds its structural defaults, its
// own rows of summary.md and its own figures.
class Didactic : public ConfiguredStudy<DidacticConfig> {
 public:
  Didactic(const char* name, const char* description, const char* task_set, std::vector<DidacticVariant> variants)
      : name_(name), description_(description), task_set_(task_set), variants_(std::move(variants)) {
    applyStudyDefaults();
  }
  std::string name() const override { return name_; }
  std::string description() const override { return description_; }

  void configure(const toml::table& table) override {
    config_ = DidacticConfig{};
    applyStudyDefaults();
    DidacticConfig c = config_;
    readConfig(table, c);
    if (c.study != name_) throw ConfigError("study must be \"" + name_ + "\", got \"" + c.study + "\"");
    config_ = c;
  }

  // The largest learner (over the variants) times the units running at once.
  std::int64_t estimateMemoryBytes(int jobs) const override {
    const auto& c = config_;
    const agent::LearnerShape shape = pointMassShape(c.env);
    std::int64_t per_unit = 0;
    for (DidacticVariant v : c.variants) {
      std::int64_t bytes = agent::estimateLearnerBytes(c.learnerFor(v), shape);
      if (c.probe_rollouts > 0) {  // the probe's learner (its replay replaced by the fit set) beside the trained one
        agent::LearnerConfig probe = c.learnerFor(v);
        // validate() bounds it below int's range
        probe.replay.capacity = int(std::max<std::int64_t>(1, c.probeFitTransitions(shape.task_count, shape.horizon)));
        bytes += agent::estimateLearnerBytes(probe, shape);
      }
      per_unit = std::max(per_unit, bytes);
    }
    const std::int64_t units = std::int64_t(c.variants.size()) * std::int64_t(c.seeds.size());
    const std::int64_t at_once = std::max<std::int64_t>(1, std::min<std::int64_t>(jobs, units));
    return per_unit > INT64_MAX / at_once ? INT64_MAX : per_unit * at_once;
  }

  // The costliest variant's learner updates × network columns (the suite starts the longest units first).
  double unitCost() const override {
    double most = 0;
    for (DidacticVariant v : config_.variants) {
      const agent::LearnerConfig l = config_.learnerFor(v);
      most = std::max(most, double(agent::learnerUpdates(l, config_.env_steps)) * double(agent::learnerMaxColumns(l)));
    }
    return most;
  }

  // One unit per variant × seed (experiments/unit_runner.h), checkpointed at every evaluation boundary; up
  // to ctx.jobs of them at once.
  void run(RunContext& ctx) override {
    const auto& c = config_;
    dynamics::PointMass probe(c.env);
    const int T = probe.spec().task_count;
    const CsvSchema schema = didacticSchema(c.learner.embedding.z_size, c.probe_rollouts > 0);
    const auto layout = dynamics::makeTaskLayout(c.env);
    std::vector<analysis::GoalRegion> goals;
    for (const auto& g : layout.goals) goals.push_back({g.x, g.y, c.env.goal_radius});

    // The units in their fixed order (the order of the CSV rows): variant × seed.
    std::vector<UnitSpec> specs;
    std::vector<DidacticVariant> unit_variant;
    for (DidacticVariant variant : c.variants)
      for (int seed : ctx.seeds) {
        specs.push_back({toString(variant) + std::string("-seed") + std::to_string(seed), seed, c.env_steps});
        unit_variant.push_back(variant);
      }
    UnitRunner runner(ctx, name(), schema, resolvedConfig(), specs);
    runner.run([&](Unit& unit) {
      const std::string variant = toString(unit_variant[unit.index()]);
      const int seed = unit.seed();
      const agent::LearnerConfig lc = unit.learnerConfig(c.learnerFor(unit_variant[unit.index()]));
      UnitRows& out = unit.rows();
      dynamics::PointMass env(c.env), eval_env(c.env);
      agent::Trainer trainer(env.spec(), lc, static_cast<std::uint64_t>(seed));
      Rng eval_rng(static_cast<std::uint64_t>(seed) * 7919u + 17u);
      const std::string study = name();
      auto evaluate = [&](std::int64_t steps) {
        for (int task = 0; task < T; ++task) {
          std::vector<double> r;
          std::vector<Eigen::Vector2d> ends;
          std::set<std::vector<float>> zs;
          for (int e = 0; e < c.eval_episodes; ++e) {
            const agent::EpisodeResult res = trainer.runEpisode(eval_env, task, eval_rng);
            r.push_back(res.episode_return);
            ends.emplace_back(res.episode.final_observation[0], res.episode.final_observation[1]);
            if (res.episode.z.size()) zs.insert(std::vector<float>(res.episode.z.data(), res.episode.z.data() + res.episode.z.rows()));
          }
          const auto a = analysis::aggregate(r);
          out.row("returns.csv", {study, variant, (long long)seed, (long long)steps, (long long)task, a.mean, a.std});
          // distinct z (a Gaussian z is always distinct) and goals reached by these episodes
          const auto cov = analysis::calcCoverage(ends, goals, c.coverage_min_fraction);
          long long covered = 0;
          for (double f : cov.fraction) covered += f >= c.coverage_min_fraction;
          out.row("evaluation.csv", {study, variant, (long long)seed, (long long)steps, (long long)task, (long long)zs.size(), covered});
        }
      };
      auto on_metrics = [&](const agent::TrainMetrics& m) {
        const bool latent = m.embedding.entropy.size() > 0;
        const double h = latent ? m.embedding_entropy.mean() : NAN;
        const double max_mu = latent ? m.embedding.max_abs_mean.maxCoeff() : NAN;
        const long long at_bound = latent ? m.embedding.at_bound.sum() : 0;
        out.row("training.csv", {study, variant, (long long)seed, (long long)m.updates, (long long)m.env_steps, m.wall_time_s,
                                 m.critic_loss, m.mean_abs_q, m.mean_c, m.inference_log_likelihood, m.clipped_fraction,
                                 (long long)m.skipped_updates, h, m.embedding_log_prob,
                                 m.inference_log_likelihood - m.embedding_log_prob, m.alpha2, max_mu, at_bound,
                                 m.policy_log_std_at_bound, m.inference_log_std_at_bound});
        if (!latent) return;
        for (int t = 0; t < m.embedding.entropy.size(); ++t)
          out.row("embedding.csv", {study, variant, (long long)seed, (long long)m.updates, (long long)t, m.embedding.entropy[t],
                                    m.embedding.max_abs_mean[t], (long long)m.embedding.at_bound[t]});
        analysis::EmbeddingParams p = embeddingParamsOf(trainer.learner());
        const Eigen::MatrixXd K = analysis::calcKlMatrix(p);
        for (int i = 0; i < K.rows(); ++i)
          for (int j = 0; j < K.cols(); ++j)
            if (i != j) out.row("kl.csv", {study, variant, (long long)seed, (long long)m.updates, (long long)i, (long long)j, K(i, j)});
      };
      // An evaluation at 0 steps, then at every boundary (eval_period steps), a checkpoint after each but the last.
      if (!unit.saved()) evaluate(0);
      trainInChunks(unit, trainer, env, eval_rng, {c.env_steps, c.eval_period, on_metrics, evaluate});
      finalRollouts(trainer, eval_env, eval_rng, study, variant, seed, T, goals, out);
      if (c.probe_rollouts > 0 && lc.hasLatent()) inferenceProbe(trainer, eval_env, lc, study, variant, seed, T, out);
    });
    runner.writeCsvs();
    if (!ctx.quiet) *ctx.log << name() << ": CSVs written; now summary.md and the figures\n";
    for (const auto& f : report(ctx.dir, *ctx.log)) ctx.outputs.push_back(f);
  }

  std::vector<std::string> report(const std::filesystem::path& dir, std::ostream& log) override;

 private:
  // The study's own defaults live in experiments/configs/<study>.toml; these are the structural ones.
  void applyStudyDefaults() {
    config_.study = name_;
    config_.env.task_set = task_set_;
    config_.variants = variants_;
  }

 protected:
  // The study's own rows of the summary table, and its own figures (files appended to `written`).
  virtual void studyRows(const std::filesystem::path& dir, const DidacticConfig& c, std::ostream& md) const = 0;
  virtual void studyFigures(const std::filesystem::path&, const DidacticConfig&, const CsvSchema&,
                            std::vector<std::string>&) const {}
  // The study's own sections of summary.md, after the claims.
  virtual void studySections(const std::filesystem::path&, const DidacticConfig&, std::ostream&) const {}

 private:
  void finalRollouts(agent::Trainer& trainer, dynamics::PointMass& env, Rng& rng, const std::string& study,
                     const std::string& variant, int seed, int T, const std::vector<analysis::GoalRegion>& goals,
                     UnitRows& out) const {
    const auto& c = config_;
    const auto& learner = trainer.learner();
    std::vector<Eigen::Vector2d> ends;
    int rollout = 0;
    for (int task = 0; task < T; ++task) {
      for (int k = 0; k < c.eval_rollouts; ++k, ++rollout) {
        agent::ActOptions opt;
        opt.mean_action = c.mean_action_rollouts;
        const agent::EpisodeResult r = trainer.runEpisode(env, task, rng, opt);
        const agent::Episode& ep = r.episode;
        const int steps = static_cast<int>(ep.observations.cols());
        const Eigen::VectorXf z = ep.z.size() ? Eigen::VectorXf(ep.z.col(0)) : Eigen::VectorXf();
        for (int t = 0; t <= steps; ++t) {
          const Eigen::VectorXf s = t < steps ? Eigen::VectorXf(ep.observations.col(t)) : ep.final_observation;
          std::vector<reports::CsvValue> row = {study, variant, (long long)seed, (long long)task, (long long)rollout};
          for (int d = 0; d < c.learner.embedding.z_size; ++d) row.push_back(d < z.size() ? double(z[d]) : NAN);
          row.push_back((long long)t);
          row.push_back(double(s[0]));
          row.push_back(double(s[1]));
          out.row("trajectories.csv", row);
        }
        ends.emplace_back(ep.final_observation[0], ep.final_observation[1]);
        if (!learner.config().hasLatent()) continue;
        const EpisodeInferenceError e = episodeInferenceError(learner, ep);
        for (int i = 0; i < steps; ++i)
          out.row("inference_error.csv",
                  {study, variant, (long long)seed, (long long)task, (long long)rollout, (long long)i, e.raw[i], e.scaled[i]});
      }
    }
    const auto cov = analysis::calcCoverage(ends, goals, c.coverage_min_fraction);
    for (std::size_t g = 0; g < goals.size(); ++g) out.row("coverage.csv", {study, variant, (long long)seed, (long long)g, cov.fraction[g]});
    out.row("coverage.csv", {study, variant, (long long)seed, (long long)-1, cov.none_fraction});
  }

  // The fresh-q probe (DidacticConfig::probe_rollouts): fit a new q to rollouts of the final policy, then the
  // inference error of it and of the learner's q on held-out rollouts (inference_probe.csv, q = fresh | learner).
  // Its own RNG streams, after the final rollouts: nothing else of the run changes.
  void inferenceProbe(agent::Trainer& trainer, dynamics::PointMass& env, const agent::LearnerConfig& lc,
                      const std::string& study, const std::string& variant, int seed, int T, UnitRows& out) const {
    const auto& c = config_;
    const auto& learner = trainer.learner();
    Rng rng(static_cast<std::uint64_t>(seed) * 104729u + 31u);
    agent::ActOptions opt;
    opt.mean_action = false;  // sampled actions, as in the replay q is trained on
    const bool from_replay = c.probe_fit_set == "replay";
    const int capacity = from_replay ? 1 : int(std::max<std::int64_t>(1, c.probeFitTransitions(T, c.env.horizon)));
    agent::ReplayBuffer rollouts(learner.observationSize(), learner.actionSize(), learner.zSize(), capacity);
    if (!from_replay)
      for (int task = 0; task < T; ++task)
        for (int k = 0; k < c.probe_rollouts; ++k) rollouts.add(std::move(trainer.runEpisode(env, task, rng, opt).episode));
    const agent::ReplayBuffer& fit_set = from_replay ? trainer.replay() : rollouts;
    agent::LearnerConfig probe_config = lc;
    if (c.probe_q_input == "states") probe_config.inference.reads_action = false;
    agent::SkillLearner probe(env.spec(), probe_config, static_cast<std::uint64_t>(seed) * 104729u + 7u);
    agent::ReplayBatch batch;
    for (int u = 0; u < c.probe_updates; ++u) {
      fit_set.sample(lc.batch_size, lc.retrace.sequence_length, lc.inference.history, rng, batch);
      probe.fitInference(batch);
    }
    int rollout = 0;
    for (int task = 0; task < T; ++task)
      for (int k = 0; k < c.eval_rollouts; ++k, ++rollout) {
        const agent::Episode ep = trainer.runEpisode(env, task, rng, opt).episode;
        const EpisodeInferenceError fresh = episodeInferenceError(probe, learner, ep);
        const EpisodeInferenceError own = episodeInferenceError(learner, ep);
        for (const auto& [q, e] : {std::pair<const char*, const EpisodeInferenceError*>{"fresh", &fresh}, {"learner", &own}})
          for (std::size_t i = 0; i < e->raw.size(); ++i)
            out.row("inference_probe.csv", {study, variant, (long long)seed, (long long)task, (long long)rollout,
                                            (long long)i, std::string(q), e->raw[i], e->scaled[i]});
      }
  }

  std::string name_, description_, task_set_;
  std::vector<DidacticVariant> variants_;
};

// Per-seed values in seed order, and in `list` as summary.md prints them ("a, b, c").
std::vector<double> seedValues(const PerSeed<double>& per_seed, std::string& list) {
  std::vector<double> x;
  std::ostringstream os;
  for (const auto& [seed, e] : per_seed) {
    x.push_back(e);
    os << (x.size() > 1 ? ", " : "") << e;
  }
  list = os.str();
  return x;
}

// A paired difference regularized − unregularized by seed, as summary.md writes it: its mean with the 95 % CI and
// the seeds where it is negative.
std::string pairedDifferenceCell(const std::vector<double>& d) {
  const auto lower = std::count_if(d.begin(), d.end(), [](double x) { return x < 0; });
  return fmtCi(analysis::aggregate(d)) + "; lower in " + std::to_string(lower) + " of " + std::to_string(d.size());
}

std::vector<std::string> Didactic::report(const std::filesystem::path& dir, std::ostream&) {
  DidacticConfig c;
  c.study = name_;
  try {
    readConfig(parseToml(reports::readFile(dir / "config.toml"), (dir / "config.toml").string()), c);
  } catch (const ConfigError& e) {
    throw std::runtime_error(e.what());
  }
  // Every CSV the figures and claims read: the schema's header and a number in every numeric cell, so that a
  // garbled file is refused naming its line and column instead of drawn (reports::CsvError, exit 2).
  for (const auto& [file, header] : didacticSchema(c.learner.embedding.z_size, c.probe_rollouts > 0))
    if (std::filesystem::exists(dir / file)) reports::readCsvChecked(dir / file, header, {"study", "variant", "q"});
  std::ostringstream md;
  md << "# " << name() << "\n\n" << description() << ".\n\n"
     << "Generated by `skillspace report` from the CSV files of this directory. Values are means over seeds with\n"
     << "the 95 % confidence interval of the mean (Student's t); n = number of seeds.\n\n"
     << "| claim | variant | paper | ours (95 % CI) | n |\n|---|---|---|---|---|\n";

  // Final returns per variant (last evaluation of each seed): the mean over tasks, and per task the mean over seeds
  const auto final_returns = finalReturnsPerTask(dir);
  static const PerSeed<std::map<int, double>> kNoSeeds;
  const auto finalOf = [&](const std::string& v) -> const PerSeed<std::map<int, double>>& {
    const auto it = final_returns.find(v);
    return it == final_returns.end() ? kNoSeeds : it->second;
  };
  for (const auto& v : c.variantNames()) {
    std::vector<double> per_seed;
    for (const auto& [seed, tasks] : finalOf(v)) {
      double s = 0;
      for (const auto& [t, x] : tasks) s += x;
      per_seed.push_back(s / tasks.size());
    }
    const auto a = analysis::aggregate(per_seed);
    md << "| final evaluation return (mean over tasks) | " << v << " | – | " << fmtCi(a, 2) << " | " << a.n << " |\n";
  }
  for (const auto& v : c.variantNames()) {
    const auto& seeds = finalOf(v);
    std::map<int, std::vector<double>> per_task;
    for (const auto& [seed, tasks] : seeds)
      for (const auto& [t, x] : tasks) per_task[t].push_back(x);
    if (per_task.size() < 2) continue;
    std::ostringstream list;
    for (const auto& [t, x] : per_task) list << (t ? ", " : "") << "t" << t + 1 << " " << fmtCi(analysis::aggregate(x), 1);
    md << "| final evaluation return per task | " << v << " | – | " << list.str() << " | " << seeds.size() << " |\n";
  }

  studyRows(dir, c, md);
  // The paper's claims (experiments/claims.h), each judged by its pass rule
  std::vector<std::string> verdicts;
  for (const Claim* claim : claimsOf(name())) {
    const Evidence e = claim->judge(dir, *claim);
    if (!e.available) continue;
    verdicts.push_back("- " + claim->claim + ", pass rule: " + claim->rule + ": **" +
                       (e.reproduced ? "reproduced" : "not reproduced") + "** (" + e.text + ")");
  }
  if (!verdicts.empty()) {
    md << "\nThe paper's claims, judged by their pass rules (experiments/claims.cpp):\n\n";
    for (const auto& v : verdicts) md << v << "\n";
  }
  studySections(dir, c, md);
  md << "\nDefinitions: analysis/goal_coverage.h (coverage), analysis/inference_error.h (inference error),\n"
     << "analysis/embedding_kl.h (KL). Columns of every CSV: reports/README.md.\n";
  reports::writeFileAtomic(dir / "summary.md", md.str());
  std::vector<std::string> written = {"summary.md"};

  // Figures (gnuplot): trajectories over the goal regions, returns, and the study's own curve.
  const auto layout = dynamics::makeTaskLayout(c.env);
  std::ostringstream goals;
  int obj = 1;
  for (const auto& g : layout.goals)
    goals << "set object " << obj++ << " circle at " << g.x << "," << g.y << " size " << c.env.goal_radius
          << " fc rgb '#c8e6c9' fs solid 0.6 noborder behind\n";
  // gnuplot addresses columns by number: `$N` of a column looked up by name in the schema
  const CsvSchema schema = didacticSchema(c.learner.embedding.z_size, c.probe_rollouts > 0);
  auto col = [&](const std::string& file, const std::string& column) { return "$" + std::to_string(csvColumn(schema, file, column)); };
  const std::string T = "trajectories.csv", R = "returns.csv";
  for (const auto& v : c.variantNames()) {
    std::ostringstream g;
    // One line per rollout (a plot per rollout index, so consecutive rollouts are not joined).
    const int rollouts = c.eval_rollouts * dynamics::PointMass(c.env).spec().task_count;
    const double w = c.env.arena_half_width;
    g << goals.str() << "set size ratio -1\nset key off\nset termoption noenhanced\n"
      << "set xrange [" << -w << ":" << w << "]\nset yrange [" << -w << ":" << w << "]\n"
      << "set title '" << name() << ", " << v << ": " << c.eval_rollouts
      << " rollouts per task with z ~ p(z|t), seed " << c.seeds.front() << "; green: goal regions'\n"
      << "set xlabel 'x (m)'\nset ylabel 'y (m)'\n"
      << "plot for [r=0:" << rollouts - 1 << "] '" << T << "' skip 1 using (strcol(" << csvColumn(schema, T, "variant")
      << ") eq '" << v << "' && " << col(T, "seed") << " == " << c.seeds.front() << " && " << col(T, "rollout")
      << " == r ? " << col(T, "x") << " : 1/0):" << csvColumn(schema, T, "y") << " with lines lc r+1 lw 1\n";
    for (const auto& f : reports::renderFigure(dir, "trajectories_" + v, g.str())) written.push_back(f);
  }
  {
    std::ostringstream g;
    g << "set key top left\nset termoption noenhanced\nset title '" << name() << ": evaluation return (mean over seeds and tasks)'\n"
      << "set xlabel 'environment steps'\nset ylabel 'return'\nplot ";
    for (std::size_t i = 0; i < c.variants.size(); ++i)
      g << (i ? ", " : "") << "'" << R << "' skip 1 using " << csvColumn(schema, R, "env_steps") << ":(strcol("
        << csvColumn(schema, R, "variant") << ") eq '" << c.variantNames()[i] << "' ? " << col(R, "return_mean")
        << " : 1/0) smooth unique with linespoints title '" << c.variantNames()[i] << "'";
    g << "\n";
    for (const auto& f : reports::renderFigure(dir, "returns", g.str())) written.push_back(f);
  }
  studyFigures(dir, c, schema, written);
  return written;
}


// multigoal (Fig. 2 left/middle): T = 1, four goals; Bernoulli against Gaussian z.
class Multigoal final : public Didactic {
 public:
  Multigoal()
      : Didactic("multigoal", "section 6.1, Fig. 2 left/middle: one task, four goals; Bernoulli vs Gaussian embedding",
                 "multigoal", {DidacticVariant::kBernoulli, DidacticVariant::kGaussian}) {}

 protected:
  void studyRows(const std::filesystem::path& dir, const DidacticConfig& c, std::ostream& md) const override {
    for (const auto& v : c.variantNames()) {
      std::vector<double> x;
      for (const auto& [seed, n] : goalsCoveredPerSeed(dir, v, c.coverage_min_fraction)) x.push_back(n);
      const auto a = analysis::aggregate(x);
      std::ostringstream per_seed;
      for (std::size_t i = 0; i < x.size(); ++i) per_seed << (i ? ", " : "") << x[i];
      md << "| distinct goals reached by " << c.eval_rollouts << " rollouts with z ~ p(z\\|t) (fraction ≥ "
         << c.coverage_min_fraction << ") | " << v << " | " << paperValue(name(), v, "–") << " | " << fmtCi(a, 2)
         << "; median " << median(x) << "; per seed " << per_seed.str() << " | " << a.n << " |\n";
    }
  }

  // Where each Bernoulli code's final rollouts end: two codes in one goal is how a goal goes uncovered, and a
  // code drawn fewer than coverage_min_fraction × eval_rollouts times cannot cover its goal.
  void studySections(const std::filesystem::path& dir, const DidacticConfig& c, std::ostream& md) const override {
    const std::string v = toString(DidacticVariant::kBernoulli);
    const auto names = c.variantNames();
    if (std::find(names.begin(), names.end(), v) == names.end() || !std::filesystem::exists(dir / "trajectories.csv")) return;
    std::vector<analysis::GoalRegion> goals;
    for (const auto& g : dynamics::makeTaskLayout(c.env).goals) goals.push_back({g.x, g.y, c.env.goal_radius});
    const auto ends = codeEndGoals(dir, v, goals);
    if (ends.empty()) return;
    md << "\n## Where each code goes (" << v << ")\n\n"
       << "The final rollouts of trajectories.csv grouped by their code z: per seed, each code drawn, and how many of\n"
       << "its rollouts end in each goal (numbered as in coverage.csv:";
    const auto at = [](double x) {  // metres to the centimetre, without a "-0.00" for a round-off
      std::ostringstream o;
      o << std::fixed << std::setprecision(2) << (std::abs(x) < 5e-3 ? 0.0 : x);
      return o.str();
    };
    for (std::size_t g = 0; g < goals.size(); ++g) md << (g ? "," : "") << " " << g << " at (" << at(goals[g].x) << ", " << at(goals[g].y) << ")";
    md << "; \"none\" outside every goal). Two codes in one goal leave a goal uncovered.\n\n"
       << "| seed | code: goal × rollouts | goals with more than one code |\n|---|---|---|\n";
    for (const auto& [s, codes] : ends) {  // in seed order (PerSeed)
      std::ostringstream row, shared;
      std::map<int, std::vector<std::string>> by_goal;  // goal -> the codes most of whose rollouts end there
      bool first = true;
      for (const auto& [code, goals] : codes) {
        row << (first ? "" : "; ") << "(" << code << "):";
        first = false;
        int best = -1, best_n = -1;
        for (const auto& [g, k] : goals) {
          row << " " << (g < 0 ? std::string("none") : std::to_string(g)) << " × " << k;
          if (k > best_n) best = g, best_n = k;
        }
        if (best >= 0) by_goal[best].push_back("(" + code + ")");
      }
      bool any = false;
      for (const auto& [g, codes] : by_goal)
        if (codes.size() > 1) {
          shared << (any ? "; " : "") << g << ":";
          for (const auto& code : codes) shared << " " << code;
          any = true;
        }
      md << "| " << s << " | " << row.str() << " | " << (any ? shared.str() : std::string("–")) << " |\n";
    }
  }
};

// duplicate-tasks (Fig. 2 right): T = 4, tasks 1 and 3 identical; the KL between task embeddings.
class DuplicateTasks final : public Didactic {
 public:
  DuplicateTasks()
      : Didactic("duplicate-tasks",
                 "section 6.1, Fig. 2 right: four tasks, tasks 1 and 3 identical; KL between embeddings", "duplicate",
                 {DidacticVariant::kEmbedding}) {}

 protected:
  void studyRows(const std::filesystem::path& dir, const DidacticConfig&, std::ostream& md) const override {
    const auto last = finalKlFromFirstTask(dir);
    std::vector<double> per_j[4];
    for (int j = 1; j < 4; ++j) {
      for (const auto& [s, kl] : last)
        if (kl.count(j)) per_j[j].push_back(kl.at(j));
      const auto a = analysis::aggregate(per_j[j]);
      std::ostringstream per_seed;
      for (std::size_t i = 0; i < per_j[j].size(); ++i) per_seed << (i ? ", " : "") << per_j[j][i];
      md << "| final KL(p(z\\|t1) ‖ p(z\\|t" << j + 1 << ")) | embedding | "
         << (j == 2 ? paperValue(name(), "embedding", "≈ 0") : "large") << " | " << fmtCi(a) << "; per seed "
         << per_seed.str() << " | " << a.n << " |\n";
    }
    // In how many seeds KL(t1‖t3) is the smallest of the three, and its median against the others'
    const DuplicateKl dk = duplicateKl(dir);
    const std::vector<double>& others = dk.others;
    const std::size_t seeds_n = dk.k13.size();
    md << "| seeds where KL(t1‖t3) is the smallest of the three | embedding | every seed | " << dk.smallest << " of "
       << seeds_n << " | " << seeds_n << " |\n";
    if (!per_j[2].empty())
      md << "| median KL(t1‖t3) / median min(KL(t1‖t2), KL(t1‖t4)) | embedding | ≈ 0 | " << median(per_j[2]) << " / "
         << median(others) << " = " << median(per_j[2]) / median(others) << " | " << per_j[2].size() << " |\n";
    // Issue 10's three lines together (the KL claim's rule and every task's mean final return ≥ 15), on all the
    // seeds and on every 5-seed subset of them: how often a 5-seed sample would meet them all
    if (seeds_n == 0) return;
    const auto final_returns = finalReturnsPerTask(dir);
    std::vector<std::vector<double>> returns(seeds_n);  // per seed of dk, in task order
    if (const auto v = final_returns.find("embedding"); v != final_returns.end())
      for (std::size_t i = 0; i < seeds_n; ++i)
        if (const auto s = v->second.find(dk.seeds[i]); s != v->second.end())
          for (const auto& [t, x] : s->second) returns[i].push_back(x);
    const double bound = claimsOf(name()).front()->target;
    const auto lines = [&](const std::vector<int>& s) {
      return duplicateLinesHold(dk, returns, s, bound, kDuplicateTaskReturnLine);
    };
    std::vector<int> all(seeds_n);
    for (std::size_t i = 0; i < seeds_n; ++i) all[i] = static_cast<int>(i);
    long long count = 0;
    const double f = subsetPassFraction(static_cast<int>(seeds_n), 5, lines, &count);
    md << "| the KL claim's rule and every task's mean final return ≥ " << kDuplicateTaskReturnLine
       << " (issue 10's three lines) | embedding | – | " << (lines(all) ? "met" : "not met") << " on the " << seeds_n
       << " seeds";
    if (std::isfinite(f)) md << "; 5-seed subsets meeting them: " << std::lround(100 * f) << " % of " << count;
    md << " | " << seeds_n << " |\n";
  }
  // KL over training (no KL rows when the learner has no latent, e.g. --set learner.variant="task-id": no figure then)
  void studyFigures(const std::filesystem::path& dir, const DidacticConfig&, const CsvSchema& schema,
                    std::vector<std::string>& written) const override {
    if (reports::readCsv(dir / "kl.csv").rows.empty()) return;
    auto col = [&](const std::string& file, const std::string& column) {
      return "$" + std::to_string(csvColumn(schema, file, column));
    };
    const std::string K = "kl.csv";
    std::ostringstream g;
    g << "set key top right\nset termoption noenhanced\nset logscale y\nset title 'KL(p(z|t1) || p(z|tj)) over "
         "training (mean over seeds)'\n"
      << "set xlabel 'learner updates'\nset ylabel 'KL'\nplot ";
    for (int j = 1; j < 4; ++j)
      g << (j > 1 ? ", " : "") << "'" << K << "' skip 1 using " << csvColumn(schema, K, "update") << ":("
        << col(K, "task_i") << " == 0 && " << col(K, "task_j") << " == " << j << " ? " << col(K, "kl")
        << " + 1e-6 : 1/0) smooth unique with lines lw 2 title 'KL(t1||t" << j + 1 << ")'";
    g << "\n";
    for (const auto& f : reports::renderFigure(dir, "kl", g.str())) written.push_back(f);
  }
};

// two-goal (appendix A.6, Fig. 5): T = 2, 3-D Gaussian z, with and without the inference regularizer.
class TwoGoal final : public Didactic {
 public:
  TwoGoal()
      : Didactic("two-goal",
                 "appendix A.6, Fig. 5: two goals, 3-D Gaussian z, with vs without the inference regularizer",
                 "two-goal", {DidacticVariant::kRegularized, DidacticVariant::kUnregularized}) {}

 protected:
  void studyRows(const std::filesystem::path& dir, const DidacticConfig& c, std::ostream& md) const override {
    for (const char* column : {"abs_error_scaled", "abs_error"}) {
      const bool scaled = std::string(column) == "abs_error_scaled";
      std::map<std::string, PerSeed<double>> per_seed;
      for (const auto& v : c.variantNames()) {
        per_seed[v] = meanInferenceErrorPerSeed(dir, v, column);
        std::string list;
        const auto a = analysis::aggregate(seedValues(per_seed[v], list));
        md << "| mean inference error "
           << (scaled ? "\\|E_q[z\\|a,s^H] − z\\| / σ_t" : "\\|E_q[z\\|a,s^H] − z\\| (raw units)")
           << " over steps and rollouts | " << v << " | " << paperValue(name(), v, "higher (constant residual)")
           << " | " << fmtCi(a) << "; per seed " << list << " | " << a.n << " |\n";
      }
      // paired by seed: regularized − unregularized
      if (per_seed.count("regularized") && per_seed.count("unregularized")) {
        const std::vector<double> d = pairedInferenceErrorDifference(dir, column);
        md << "| paired difference regularized − unregularized" << (scaled ? " (σ-scaled)" : " (raw)")
           << "; seeds where regularized is lower | – | < 0 | " << pairedDifferenceCell(d) << " | "
           << analysis::aggregate(d).n << " |\n";
      }
      // The reference a q must beat to have read z from behaviour at all: the task-mean predictor's √(2/π)
      if (scaled) {
        const double ref = analysis::taskMeanPredictorScaledError();
        std::ostringstream r;
        r << std::setprecision(3) << ref;
        md << "| σ-scaled error of a predictor that knows only the task's mean μ_t, √(2/π); seeds below it | – | – | "
           << r.str();
        for (const auto& [v, errors] : per_seed) {
          const auto below = std::count_if(errors.begin(), errors.end(), [&](const auto& e) { return e.second < ref; });
          md << "; " << v << " " << below << " of " << errors.size();
        }
        md << " | " << (per_seed.empty() ? 0 : per_seed.begin()->second.size()) << " |\n";
      }
    }
    if (c.probe_rollouts > 0 && std::filesystem::exists(dir / "inference_probe.csv")) probeRows(dir, c, md);
  }
  // The fresh-q probe's rows (DidacticConfig::probe_rollouts): σ-scaled errors on its held-out rollouts (sampled
  // actions) of the fresh q and of the learner's q, the seeds below the task-mean predictor, and the paired
  // difference regularized − unregularized.
  void probeRows(const std::filesystem::path& dir, const DidacticConfig& c, std::ostream& md) const {
    const double ref = analysis::taskMeanPredictorScaledError();
    for (const char* q : {"fresh", "learner"}) {
      const std::string who = std::string(q) == "fresh"
                                  ? "a q" + std::string(c.probe_q_input == "states" ? " on s^H alone" : "") +
                                        " fitted afresh to " +
                                        (c.probe_fit_set == "replay" ? std::string("the learner's final replay")
                                                                     : std::to_string(c.probe_rollouts) +
                                                                           " rollouts per task of the final policy")
                                  : "the learner's q";
      for (const auto& v : c.variantNames()) {
        std::string list;
        const std::vector<double> x = seedValues(meanInferenceErrorPerSeed(dir, v, "abs_error_scaled", q), list);
        const auto below = std::count_if(x.begin(), x.end(), [&](double e) { return e < ref; });
        md << "| probe: σ-scaled inference error of " << who << ", on held-out rollouts with sampled actions | " << v
           << " | – | " << fmtCi(analysis::aggregate(x)) << "; per seed " << list << "; below √(2/π) in " << below
           << " of " << x.size() << " | " << x.size() << " |\n";
      }
      if (c.variantNames().size() == 2) {
        const std::vector<double> d = pairedInferenceErrorDifference(dir, "abs_error_scaled", q);
        md << "| probe: paired difference regularized − unregularized, " << who << " (σ-scaled) | – | < 0 | "
           << pairedDifferenceCell(d) << " | " << d.size() << " |\n";
      }
    }
  }
  // The inference error along an episode
  void studyFigures(const std::filesystem::path& dir, const DidacticConfig& c, const CsvSchema& schema,
                    std::vector<std::string>& written) const override {
    auto col = [&](const std::string& file, const std::string& column) {
      return "$" + std::to_string(csvColumn(schema, file, column));
    };
    const std::string E = "inference_error.csv";
    std::ostringstream g;
    g << "set key top right\nset termoption noenhanced\nset title 'inference error along an episode (mean over "
         "rollouts and seeds)'\n"
      << "set xlabel 'step'\nset ylabel '|E_q[z|a,s^H] - z|'\nplot ";
    for (std::size_t i = 0; i < c.variants.size(); ++i)
      g << (i ? ", " : "") << "'" << E << "' skip 1 using " << csvColumn(schema, E, "step") << ":(strcol("
        << csvColumn(schema, E, "variant") << ") eq '" << c.variantNames()[i] << "' ? " << col(E, "abs_error")
        << " : 1/0) smooth unique with lines lw 2 title '" << c.variantNames()[i] << "'";
    g << "\n";
    for (const auto& f : reports::renderFigure(dir, "inference_error", g.str())) written.push_back(f);
  }
};

}  // namespace

std::unique_ptr<Study> makeDidacticStudy(const std::string& name) {
  if (name == "multigoal") return std::make_unique<Multigoal>();
  if (name == "duplicate-tasks") return std::make_unique<DuplicateTasks>();
  if (name == "two-goal") return std::make_unique<TwoGoal>();
  throw ConfigError("makeDidacticStudy: unknown study " + name);
}

}  // namespace skillspace::experiments

#include "experiments/pointmass_transfer.h"

#include <cmath>
#include <map>
#include <mutex>
#include <ostream>
#include <set>
#include <sstream>

#include "agent/learner_checkpoint.h"
#include "agent/trainer.h"
#include "analysis/aggregate.h"
#include "experiments/resources.h"
#include "experiments/unit_runner.h"
#include "reports/atomic_file.h"
#include "reports/csv.h"
#include "reports/figures.h"
#include "reports/progress.h"

namespace skillspace::experiments {

void PointMassTransferConfig::validate() const {
  if (seeds.empty()) throw std::invalid_argument("seeds must hold at least one seed, got []");
  if (tasks.empty() || methods.empty()) throw std::invalid_argument("tasks and methods must not be empty");
  agent::LearnerConfig p = pretrain;
  p.validate();
  // Each environment the study builds (pre-training on four-directions, then each task) and the learners'
  // rules across sections (agent/learner_budget.h), before the run starts.
  auto envFor = [&](const std::string& task) {
    dynamics::PointMassConfig e = env;
    e.task_set = task;
    try {
      e.validate();
    } catch (const std::invalid_argument& err) {
      std::string msg = err.what();  // dynamics' message names the keys of [env] without the section
      for (const char* key : {"sequence_second", "directions_deg"})
        for (auto i = msg.find(std::string(" ") + key); i != std::string::npos; i = msg.find(std::string(" ") + key, i + 5))
          msg.insert(i + 1, "env.");
      throw std::invalid_argument("env." + msg + " (for task_set \"" + task + "\")");
    }
    return e;
  };
  agent::checkLearnerFits(p, pointMassShape(envFor("four-directions")), "pretrain", "env.horizon");
  bool flat = false;
  for (const auto m : methods) flat = flat || m == agent::TransferMethod::kFlat;
  for (const std::string& task : tasks) {
    agent::LearnerShape shape = pointMassShape(envFor(task));
    // The high-level learner acts every hold_steps low-level steps; flat acts at every step.
    if (!flat) shape.horizon = (shape.horizon + transfer.hold_steps - 1) / transfer.hold_steps;
    agent::checkLearnerFits(transfer.learner, shape, "transfer.learner",
                            flat ? "env.horizon" : "env.horizon / transfer.hold_steps");
  }
}

std::int64_t PointMassTransferConfig::estimateMemoryBytes(int jobs) const {
  dynamics::PointMassConfig e = env;
  e.task_set = "four-directions";
  const agent::LearnerShape pre_shape = pointMassShape(e);
  agent::LearnerConfig pre = pretrain;
  pre.variant = agent::Variant::kEmbedding;
  const std::int64_t pre_bytes = agent::estimateLearnerBytes(pre, pre_shape);
  pre.replay.capacity = 0;
  const std::int64_t pre_nets = agent::estimateLearnerBytes(pre, pre_shape);  // a kept learner, no replay
  agent::LearnerShape high = pre_shape;  // the high-level learner: its action is z (d_z) or the task vector (T)
  high.action_size = std::max({pre.embedding.z_size, pre_shape.task_count, pre_shape.action_size});
  high.observation_size = pre_shape.observation_size + 1;
  const std::int64_t transfer_bytes = agent::estimateLearnerBytes(transfer.learner, high) + pre_nets;
  const std::int64_t variants = 3, n_seeds = std::int64_t(seeds.size());
  const std::int64_t units = n_seeds * (variants + std::int64_t(tasks.size() * methods.size()));
  const std::int64_t at_once = std::max<std::int64_t>(1, std::min<std::int64_t>(jobs, units));
  const double total = double(std::max(pre_bytes, transfer_bytes)) * double(at_once) + double(pre_nets) * double(variants * n_seeds);
  return total > 9e18 ? INT64_MAX : static_cast<std::int64_t>(total);
}

namespace {

class PointMassTransfer final : public ConfiguredStudy<PointMassTransferConfig> {
 public:
  std::string name() const override { return "pointmass-transfer"; }
  std::string description() const override {
    return "section 5 on the point mass: pre-train on four directions, transfer to a diagonal goal and a goal sequence";
  }

  // Units (experiments/unit_runner.h), per seed: "pretrain-<variant>-seed<s>" for each pre-training variant,
  // checkpointed every checkpoint_period environment steps; then "transfer-<task>-<method>-seed<s>",
  // checkpointed every checkpoint_period low-level steps (agent::TransferRun::checkpoint, with
  // study/env_steps = its low-level steps) but nlopt-search, which is rerun from its start if unfinished.
  // Up to ctx.jobs units at once: every pre-training, then every transfer.
  std::int64_t estimateMemoryBytes(int jobs) const override { return config_.estimateMemoryBytes(jobs); }

  void run(RunContext& ctx) override {
    const auto& c = config_;
    std::set<agent::Variant> variants;  // the pre-trainings the methods need, in the enum's order
    for (const auto m : c.methods)
      if (agent::pretrainVariant(m) != agent::Variant::kFlat) variants.insert(agent::pretrainVariant(m));
    std::vector<std::string> zh = {"study", "task", "method", "seed", "step"};
    for (int k = 0; k < 4; ++k) zh.push_back("z" + std::to_string(k));  // z (d ≤ 4) or task vector (T = 4)
    for (const char* h : {"x", "y", "reward"}) zh.push_back(h);
    std::vector<std::string> nh = {"study", "task", "seed", "evaluations", "episodes", "search_return", "fresh_return"};
    for (int k = 0; k < c.pretrain.embedding.z_size; ++k) nh.push_back("z" + std::to_string(k));
    const CsvSchema schema = {{"transfer.csv", {"study", "task", "method", "seed", "env_steps", "return_mean"}},
                              {"pretrain.csv", {"study", "variant", "seed", "env_steps", "task", "return_mean"}},
                              {"z_trace.csv", zh},
                              {"nlopt_search.csv", nh}};
    // The units in their fixed order (the order of the CSV rows): per seed its pre-trainings, then its
    // transfers. They run in two phases, each up to --jobs units at once: every pre-training, then every
    // transfer (so a transfer starts after its seed's pre-trainings are done).
    struct Job {
      agent::Variant variant;  // a pre-training's (a transfer's: kFlat)
      std::string task;        // a transfer's task and method
      agent::TransferMethod method;
    };
    std::vector<UnitSpec> specs;
    std::vector<Job> jobs;
    std::vector<std::size_t> pretrainings, transfers;
    for (int seed : ctx.seeds) {
      const std::string s = "-seed" + std::to_string(seed);
      for (const auto variant : variants) {
        pretrainings.push_back(specs.size());
        specs.push_back({"pretrain-" + std::string(toString(variant)) + s, seed, c.pretrain_steps});
        jobs.push_back({variant, "", agent::TransferMethod::kFlat});
      }
      for (const auto& task : c.tasks)
        for (const auto method : c.methods) {
          transfers.push_back(specs.size());
          specs.push_back({"transfer-" + task + "-" + toString(method) + s, seed, c.transfer.env_steps});
          jobs.push_back({agent::Variant::kFlat, task, method});
        }
    }
    UnitRunner runner(ctx, name(), schema, resolvedConfig(), specs);
    auto checkpointPath = [&](agent::Variant variant, int seed) {
      return ctx.dir / "checkpoints" / (toString(variant) + std::string("-seed") + std::to_string(seed) + ".ckpt");
    };
    // A finished pre-training's learner comes from its checkpoints/ file: read them all before running
    // anything, so that a corrupt one is refused (exit 2) before any work. The others fill their slots (made
    // here) as their pre-training finishes.
    std::map<std::pair<agent::Variant, int>, std::unique_ptr<agent::SkillLearner>> finished;
    for (std::size_t u : pretrainings) {
      const auto key = std::make_pair(jobs[u].variant, specs[u].seed);
      const auto path = checkpointPath(key.first, key.second);
      ctx.outputs.push_back("checkpoints/" + path.filename().string());
      finished[key] = nullptr;
      if (runner.isDone(u)) try {
          finished[key] = agent::loadSkillLearner(path);
        } catch (const agent::CheckpointError& e) {
          throw ConfigError(std::string("--resume: ") + e.what() + "; the file is left as it is: delete it and units/" +
                            specs[u].name + ".ckpt to rerun that pre-training, or rerun the study with --force");
        }
    }
    std::filesystem::create_directories(ctx.dir / "checkpoints");

    // Pre-training on four-directions, one learner per variant the methods need and seed.
    dynamics::PointMassConfig pre_env_config = c.env;
    pre_env_config.task_set = "four-directions";
    runner.run(
        [&](Unit& unit) {
          const agent::Variant variant = jobs[unit.index()].variant;
          const int seed = unit.seed();
          dynamics::PointMass env(pre_env_config), eval_env(pre_env_config);
          agent::LearnerConfig lc = c.pretrain;
          lc.variant = variant;
          agent::Trainer trainer(env.spec(), unit.learnerConfig(lc), static_cast<std::uint64_t>(seed));
          Rng eval_rng(static_cast<std::uint64_t>(seed) * 104729u + 1);
          trainInChunks(unit, trainer, env, eval_rng, {c.pretrain_steps, c.checkpoint_period, {}, {}});
          for (int task = 0; task < env.spec().task_count; ++task) {
            double r = 0;
            for (int e = 0; e < 10; ++e) r += trainer.runEpisode(eval_env, task, eval_rng).episode_return;
            unit.rows().row("pretrain.csv", {name(), toString(variant), (long long)seed, (long long)trainer.envSteps(), (long long)task, r / 10});
          }
          const auto path = checkpointPath(variant, seed);
          agent::saveTrainerCheckpoint(trainer, path, false);
          finished.at({variant, seed}) = agent::loadSkillLearner(path);  // its own slot, made above
        },
        pretrainings);
    // Transfer. The pre-trained learners are only read (TransferRun copies the one it needs). NLopt's random
    // generator is global to the library (agent/embedding_search.h), so nlopt-search units run one at a time.
    std::mutex nlopt_mutex;
    runner.run(
        [&](Unit& unit) {
          const Job& job = jobs[unit.index()];
          dynamics::PointMassConfig env_config = c.env;
          env_config.task_set = job.task;
          const dynamics::PointMass new_task(env_config);
          const agent::Variant variant = agent::pretrainVariant(job.method);
          const agent::SkillLearner* pretrained =
              variant == agent::Variant::kFlat ? nullptr : finished.at({variant, unit.seed()}).get();
          std::unique_lock<std::mutex> lock(nlopt_mutex, std::defer_lock);
          if (job.method == agent::TransferMethod::kNloptSearch) lock.lock();
          transferUnit(job.task, job.method, new_task, pretrained, unit);
        },
        transfers);
    runner.writeCsvs();
    if (!ctx.quiet) *ctx.log << name() << ": CSVs written; now summary.md and the figures\n";
    for (const auto& f : report(ctx.dir, *ctx.log)) ctx.outputs.push_back(f);
  }

  std::vector<std::string> report(const std::filesystem::path& dir, std::ostream&) override {
    PointMassTransferConfig c;
    try {
      readConfig(parseToml(reports::readFile(dir / "config.toml"), (dir / "config.toml").string()), c);
    } catch (const ConfigError& e) {
      throw std::runtime_error(e.what());
    }
    const auto t = reports::readCsvChecked(dir / "transfer.csv", {"study", "task", "method", "seed", "env_steps", "return_mean"},
                                           {"study", "task", "method"});
    const auto ct = t.column("task"), cm = t.column("method"), cs = t.column("seed"), ce = t.column("env_steps"),
               cr = t.column("return_mean");
    // (task, method) -> seed -> curve
    std::map<std::pair<std::string, std::string>, std::map<std::string, std::vector<std::pair<double, double>>>> curves;
    for (const auto& r : t.rows) curves[{r[ct], r[cm]}][r[cs]].push_back({std::stod(r[ce]), std::stod(r[cr])});

    std::ostringstream md;
    md << "# pointmass-transfer\n\n" << description() << ".\n\n"
       << "Generated by `skillspace report` from transfer.csv. Means over seeds with 95 % CIs (Student's t).\n"
       << "*Steps to reach* = low-level environment steps at the first evaluation with mean return ≥ "
       << c.target_return << " (mean over the seeds that reach it; `reached` counts them). nlopt-search's curve is its\n"
       << "best-so-far return on the search seeds against the low-level steps the search used; its final value is\n"
       << "the winner's return on fresh seeds.\n\n"
       << "| task | method | final return (95 % CI) | steps to reach | reached | n |\n|---|---|---|---|---|---|\n";
    const std::string A = "transfer_aggregate.csv";
    const CsvSchema aggregate_schema = {{A, {"task", "method", "env_steps", "n", "mean", "ci_low", "ci_high"}}};
    std::ostringstream agg;
    agg << reports::csvLine(std::vector<reports::CsvValue>(aggregate_schema[0].second.begin(), aggregate_schema[0].second.end()));
    char buf[512];
    for (const auto& task : c.tasks)
      for (const auto m : c.methods) {
        const std::string method = toString(m);
        auto it = curves.find({task, method});
        if (it == curves.end()) continue;
        std::vector<double> finals, reach;
        std::map<double, std::vector<double>> by_step;
        for (const auto& [seed, curve] : it->second) {
          finals.push_back(curve.back().second);
          for (const auto& [s, r] : curve) by_step[s].push_back(r);
          for (const auto& [s, r] : curve)
            if (r >= c.target_return) {
              reach.push_back(s);
              break;
            }
        }
        for (const auto& [s, rs] : by_step) {
          const auto a = analysis::aggregate(rs);
          agg << task << "," << method << "," << reports::formatNumber(s) << "," << a.n << "," << reports::formatNumber(a.mean)
              << "," << reports::formatNumber(a.ci95_low) << "," << reports::formatNumber(a.ci95_high) << "\n";
        }
        const auto f = analysis::aggregate(finals), r = analysis::aggregate(reach);
        std::snprintf(buf, sizeof buf, "| %s | %s | %.2f [%.2f, %.2f] | %s | %d of %d | %d |\n", task.c_str(), method.c_str(),
                      f.mean, f.ci95_low, f.ci95_high, r.n ? std::to_string((long long)r.mean).c_str() : "not reached",
                      r.n, f.n, f.n);
        md << buf;
      }
    md << "\nThe paper (Fig. 4, manipulation) finds the embedding transfer fastest, with scratch, task-id and no-KL\n"
       << "slower or failing; this study asks the same on the point mass. Columns: reports/README.md.\n";
    reports::writeFileAtomic(dir / "summary.md", md.str());
    reports::writeFileAtomic(dir / "transfer_aggregate.csv", agg.str());
    std::vector<std::string> written = {"summary.md", "transfer_aggregate.csv"};
    for (const auto& task : c.tasks) {
      std::ostringstream g;
      g << "set termoption noenhanced\nset key bottom right\nset title 'pointmass-transfer, " << task
        << ": return (mean and 95 % CI over seeds)'\nset xlabel 'low-level environment steps'\nset ylabel 'return'\nplot ";
      int i = 0;
      // columns by name (csvColumn), as gnuplot's $N
      auto col = [&](const char* column) { return std::to_string(csvColumn(aggregate_schema, A, column)); };
      for (const auto m : c.methods) {
        const std::string method = toString(m);
        const std::string sel = "(strcol(" + col("task") + ") eq '" + task + "' && strcol(" + col("method") + ") eq '" + method + "' ? ";
        const std::string x = "'" + A + "' skip 1 using " + col("env_steps") + ":";
        g << (i ? ", " : "") << x << sel << "$" << col("ci_low") << " : 1/0):" << sel << "$" << col("ci_high")
          << " : 1/0) with filledcurves lc " << i + 1 << " fs transparent solid 0.2 notitle, " << x << sel << "$"
          << col("mean") << " : 1/0) with linespoints lc " << i + 1 << " title '" << method << "'";
        ++i;
      }
      g << "\n";
      for (const auto& f : reports::renderFigure(dir, "transfer_" + task, g.str())) written.push_back(f);
    }
    return written;
  }

 private:
  // One transfer run, from its start or from the unit's checkpoint: its learning curve, search result and
  // trace into the unit's rows.
  // `pretrained`: the learner of the method's pre-training variant (nullptr for flat).
  void transferUnit(const std::string& task, agent::TransferMethod m, const dynamics::PointMass& new_task,
                    const agent::SkillLearner* pretrained, Unit& unit) const {
    const auto& c = config_;
    const int seed = unit.seed();
    UnitRows& out = unit.rows();
    agent::TransferConfig tc = c.transfer;
    tc.method = m;
    const std::string method = toString(m);
    std::unique_ptr<agent::TransferRun> run;
    if (!pretrained) run = std::make_unique<agent::TransferRun>(tc, new_task, static_cast<std::uint64_t>(seed));
    else run = std::make_unique<agent::TransferRun>(tc, new_task, *pretrained, static_cast<std::uint64_t>(seed));
    const auto on_point = [&](const agent::TransferCurvePoint& p) {
      out.row("transfer.csv", {name(), task, method, (long long)seed, (long long)p.env_steps, p.return_mean});
    };
    const auto on_progress = [&](std::int64_t s, std::int64_t) { unit.progress(std::min<std::int64_t>(s, tc.env_steps)); };
    if (!run->checkpointable()) {
      run->run(on_point, on_progress);  // nlopt-search: from its start (NLopt's state is internal)
    } else {
      // Checkpointed at the first episode end after every checkpoint_period low-level steps; a saved unit
      // continues from its checkpoint, whose curve points are already among the unit's rows.
      if (const agent::Checkpoint* saved = unit.saved()) {
        run->restore(*saved);
        on_progress(run->lowLevelSteps(), tc.env_steps);
      }
      const std::int64_t period = c.checkpoint_period;
      while (!run->runUntil((run->lowLevelSteps() / period + 1) * period, on_point, on_progress)) {
        agent::Checkpoint ck = run->checkpoint();
        ck.putInt("study/env_steps", run->lowLevelSteps());
        unit.checkpoint(std::move(ck));
      }
    }
    const agent::TransferResult& result = run->result();
    if (result.search) {
      std::vector<reports::CsvValue> row = {name(), task, (long long)seed, (long long)result.search->evaluations,
                                            (long long)result.search->episodes, result.search->search_return,
                                            result.search->fresh_return};
      for (int k = 0; k < c.pretrain.embedding.z_size; ++k)
        row.push_back(k < result.search->best.size() ? result.search->best[k] : NAN);
      out.row("nlopt_search.csv", row);
    }
    Rng trace_rng(static_cast<std::uint64_t>(seed) * 15485863u + 7);
    const agent::TransferTrace tr = run->traceEpisode(trace_rng);
    for (int j = 0; j < tr.observations.cols(); ++j) {
      std::vector<reports::CsvValue> row = {name(), task, method, (long long)seed, (long long)j};
      for (int k = 0; k < 4; ++k) row.push_back(k < tr.z.rows() ? tr.z(k, j) : NAN);
      row.push_back(tr.observations(0, j));
      row.push_back(tr.observations(1, j));
      row.push_back(tr.rewards[j]);
      out.row("z_trace.csv", row);
    }
  }
};

}  // namespace

std::unique_ptr<Study> makePointMassTransferStudy() { return std::make_unique<PointMassTransfer>(); }

}  // namespace skillspace::experiments

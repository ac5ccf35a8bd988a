#include "experiments/manipulation_transfer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <ostream>
#include <set>
#include <sstream>

#include "agent/learner_checkpoint.h"
#include "analysis/aggregate.h"
#include "reports/atomic_file.h"
#include "reports/csv.h"
#include "reports/figures.h"

namespace skillspace::experiments {

namespace fs = std::filesystem;

void ManipulationTransferConfig::validate() const {
  if (seeds.empty()) throw std::invalid_argument("seeds must hold at least one seed, got []");
  if (tasks.empty() || methods.empty()) throw std::invalid_argument("tasks and methods must not be empty");
  checkTaskSetUnset(env);
  std::vector<agent::Variant> variants;
  for (const auto m : methods)
    if (m != agent::TransferMethod::kFlat) variants.push_back(agent::pretrainVariant(m));
  if (pretrain_dir.empty()) pretrain.check(env, tasks, variants, "pretrain.");
  bool flat = false;
  for (const auto m : methods) flat = flat || m == agent::TransferMethod::kFlat;
  for (const auto task : tasks) {
    agent::LearnerShape shape = sceneShape(sceneFor(env, toString(task)), 1);
    // The high-level learner acts every hold_steps low-level steps (its action z, or the task vector); flat acts
    // at every step on the torques.
    shape.action_size = std::max({pretrain.learner.embedding.z_size, 2, shape.action_size});
    if (!flat) shape.horizon = (shape.horizon + transfer.hold_steps - 1) / transfer.hold_steps;
    agent::checkLearnerFits(transfer.learner, shape, "transfer.learner",
                            flat ? "env.horizon" : "env.horizon / transfer.hold_steps");
  }
}

std::vector<PretrainJob> ManipulationTransferConfig::pretrainJobs(const std::vector<int>& run_seeds) const {
  std::set<PretrainJob> seen;
  std::vector<PretrainJob> jobs;
  for (int seed : run_seeds)
    for (const auto task : tasks)
      for (const auto m : methods) {
        if (m == agent::TransferMethod::kFlat) continue;
        const PretrainJob j{task, agent::pretrainVariant(m), seed};
        if (seen.insert(j).second) jobs.push_back(j);
      }
  return jobs;
}

const CsvSchema& transferSchema() {
  static const CsvSchema schema = {
      {"transfer.csv", {"study", "task", "method", "seed", "env_steps", "return_mean", "success_rate"}},
      {"nlopt_search.csv",
       {"study", "task", "seed", "evaluations", "episodes", "search_return", "fresh_return", "success_rate"}}};
  return schema;
}

namespace {

double num(const std::string& s) { return std::stod(s); }

// --- the curves and their numbers -------------------------------------------------------------------

struct Curve {
  std::vector<double> steps, ret, succ;
};
// task -> method -> seed -> curve, from transfer.csv
using Curves = std::map<std::string, std::map<std::string, std::map<int, Curve>>>;

Curves readCurves(const fs::path& dir) {
  const auto t = reports::readCsvChecked(dir / "transfer.csv", transferSchema()[0].second, {"study", "task", "method"});
  const auto ct = t.column("task"), cm = t.column("method"), cs = t.column("seed"), ce = t.column("env_steps"),
             cr = t.column("return_mean"), cx = t.column("success_rate");
  Curves c;
  for (const auto& r : t.rows) {
    Curve& k = c[r[ct]][r[cm]][int(num(r[cs]))];
    k.steps.push_back(num(r[ce]));
    k.ret.push_back(num(r[cr]));
    k.succ.push_back(num(r[cx]));
  }
  return c;
}

// The mean of y over [x_0, x_end] by the trapezoid rule (linear between the points): the area under the curve
// divided by its width. x_end ≥ the last x: the whole curve. NaN values are skipped.
double curveMean(const std::vector<double>& x, const std::vector<double>& y, double x_end) {
  std::vector<std::pair<double, double>> p;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (std::isfinite(y[i])) p.push_back({x[i], y[i]});
  if (p.empty()) return NAN;
  if (p.size() == 1 || x_end <= p[0].first) return p[0].second;
  double area = 0, width = 0;
  for (std::size_t i = 1; i < p.size() && p[i - 1].first < x_end; ++i) {
    double x1 = p[i].first, y1 = p[i].second;
    if (x1 > x_end) {
      y1 = p[i - 1].second + (y1 - p[i - 1].second) * (x_end - p[i - 1].first) / (x1 - p[i - 1].first);
      x1 = x_end;
    }
    area += 0.5 * (p[i - 1].second + y1) * (x1 - p[i - 1].first);
    width += x1 - p[i - 1].first;
  }
  return width > 0 ? area / width : p[0].second;
}

double lastFinite(const std::vector<double>& y) {
  for (auto it = y.rbegin(); it != y.rend(); ++it)
    if (std::isfinite(*it)) return *it;
  return NAN;
}

// The first low-level step count at which the success rate is ≥ target; NaN if never.
double stepsToReach(const Curve& k, double target) {
  for (std::size_t i = 0; i < k.steps.size(); ++i)
    if (std::isfinite(k.succ[i]) && k.succ[i] >= target) return k.steps[i];
  return NAN;
}

struct MethodNumbers {
  std::vector<int> seeds;
  std::vector<double> final_success, final_return, reach, auc_success, auc_return, early_return;
};

MethodNumbers numbersOf(const std::map<int, Curve>& per_seed, double target) {
  MethodNumbers n;
  for (const auto& [seed, k] : per_seed) {
    n.seeds.push_back(seed);
    n.final_success.push_back(lastFinite(k.succ));
    n.final_return.push_back(lastFinite(k.ret));
    n.reach.push_back(stepsToReach(k, target));
    const double end = k.steps.empty() ? 0 : k.steps.back();
    n.auc_success.push_back(curveMean(k.steps, k.succ, end));
    n.auc_return.push_back(curveMean(k.steps, k.ret, end));
    n.early_return.push_back(curveMean(k.steps, k.ret, 0.5 * end));
  }
  return n;
}

std::string join(const std::vector<double>& x, int precision) {
  std::ostringstream s;
  for (std::size_t i = 0; i < x.size(); ++i) {
    s << (i ? ", " : "");
    if (std::isfinite(x[i])) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.*f", precision, x[i]);
      s << buf;
    } else {
      s << "–";
    }
  }
  return s.str();
}

const std::map<int, Curve>* find(const Curves& c, const std::string& task, const std::string& method) {
  auto t = c.find(task);
  if (t == c.end()) return nullptr;
  auto m = t->second.find(method);
  return m == t->second.end() ? nullptr : &m->second;
}

// --- the claims ---------------------------------------------------------------------------------------

// The seeds both methods ran, with a value of each (paired).
std::vector<std::pair<double, double>> paired(const std::map<int, Curve>& a, const std::map<int, Curve>& b,
                                              double (*value)(const Curve&)) {
  std::vector<std::pair<double, double>> p;
  for (const auto& [seed, k] : a)
    if (b.count(seed)) p.push_back({value(k), value(b.at(seed))});
  return p;
}
double earlyReturn(const Curve& k) { return curveMean(k.steps, k.ret, 0.5 * (k.steps.empty() ? 0 : k.steps.back())); }
double aucReturn(const Curve& k) { return curveMean(k.steps, k.ret, k.steps.empty() ? 0 : k.steps.back()); }
double finalSuccess(const Curve& k) { return lastFinite(k.succ); }

}  // namespace

// C5 spring-wall: the embedding's mean return over the first half of the budget is above no-kl's in every seed
// (paired), and the final success rates differ by at most target (mean over seeds).
Evidence judgeSpringWallEarly(const fs::path& dir, const Claim& claim) {
  Evidence e;
  const Curves c = readCurves(dir);
  const auto* emb = find(c, "spring-wall", "embedding");
  const auto* nokl = find(c, "spring-wall", "no-kl");
  if (!emb || !nokl) return e;
  const auto early = paired(*emb, *nokl, earlyReturn);
  const auto fin = paired(*emb, *nokl, finalSuccess);
  if (early.empty()) return e;
  e.available = true;
  int faster = 0;
  double dfinal = 0;
  std::vector<double> de;
  for (std::size_t i = 0; i < early.size(); ++i) {
    de.push_back(early[i].first - early[i].second);
    e.per_seed.push_back(de.back());
    faster += de.back() > 0;
    dfinal += (fin[i].first - fin[i].second) / double(fin.size());
  }
  e.reproduced = faster == int(early.size()) && std::fabs(dfinal) <= claim.target;
  std::ostringstream s;
  s << "early mean return embedding − no-kl per seed " << join(de, 3) << " (above 0 in " << faster << " of "
    << early.size() << "); final success embedding − no-kl " << dfinal;
  e.text = s.str();
  return e;
}

namespace {
// C6, C7: on `task`, the embedding's final success rate is ≥ target in every seed and the mean final success of
// each other method of Fig. 4 (no-kl, task-id, flat) is below target.
Evidence onlyEmbeddingSolves(const fs::path& dir, const Claim& claim, const std::string& task) {
  Evidence e;
  const Curves c = readCurves(dir);
  const auto* emb = find(c, task, "embedding");
  if (!emb) return e;
  e.available = true;
  int solved = 0;
  for (const auto& [seed, k] : *emb) {
    e.per_seed.push_back(finalSuccess(k));
    solved += e.per_seed.back() >= claim.target;
  }
  std::ostringstream s;
  s << "embedding final success per seed " << join(e.per_seed, 2) << " (≥ " << claim.target << " in " << solved << " of "
    << e.per_seed.size() << ")";
  bool others_fail = true;
  for (const char* m : {"no-kl", "task-id", "flat"}) {
    const auto* o = find(c, task, m);
    if (!o) continue;
    std::vector<double> f;
    for (const auto& [seed, k] : *o) f.push_back(finalSuccess(k));
    const double mean = analysis::aggregate(f).mean;
    others_fail = others_fail && mean < claim.target;
    s << "; " << m << " mean " << mean;
  }
  e.reproduced = solved == int(e.per_seed.size()) && others_fail;
  e.text = s.str();
  return e;
}
}  // namespace

Evidence judgeOnlyEmbeddingSolves(const fs::path& dir, const Claim& claim) {
  // the task is the claim's: "l-wall" (C6) or "rail-push" (C7), named at the start of its text
  const std::string task = claim.claim.find("rail-push") != std::string::npos ? "rail-push" : "l-wall";
  return onlyEmbeddingSolves(dir, claim, task);
}

// C9: on every task run with both, the embedding's area under the return curve (its mean over the budget) is
// above flat's in every seed.
Evidence judgeEmbeddingBeatsFlat(const fs::path& dir, const Claim&) {
  Evidence e;
  const Curves c = readCurves(dir);
  int above = 0, pairs = 0;
  std::ostringstream s;
  for (const auto& [task, methods] : c) {
    const auto* emb = find(c, task, "embedding");
    const auto* flat = find(c, task, "flat");
    if (!emb || !flat) continue;
    std::vector<double> d;
    for (const auto& [a, b] : paired(*emb, *flat, aucReturn)) {
      d.push_back(a - b);
      e.per_seed.push_back(a - b);
      above += a > b;
      ++pairs;
    }
    s << (s.str().empty() ? "" : "; ") << task << ": embedding − flat " << join(d, 3);
  }
  e.available = pairs > 0;
  e.reproduced = e.available && above == pairs;
  e.text = "area under the return curve (mean return over the budget), " + s.str() + " (above in " +
           std::to_string(above) + " of " + std::to_string(pairs) + ")";
  return e;
}

namespace {

class ManipulationTransfer final : public PretrainedStudy<ManipulationTransferConfig> {
 public:
  std::string name() const override { return "manipulation-transfer"; }
  std::string description() const override {
    return "section 6.2, Fig. 4: transfer to spring-wall, l-wall and rail-push from the pre-trained skill pairs";
  }

  std::int64_t estimateMemoryBytes(int jobs) const override {
    const auto& c = config_;
    const dynamics::SceneConfig e = sceneFor(c.env, pretrainTaskSet(c.tasks.front()));
    const std::int64_t kept = c.pretrain.keptBytes(e), pre_unit = c.pretrain_dir.empty() ? c.pretrain.unitBytes(e) : 0;
    agent::LearnerShape high = sceneShape(e, 1);
    const std::int64_t transfer_unit = agent::estimateLearnerBytes(c.transfer.learner, high) + kept;
    const std::int64_t units = std::int64_t(c.seeds.size() * c.tasks.size() * c.methods.size());
    const std::int64_t at_once = std::max<std::int64_t>(1, std::min<std::int64_t>(jobs, units));
    const double total = double(std::max(pre_unit, transfer_unit)) * double(at_once) +
                         double(kept) * double(c.pretrainJobs(c.seeds).size());
    return total > 9e18 ? INT64_MAX : static_cast<std::int64_t>(total);
  }

  // Units: the pre-trainings (when pretrain_dir is ""), then per seed "transfer-<task>-<method>-seed<s>",
  // checkpointed at the first episode end after every checkpoint_period low-level steps (not nlopt-search,
  // which reruns from its start). Two phases, each up to --jobs units at once.
  void run(RunContext& ctx) override {
    const auto& c = config_;
    struct Job {
      ManipulationPair task;
      agent::TransferMethod method;
    };
    std::vector<Job> jobs;
    std::vector<UnitSpec> own;
    for (int seed : ctx.seeds)
      for (const auto task : c.tasks)
        for (const auto method : c.methods) {
          jobs.push_back({task, method});
          own.push_back({std::string("transfer-") + toString(task) + "-" + toString(method) + "-seed" + std::to_string(seed),
                         seed, c.transfer.env_steps});
        }
    std::mutex nlopt_mutex;  // NLopt's generator is global to the library (agent/embedding_search.h)
    runAfterPretraining(ctx, transferSchema(), own, [&](Unit& unit, std::size_t k, const Pretraining& pre) {
      const Job& job = jobs.at(k);
      const agent::SkillLearner* learner = nullptr;
      if (job.method != agent::TransferMethod::kFlat)
        learner = &pre.learner({job.task, agent::pretrainVariant(job.method), unit.seed()});
      std::unique_lock<std::mutex> lock(nlopt_mutex, std::defer_lock);
      if (job.method == agent::TransferMethod::kNloptSearch) lock.lock();
      transferUnit(job.task, job.method, learner, unit);
    });
  }

  std::vector<std::string> report(const fs::path& dir, std::ostream&) override;

 private:
  void transferUnit(ManipulationPair task_pair, agent::TransferMethod m, const agent::SkillLearner* pretrained,
                    Unit& unit) const;
};

// One transfer run, from its start or from the unit's checkpoint. At every evaluation of the run (its return,
// agent/transfer.h) the same policy runs success_episodes more episodes on the scene whose last observations
// give the success rate (TransferCurvePoint has the return only); their RNG is saved with the checkpoint.
void ManipulationTransfer::transferUnit(ManipulationPair task_pair, agent::TransferMethod m,
                                        const agent::SkillLearner* pretrained, Unit& unit) const {
  const auto& c = config_;
  const int seed = unit.seed();
  const std::string task = toString(task_pair), method = toString(m);
  const dynamics::ManipulationScene scene(sceneFor(c.env, task));
  agent::TransferConfig tc = c.transfer;
  tc.method = m;
  std::unique_ptr<agent::TransferRun> run =
      pretrained ? std::make_unique<agent::TransferRun>(tc, scene, *pretrained, static_cast<std::uint64_t>(seed))
                 : std::make_unique<agent::TransferRun>(tc, scene, static_cast<std::uint64_t>(seed));
  Rng success_rng(static_cast<std::uint64_t>(seed) * 15485863u + 31u * static_cast<unsigned>(task_pair) +
                  static_cast<unsigned>(m) + 7u);
  // The environment the success episodes run in: the high-level MDP over the frozen skills, or the scene (flat).
  std::unique_ptr<dynamics::Environment> success_env;
  std::unique_ptr<agent::TransferEnvironment> high_env;
  if (pretrained) {
    const agent::FrozenSkill skill(*run->pretrained());
    const int hold = m == agent::TransferMethod::kNloptSearch ? tc.nlopt_search.hold_steps : tc.hold_steps;
    high_env = std::make_unique<agent::TransferEnvironment>(
        scene, skill, agent::makeObservationMap(tc.skill_observation, scene.spec().observation_size, skill.observationSize()),
        run->box(), hold);
  } else {
    success_env = scene.clone();
  }
  auto successOfEpisodes = [&]() {
    double wins = 0;
    for (int e = 0; e < c.success_episodes; ++e) {
      agent::ActOptions opt;
      opt.mean_action = tc.eval_mean_action;
      dynamics::Environment& env = high_env ? static_cast<dynamics::Environment&>(*high_env) : *success_env;
      const agent::EpisodeResult r = run->trainer()->runEpisode(env, 0, success_rng, opt);
      wins += episodeSucceeded(scene, 0, r.episode.final_observation.cast<double>());
    }
    return wins / c.success_episodes;
  };
  UnitRows& out = unit.rows();
  const auto on_progress = [&](std::int64_t s, std::int64_t) { unit.progress(std::min<std::int64_t>(s, tc.env_steps)); };
  if (!run->checkpointable()) {  // nlopt-search: from its start (NLopt's state is internal)
    std::vector<agent::TransferCurvePoint> points;
    run->run([&](const agent::TransferCurvePoint& p) { points.push_back(p); }, on_progress);
    const agent::EmbeddingSearchResult& s = *run->result().search;
    // The winner on the scene: z_k = best.segment(k d, d) for the k-th decision (the last to the episode's end).
    const int d = static_cast<int>(run->box().lower.size());
    const int S = static_cast<int>(s.best.size()) / d;
    double wins = 0;
    for (int e = 0; e < c.success_episodes; ++e) {
      Eigen::VectorXd x = high_env->reset(0, success_rng);
      dynamics::StepResult r;
      for (int k = 0; !r.truncated && !r.terminal; ++k) {
        r = high_env->step(high_env->actionFromLatent(s.best.segment(std::min(k, S - 1) * d, d)));
        x = r.observation;
      }
      wins += episodeSucceeded(scene, 0, x);
    }
    const double success = wins / c.success_episodes;
    for (std::size_t i = 0; i < points.size(); ++i)
      out.row("transfer.csv", {name(), task, method, (long long)seed, (long long)points[i].env_steps, points[i].return_mean,
                               i + 1 == points.size() ? success : NAN});
    out.row("nlopt_search.csv", {name(), task, (long long)seed, (long long)s.evaluations, (long long)s.episodes,
                                 s.search_return, s.fresh_return, success});
    return;
  }
  const auto on_point = [&](const agent::TransferCurvePoint& p) {
    out.row("transfer.csv", {name(), task, method, (long long)seed, (long long)p.env_steps, p.return_mean, successOfEpisodes()});
  };
  // Checkpointed at the first episode end after every checkpoint_period low-level steps; a saved unit continues
  // from its checkpoint, whose curve points are already among the unit's rows.
  if (const agent::Checkpoint* saved = unit.saved()) {
    run->restore(*saved);
    saved->getRng("study/success_rng", success_rng);
    on_progress(run->lowLevelSteps(), tc.env_steps);
  }
  const std::int64_t period = c.checkpoint_period;
  while (!run->runUntil((run->lowLevelSteps() / period + 1) * period, on_point, on_progress)) {
    agent::Checkpoint ck = run->checkpoint();
    ck.putInt("study/env_steps", run->lowLevelSteps());
    ck.putRng("study/success_rng", success_rng);
    unit.checkpoint(std::move(ck));
  }
}

std::vector<std::string> ManipulationTransfer::report(const fs::path& dir, std::ostream&) {
  const auto c = readRunConfig<ManipulationTransferConfig>(dir);
  reports::readCsvChecked(dir / "nlopt_search.csv", transferSchema()[1].second, {"study", "task"});
  const Curves curves = readCurves(dir);
  std::ostringstream md;
  md << "# " << name() << "\n\n" << description() << ".\n\n"
     << "Generated by `skillspace report` from transfer.csv (columns: reports/README.md). Each evaluation runs\n"
     << c.transfer.eval_episodes << " episodes for the return (agent/transfer.h) and " << c.success_episodes
     << " more of the same policy\nfor the success rate (the block in the goal region at the episode's end; "
     << "an episode a simulation error\nended counts as unsuccessful). Means over seeds with the 95 % CI of the mean "
     << "(Student's t; a single value\nwith one seed), then the per-seed values. *Steps to reach* = low-level steps at "
     << "the first evaluation with\nsuccess rate ≥ " << c.target_success
     << "; *AUC* = the area under the curve over the budget divided by its width (the curve's mean;\ntrapezoid rule).\n"
     << "nlopt-search's curve is its best-so-far return on the search seeds against the search's low-level steps;\n"
     << "its success rate is the winner's, at the end.\n\n"
     << "| task | method | final success | per seed | final return | steps to reach | success AUC | return AUC | n |\n"
     << "|---|---|---|---|---|---|---|---|---|\n";
  for (const auto tp : c.tasks)
    for (const auto mm : c.methods) {
      const std::string task = toString(tp), method = toString(mm);
      const auto* k = find(curves, task, method);
      if (!k) continue;
      const MethodNumbers n = numbersOf(*k, c.target_success);
      int reached = 0;
      for (double r : n.reach) reached += std::isfinite(r);
      md << "| " << task << " | " << method << " | " << fmtMeanCi(n.final_success, 2) << " | " << join(n.final_success, 2)
         << " | " << fmtMeanCi(n.final_return, 1) << " | " << (reached ? fmtMeanCi(n.reach, 0) : "not reached") << " (" << reached
         << " of " << n.seeds.size() << ") | " << fmtMeanCi(n.auc_success, 3) << " | " << fmtMeanCi(n.auc_return, 2) << " | "
         << n.seeds.size() << " |\n";
    }
  md << "\n" << claimsTable(dir, name());
  reports::writeFileAtomic(dir / "summary.md", md.str());
  std::vector<std::string> written = {"summary.md"};

  // The curves with 95 % CI bands over seeds (transfer_aggregate.csv), one figure per task and quantity.
  const std::string A = "transfer_aggregate.csv";
  const CsvSchema agg_schema = {{A,
                                 {"task", "method", "env_steps", "n", "return_mean", "return_low", "return_high",
                                  "success_mean", "success_low", "success_high"}}};
  std::ostringstream agg;
  agg << reports::csvLine(std::vector<reports::CsvValue>(agg_schema[0].second.begin(), agg_schema[0].second.end()));
  for (const auto tp : c.tasks)
    for (const auto mm : c.methods) {
      const std::string task = toString(tp), method = toString(mm);
      const auto* k = find(curves, task, method);
      if (!k) continue;
      std::map<double, std::pair<std::vector<double>, std::vector<double>>> at;
      for (const auto& [seed, curve] : *k)
        for (std::size_t i = 0; i < curve.steps.size(); ++i) {
          at[curve.steps[i]].first.push_back(curve.ret[i]);
          if (std::isfinite(curve.succ[i])) at[curve.steps[i]].second.push_back(curve.succ[i]);
        }
      for (const auto& [s, v] : at) {
        const auto r = analysis::aggregate(v.first);
        const auto x = v.second.empty() ? analysis::Aggregate{0, NAN, NAN, NAN, NAN} : analysis::aggregate(v.second);
        agg << reports::csvLine({task, method, s, (long long)r.n, r.mean, r.ci95_low, r.ci95_high, x.mean, x.ci95_low, x.ci95_high});
      }
    }
  reports::writeFileAtomic(dir / A, agg.str());
  written.push_back(A);
  auto col = [&](const char* column) { return std::to_string(csvColumn(agg_schema, A, column)); };
  for (const auto tp : c.tasks)
    for (const char* q : {"return", "success"}) {
      const std::string task = toString(tp), quantity = q;
      std::ostringstream g;
      g << "set termoption noenhanced\nset key outside right\nset title 'manipulation-transfer, " << task << ": "
        << (quantity == "return" ? "return" : "success rate") << " (mean and 95 % CI over seeds)'\n"
        << "set xlabel 'low-level environment steps'\nset ylabel '" << (quantity == "return" ? "return" : "success rate")
        << "'\nplot ";
      int i = 0;
      for (const auto mm : c.methods) {
        const std::string method = toString(mm);
        const std::string sel = "(strcol(" + col("task") + ") eq '" + task + "' && strcol(" + col("method") + ") eq '" +
                                method + "' ? ";
        const std::string x = "'" + A + "' skip 1 using " + col("env_steps") + ":";
        g << (i ? ", " : "") << x << sel << "$" << col((quantity + "_low").c_str()) << " : 1/0):" << sel << "$"
          << col((quantity + "_high").c_str()) << " : 1/0) with filledcurves lc " << i + 1
          << " fs transparent solid 0.2 notitle, " << x << sel << "$" << col((quantity + "_mean").c_str())
          << " : 1/0) with linespoints lc " << i + 1 << " title '" << method << "'";
        ++i;
      }
      g << "\n";
      for (const auto& f : reports::renderFigure(dir, "transfer_" + quantity + "_" + task, g.str(), 900, 600))
        written.push_back(f);
    }
  return written;
}

}  // namespace

std::unique_ptr<Study> makeManipulationTransferStudy() { return std::make_unique<ManipulationTransfer>(); }

}  // namespace skillspace::experiments

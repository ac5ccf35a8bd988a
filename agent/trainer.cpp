// Acting and learning: deterministic and threaded schedules (docs/DESIGN.md "Acting and learning").
#include "agent/trainer.h"

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <limits>
#include <mutex>
#include <thread>

#include "agent/learner_budget.h"

namespace skillspace::agent {

namespace {
double nowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
// q's recent batches (inference.recent_transitions) draw from their own stream, past any actor's (2 + k, k < 256),
// so that the update's batches are those of a run without the option
constexpr std::uint64_t kQSampleStream = 1u << 20;
// splitmix64: independent seeds for the learner, the sampler and each actor from one run seed
std::uint64_t mixSeed(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t z = seed + 0x9e3779b97f4a7c15ULL * (stream + 1);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
}  // namespace

Trainer::Trainer(const dynamics::EnvSpec& spec, const LearnerConfig& config, std::uint64_t seed)
    : config_(config),
      learner_(spec, config, mixSeed(seed, 0)),
      replay_(spec.observation_size, spec.action_size, learner_.zSize(), config.replay.capacity),
      sample_rng_(mixSeed(seed, 1)),
      q_sample_rng_(mixSeed(seed, kQSampleStream)) {
  const int n = config_.trainer.deterministic ? 1 : config_.actor.threads;
  for (int k = 0; k < n; ++k) {
    actor_rngs_.emplace_back(mixSeed(seed, 2 + k));
    actors_.push_back(std::make_unique<Actor>(learner_));
    next_task_.push_back(k % spec.task_count);
  }
  return_sum_.assign(spec.task_count, 0.0);
  return_count_.assign(spec.task_count, 0);
  start_time_ = nowSeconds();
}

Trainer::~Trainer() = default;

std::int64_t Trainer::targetUpdates(std::int64_t env_steps) const { return learnerUpdates(config_, env_steps); }

void Trainer::learnOnce() {
  replay_.sample(config_.batch_size, config_.retrace.sequence_length, config_.inference.history, sample_rng_, batch_);
  if (config_.replay.relabel_fraction > 0) {  // some sequences to another task (SkillLearner::relabel)
    const dynamics::Environment& env = *envs_.front();  // taskReward reads no episode state: safe beside actor 0
    learner_.relabel(batch_, [&env](int task, const Eigen::Ref<const Eigen::VectorXd>& next, double& r) {
      return env.taskReward(task, next, r);
    });
  }
  const ReplayBatch* q_batch = nullptr;
  if (config_.inference.recent_transitions > 0 && learner_.zSize() > 0) {  // eq. 6 also on the recent transitions
    replay_.sample(config_.batch_size, config_.retrace.sequence_length, config_.inference.history, q_sample_rng_,
                   q_batch_, config_.inference.recent_transitions);
    q_batch = &q_batch_;
  }
  const UpdateStats s = learner_.update(batch_, q_batch);
  if (!s.skipped) {
    stats_sum_.critic_loss += s.critic_loss;
    stats_sum_.mean_abs_q += s.mean_abs_q;
    stats_sum_.mean_c += s.mean_c;
    stats_sum_.actor_objective += s.actor_objective;
    stats_sum_.inference_log_likelihood += s.inference_log_likelihood;
    stats_sum_.embedding_log_prob += s.embedding_log_prob;
    stats_sum_.alpha2 += s.alpha2;
    stats_sum_.policy_log_std_at_bound += s.policy_log_std_at_bound;
    stats_sum_.inference_log_std_at_bound += s.inference_log_std_at_bound;
    ++stats_count_;
  }
}

void Trainer::recordEpisode(const EpisodeResult& r) {
  env_steps_ += r.steps;
  ++episodes_;
  steps_since_ += r.steps;
  clipped_since_ += r.clipped_steps;
  return_sum_[r.episode.task] += r.episode_return;
  ++return_count_[r.episode.task];
}

void Trainer::report(const MetricsCallback& on_metrics) {
  TrainMetrics m;
  m.updates = learner_.updates();
  m.skipped_updates = learner_.skippedUpdates();
  m.env_steps = env_steps_;
  m.episodes = episodes_;
  m.wall_time_s = nowSeconds() - start_time_;
  const int T = learner_.taskCount();
  m.task_return.resize(T);
  m.task_episodes = return_count_;
  for (int t = 0; t < T; ++t)
    m.task_return[t] = return_count_[t] ? return_sum_[t] / return_count_[t] : std::numeric_limits<double>::quiet_NaN();
  const double n = std::max(1, stats_count_);
  m.critic_loss = stats_sum_.critic_loss / n;
  m.mean_abs_q = stats_sum_.mean_abs_q / n;
  m.mean_c = stats_sum_.mean_c / n;
  m.actor_objective = stats_sum_.actor_objective / n;
  m.inference_log_likelihood = stats_sum_.inference_log_likelihood / n;
  m.clipped_fraction = steps_since_ ? static_cast<double>(clipped_since_) / steps_since_ : 0.0;
  m.embedding_log_prob = stats_sum_.embedding_log_prob / n;
  m.alpha2 = stats_count_ ? stats_sum_.alpha2 / n : learner_.config().alpha2At(learner_.updates());
  m.policy_log_std_at_bound = stats_sum_.policy_log_std_at_bound / n;
  m.inference_log_std_at_bound = stats_sum_.inference_log_std_at_bound / n;
  m.embedding_entropy = learner_.embeddingEntropy().cast<double>();
  m.embedding = learner_.embeddingDiagnostics();
  m.kl = learner_.embeddingKl().cast<double>();
  return_sum_.assign(T, 0.0);
  return_count_.assign(T, 0);
  stats_sum_ = UpdateStats{};
  stats_count_ = 0;
  steps_since_ = clipped_since_ = 0;
  if (on_metrics) on_metrics(m);
}

void Trainer::train(const dynamics::Environment& env, std::int64_t budget, const MetricsCallback& on_metrics,
                    const ProgressCallback& on_progress) {
  const auto& spec = env.spec();
  if (spec.observation_size != learner_.observationSize() || spec.action_size != learner_.actionSize() ||
      spec.task_count != learner_.taskCount())
    throw std::invalid_argument("Trainer::train: the environment's spec differs from the learner's");
  double probe = 0.0;
  if (config_.replay.relabel_fraction > 0 && spec.task_count > 1 &&
      !env.taskReward(0, Eigen::VectorXd::Zero(spec.observation_size), probe))
    throw std::invalid_argument("config: replay.relabel_fraction needs a scene whose every task's reward is a function "
                                "of the next observation (Environment::taskReward); " + spec.name +
                                " has none: set replay.relabel_fraction = 0");
  if (envs_.empty())
    for (std::size_t k = 0; k < actors_.size(); ++k) envs_.push_back(env.clone());
  if (config_.trainer.deterministic) trainDeterministic(budget, on_metrics, on_progress);
  else trainThreaded(budget, on_metrics, on_progress);
}

void Trainer::trainDeterministic(std::int64_t budget, const MetricsCallback& on_metrics,
                                 const ProgressCallback& on_progress) {
  const int T = learner_.taskCount();
  Actor& actor = *actors_[0];
  bool reported_last = false;
  while (env_steps_ < budget) {
    const int task = next_task_[0];
    next_task_[0] = (task + 1) % T;
    EpisodeResult r = actor.runEpisode(*envs_[0], task, actor_rngs_[0]);
    recordEpisode(r);
    replay_.add(std::move(r.episode));
    while (learner_.updates() + learner_.skippedUpdates() < targetUpdates(env_steps_)) {
      learnOnce();
      const std::int64_t done = learner_.updates() + learner_.skippedUpdates();
      if (done % config_.actor.param_refresh == 0) actor.syncFrom(learner_);
      reported_last = done % config_.trainer.metrics_period == 0;
      if (reported_last) report(on_metrics);
    }
    if (on_progress) on_progress(env_steps_, budget);
  }
  if (!reported_last) report(on_metrics);
}

// State shared between the learner thread and the actor threads (all under mu).
struct Trainer::Shared {
  std::mutex mu;
  std::condition_variable cv;
  std::int64_t updates_done = 0;
  int actors_running = 0;
  bool stop = false;
  std::vector<EpisodeResult> finished;  // drained by the learner (stats only; the episode goes to the replay)
  // parameter snapshot
  std::mutex snap_mu;
  Eigen::VectorXf policy_params, embedding_params;
  std::int64_t version = 0;
};

void Trainer::trainThreaded(std::int64_t budget, const MetricsCallback& on_metrics, const ProgressCallback& on_progress) {
  Shared sh;
  const int n = static_cast<int>(actors_.size());
  const int T = learner_.taskCount();
  sh.policy_params = learner_.policyNet().params();
  if (learner_.zSize() > 0) sh.embedding_params = learner_.embeddingNet().params();
  sh.version = 1;
  sh.actors_running = n;
  std::int64_t steps_claimed = env_steps_;  // under sh.mu
  std::int64_t steps_collected = env_steps_;
  const double ratio = config_.trainer.replay_ratio;
  const std::int64_t warmup = config_.trainer.warmup_steps;
  const std::int64_t max_lag = config_.trainer.max_lag_steps;
  const std::int64_t updates_at_start = learner_.updates() + learner_.skippedUpdates();
  sh.updates_done = updates_at_start;

  auto actor_loop = [&](int k) {
    std::int64_t my_version = 0;
    Actor& actor = *actors_[k];
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(sh.mu);
        // wait while too far ahead of the learner: steps beyond what the ratio has consumed > max_lag
        sh.cv.wait(lock, [&] {
          if (sh.stop || steps_claimed >= budget) return true;
          if (steps_claimed < warmup) return true;
          const double consumed_steps = static_cast<double>(sh.updates_done) / ratio + warmup;
          return static_cast<double>(steps_claimed) - consumed_steps <= static_cast<double>(max_lag);
        });
        if (sh.stop || steps_claimed >= budget) break;
        steps_claimed += envs_[k]->spec().horizon > 0 ? envs_[k]->spec().horizon : 1;
      }
      {
        std::lock_guard<std::mutex> lock(sh.snap_mu);
        if (sh.version != my_version) {
          actor.setParams(sh.policy_params, sh.embedding_params);
          my_version = sh.version;
        }
      }
      const int task = next_task_[k];
      next_task_[k] = (task + 1) % T;
      EpisodeResult r = actor.runEpisode(*envs_[k], task, actor_rngs_[k]);
      const int horizon = envs_[k]->spec().horizon > 0 ? envs_[k]->spec().horizon : 1;
      Episode ep = std::move(r.episode);
      r.episode.task = ep.task;
      replay_.add(std::move(ep));
      {
        std::lock_guard<std::mutex> lock(sh.mu);
        steps_claimed += r.steps - horizon;  // the claim was the horizon; correct to the real length
        steps_collected += r.steps;
        sh.finished.push_back(std::move(r));
      }
      sh.cv.notify_all();
    }
    {
      std::lock_guard<std::mutex> lock(sh.mu);
      --sh.actors_running;
    }
    sh.cv.notify_all();
  };

  std::vector<std::thread> threads;
  threads.reserve(n);
  for (int k = 0; k < n; ++k) threads.emplace_back(actor_loop, k);

  std::vector<EpisodeResult> drained;
  std::int64_t last_progress = -1;
  for (;;) {
    bool may_update = false, done = false;
    {
      std::unique_lock<std::mutex> lock(sh.mu);
      sh.cv.wait(lock, [&] {
        return !sh.finished.empty() || sh.updates_done < targetUpdates(steps_collected) || sh.actors_running == 0;
      });
      drained.swap(sh.finished);
      may_update = sh.updates_done < targetUpdates(steps_collected);
      done = sh.actors_running == 0 && !may_update && drained.empty();
    }
    for (auto& r : drained) recordEpisode(r);
    drained.clear();
    if (on_progress && env_steps_ != last_progress) {
      on_progress(env_steps_, budget);
      last_progress = env_steps_;
    }
    if (done) break;
    if (!may_update) continue;
    learnOnce();
    const std::int64_t total = learner_.updates() + learner_.skippedUpdates();
    if (total % config_.actor.param_refresh == 0) {
      std::lock_guard<std::mutex> lock(sh.snap_mu);
      sh.policy_params = learner_.policyNet().params();
      if (learner_.zSize() > 0) sh.embedding_params = learner_.embeddingNet().params();
      ++sh.version;
    }
    if (total % config_.trainer.metrics_period == 0) report(on_metrics);
    {
      std::lock_guard<std::mutex> lock(sh.mu);
      sh.updates_done = total;
    }
    sh.cv.notify_all();
  }
  for (auto& t : threads) t.join();
  (void)updates_at_start;
  report(on_metrics);
}

EpisodeResult Trainer::runEpisode(dynamics::Environment& env, int task, Rng& rng, const ActOptions& options) {
  Actor actor(learner_);
  return actor.runEpisode(env, task, rng, options);
}

}  // namespace skillspace::agent

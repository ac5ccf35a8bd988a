// Transfer over the learned embedding (paper section 5; docs/DESIGN.md "Transfer"), and the NLopt search baseline.
#include "agent/transfer.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "agent/checkpoint.h"
#include "agent/distributions.h"
#include "agent/config_check.h"
#include "agent/learner_checkpoint.h"

namespace skillspace::agent {

void TransferConfig::validate() const {
  checkConfigRanges(*this, "");  // every key's range as visit declares it
  if (!(task_vector_low < task_vector_high))
    throw std::invalid_argument("config: task_vector_low must be below task_vector_high");
  if (learner.variant != Variant::kFlat)
    throw std::invalid_argument(std::string("config: learner.variant must be flat (the high-level learner), got ") +
                                toString(learner.variant));
  learner.validate();
  nlopt_search.validate();
}

// --- the frozen policy ---

FrozenSkill::FrozenSkill(const SkillLearner& learner)
    : S_(learner.observationSize()),
      A_(learner.actionSize()),
      cond_(learner.latentSize()),
      ls_lo_(static_cast<float>(learner.config().policy.log_std_min)),
      ls_hi_(learner.policyLogStdMax()),
      center_(learner.actionCenter()),
      half_(learner.actionHalfRange()),
      policy_(learner.policyNet()) {
  policy_.reserve(1);
  x_.resize(S_ + cond_, 1);
  eps_.resize(A_, 1);
  u_.resize(A_, 1);
}

Eigen::VectorXd FrozenSkill::act(const Eigen::VectorXd& s, const Eigen::VectorXf& c, Rng& rng, bool mean_action) {
  if (s.size() != S_ || c.size() != cond_)
    throw std::invalid_argument("FrozenSkill::act: observation " + std::to_string(s.size()) + " / latent " +
                                std::to_string(c.size()) + ", expected " + std::to_string(S_) + " / " +
                                std::to_string(cond_));
  x_.col(0).head(S_) = s.cast<float>();
  if (cond_ > 0) x_.col(0).tail(cond_) = c;
  const Eigen::MatrixXf raw = policy_.forward(x_);
  policyHead<float>(raw, center_, half_, ls_lo_, ls_hi_, mean_, log_std_);
  // a ~ π(·|s, z): the frozen policy samples its actions (docs/DESIGN.md "Transfer")
  if (mean_action) {
    u_ = mean_;
  } else {
    DiagGaussian<float>::sampleNoise(rng, eps_);
    DiagGaussian<float>::sample(mean_, log_std_, eps_, u_);
  }
  return u_.col(0).cast<double>();
}

Eigen::VectorXd ObservationMap::apply(const Eigen::VectorXd& x) const {
  Eigen::VectorXd s(indices.size());
  for (std::size_t i = 0; i < indices.size(); ++i) s[i] = x[indices[i]];
  return s;
}

ObservationMap makeObservationMap(const std::vector<int>& configured, int new_size, int skill_size) {
  ObservationMap m;
  if (configured.empty()) {
    if (new_size < skill_size)
      throw std::invalid_argument("transfer: the new task's observation size " + std::to_string(new_size) +
                                  " is smaller than the checkpoint's observation size " +
                                  std::to_string(skill_size) + " (set transfer.skill_observation)");
    for (int i = 0; i < skill_size; ++i) m.indices.push_back(i);
    return m;
  }
  if (static_cast<int>(configured.size()) != skill_size)
    throw std::invalid_argument("transfer: skill_observation has " + std::to_string(configured.size()) +
                                " entries, the checkpoint's observation size is " + std::to_string(skill_size));
  for (int i : configured)
    if (i < 0 || i >= new_size)
      throw std::invalid_argument("transfer: skill_observation index " + std::to_string(i) +
                                  " is outside the new task's observation size " + std::to_string(new_size));
  m.indices = configured;
  return m;
}

EmbeddingBox transferBox(const SkillLearner& frozen, double sigmas, double task_low, double task_high) {
  const Variant variant = frozen.config().variant;
  const int d = frozen.latentSize();
  if (variant == Variant::kTaskId) {
    return {Eigen::VectorXd::Constant(d, task_low), Eigen::VectorXd::Constant(d, task_high)};
  }
  if (variant == Variant::kFlat) throw std::invalid_argument("transfer: a flat checkpoint has no latent to transfer over");
  if (frozen.config().embedding.family == Family::kBernoulli)
    return {Eigen::VectorXd::Zero(d), Eigen::VectorXd::Ones(d)};
  // marginal p(z) = (1/T) Σ_t N(μ_t, σ_t²): mean = avg μ_t, var = avg(σ_t² + μ_t²) − mean²
  const Eigen::MatrixXd p = frozen.embeddingParams().cast<double>();
  const Eigen::MatrixXd mu = p.topRows(d);
  const Eigen::MatrixXd var_t = (2.0 * p.bottomRows(d)).array().exp();
  const Eigen::VectorXd mean = mu.rowwise().mean();
  const Eigen::VectorXd second = (var_t.array() + mu.array().square()).matrix().rowwise().mean();
  const Eigen::VectorXd stddev = (second.array() - mean.array().square()).max(1e-12).sqrt();
  return marginalBox(mean, stddev, sigmas);
}

// --- the high-level environment ---

TransferEnvironment::TransferEnvironment(const dynamics::Environment& base, FrozenSkill skill, ObservationMap map,
                                         EmbeddingBox box, int hold_steps)
    : base_(base.clone()),
      skill_(std::move(skill)),
      map_(std::move(map)),
      box_(std::move(box)),
      hold_(hold_steps),
      low_steps_(std::make_shared<std::atomic<std::int64_t>>(0)) {
  const dynamics::EnvSpec& b = base_->spec();
  if (hold_ < 1) throw std::invalid_argument("TransferEnvironment: hold_steps must be >= 1");
  if (b.action_size != skill_.actionSize())
    throw std::invalid_argument("TransferEnvironment: action size is " + std::to_string(skill_.actionSize()) +
                                " in the frozen policy, the task's is " + std::to_string(b.action_size));
  if (static_cast<int>(map_.indices.size()) != skill_.observationSize())
    throw std::invalid_argument("TransferEnvironment: the observation map has the wrong size");
  if (box_.lower.size() != skill_.latentSize() || box_.upper.size() != skill_.latentSize())
    throw std::invalid_argument("TransferEnvironment: the box has the wrong size");
  spec_.name = "transfer/" + b.name;
  spec_.observation_size = b.observation_size;
  spec_.action_size = skill_.latentSize();
  // the high-level learner acts in the box normalized to [-1, 1]^d (see latentFromAction)
  spec_.action_low = Eigen::VectorXd::Constant(box_.lower.size(), -1.0);
  spec_.action_high = Eigen::VectorXd::Constant(box_.lower.size(), 1.0);
  center_ = 0.5 * (box_.lower + box_.upper);
  half_ = 0.5 * (box_.upper - box_.lower);
  spec_.task_count = b.task_count;
  spec_.horizon = b.horizon > 0 ? (b.horizon + hold_ - 1) / hold_ : 0;
  spec_.control_period = b.control_period * hold_;
}

Eigen::VectorXd TransferEnvironment::reset(int task, Rng& rng) {
  obs_ = base_->reset(task, rng);
  skill_rng_.seed(rng());
  ++counters_.episodes;
  if (recording_) trace_ = TransferTrace{};
  return obs_;
}

Eigen::VectorXd TransferEnvironment::latentFromAction(const Eigen::VectorXd& u) const {
  return center_ + half_.cwiseProduct(u.cwiseMax(-1.0).cwiseMin(1.0));
}

Eigen::VectorXd TransferEnvironment::actionFromLatent(const Eigen::VectorXd& z) const {
  Eigen::VectorXd u = Eigen::VectorXd::Zero(z.size());
  for (Eigen::Index i = 0; i < z.size(); ++i)
    if (half_[i] > 0) u[i] = (z[i] - center_[i]) / half_[i];
  return u;
}

dynamics::StepResult TransferEnvironment::step(const Eigen::VectorXd& u) {
  if ((u.array().abs() > 1.0).any()) ++counters_.clipped_steps;
  const Eigen::VectorXd zc = latentFromAction(u);
  const Eigen::VectorXf zf = zc.cast<float>();
  ++counters_.steps;
  dynamics::StepResult out;
  // r^h = Σ_{k < K_h} r_k, z held (docs/DESIGN.md "Transfer")
  for (int k = 0; k < hold_; ++k) {
    const Eigen::VectorXd a = skill_.act(map_.apply(obs_), zf, skill_rng_, /*mean_action=*/false);
    dynamics::StepResult r = base_->step(a);
    low_steps_->fetch_add(1);
    if (recording_) {
      const Eigen::Index j = trace_.rewards.size();
      trace_.z.conservativeResize(zc.size(), j + 1);
      trace_.z.col(j) = zc;
      trace_.observations.conservativeResize(obs_.size(), j + 1);
      trace_.observations.col(j) = obs_;
      trace_.rewards.conservativeResize(j + 1);
      trace_.rewards[j] = r.reward;
      trace_.episode_return += r.reward;
    }
    out.reward += r.reward;
    obs_ = r.observation;
    out.terminal = r.terminal;
    out.truncated = r.truncated;
    out.truncation_reason = r.truncation_reason;
    if (r.terminal || r.truncated) break;
  }
  out.observation = obs_;
  return out;
}

std::unique_ptr<dynamics::Environment> TransferEnvironment::clone() const {
  auto c = std::make_unique<TransferEnvironment>(*base_, skill_, map_, box_, hold_);
  c->low_steps_ = low_steps_;
  return c;
}

double frozenReturn(dynamics::Environment& env, FrozenSkill& skill, const ObservationMap& map,
                    const Eigen::VectorXd& x, int hold, const EpisodeSeeds& seeds, bool mean_action, int task,
                    std::int64_t* steps) {
  const int d = skill.latentSize();
  if (d == 0 || x.size() % d != 0) throw std::invalid_argument("frozenReturn: x must hold whole z's");
  const int S = static_cast<int>(x.size() / d);
  const int horizon = std::max(1, env.spec().horizon);
  double sum = 0;
  for (std::uint64_t seed : seeds) {
    Rng rng(seed);
    Eigen::VectorXd obs = env.reset(task, rng);
    for (int j = 0; j < horizon; ++j) {
      const int k = std::min(j / hold, S - 1);
      const Eigen::VectorXf z = x.segment(k * d, d).cast<float>();
      const dynamics::StepResult r = env.step(skill.act(map.apply(obs), z, rng, mean_action));
      sum += r.reward;
      obs = r.observation;
      if (steps) ++*steps;
      if (r.terminal || r.truncated) break;
    }
  }
  return seeds.empty() ? 0.0 : sum / static_cast<double>(seeds.size());
}

// --- a transfer run ---

TransferRun::TransferRun(const TransferConfig& config, const dynamics::Environment& new_task, std::uint64_t seed)
    : config_(config) {
  config_.validate();
  if (config_.method != TransferMethod::kFlat) {
    if (config_.checkpoint.empty())
      throw std::invalid_argument(std::string("config: transfer.checkpoint is required for method ") + toString(config_.method));
    pretrained_ = loadSkillLearner(config_.checkpoint);
  }
  setUp(new_task, seed);
}

TransferRun::TransferRun(const TransferConfig& config, const dynamics::Environment& new_task,
                         const SkillLearner& pretrained, std::uint64_t seed)
    : config_(config) {
  config_.validate();
  if (config_.method != TransferMethod::kFlat) pretrained_ = std::make_unique<SkillLearner>(pretrained);
  setUp(new_task, seed);
}

TransferRun::~TransferRun() = default;

void TransferRun::setUp(const dynamics::Environment& new_task, std::uint64_t seed) {
  new_task_ = new_task.clone();
  rng_.seed(seed ^ 0x7472616e73666572ULL);
  const dynamics::EnvSpec& spec = new_task_->spec();
  LearnerConfig lc = config_.learner;
  lc.variant = Variant::kFlat;
  if (config_.method == TransferMethod::kFlat) {
    trainer_ = std::make_unique<Trainer>(spec, lc, seed);
    return;
  }
  const SkillLearner& pre = *pretrained_;
  const std::string where = config_.checkpoint.empty() ? "the pre-trained learner" : "checkpoint '" + config_.checkpoint + "'";
  const Variant variant = pre.config().variant;
  const bool ok = config_.method == TransferMethod::kNloptSearch ? variant != Variant::kFlat
                                                                 : variant == pretrainVariant(config_.method);
  if (!ok)
    throw std::invalid_argument(std::string("transfer: method ") + toString(config_.method) +
                                " needs a learner pre-trained with variant " +
                                (config_.method == TransferMethod::kNloptSearch ? std::string("embedding, no-kl or task-id")
                                                                                : toString(pretrainVariant(config_.method))) +
                                ", " + where + " has variant " + toString(variant));
  if (pre.actionSize() != spec.action_size)
    throw std::invalid_argument("transfer: action size is " + std::to_string(pre.actionSize()) + " in " + where +
                                ", expected " + std::to_string(spec.action_size) + " (the new task's)");
  const dynamics::EnvSpec& ps = pre.spec();
  if (ps.action_low.size() == spec.action_low.size() && ps.action_high.size() == spec.action_high.size() &&
      (ps.action_low != spec.action_low || ps.action_high != spec.action_high))
    throw std::invalid_argument("transfer: the action bounds of " + where + " differ from the new task's");
  try {
    map_ = makeObservationMap(config_.skill_observation, spec.observation_size, pre.observationSize());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string(e.what()) + " [" + where + "]");
  }
  box_ = transferBox(pre, config_.box_sigmas, config_.task_vector_low, config_.task_vector_high);
  if (config_.method == TransferMethod::kNloptSearch) {
    eval_env_ = std::make_unique<TransferEnvironment>(*new_task_, FrozenSkill(pre), map_, box_, 1);
    return;
  }
  train_env_ = std::make_unique<TransferEnvironment>(*new_task_, FrozenSkill(pre), map_, box_, config_.hold_steps);
  eval_env_ = std::make_unique<TransferEnvironment>(*new_task_, FrozenSkill(pre), map_, box_, config_.hold_steps);
  // γ_h = γ^{K_h}: one high-level step is K_h low-level steps
  lc.retrace.gamma = std::pow(config_.learner.retrace.gamma, config_.hold_steps);
  // The warm-up and the replay ratio count LOW-level steps, like env_steps: the Trainer counts its own
  // (decision) steps, so the warm-up is divided by K_h and the ratio multiplied by it. Every method then
  // makes the same updates per low-level step after the same low-level warm-up (flat's are its own steps);
  // unscaled, hold_steps = 10 with warmup_steps = 1000 spent 10,000 low-level steps before the first update.
  const int hold = config_.hold_steps;
  lc.trainer.warmup_steps = (config_.learner.trainer.warmup_steps + hold - 1) / hold;
  lc.trainer.replay_ratio = config_.learner.trainer.replay_ratio * hold;
  trainer_ = std::make_unique<Trainer>(train_env_->spec(), lc, seed);
}

std::int64_t TransferRun::lowSteps() const {
  if (train_env_) return train_env_->lowLevelSteps();
  return trainer_ ? trainer_->envSteps() : 0;
}

double TransferRun::evaluate(Rng& rng) {
  const int E = config_.eval_episodes;
  if (config_.method == TransferMethod::kNloptSearch) {
    if (!search_) throw std::logic_error("TransferRun::evaluate: run() the search first");
    EpisodeSeeds seeds(E);
    for (auto& s : seeds) s = rng();
    FrozenSkill skill(*pretrained_);
    return frozenReturn(*new_task_, skill, map_, search_->best, config_.nlopt_search.hold_steps, seeds);
  }
  ActOptions opt;
  opt.mean_action = config_.eval_mean_action;
  double sum = 0;
  for (int e = 0; e < E; ++e)
    sum += trainer_->runEpisode(train_env_ ? static_cast<dynamics::Environment&>(*eval_env_) : *new_task_, 0, rng, opt)
               .episode_return;
  return sum / E;
}

void TransferRun::emit(std::int64_t steps, double ret, const TransferCurveCallback& on_point) {
  result_.curve.push_back({steps, ret});
  if (on_point) on_point(result_.curve.back());
}

void TransferRun::runSearch(const TransferCurveCallback& on_point, const ProgressCallback& on_progress) {
  FrozenSkill skill(*pretrained_);
  std::int64_t steps = 0;
  double best = -std::numeric_limits<double>::infinity();
  EpisodeSeeds search_seeds;
  const int hold = config_.nlopt_search.hold_steps;
  auto evaluate = [&](const Eigen::VectorXd& x, const EpisodeSeeds& seeds) {
    if (search_seeds.empty()) search_seeds = seeds;
    const bool searching = seeds == search_seeds;
    const double r = frozenReturn(*new_task_, skill, map_, x, hold, seeds, false, 0, searching ? &steps : nullptr);
    if (searching) {
      if (std::isfinite(r)) best = std::max(best, r);
      emit(steps, best, on_point);
      if (on_progress) on_progress(steps, 0);
    }
    return r;
  };
  search_ = searchEmbedding(config_.nlopt_search, box_, evaluate, rng_);
  result_.search = search_;
  result_.final_return = search_->fresh_return;
}

TransferResult TransferRun::run(const TransferCurveCallback& on_point, const ProgressCallback& on_progress) {
  runUntil(std::numeric_limits<std::int64_t>::max(), on_point, on_progress);
  return result_;
}

bool TransferRun::runUntil(std::int64_t until, const TransferCurveCallback& on_point,
                           const ProgressCallback& on_progress) {
  if (finished_) return true;
  if (config_.method == TransferMethod::kNloptSearch) {
    runSearch(on_point, on_progress);
    return finished_ = true;
  }
  if (!started_) {
    eval_rng_.seed(rng_());
    emit(0, evaluate(eval_rng_), on_point);
    next_eval_ = config_.eval_period;
    started_ = true;
  }
  const std::int64_t budget = config_.env_steps;
  const int hold = train_env_ ? config_.hold_steps : 1;
  // Training to x stops at the first episode end with lowSteps() ≥ x (the Trainer stops at episode ends,
  // and its budget of ceil((x − low)/K_h) decisions cannot reach x earlier), so stopping at `until` on the
  // way to an evaluation boundary takes the same episodes as going there at once.
  auto trainTo = [&](std::int64_t x) {
    while (lowSteps() < x) {
      const std::int64_t more = (x - lowSteps() + hold - 1) / hold;
      trainer_->train(train_env_ ? static_cast<const dynamics::Environment&>(*train_env_) : *new_task_,
                      trainer_->envSteps() + std::max<std::int64_t>(1, more));
    }
  };
  while (!finished_) {
    const std::int64_t target = std::min<std::int64_t>(next_eval_, budget);
    if (lowSteps() >= until && lowSteps() < target) break;  // the chunk ends between two evaluations
    trainTo(std::min(target, until));
    if (lowSteps() < target) continue;  // reached `until` first: the check above ends the chunk
    result_.final_return = evaluate(eval_rng_);
    emit(lowSteps(), result_.final_return, on_point);
    if (on_progress) on_progress(lowSteps(), budget);
    next_eval_ += config_.eval_period;
    if (target >= budget) finished_ = true;
  }
  return finished_;
}

Checkpoint TransferRun::checkpoint() {
  if (!checkpointable())
    throw std::logic_error("TransferRun::checkpoint: an nlopt-search run has no checkpoint (NLopt's state is internal)");
  Checkpoint ck = makeTrainerCheckpoint(*trainer_, /*with_replay=*/true);
  ck.putString("transfer/method", toString(config_.method));
  ck.putInt("transfer/low_steps", lowSteps());
  ck.putInt("transfer/next_eval", next_eval_);
  ck.putInt("transfer/started", started_ ? 1 : 0);
  ck.putInt("transfer/finished", finished_ ? 1 : 0);
  ck.putRng("transfer/rng", rng_);
  ck.putRng("transfer/eval_rng", eval_rng_);
  Eigen::MatrixXd curve(2, static_cast<Eigen::Index>(result_.curve.size()));
  for (std::size_t i = 0; i < result_.curve.size(); ++i) {
    curve(0, static_cast<Eigen::Index>(i)) = static_cast<double>(result_.curve[i].env_steps);
    curve(1, static_cast<Eigen::Index>(i)) = result_.curve[i].return_mean;
  }
  ck.putMatrix("transfer/curve", curve);
  ck.putMatrix("transfer/final_return", Eigen::MatrixXd::Constant(1, 1, result_.final_return));
  return ck;
}

void TransferRun::restore(const Checkpoint& ck) {
  if (!checkpointable())
    throw std::logic_error("TransferRun::restore: an nlopt-search run has no checkpoint (NLopt's state is internal)");
  const std::string method = ck.getString("transfer/method");
  if (method != toString(config_.method))
    throw CheckpointError("checkpoint '" + ck.source() + "': a transfer run of method " + method +
                          ", expected " + toString(config_.method));
  const Eigen::MatrixXd curve = ck.getMatrix<double>("transfer/curve");
  const Eigen::MatrixXd final_return = ck.getMatrix<double>("transfer/final_return");
  if (curve.rows() != 2 || final_return.size() != 1)
    throw CheckpointError("checkpoint '" + ck.source() + "': malformed transfer/curve or transfer/final_return");
  const std::int64_t low = ck.getInt("transfer/low_steps"), next = ck.getInt("transfer/next_eval");
  const bool started = ck.getInt("transfer/started") == 1, finished = ck.getInt("transfer/finished") == 1;
  Rng rng, eval_rng;
  ck.getRng("transfer/rng", rng);
  ck.getRng("transfer/eval_rng", eval_rng);
  restoreTrainer(*trainer_, ck);  // checks the shapes; the last step that can refuse
  if (train_env_) train_env_->setLowLevelSteps(low);
  next_eval_ = next;
  started_ = started;
  finished_ = finished;
  rng_ = rng;
  eval_rng_ = eval_rng;
  result_ = TransferResult{};
  for (Eigen::Index i = 0; i < curve.cols(); ++i)
    result_.curve.push_back({static_cast<std::int64_t>(curve(0, i)), curve(1, i)});
  result_.final_return = final_return(0, 0);
}

TransferTrace TransferRun::traceEpisode(Rng& rng) {
  if (config_.method == TransferMethod::kFlat) {
    ActOptions opt;
    opt.mean_action = config_.eval_mean_action;
    const EpisodeResult r = trainer_->runEpisode(*new_task_, 0, rng, opt);
    TransferTrace t;
    t.observations = r.episode.observations.cast<double>();
    t.rewards = r.episode.rewards.cast<double>();
    t.z.resize(0, r.steps);
    t.episode_return = r.episode_return;
    return t;
  }
  eval_env_->setRecording(true);
  if (config_.method == TransferMethod::kNloptSearch) {
    if (!search_) throw std::logic_error("TransferRun::traceEpisode: run() the search first");
    const int d = static_cast<int>(box_.lower.size());
    const int S = static_cast<int>(search_->best.size() / d);
    const int hold = config_.nlopt_search.hold_steps;
    eval_env_->reset(0, rng);
    for (int j = 0; j < std::max(1, new_task_->spec().horizon); ++j) {
      const dynamics::StepResult r = eval_env_->step(eval_env_->actionFromLatent(search_->best.segment(std::min(j / hold, S - 1) * d, d)));
      if (r.terminal || r.truncated) break;
    }
  } else {
    ActOptions opt;
    opt.mean_action = config_.eval_mean_action;
    trainer_->runEpisode(*eval_env_, 0, rng, opt);
  }
  eval_env_->setRecording(false);
  return eval_env_->trace();
}

}  // namespace skillspace::agent

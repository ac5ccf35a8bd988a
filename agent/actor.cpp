// Acting with a held z (paper section 4, A.2; docs/DESIGN.md "z schedule").
#include "agent/actor.h"

#include <cmath>

#include "agent/distributions.h"

namespace skillspace::agent {

Actor::Actor(const SkillLearner& learner) {
  const auto& c = learner.config();
  S_ = learner.observationSize();
  A_ = learner.actionSize();
  T_ = learner.taskCount();
  dz_ = learner.zSize();
  cond_ = learner.latentSize();
  bernoulli_ = c.embedding.family == Family::kBernoulli;
  tau_ = static_cast<float>(c.embedding.temperature);
  logit_bound_ = static_cast<float>(c.embedding.logit_bound);
  emb_ls_lo_ = static_cast<float>(c.embedding.log_std_min);
  emb_ls_hi_ = static_cast<float>(c.embedding.log_std_max);
  pol_ls_lo_ = static_cast<float>(c.policy.log_std_min);
  pol_ls_hi_ = learner.policyLogStdMax();
  center_ = learner.actionCenter();
  half_ = learner.actionHalfRange();
  const auto& spec = learner.spec();
  low_ = Eigen::VectorXf::Constant(A_, -INFINITY);
  high_ = Eigen::VectorXf::Constant(A_, INFINITY);
  if (spec.action_low.size() == A_) low_ = spec.action_low.cast<float>();
  if (spec.action_high.size() == A_) high_ = spec.action_high.cast<float>();
  policy_ = learner.policyNet();
  policy_.reserve(1);
  if (dz_ > 0) embedding_ = learner.embeddingNet();
  identity_T_ = Eigen::MatrixXf::Identity(T_, T_);
}

void Actor::syncFrom(const SkillLearner& learner) {
  policy_.copyParamsFrom(learner.policyNet());
  if (dz_ > 0) embedding_.copyParamsFrom(learner.embeddingNet());
}

void Actor::setParams(const Eigen::VectorXf& policy_params, const Eigen::VectorXf& embedding_params) {
  policy_.params() = policy_params;
  if (dz_ > 0) embedding_.params() = embedding_params;
}

Eigen::VectorXf Actor::sampleLatent(int task, Rng& rng, double* log_b) {
  *log_b = 0;
  if (dz_ == 0) {
    Eigen::VectorXf c = Eigen::VectorXf::Zero(cond_);
    if (cond_ > 0) c[task] = 1;
    return c;
  }
  Eigen::MatrixXf p = embedding_.forward(identity_T_);
  Eigen::MatrixXf z(dz_, 1), noise(dz_, 1);
  Eigen::RowVectorXf lp(1);
  if (bernoulli_) {
    Eigen::MatrixXf logits = p.col(task).cwiseMax(-logit_bound_).cwiseMin(logit_bound_), soft(dz_, 1);
    Bernoulli<float>::sampleNoise(rng, noise);
    Bernoulli<float>::relaxedSample(logits, noise, tau_, soft, z);
    Bernoulli<float>::logPmf(z, logits, lp);
  } else {
    Eigen::MatrixXf mu = p.col(task).head(dz_);
    Eigen::MatrixXf ls = p.col(task).tail(dz_).cwiseMax(emb_ls_lo_).cwiseMin(emb_ls_hi_);
    DiagGaussian<float>::sampleNoise(rng, noise);
    DiagGaussian<float>::sample(mu, ls, noise, z);
    DiagGaussian<float>::logDensity(z, mu, ls, lp);
  }
  *log_b = lp[0];
  return z.col(0);
}

EpisodeResult Actor::runEpisode(dynamics::Environment& env, int task, Rng& rng, const ActOptions& options) {
  EpisodeResult res;
  const int horizon = options.max_steps > 0 ? options.max_steps : std::max(1, env.spec().horizon);
  // z ~ p(z|t), held for the episode
  double log_b_z = 0;
  Eigen::VectorXf latent;
  if (options.latent) {
    latent = *options.latent;
    if (latent.size() != cond_) throw std::invalid_argument("Actor::runEpisode: the latent has the wrong size");
  } else {
    latent = sampleLatent(task, rng, &log_b_z);
  }
  Eigen::VectorXd obs = env.reset(task, rng);
  Episode& ep = res.episode;
  ep.task = task;
  ep.observations.resize(S_, horizon);
  ep.actions.resize(A_, horizon);
  ep.rewards.resize(horizon);
  ep.log_b_u.resize(horizon);
  ep.z = dz_ > 0 ? Eigen::MatrixXf(latent) : Eigen::MatrixXf(0, 1);
  ep.log_b_z = Eigen::VectorXf::Constant(1, static_cast<float>(log_b_z));
  ep.end = EpisodeEnd::kTruncated;
  Eigen::MatrixXf x(S_ + cond_, 1), mean, log_std, u(A_, 1), eps(A_, 1);
  Eigen::RowVectorXf lp(1);
  if (cond_ > 0) x.col(0).tail(cond_) = latent;
  int T = 0;
  bool ended = false;
  while (T < horizon && !ended) {
    x.col(0).head(S_) = obs.cast<float>();
    const Eigen::MatrixXf raw = policy_.forward(x);
    policyHead<float>(raw, center_, half_, pol_ls_lo_, pol_ls_hi_, mean, log_std);
    // u ~ π(·|s, z), stored unclipped with log b(u|z,s,t)
    if (options.mean_action) {
      u = mean;
    } else {
      DiagGaussian<float>::sampleNoise(rng, eps);
      DiagGaussian<float>::sample(mean, log_std, eps, u);
    }
    DiagGaussian<float>::logDensity(u, mean, log_std, lp);
    if ((u.col(0).array() < low_.array()).any() || (u.col(0).array() > high_.array()).any()) ++res.clipped_steps;
    ep.observations.col(T) = x.col(0).head(S_);
    ep.actions.col(T) = u.col(0);
    ep.log_b_u[T] = lp[0];
    const dynamics::StepResult r = env.step(u.col(0).cast<double>());
    ep.rewards[T] = static_cast<float>(r.reward);
    res.episode_return += r.reward;
    obs = r.observation;
    ++T;
    if (r.terminal) {
      ep.end = EpisodeEnd::kTerminal;
      ended = true;
    } else if (r.truncated) {
      ended = true;
    }
  }
  ep.observations.conservativeResize(S_, T);
  ep.actions.conservativeResize(A_, T);
  ep.rewards.conservativeResize(T);
  ep.log_b_u.conservativeResize(T);
  ep.final_observation = obs.cast<float>();
  res.steps = T;
  return res;
}

}  // namespace skillspace::agent

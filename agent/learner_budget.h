// What a learner config needs of the environment it learns in, checked before a run starts (issue 12):
// the cross-field rules a config struct's own ranges cannot see (a replay that holds one episode, batch
// products that fit the networks' int column counts) and an estimate of the memory one learner holds, so
// that a run which cannot fit is refused before anything is written. All products in 64 bits.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "agent/learner_config.h"

namespace skillspace::agent {

// The sizes of the environment a learner acts in (dynamics::EnvSpec's, without building it).
struct LearnerShape {
  int observation_size = 1;  // S
  int action_size = 1;       // A
  int task_count = 1;        // T
  int horizon = 1;           // steps per episode (the replay must hold one whole episode)
};

namespace detail {
inline std::int64_t mlpParams(std::int64_t in, const std::vector<int>& hidden, std::int64_t out) {
  std::int64_t p = 0, prev = in;
  for (int h : hidden) p += (prev + 1) * h, prev = h;
  return p + (prev + 1) * out;
}
inline std::int64_t mlpUnits(std::int64_t in, const std::vector<int>& hidden, std::int64_t out) {
  std::int64_t u = in + out;
  for (int h : hidden) u += h;
  return u;
}
// Floats of one Mlp: parameters and gradients (and Adam's two moments when trained), and the
// activation, delta and input-gradient buffers of `columns` columns.
inline std::int64_t mlpFloats(std::int64_t in, const std::vector<int>& hidden, std::int64_t out, std::int64_t columns,
                              bool trained) {
  return mlpParams(in, hidden, out) * (trained ? 4 : 2) + 2 * mlpUnits(in, hidden, out) * columns;
}
}  // namespace detail

// The columns of the largest network batch: the target critic's (retrace.action_samples + 1) ×
// batch_size × retrace.sequence_length.
inline std::int64_t learnerMaxColumns(const LearnerConfig& c) {
  return (std::int64_t(c.retrace.action_samples) + 1) * c.batch_size * c.retrace.sequence_length;
}

// The learner updates a trainer makes in `env_steps` environment steps: replay_ratio × (env steps −
// warm-up), none during the warm-up (agent::Trainer's schedule).
inline std::int64_t learnerUpdates(const LearnerConfig& c, std::int64_t env_steps) {
  if (env_steps < c.trainer.warmup_steps) return 0;
  return static_cast<std::int64_t>(
      std::floor(c.trainer.replay_ratio * static_cast<double>(env_steps - c.trainer.warmup_steps)));
}

// Throws std::invalid_argument ("config: <section>.<key> ...", naming the keys and the fix) when `c`
// cannot run in an environment of shape `s`: the replay is smaller than one episode, a batch product or a
// network's parameter count overflows an int. `section` prefixes the learner's keys ("learner"),
// `horizon_key` names where the horizon comes from ("env.horizon").
inline void checkLearnerFits(const LearnerConfig& c, const LearnerShape& s, const std::string& section,
                             const std::string& horizon_key) {
  const std::string p = section.empty() ? "" : section + ".";
  constexpr std::int64_t kIntMax = std::numeric_limits<int>::max();
  if (c.replay.capacity < s.horizon)
    throw std::invalid_argument("config: " + p + "replay.capacity = " + std::to_string(c.replay.capacity) +
                                " is smaller than one episode (" + horizon_key + " gives " + std::to_string(s.horizon) +
                                " steps), so no episode could be stored; raise " + p + "replay.capacity to at least " +
                                std::to_string(s.horizon));
  const std::int64_t columns = learnerMaxColumns(c);
  if (columns > kIntMax)
    throw std::invalid_argument(
        "config: " + p + "batch_size × " + p + "retrace.sequence_length × (" + p + "retrace.action_samples + 1) = " +
        std::to_string(c.batch_size) + " × " + std::to_string(c.retrace.sequence_length) + " × " +
        std::to_string(c.retrace.action_samples + 1) + " = " + std::to_string(columns) +
        " network columns, more than 2147483647; lower one of them");
  const std::int64_t dz = c.hasLatent() ? c.embedding.z_size : 0;
  const std::int64_t S = s.observation_size, A = s.action_size, T = s.task_count;
  const std::int64_t critic_in = S + A + dz + T;
  const std::int64_t q_in = c.inference.inputSize(S, A);
  struct Net {
    const char* key;
    std::int64_t params;
  };
  const Net nets[] = {{"policy.hidden", detail::mlpParams(S + std::max(dz, T), c.policy.hidden, 2 * A)},
                      {"critic.hidden", detail::mlpParams(critic_in, c.critic.hidden, 1)},
                      {"inference.hidden",
                       detail::mlpParams(q_in, c.inference.hidden, 2 * std::max<std::int64_t>(dz, 1))}};
  for (const Net& n : nets)
    if (n.params > kIntMax)
      throw std::invalid_argument("config: " + p + n.key + " gives a network of " + std::to_string(n.params) +
                                  " parameters, more than 2147483647; use fewer or narrower layers");
}

// An estimate of the bytes one learner of config `c` holds in an environment of shape `s`: its networks
// (parameters, gradients, Adam moments, activation buffers of the batch columns), the actors' policy
// snapshots, the replay of replay.capacity transitions and the sampled batch (two with
// inference.recent_transitions). A lower bound of the learner's own allocations, not of the process (the
// environment, the rows, the libraries).
inline std::int64_t estimateLearnerBytes(const LearnerConfig& c, const LearnerShape& s) {
  const std::int64_t dz = c.hasLatent() ? c.embedding.z_size : 0;
  const std::int64_t S = s.observation_size, A = s.action_size, T = s.task_count;
  const std::int64_t H = c.inference.history;
  const std::int64_t q_in = c.inference.inputSize(S, A);
  const std::int64_t BN = std::int64_t(c.batch_size) * c.retrace.sequence_length;
  const std::int64_t MBN = learnerMaxColumns(c);
  const std::int64_t critic_in = S + A + dz + T;
  const std::int64_t threads = c.trainer.deterministic ? 1 : c.actor.threads;
  double floats = 0;  // double: a sum that may exceed int64 for absurd configs stays ordered
  floats += double(detail::mlpFloats(S + std::max(dz, T), c.policy.hidden, 2 * A, BN, true));
  floats += double(detail::mlpParams(S + std::max(dz, T), c.policy.hidden, 2 * A)) * (threads + 1);  // snapshots
  floats += double(detail::mlpFloats(critic_in, c.critic.hidden, 1, BN, true));
  floats += double(detail::mlpFloats(critic_in, c.critic.hidden, 1, MBN, false));  // the target critic
  if (dz > 0) floats += double(detail::mlpFloats(q_in, c.inference.hidden, 2 * dz, BN, true));
  floats += double(c.replay.capacity) * double(S + A + dz + 4);  // s, u, z, r, log b(u), log b(z), valid
  const double batches = dz > 0 && c.inference.recent_transitions > 0 ? 2.0 : 1.0;  // q's own recent batch
  floats += batches * double(BN) * double(S * (H + 2) + A + dz + 8);  // the sampled batch(es)
  floats += double(MBN) * double(A + 4);                         // the action samples and their log-densities
  const double bytes = floats * 4.0;                              // float
  return bytes > 9e18 ? std::numeric_limits<std::int64_t>::max() : static_cast<std::int64_t>(bytes);
}

}  // namespace skillspace::agent

// Episode replay for off-policy learning (paper section 3.3 and A.2; docs/DESIGN.md "Replay").
// Whole episodes are stored: s_j, the unclipped Gaussian sample u_j, r_j, the task id t, the z that was
// acted on, log b(u_j|z,s_j,t), log b(z|t), how the episode ended (terminal or truncated) and its final
// observation s_T, so the learner can bootstrap after a time-limit truncation. Capacity is counted in
// transitions (paper: 1e5); the oldest whole episodes are evicted to make room. Sequences of length up to
// N start at a transition drawn uniformly over all stored transitions (Retrace, eq. 7).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <iosfwd>
#include <mutex>
#include <stdexcept>
#include <string>

#include "dynamics/choice.h"
#include "dynamics/environment.h"

namespace skillspace::agent {

// An unbiased draw from [0, n), n > 0, independent of the standard library's distribution implementation (so a
// run draws the same on every platform).
std::int64_t uniformIndex(Rng& rng, std::int64_t n);
// A draw from [0, 1): the top 53 bits of one rng() output, likewise the same on every platform.
double uniformUnit(Rng& rng);

// replay.relabel_to: which other task a relabelled sequence takes (ReplayConfig).
enum class RelabelTo { kAny, kRewarded };
SKILLSPACE_CHOICES(RelabelTo, {RelabelTo::kAny, "any"}, {RelabelTo::kRewarded, "rewarded"})

// replay.* keys. The batch size B, the sequence length N (retrace.sequence_length) and the inference
// history H belong to the learner and are passed to sample().
struct ReplayConfig {
  int capacity = 100000;  // transitions kept (paper Table 1: 1e5); the oldest whole episodes go first
  // The fraction of sampled sequences the learner relabels to another task before each update (0: none, the
  // paper's replay). A relabelled sequence keeps its states and actions and takes a task t' drawn uniformly among
  // the others, that task's reward for every step (the scene's Environment::taskReward) and a fresh z ~ p(z|t');
  // Retrace's traces correct for the actions, and q is not fitted on it (SkillLearner::relabel).
  double relabel_fraction = 0.0;
  // any: t' uniform over the other tasks; rewarded: uniform over the other tasks that some valid step of the
  // sequence rewards (hindsight: a sequence no other task rewards is left alone). rewarded selects sequences by
  // their outcome, so Retrace's multi-step targets on them are biased upward, as hindsight relabelling's are.
  RelabelTo relabel_to = RelabelTo::kAny;

  template <class V>
  void visit(V& v) {
    v.field("capacity", capacity, 1, 100000000);
    v.field("relabel_fraction", relabel_fraction, 0.0, 1.0);
    v.field("relabel_to", relabel_to);
  }
  // Throws std::invalid_argument naming the key, e.g. "config: replay.capacity must be in [1, 100000000], got 0".
  void validate() const;
};

enum class EpisodeEnd : std::uint8_t {
  kTerminal = 0,   // a true terminal: the value after the last step is zero
  kTruncated = 1,  // time limit or numerical trouble: the learner bootstraps with V'(s_T)
};

// One finished episode of length T, as handed to ReplayBuffer::add (moved in, so no copy).
// z is held for the episode (Z x 1, log_b_z of size 1) or given per step (Z x T, log_b_z of size T) when
// z is resampled inside an episode.
struct Episode {
  int task = 0;                       // t in [0, T_tasks)
  Eigen::MatrixXf observations;       // S x T: s_0 .. s_{T-1}
  Eigen::MatrixXf actions;            // A x T: u_j, the unclipped Gaussian sample
  Eigen::VectorXf rewards;            // T: r_j, the environment reward (r̂ is recomputed by the learner)
  Eigen::VectorXf log_b_u;            // T: log b(u_j | z, s_j, t) under the acting policy
  Eigen::MatrixXf z;                  // Z x 1 or Z x T: the z that was acted on
  Eigen::VectorXf log_b_z;            // 1 or T: log b(z | t) of the acting embedding
  Eigen::VectorXf final_observation;  // S: s_T, the observation after the last step
  EpisodeEnd end = EpisodeEnd::kTruncated;

  int length() const { return static_cast<int>(observations.cols()); }
};

// A sampled batch of B sequences of N steps, column b*N + j holding step j of sequence b. Preallocated by
// the first sample() at a given (B, N, H) and reused afterwards (no allocation).
// Padding columns (j at or beyond a sequence's length) have valid = 0, zeros in every float field except
// z, and the sequence's task and z, so a network evaluated on them sees finite, in-range inputs.
struct ReplayBatch {
  int batch_size = 0;       // B
  int sequence_length = 0;  // N
  int history = 0;          // H

  Eigen::MatrixXf s;          // S x BN: s_j
  Eigen::MatrixXf s_next;     // S x BN: s_{j+1}; at the episode's last step the stored final observation s_T
  Eigen::MatrixXf u;          // A x BN: u_j (unclipped)
  Eigen::MatrixXf z;          // Z x BN: the z acted on at step j
  Eigen::MatrixXf s_history;  // S(H+1) x BN: [s_{j-H}; ...; s_j] stacked, oldest first; before the episode
                              // start (or a z switch) padded by repeating the segment's first observation
  Eigen::VectorXf r;          // BN: r_j
  Eigen::VectorXf log_b_u;    // BN: log b(u_j | z, s_j, t)
  Eigen::VectorXf log_b_z;    // BN: log b(z | t)
  Eigen::VectorXf valid;      // BN: 1 for a real step, 0 for padding
  Eigen::VectorXf terminal;   // BN: 1 if the episode ends after this step with a true terminal
  Eigen::VectorXf truncated;  // BN: 1 if the episode ends after this step with a truncation
  Eigen::VectorXi task;       // BN: t
  Eigen::VectorXf relabelled; // BN: 1 where SkillLearner::relabel gave the sequence another task (0 from sample)
  Eigen::VectorXi step;       // BN: j, the step index inside its episode (-1 for padding)
  Eigen::VectorXi length;     // B: valid steps of each sequence, in [1, N]
  Eigen::Matrix<std::int64_t, Eigen::Dynamic, 1> episode_id;  // B: the sampled episode's id (see add)

  int columns() const { return batch_size * sequence_length; }
};

// Thread-safe: every public member takes an internal lock, so actor threads may add while the learner samples.
class ReplayBuffer {
 public:
  ReplayBuffer(int observation_size, int action_size, int z_size, int capacity = ReplayConfig{}.capacity);
  ReplayBuffer(const ReplayBuffer&) = delete;
  ReplayBuffer& operator=(const ReplayBuffer&) = delete;

  int observation_size() const { return observation_size_; }
  int action_size() const { return action_size_; }
  int z_size() const { return z_size_; }
  int capacity() const { return capacity_; }

  // Stores a finished episode, evicting the oldest episodes until it fits. Shape errors (and an episode longer
  // than the capacity) throw std::invalid_argument. An episode with a non-finite entry is dropped and counted
  // (rejected_episodes()), since numerical trouble must not stop a run; returns whether it was stored.
  // Episodes get consecutive ids from 0 in the order they are added (rejected ones get none).
  bool add(Episode&& episode);

  std::int64_t size() const;           // stored transitions
  std::int64_t episodes() const;       // stored episodes
  std::int64_t rejected_episodes() const;
  std::int64_t evicted_episodes() const;
  void clear();                        // removes all content and resets ids and counters

  // Draws B sequences of up to N steps (H steps of history for q(z|a, s^H)); see ReplayBatch.
  // Each start is a transition drawn uniformly over all stored ones, or, with recent > 0, over the last
  // min(recent, size()) stored (the q batches of inference.recent_transitions). Throws std::runtime_error when
  // empty, std::invalid_argument for B < 1, N < 1, H < 0 or recent < 0.
  void sample(int batch_size, int sequence_length, int history, Rng& rng, ReplayBatch& out,
              std::int64_t recent = 0) const;

  // Checkpoint hooks: the whole content in a binary form (host byte order). load() replaces the content
  // (strong guarantee: on error the buffer is unchanged), keeps this buffer's capacity (evicting if the saved
  // content is larger), and throws std::runtime_error on a short read, a bad header or a size mismatch.
  // save(); load(); save() writes identical bytes, and sampling after load draws what it would have before.
  void save(std::ostream& os) const;
  void load(std::istream& is);

 private:
  struct Stored {
    Episode episode;
    std::int64_t id = 0;
    std::int64_t first = 0;  // running transition index of step 0 (monotone over the buffer's life)
  };

  void addLocked(Stored&& stored);

  int observation_size_;
  int action_size_;
  int z_size_;
  int capacity_;

  mutable std::mutex mutex_;
  std::deque<Stored> episodes_;
  std::int64_t size_ = 0;             // stored transitions
  std::int64_t next_id_ = 0;          // id of the next added episode
  std::int64_t next_first_ = 0;       // running transition index of the next added episode
  std::int64_t rejected_ = 0;
  std::int64_t evicted_ = 0;
};

}  // namespace skillspace::agent

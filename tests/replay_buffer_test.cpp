// Tests of agent/replay_buffer.h: eviction by transition capacity, uniform sequence starts, history padding,
// next observation at the episode end, masks and flags, checkpoints, no allocation in sample().
#include "agent/replay_buffer.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

// Count malloc calls (Eigen allocates with malloc, the standard library with operator new -> malloc) so the
// test can check that sample() allocates nothing after its first call. glibc only; off under sanitizers.
#if defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
#define SKILLSPACE_COUNT_MALLOC 1
namespace {
std::atomic<long> g_malloc_calls{0};
}
extern "C" void* __libc_malloc(std::size_t size);
extern "C" void* malloc(std::size_t size) {
  g_malloc_calls.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(size);
}
#endif

namespace skillspace::agent {
namespace {

constexpr int S = 2, A = 1, Z = 2;

// An episode whose entries encode where they come from: s_j = (100 e + j, -(100 e + j)), u_j = 1000 e + j,
// r_j = j, log b(u_j) = -j, z = (e, 2e), log b(z) = -e, s_T = (100 e + 50, 7).
Episode makeEpisode(int e, int length, EpisodeEnd end, int task = 0) {
  Episode ep;
  ep.task = task;
  ep.observations.resize(S, length);
  ep.actions.resize(A, length);
  ep.rewards.resize(length);
  ep.log_b_u.resize(length);
  for (int j = 0; j < length; ++j) {
    ep.observations(0, j) = 100.0f * e + j;
    ep.observations(1, j) = -(100.0f * e + j);
    ep.actions(0, j) = 1000.0f * e + j;
    ep.rewards(j) = static_cast<float>(j);
    ep.log_b_u(j) = -static_cast<float>(j);
  }
  ep.z.resize(Z, 1);
  ep.z << static_cast<float>(e), 2.0f * e;
  ep.log_b_z = Eigen::VectorXf::Constant(1, -static_cast<float>(e));
  ep.final_observation.resize(S);
  ep.final_observation << 100.0f * e + 50.0f, 7.0f;
  ep.end = end;
  return ep;
}

TEST(ReplayBuffer, EvictsOldestWholeEpisodesWhenTransitionCapacityIsExceeded) {
  ReplayBuffer replay(S, A, Z, 10);
  replay.add(makeEpisode(0, 4, EpisodeEnd::kTruncated));
  replay.add(makeEpisode(1, 4, EpisodeEnd::kTruncated));
  EXPECT_EQ(replay.size(), 8);
  EXPECT_EQ(replay.episodes(), 2);
  replay.add(makeEpisode(2, 2, EpisodeEnd::kTruncated));  // exactly full
  EXPECT_EQ(replay.size(), 10);
  EXPECT_EQ(replay.evicted_episodes(), 0);
  replay.add(makeEpisode(3, 5, EpisodeEnd::kTerminal));  // needs 5: evicts episodes 0 and 1
  EXPECT_EQ(replay.size(), 7);
  EXPECT_EQ(replay.episodes(), 2);
  EXPECT_EQ(replay.evicted_episodes(), 2);
  Rng rng(1);
  ReplayBatch batch;
  std::map<std::int64_t, int> seen;
  for (int i = 0; i < 50; ++i) {
    replay.sample(8, 1, 0, rng, batch);
    for (int b = 0; b < 8; ++b) {
      ++seen[batch.episode_id(b)];
      EXPECT_EQ(batch.s(0, b), 100.0f * batch.episode_id(b) + batch.step(b));  // content matches its id
    }
  }
  EXPECT_EQ(seen.size(), 2u);
  EXPECT_TRUE(seen.count(2) && seen.count(3));
  EXPECT_THROW(replay.add(makeEpisode(4, 11, EpisodeEnd::kTerminal)), std::invalid_argument);
}

TEST(ReplayBuffer, DrawsSequenceStartsUniformlyOverTransitions) {
  // Episodes of 1, 3 and 6 steps: 10 transitions, each should start a sequence with probability 1/10
  // (sampling an episode first would give the single step probability 1/3).
  ReplayBuffer replay(S, A, Z);
  replay.add(makeEpisode(0, 1, EpisodeEnd::kTerminal));
  replay.add(makeEpisode(1, 3, EpisodeEnd::kTerminal));
  replay.add(makeEpisode(2, 6, EpisodeEnd::kTruncated));
  Rng rng(12345);
  ReplayBatch batch;
  std::map<std::pair<std::int64_t, int>, int> counts;
  const int draws = 20000, B = 50, N = 4;
  for (int i = 0; i < draws / B; ++i) {
    replay.sample(B, N, 0, rng, batch);
    for (int b = 0; b < B; ++b) ++counts[{batch.episode_id(b), batch.step(b * N)}];
  }
  ASSERT_EQ(counts.size(), 10u);
  double chi2 = 0.0;
  const double expected = draws / 10.0;
  for (const auto& [key, n] : counts) chi2 += (n - expected) * (n - expected) / expected;
  // 9 degrees of freedom: P(chi2 > 27.88) = 0.001 under uniform sampling (fixed seed, so deterministic)
  EXPECT_LT(chi2, 27.88);
}

TEST(ReplayBuffer, RecentDrawsStartOnlyInTheLastTransitionsAndEveryOneOfThem) {
  // Episodes 0..3 of 4 steps; a capacity of 14 evicts episode 0 (so the span's base is not the buffer's first
  // running index), leaving 12 transitions. recent = 6 covers episode 3 and the last 2 steps of episode 2.
  ReplayBuffer replay(S, A, Z, 14);
  for (int e = 0; e < 4; ++e) replay.add(makeEpisode(e, 4, EpisodeEnd::kTruncated));
  ASSERT_EQ(replay.size(), 12);
  Rng rng(3);
  ReplayBatch batch;
  std::map<std::pair<std::int64_t, int>, int> starts;
  for (int i = 0; i < 200; ++i) {
    replay.sample(10, 2, 1, rng, batch, 6);
    for (int b = 0; b < 10; ++b) ++starts[{batch.episode_id(b), batch.step(b * 2)}];
  }
  ASSERT_EQ(starts.size(), 6u);  // exactly the last six transitions, each drawn
  for (const auto& [key, n] : starts) {
    EXPECT_TRUE(key.first == 3 || (key.first == 2 && key.second >= 2)) << key.first << " " << key.second;
    EXPECT_GT(n, 200) << "about 2000/6 each";
  }
  // recent >= size() and recent = 0 draw alike (the same starts from the same generator state)
  Rng a(7), b(7);
  ReplayBatch all, wide;
  replay.sample(10, 2, 1, a, all);
  replay.sample(10, 2, 1, b, wide, 1000);
  EXPECT_EQ(all.episode_id, wide.episode_id);
  EXPECT_EQ(all.step, wide.step);
  EXPECT_THROW(replay.sample(10, 2, 1, a, all, -1), std::invalid_argument);
}

TEST(ReplayBuffer, PadsHistoryAtEpisodeStartByRepeatingTheFirstObservation) {
  ReplayBuffer replay(S, A, Z);
  replay.add(makeEpisode(3, 6, EpisodeEnd::kTruncated));
  Rng rng(2);
  ReplayBatch batch;
  const int H = 3, N = 6;
  for (int i = 0; i < 20; ++i) {
    replay.sample(4, N, H, rng, batch);
    ASSERT_EQ(batch.s_history.rows(), S * (H + 1));
    for (int col = 0; col < batch.columns(); ++col) {
      if (batch.valid(col) == 0.0f) continue;
      const int j = batch.step(col);
      for (int h = 0; h <= H; ++h) {
        const int src = std::max(0, j - H + h);  // [s_{j-H}, ..., s_j], s_0 repeated before the start
        EXPECT_EQ(batch.s_history(h * S + 0, col), 300.0f + src) << "step " << j << " slot " << h;
        EXPECT_EQ(batch.s_history(h * S + 1, col), -(300.0f + src));
      }
      EXPECT_EQ(batch.s_history.block(H * S, col, S, 1), batch.s.col(col));  // the last slot is s_j
    }
  }
  // H = 0: the history is s_j itself
  replay.sample(4, N, 0, rng, batch);
  EXPECT_EQ(batch.s_history, batch.s);
}

TEST(ReplayBuffer, CutsHistoryAtAZSwitchWhenZIsGivenPerStep) {
  ReplayBuffer replay(S, A, Z);
  Episode ep = makeEpisode(1, 6, EpisodeEnd::kTruncated);
  ep.z = Eigen::MatrixXf::Zero(Z, 6);
  ep.z.rightCols(2).setOnes();  // z switches before step 4
  ep.log_b_z = Eigen::VectorXf::Zero(6);
  replay.add(std::move(ep));
  Rng rng(3);
  ReplayBatch batch;
  for (int i = 0; i < 20; ++i) {
    replay.sample(1, 1, 2, rng, batch);
    const int j = batch.step(0);
    const int seg = j >= 4 ? 4 : 0;
    for (int h = 0; h <= 2; ++h) EXPECT_EQ(batch.s_history(h * S, 0), 100.0f + std::max(seg, j - 2 + h));
    EXPECT_EQ(batch.z(0, 0), j >= 4 ? 1.0f : 0.0f);
  }
}

TEST(ReplayBuffer, CopiesEveryFieldAndUsesTheFinalObservationAtTheEpisodeEnd) {
  ReplayBuffer replay(S, A, Z);
  replay.add(makeEpisode(1, 3, EpisodeEnd::kTerminal, 2));
  replay.add(makeEpisode(2, 2, EpisodeEnd::kTruncated, 0));
  Rng rng(4);
  ReplayBatch batch;
  int terminal_seen = 0, truncated_seen = 0;
  for (int i = 0; i < 30; ++i) {
    replay.sample(4, 3, 1, rng, batch);
    for (int col = 0; col < batch.columns(); ++col) {
      if (batch.valid(col) == 0.0f) continue;
      const int e = static_cast<int>(batch.episode_id(col / 3)) + 1;  // ids 0, 1 were made as e = 1, 2
      const int T = e == 1 ? 3 : 2;
      const int j = batch.step(col);
      EXPECT_EQ(batch.s(0, col), 100.0f * e + j);
      EXPECT_EQ(batch.u(0, col), 1000.0f * e + j);
      EXPECT_EQ(batch.r(col), static_cast<float>(j));
      EXPECT_EQ(batch.log_b_u(col), -static_cast<float>(j));
      EXPECT_EQ(batch.z(1, col), 2.0f * e);
      EXPECT_EQ(batch.log_b_z(col), -static_cast<float>(e));
      EXPECT_EQ(batch.task(col), e == 1 ? 2 : 0);
      const bool last = j == T - 1;
      // s_{j+1}, and at the end the stored s_T rather than anything from the next episode
      EXPECT_EQ(batch.s_next(0, col), last ? 100.0f * e + 50.0f : 100.0f * e + j + 1);
      EXPECT_EQ(batch.s_next(1, col), last ? 7.0f : -(100.0f * e + j + 1));
      EXPECT_EQ(batch.terminal(col), last && e == 1 ? 1.0f : 0.0f);
      EXPECT_EQ(batch.truncated(col), last && e == 2 ? 1.0f : 0.0f);
      terminal_seen += batch.terminal(col) != 0.0f;
      truncated_seen += batch.truncated(col) != 0.0f;
    }
  }
  EXPECT_GT(terminal_seen, 0);
  EXPECT_GT(truncated_seen, 0);
}

TEST(ReplayBuffer, MasksStepsAfterTheEpisodeEnd) {
  ReplayBuffer replay(S, A, Z);
  replay.add(makeEpisode(0, 3, EpisodeEnd::kTerminal, 1));
  replay.add(makeEpisode(1, 9, EpisodeEnd::kTruncated, 1));
  Rng rng(5);
  ReplayBatch batch;
  const int N = 4;
  std::map<int, int> lengths;
  for (int i = 0; i < 30; ++i) {
    replay.sample(8, N, 0, rng, batch);
    for (int b = 0; b < 8; ++b) {
      const int T = batch.episode_id(b) == 0 ? 3 : 9;
      const int j0 = batch.step(b * N);
      ASSERT_GE(j0, 0);
      EXPECT_EQ(batch.length(b), std::min(N, T - j0));
      ++lengths[batch.length(b)];
      for (int k = 0; k < N; ++k) {
        const int col = b * N + k;
        const bool valid = k < batch.length(b);
        EXPECT_EQ(batch.valid(col), valid ? 1.0f : 0.0f);
        EXPECT_EQ(batch.step(col), valid ? j0 + k : -1);
        EXPECT_EQ(batch.task(col), 1);  // padding keeps an in-range task id
        if (!valid) {
          EXPECT_EQ(batch.r(col), 0.0f);
          EXPECT_EQ(batch.terminal(col) + batch.truncated(col), 0.0f);
          EXPECT_TRUE(batch.s.col(col).isZero());
          EXPECT_EQ(batch.z(0, col), static_cast<float>(batch.episode_id(b)));
        }
      }
    }
  }
  EXPECT_GE(lengths.size(), 3u);  // full and shortened sequences both occur
}

TEST(ReplayBuffer, RejectsMisshapenEpisodesAndDropsNonFiniteOnes) {
  ReplayBuffer replay(S, A, Z);
  Episode wrong = makeEpisode(0, 3, EpisodeEnd::kTerminal);
  wrong.actions.resize(A, 2);
  EXPECT_THROW(replay.add(std::move(wrong)), std::invalid_argument);
  Episode nan = makeEpisode(0, 3, EpisodeEnd::kTerminal);
  nan.observations(1, 1) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(replay.add(std::move(nan)));
  EXPECT_EQ(replay.rejected_episodes(), 1);
  EXPECT_EQ(replay.size(), 0);
  Rng rng(6);
  ReplayBatch batch;
  EXPECT_THROW(replay.sample(1, 1, 0, rng, batch), std::runtime_error);
  EXPECT_TRUE(replay.add(makeEpisode(0, 3, EpisodeEnd::kTerminal)));
  EXPECT_THROW(replay.sample(0, 1, 0, rng, batch), std::invalid_argument);
  replay.clear();
  EXPECT_EQ(replay.size(), 0);
  EXPECT_EQ(replay.episodes(), 0);
}

std::string saved(const ReplayBuffer& replay) {
  std::ostringstream os(std::ios::binary);
  replay.save(os);
  return os.str();
}

void fill(ReplayBuffer& replay) {
  replay.add(makeEpisode(0, 4, EpisodeEnd::kTruncated, 0));
  replay.add(makeEpisode(1, 5, EpisodeEnd::kTerminal, 1));
  Episode per_step = makeEpisode(2, 3, EpisodeEnd::kTruncated, 2);
  per_step.z = Eigen::MatrixXf::Random(Z, 3);
  per_step.log_b_z = Eigen::VectorXf::Random(3);
  replay.add(std::move(per_step));
  replay.add(makeEpisode(3, 6, EpisodeEnd::kTerminal, 0));  // evicts episode 0
}

TEST(ReplayBuffer, SaveAndLoadRoundTripByteExactly) {
  ReplayBuffer replay(S, A, Z, 16);
  fill(replay);
  ASSERT_EQ(replay.evicted_episodes(), 1);
  const std::string bytes = saved(replay);
  ReplayBuffer restored(S, A, Z, 16);
  std::istringstream is(bytes, std::ios::binary);
  restored.load(is);
  EXPECT_EQ(restored.size(), replay.size());
  EXPECT_EQ(restored.episodes(), replay.episodes());
  EXPECT_EQ(saved(restored), bytes);
  // the restored buffer samples what the original would have
  Rng rng_a(9), rng_b(9);
  ReplayBatch a, b;
  replay.sample(6, 4, 2, rng_a, a);
  restored.sample(6, 4, 2, rng_b, b);
  EXPECT_EQ(a.s_history, b.s_history);
  EXPECT_EQ(a.z, b.z);
  EXPECT_EQ(a.episode_id, b.episode_id);
  EXPECT_EQ(a.s_next, b.s_next);
  // ids continue after a restore
  replay.add(makeEpisode(4, 1, EpisodeEnd::kTerminal));
  restored.add(makeEpisode(4, 1, EpisodeEnd::kTerminal));
  EXPECT_EQ(saved(restored), saved(replay));
}

TEST(ReplayBuffer, LoadThrowsOnAShortReadAndKeepsItsContent) {
  ReplayBuffer replay(S, A, Z, 16);
  fill(replay);
  const std::string bytes = saved(replay);
  ReplayBuffer target(S, A, Z, 16);
  target.add(makeEpisode(7, 2, EpisodeEnd::kTerminal));
  const std::string before = saved(target);
  for (std::size_t cut = 0; cut < bytes.size(); cut += 7) {
    std::istringstream is(bytes.substr(0, cut), std::ios::binary);
    EXPECT_THROW(target.load(is), std::runtime_error) << "cut at " << cut << " of " << bytes.size();
  }
  {
    std::istringstream is(bytes.substr(0, bytes.size() - 1), std::ios::binary);
    EXPECT_THROW(target.load(is), std::runtime_error);
  }
  {
    std::string bad_magic = bytes;
    bad_magic[0] = 'X';
    std::istringstream is(bad_magic, std::ios::binary);
    EXPECT_THROW(target.load(is), std::runtime_error);
  }
  EXPECT_EQ(saved(target), before);
  ReplayBuffer other_sizes(S + 1, A, Z, 16);
  std::istringstream is(bytes, std::ios::binary);
  EXPECT_THROW(other_sizes.load(is), std::runtime_error);
}

TEST(ReplayBuffer, SampleReusesTheBatchStorageAfterTheFirstCall) {
  ReplayBuffer replay(S, A, Z);
  fill(replay);
  Rng rng(10);
  ReplayBatch batch;
  replay.sample(32, 8, 3, rng, batch);
  const float* s = batch.s.data();
  const float* history = batch.s_history.data();
#ifdef SKILLSPACE_COUNT_MALLOC
  const long before = g_malloc_calls.load();
#endif
  for (int i = 0; i < 10; ++i) replay.sample(32, 8, 3, rng, batch);
#ifdef SKILLSPACE_COUNT_MALLOC
  EXPECT_EQ(g_malloc_calls.load() - before, 0) << "sample() allocated";
#endif
  EXPECT_EQ(batch.s.data(), s);
  EXPECT_EQ(batch.s_history.data(), history);
}

TEST(ReplayConfig, BadCapacityNamesTheKey) {
  ReplayConfig config;
  EXPECT_NO_THROW(config.validate());
  config.capacity = 0;
  try {
    config.validate();
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("replay.capacity must be in"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace skillspace::agent

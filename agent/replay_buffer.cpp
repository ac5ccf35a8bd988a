// Episode replay (paper section 3.3, A.2; docs/DESIGN.md "Replay"): storage, uniform sequence sampling, checkpoints.
#include "agent/replay_buffer.h"
#include "agent/config_check.h"

#include <algorithm>
#include <cstring>
#include <istream>
#include <limits>
#include <ostream>
#include <sstream>
#include <utility>

namespace skillspace::agent {

std::int64_t uniformIndex(Rng& rng, std::int64_t n) {
  const std::uint64_t range = static_cast<std::uint64_t>(n);
  const std::uint64_t limit = std::numeric_limits<std::uint64_t>::max() -
                              std::numeric_limits<std::uint64_t>::max() % range;
  std::uint64_t x;
  do {
    x = rng();
  } while (x >= limit);
  return static_cast<std::int64_t>(x % range);
}

double uniformUnit(Rng& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

namespace {

void requireShape(const char* name, Eigen::Index rows, Eigen::Index cols, Eigen::Index want_rows,
                  Eigen::Index want_cols) {
  if (rows != want_rows || cols != want_cols) {
    std::ostringstream msg;
    msg << "ReplayBuffer::add: " << name << " is " << rows << " x " << cols << ", expected " << want_rows
        << " x " << want_cols;
    throw std::invalid_argument(msg.str());
  }
}

// --- binary I/O in host byte order ---
constexpr char kMagic[8] = {'S', 'S', 'R', 'E', 'P', 'L', 'A', 'Y'};
constexpr std::uint32_t kVersion = 1;

template <class T>
void put(std::ostream& os, const T& value) {
  os.write(reinterpret_cast<const char*>(&value), sizeof(T));
}
void putFloats(std::ostream& os, const float* data, Eigen::Index count) {
  os.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(count * sizeof(float)));
}

void readBytes(std::istream& is, char* data, std::size_t bytes, const char* what) {
  is.read(data, static_cast<std::streamsize>(bytes));
  if (static_cast<std::size_t>(is.gcount()) != bytes || !is) {
    throw std::runtime_error(std::string("ReplayBuffer::load: unexpected end of stream while reading ") + what);
  }
}
template <class T>
T get(std::istream& is, const char* what) {
  T value;
  readBytes(is, reinterpret_cast<char*>(&value), sizeof(T), what);
  return value;
}
void getFloats(std::istream& is, float* data, Eigen::Index count, const char* what) {
  readBytes(is, reinterpret_cast<char*>(data), static_cast<std::size_t>(count) * sizeof(float), what);
}

[[noreturn]] void badCheckpoint(const std::string& what) {
  throw std::runtime_error("ReplayBuffer::load: " + what);
}

}  // namespace

void ReplayConfig::validate() const {
  checkConfigRanges(*this, "replay");
}

ReplayBuffer::ReplayBuffer(int observation_size, int action_size, int z_size, int capacity)
    : observation_size_(observation_size), action_size_(action_size), z_size_(z_size), capacity_(capacity) {
  if (observation_size < 1 || action_size < 1 || z_size < 0 || capacity < 1) {
    std::ostringstream msg;
    msg << "ReplayBuffer: sizes must be positive (z may be 0), got observation " << observation_size
        << ", action " << action_size << ", z " << z_size << ", capacity " << capacity;
    throw std::invalid_argument(msg.str());
  }
}

bool ReplayBuffer::add(Episode&& episode) {
  const int T = episode.length();
  if (T < 1) throw std::invalid_argument("ReplayBuffer::add: an episode needs at least one step");
  if (T > capacity_) {
    std::ostringstream msg;
    msg << "ReplayBuffer::add: an episode of " << T << " steps does not fit a capacity of " << capacity_
        << " transitions (raise replay.capacity)";
    throw std::invalid_argument(msg.str());
  }
  if (episode.task < 0) throw std::invalid_argument("ReplayBuffer::add: negative task id");
  requireShape("observations", episode.observations.rows(), episode.observations.cols(), observation_size_, T);
  requireShape("actions", episode.actions.rows(), episode.actions.cols(), action_size_, T);
  requireShape("rewards", episode.rewards.rows(), episode.rewards.cols(), T, 1);
  requireShape("log_b_u", episode.log_b_u.rows(), episode.log_b_u.cols(), T, 1);
  const Eigen::Index z_cols = episode.z.cols() == 1 ? 1 : T;
  requireShape("z", episode.z.rows(), episode.z.cols(), z_size_, z_cols);
  requireShape("log_b_z", episode.log_b_z.rows(), episode.log_b_z.cols(), z_cols, 1);
  requireShape("final_observation", episode.final_observation.rows(), episode.final_observation.cols(),
               observation_size_, 1);
  if (episode.end != EpisodeEnd::kTerminal && episode.end != EpisodeEnd::kTruncated) {
    throw std::invalid_argument("ReplayBuffer::add: end is neither terminal nor truncated");
  }

  std::lock_guard<std::mutex> lock(mutex_);
  const bool finite = episode.observations.allFinite() && episode.actions.allFinite() &&
                      episode.rewards.allFinite() && episode.log_b_u.allFinite() && episode.z.allFinite() &&
                      episode.log_b_z.allFinite() && episode.final_observation.allFinite();
  if (!finite) {
    ++rejected_;
    return false;
  }
  Stored stored;
  stored.episode = std::move(episode);
  stored.id = next_id_++;
  stored.first = next_first_;
  next_first_ += T;
  addLocked(std::move(stored));
  return true;
}

void ReplayBuffer::addLocked(Stored&& stored) {
  const int T = stored.episode.length();
  while (size_ + T > capacity_) {
    size_ -= episodes_.front().episode.length();
    episodes_.pop_front();
    ++evicted_;
  }
  size_ += T;
  episodes_.push_back(std::move(stored));
}

std::int64_t ReplayBuffer::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return size_;
}
std::int64_t ReplayBuffer::episodes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<std::int64_t>(episodes_.size());
}
std::int64_t ReplayBuffer::rejected_episodes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return rejected_;
}
std::int64_t ReplayBuffer::evicted_episodes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return evicted_;
}

void ReplayBuffer::clear() {
  std::lock_guard<std::mutex> lock(mutex_);
  episodes_.clear();
  size_ = 0;
  next_id_ = 0;
  next_first_ = 0;
  rejected_ = 0;
  evicted_ = 0;
}

void ReplayBuffer::sample(int batch_size, int sequence_length, int history, Rng& rng, ReplayBatch& out,
                          std::int64_t recent) const {
  if (batch_size < 1 || sequence_length < 1 || history < 0 || recent < 0) {
    std::ostringstream msg;
    msg << "ReplayBuffer::sample: need B >= 1, N >= 1, H >= 0, recent >= 0, got B = " << batch_size << ", N = "
        << sequence_length << ", H = " << history << ", recent = " << recent;
    throw std::invalid_argument(msg.str());
  }
  const int S = observation_size_;
  const int N = sequence_length;
  const int H = history;
  const Eigen::Index BN = static_cast<Eigen::Index>(batch_size) * N;

  // Eigen's resize() keeps the storage when the size is unchanged: no allocation after the first call.
  out.batch_size = batch_size;
  out.sequence_length = N;
  out.history = H;
  out.s.resize(S, BN);
  out.s_next.resize(S, BN);
  out.u.resize(action_size_, BN);
  out.z.resize(z_size_, BN);
  out.s_history.resize(static_cast<Eigen::Index>(S) * (H + 1), BN);
  out.r.resize(BN);
  out.log_b_u.resize(BN);
  out.log_b_z.resize(BN);
  out.valid.resize(BN);
  out.terminal.resize(BN);
  out.truncated.resize(BN);
  out.task.resize(BN);
  out.relabelled.setZero(BN);
  out.step.resize(BN);
  out.length.resize(batch_size);
  out.episode_id.resize(batch_size);

  std::lock_guard<std::mutex> lock(mutex_);
  if (size_ == 0) throw std::runtime_error("ReplayBuffer::sample: the buffer is empty");
  // The starts are drawn from the running indices [base, base + span): all stored transitions, or the last `recent`.
  const std::int64_t span = recent > 0 ? std::min(recent, size_) : size_;
  const std::int64_t base = episodes_.front().first + (size_ - span);

  for (int b = 0; b < batch_size; ++b) {
    // The start: a transition uniform over the span; find its episode by the running index.
    const std::int64_t global = base + uniformIndex(rng, span);
    auto it = std::upper_bound(episodes_.begin(), episodes_.end(), global,
                               [](std::int64_t g, const Stored& e) { return g < e.first; });
    --it;
    const Stored& stored = *it;
    const Episode& ep = stored.episode;
    const int T = ep.length();
    const int j0 = static_cast<int>(global - stored.first);
    const int len = std::min(N, T - j0);
    out.length(b) = len;
    out.episode_id(b) = stored.id;

    for (int k = 0; k < N; ++k) {
      const Eigen::Index col = static_cast<Eigen::Index>(b) * N + k;
      out.task(col) = ep.task;
      if (k >= len) {
        // padding: zeros, the sequence's task and last z
        const int z_last = ep.z.cols() == 1 ? 0 : j0 + len - 1;
        out.s.col(col).setZero();
        out.s_next.col(col).setZero();
        out.u.col(col).setZero();
        out.z.col(col) = ep.z.col(z_last);
        out.s_history.col(col).setZero();
        out.r(col) = 0.0f;
        out.log_b_u(col) = 0.0f;
        out.log_b_z(col) = 0.0f;
        out.valid(col) = 0.0f;
        out.terminal(col) = 0.0f;
        out.truncated(col) = 0.0f;
        out.step(col) = -1;
        continue;
      }
      const int j = j0 + k;
      const int zj = ep.z.cols() == 1 ? 0 : j;
      const bool last = j == T - 1;
      out.s.col(col) = ep.observations.col(j);
      if (last) {
        out.s_next.col(col) = ep.final_observation;
      } else {
        out.s_next.col(col) = ep.observations.col(j + 1);
      }
      out.u.col(col) = ep.actions.col(j);
      out.z.col(col) = ep.z.col(zj);
      out.r(col) = ep.rewards(j);
      out.log_b_u(col) = ep.log_b_u(j);
      out.log_b_z(col) = ep.log_b_z(zj);
      out.valid(col) = 1.0f;
      out.terminal(col) = last && ep.end == EpisodeEnd::kTerminal ? 1.0f : 0.0f;
      out.truncated(col) = last && ep.end == EpisodeEnd::kTruncated ? 1.0f : 0.0f;
      out.step(col) = j;

      // s^H = [s_{j-H}, ..., s_j]: the segment starts at the episode start or at the last z switch
      // (docs/DESIGN.md "z schedule"); earlier slots repeat the segment's first observation.
      int seg = j;
      if (ep.z.cols() == 1) {
        seg = std::max(0, j - H);
      } else {
        while (seg > 0 && seg > j - H && ep.z.col(seg - 1) == ep.z.col(j)) --seg;
      }
      for (int h = 0; h <= H; ++h) {
        const int src = std::max(seg, j - H + h);
        out.s_history.block(static_cast<Eigen::Index>(h) * S, col, S, 1) = ep.observations.col(src);
      }
    }
  }
}

void ReplayBuffer::save(std::ostream& os) const {
  std::lock_guard<std::mutex> lock(mutex_);
  os.write(kMagic, sizeof(kMagic));
  put(os, kVersion);
  put<std::int32_t>(os, observation_size_);
  put<std::int32_t>(os, action_size_);
  put<std::int32_t>(os, z_size_);
  put<std::int32_t>(os, capacity_);
  put<std::int64_t>(os, next_id_);
  put<std::int64_t>(os, next_first_);
  put<std::int64_t>(os, rejected_);
  put<std::int64_t>(os, evicted_);
  put<std::int64_t>(os, static_cast<std::int64_t>(episodes_.size()));
  for (const Stored& stored : episodes_) {
    const Episode& ep = stored.episode;
    put<std::int64_t>(os, stored.id);
    put<std::int64_t>(os, stored.first);
    put<std::int32_t>(os, ep.task);
    put<std::int32_t>(os, ep.length());
    put<std::int32_t>(os, static_cast<std::int32_t>(ep.z.cols()));
    put<std::uint8_t>(os, static_cast<std::uint8_t>(ep.end));
    putFloats(os, ep.observations.data(), ep.observations.size());
    putFloats(os, ep.actions.data(), ep.actions.size());
    putFloats(os, ep.rewards.data(), ep.rewards.size());
    putFloats(os, ep.log_b_u.data(), ep.log_b_u.size());
    putFloats(os, ep.z.data(), ep.z.size());
    putFloats(os, ep.log_b_z.data(), ep.log_b_z.size());
    putFloats(os, ep.final_observation.data(), ep.final_observation.size());
  }
  if (!os) throw std::runtime_error("ReplayBuffer::save: write failed");
}

void ReplayBuffer::load(std::istream& is) {
  char magic[sizeof(kMagic)];
  readBytes(is, magic, sizeof(magic), "the header");
  if (std::memcmp(magic, kMagic, sizeof(kMagic)) != 0) badCheckpoint("not a replay buffer stream (bad magic)");
  const auto version = get<std::uint32_t>(is, "the header");
  if (version != kVersion) badCheckpoint("unsupported version " + std::to_string(version));
  const auto S = get<std::int32_t>(is, "the header");
  const auto A = get<std::int32_t>(is, "the header");
  const auto Z = get<std::int32_t>(is, "the header");
  const auto saved_capacity = get<std::int32_t>(is, "the header");
  if (S != observation_size_ || A != action_size_ || Z != z_size_) {
    std::ostringstream msg;
    msg << "sizes (observation " << S << ", action " << A << ", z " << Z << ") differ from this buffer's ("
        << observation_size_ << ", " << action_size_ << ", " << z_size_ << ")";
    badCheckpoint(msg.str());
  }
  if (saved_capacity < 1) badCheckpoint("bad capacity " + std::to_string(saved_capacity));
  const auto next_id = get<std::int64_t>(is, "the header");
  const auto next_first = get<std::int64_t>(is, "the header");
  const auto rejected = get<std::int64_t>(is, "the header");
  const auto evicted = get<std::int64_t>(is, "the header");
  const auto count = get<std::int64_t>(is, "the header");
  if (count < 0 || count > saved_capacity) badCheckpoint("bad episode count " + std::to_string(count));

  std::deque<Stored> loaded;
  std::int64_t loaded_size = 0;
  for (std::int64_t e = 0; e < count; ++e) {
    Stored stored;
    stored.id = get<std::int64_t>(is, "an episode header");
    stored.first = get<std::int64_t>(is, "an episode header");
    Episode& ep = stored.episode;
    ep.task = get<std::int32_t>(is, "an episode header");
    const auto T = get<std::int32_t>(is, "an episode header");
    const auto z_cols = get<std::int32_t>(is, "an episode header");
    const auto end = get<std::uint8_t>(is, "an episode header");
    if (T < 1 || loaded_size + T > saved_capacity || ep.task < 0 || (z_cols != 1 && z_cols != T) || end > 1 ||
        (!loaded.empty() && stored.first != loaded.back().first + loaded.back().episode.length())) {
      badCheckpoint("corrupt header of episode " + std::to_string(e));
    }
    ep.end = static_cast<EpisodeEnd>(end);
    ep.observations.resize(S, T);
    ep.actions.resize(A, T);
    ep.rewards.resize(T);
    ep.log_b_u.resize(T);
    ep.z.resize(Z, z_cols);
    ep.log_b_z.resize(z_cols);
    ep.final_observation.resize(S);
    getFloats(is, ep.observations.data(), ep.observations.size(), "observations");
    getFloats(is, ep.actions.data(), ep.actions.size(), "actions");
    getFloats(is, ep.rewards.data(), ep.rewards.size(), "rewards");
    getFloats(is, ep.log_b_u.data(), ep.log_b_u.size(), "log_b_u");
    getFloats(is, ep.z.data(), ep.z.size(), "z");
    getFloats(is, ep.log_b_z.data(), ep.log_b_z.size(), "log_b_z");
    getFloats(is, ep.final_observation.data(), ep.final_observation.size(), "the final observation");
    loaded_size += T;
    loaded.push_back(std::move(stored));
  }

  std::lock_guard<std::mutex> lock(mutex_);
  episodes_.clear();
  size_ = 0;
  next_id_ = next_id;
  next_first_ = next_first;
  rejected_ = rejected;
  evicted_ = evicted;
  for (Stored& stored : loaded) addLocked(std::move(stored));  // evicts if this capacity is smaller
}

}  // namespace skillspace::agent

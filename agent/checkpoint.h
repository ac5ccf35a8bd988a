// Binary checkpoints (docs/DESIGN.md "Transfer": the pre-trained checkpoint a transfer
// run loads). A checkpoint is a set of named sections, each a typed byte blob; the learner decides what goes
// in (weights, target network, Adam state, RNG states, counters, optionally the replay via
// ReplayBuffer::save). This file only knows how to store, check and refuse.
//
// File layout (every integer little-endian, floats as their IEEE-754 bit patterns, so bit-exact):
//   magic "SKSPCKPT" (8 bytes) | format version u32 | section count u32 | payload length u64
//   payload: per section  name length u32 | name | blob length u64 | blob
//   CRC-32 (IEEE 802.3, as zlib's crc32) u32 over everything before it
// A blob starts with a one-byte type tag (bytes, int64, string, rng, float/double matrix); a matrix blob
// then holds rows, cols (i64) and the entries column-major, so its shape can be checked without decoding.
//
// Writing is atomic: the whole file is built in memory, written to a unique hidden temporary in the same
// directory (reports::PendingFile, ".skillspace-XXXXXXXX.tmp"; a user's own "<path>.tmp" is never touched),
// flushed, fsync'ed, renamed over <path>, and the directory is fsync'ed. A crash before the rename leaves
// the previous checkpoint as it was (the stale temporary is ignored by read()). A failed write removes its
// temporary file and never touches <path>. Reading never modifies anything on disk.
//
// Usage:
//   Checkpoint ck;
//   ck.putVector("policy/params", policy.params(), /*require_finite=*/true);   // weights: never non-finite
//   ck.putInt("learner/updates", updates);
//   ck.putRng("learner/rng", rng);
//   ck.write(run_dir + "/checkpoint.bin");
//   ...
//   Checkpoint in = Checkpoint::read(path);                  // throws CheckpointError if corrupt
//   in.requireInt("meta/observation_size", 5, "observation size");
//   in.requireShape("policy/params", n_params, 1, "policy parameter count");
//   auto params = in.getVector<float>("policy/params");
//   in.getRng("learner/rng", rng);
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace skillspace::agent {

// Every refusal: the message names the file (or "<memory>") and what is wrong.
class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// CRC-32 (polynomial 0xEDB88320, reflected; equals zlib's crc32(0, data, size)). `crc` chains calls.
std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc = 0);

class Checkpoint {
 public:
  static constexpr std::uint32_t kFormatVersion = 1;  // the only version read() accepts

  // --- sections ---
  bool has(const std::string& name) const { return sections_.count(name) != 0; }
  std::vector<std::string> sectionNames() const;  // sorted
  void erase(const std::string& name) { sections_.erase(name); }

  // Raw bytes, e.g. ReplayBuffer::save into a std::ostringstream. Putting a name again replaces it.
  // Names must be 1..4096 bytes; put* throw CheckpointError otherwise.
  void putBytes(const std::string& name, const std::string& bytes);
  void putInt(const std::string& name, std::int64_t value);
  void putString(const std::string& name, const std::string& value);
  // The engine's full state (operator<<); getRng restores it exactly, so the streams continue identically.
  void putRng(const std::string& name, const std::mt19937_64& rng);
  // Float or double, bit-exact. With require_finite, a NaN or Inf entry throws CheckpointError naming the
  // section and the first bad index, and nothing is stored.
  void putVector(const std::string& name, const Eigen::Ref<const Eigen::VectorXf>& v, bool require_finite = false);
  void putVector(const std::string& name, const Eigen::Ref<const Eigen::VectorXd>& v, bool require_finite = false);
  void putMatrix(const std::string& name, const Eigen::Ref<const Eigen::MatrixXf>& m, bool require_finite = false);
  void putMatrix(const std::string& name, const Eigen::Ref<const Eigen::MatrixXd>& m, bool require_finite = false);

  // Getters throw CheckpointError for a missing section ("missing section 'x'"), a section of another type
  // (e.g. asking float of a double matrix: no silent conversion) or a malformed blob.
  const std::string& getBytes(const std::string& name) const;
  std::int64_t getInt(const std::string& name) const;
  std::string getString(const std::string& name) const;
  void getRng(const std::string& name, std::mt19937_64& rng) const;
  template <typename Scalar>  // float or double
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1> getVector(const std::string& name) const;  // needs cols == 1
  template <typename Scalar>
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> getMatrix(const std::string& name) const;

  // --- shape checks for a consumer (a transfer run loading a pre-trained checkpoint) ---
  // Throws CheckpointError unless the matrix/vector section is rows x cols:
  //   "checkpoint 'f': policy layer 0 weights is 100 x 6 in the checkpoint, expected 100 x 5 (obs 4 + z 1)"
  // where `what` is "policy layer 0 weights" and `detail` the optional explanation of the expectation.
  void requireShape(const std::string& name, Eigen::Index rows, Eigen::Index cols, const std::string& what,
                    const std::string& detail = "") const;
  // The same for an int64 section used as metadata (e.g. "meta/observation_size"):
  //   "checkpoint 'f': policy input size is 6 in the checkpoint, expected 5 (observation 4 + z 1)"
  void requireInt(const std::string& name, std::int64_t expected, const std::string& what,
                  const std::string& detail = "") const;

  // --- files ---
  // The complete file image (header, sections, CRC).
  std::string serialize() const;
  // Parses a file image; `source` names it in error messages. Refuses a wrong magic, an unsupported
  // version (saying which was found and which is supported), a truncated or over-long image, a checksum
  // mismatch, or a malformed section table.
  static Checkpoint parse(const std::string& image, const std::string& source = "<memory>");
  // Atomic write, see the file comment. Throws CheckpointError (naming the path and errno text) on failure.
  void write(const std::string& path) const;
  static Checkpoint read(const std::string& path);

  // Where this checkpoint was read from ("<memory>" if built in memory): used in error messages.
  const std::string& source() const { return source_; }

 private:
  struct Section {
    std::uint8_t type = 0;
    std::string blob;  // without the type tag
  };
  const Section& find(const std::string& name, std::uint8_t type, const char* type_name) const;
  void put(const std::string& name, std::uint8_t type, std::string blob);
  template <typename Scalar>
  void putDense(const std::string& name, const Scalar* data, Eigen::Index rows, Eigen::Index cols,
                bool require_finite);
  void denseShape(const std::string& name, Eigen::Index& rows, Eigen::Index& cols) const;
  [[noreturn]] void fail(const std::string& what) const;

  std::map<std::string, Section> sections_;
  std::string source_ = "<memory>";
};

}  // namespace skillspace::agent

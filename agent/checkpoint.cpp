// Binary checkpoints: sections, CRC-32, atomic write, refusal of truncated or corrupt files.
#include "agent/checkpoint.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>

#include "reports/atomic_file.h"

namespace skillspace::agent {
namespace {

constexpr char kMagic[8] = {'S', 'K', 'S', 'P', 'C', 'K', 'P', 'T'};
constexpr std::size_t kHeaderSize = 8 + 4 + 4 + 8;  // magic, version, section count, payload length
constexpr std::size_t kCrcSize = 4;
constexpr std::size_t kMaxNameSize = 4096;

enum Type : std::uint8_t { kBytes = 0, kInt64 = 1, kString = 2, kRng = 3, kFloat = 4, kDouble = 5 };

const char* typeName(std::uint8_t type) {
  switch (type) {
    case kBytes: return "bytes";
    case kInt64: return "int64";
    case kString: return "string";
    case kRng: return "rng";
    case kFloat: return "float matrix";
    case kDouble: return "double matrix";
    default: return "unknown type";
  }
}

template <typename Scalar>
constexpr std::uint8_t denseType() {
  return sizeof(Scalar) == 4 ? kFloat : kDouble;
}

// --- little-endian encoding ---
template <typename U>
void putLE(std::string& out, U value) {
  for (std::size_t i = 0; i < sizeof(U); ++i) out.push_back(static_cast<char>((value >> (8 * i)) & 0xFF));
}

template <typename U>
U getLE(const char* p) {
  U value = 0;
  for (std::size_t i = 0; i < sizeof(U); ++i)
    value |= static_cast<U>(static_cast<unsigned char>(p[i])) << (8 * i);
  return value;
}

template <typename Scalar>
using Bits = std::conditional_t<sizeof(Scalar) == 4, std::uint32_t, std::uint64_t>;

std::string inQuotes(const std::string& s) { return "'" + s + "'"; }

std::string errnoText() { return std::strerror(errno); }

}  // namespace

std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc) {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t n = 0; n < 256; ++n) {
      std::uint32_t c = n;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[n] = c;
    }
    return t;
  }();
  const auto* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  for (std::size_t i = 0; i < size; ++i) crc = table[(crc ^ p[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

void Checkpoint::fail(const std::string& what) const {
  throw CheckpointError("checkpoint " + inQuotes(source_) + ": " + what);
}

std::vector<std::string> Checkpoint::sectionNames() const {
  std::vector<std::string> names;
  for (const auto& [name, section] : sections_) names.push_back(name);
  return names;
}

void Checkpoint::put(const std::string& name, std::uint8_t type, std::string blob) {
  if (name.empty() || name.size() > kMaxNameSize)
    fail("section name must be 1.." + std::to_string(kMaxNameSize) + " bytes, got " +
         std::to_string(name.size()));
  sections_[name] = Section{type, std::move(blob)};
}

const Checkpoint::Section& Checkpoint::find(const std::string& name, std::uint8_t type,
                                            const char* type_name) const {
  auto it = sections_.find(name);
  if (it == sections_.end()) fail("missing section " + inQuotes(name));
  if (it->second.type != type)
    fail("section " + inQuotes(name) + " holds " + typeName(it->second.type) + ", asked for " + type_name);
  return it->second;
}

void Checkpoint::putBytes(const std::string& name, const std::string& bytes) { put(name, kBytes, bytes); }

void Checkpoint::putInt(const std::string& name, std::int64_t value) {
  std::string blob;
  putLE(blob, static_cast<std::uint64_t>(value));
  put(name, kInt64, std::move(blob));
}

void Checkpoint::putString(const std::string& name, const std::string& value) { put(name, kString, value); }

void Checkpoint::putRng(const std::string& name, const std::mt19937_64& rng) {
  std::ostringstream out;
  out << rng;
  put(name, kRng, out.str());
}

template <typename Scalar>
void Checkpoint::putDense(const std::string& name, const Scalar* data, Eigen::Index rows, Eigen::Index cols,
                          bool require_finite) {
  const Eigen::Index n = rows * cols;
  if (require_finite) {
    for (Eigen::Index i = 0; i < n; ++i)
      if (!std::isfinite(data[i]))
        fail("refusing to write non-finite value " + std::to_string(data[i]) + " at index " +
             std::to_string(i) + " of section " + inQuotes(name) + " (" + std::to_string(rows) + " x " +
             std::to_string(cols) + ")");
  }
  std::string blob;
  blob.reserve(16 + sizeof(Scalar) * static_cast<std::size_t>(n));
  putLE(blob, static_cast<std::uint64_t>(rows));
  putLE(blob, static_cast<std::uint64_t>(cols));
  for (Eigen::Index i = 0; i < n; ++i) {
    Bits<Scalar> bits;
    std::memcpy(&bits, &data[i], sizeof bits);
    putLE(blob, bits);
  }
  put(name, denseType<Scalar>(), std::move(blob));
}

// A Ref may have an outer stride: copy to a plain (contiguous, column-major) object first.
void Checkpoint::putVector(const std::string& name, const Eigen::Ref<const Eigen::VectorXf>& v,
                           bool require_finite) {
  const Eigen::VectorXf c = v;
  putDense(name, c.data(), c.rows(), 1, require_finite);
}
void Checkpoint::putVector(const std::string& name, const Eigen::Ref<const Eigen::VectorXd>& v,
                           bool require_finite) {
  const Eigen::VectorXd c = v;
  putDense(name, c.data(), c.rows(), 1, require_finite);
}
void Checkpoint::putMatrix(const std::string& name, const Eigen::Ref<const Eigen::MatrixXf>& m,
                           bool require_finite) {
  const Eigen::MatrixXf c = m;
  putDense(name, c.data(), c.rows(), c.cols(), require_finite);
}
void Checkpoint::putMatrix(const std::string& name, const Eigen::Ref<const Eigen::MatrixXd>& m,
                           bool require_finite) {
  const Eigen::MatrixXd c = m;
  putDense(name, c.data(), c.rows(), c.cols(), require_finite);
}

const std::string& Checkpoint::getBytes(const std::string& name) const { return find(name, kBytes, "bytes").blob; }

std::int64_t Checkpoint::getInt(const std::string& name) const {
  const std::string& blob = find(name, kInt64, "int64").blob;
  if (blob.size() != 8) fail("section " + inQuotes(name) + " is malformed (int64 of " + std::to_string(blob.size()) + " bytes)");
  return static_cast<std::int64_t>(getLE<std::uint64_t>(blob.data()));
}

std::string Checkpoint::getString(const std::string& name) const { return find(name, kString, "string").blob; }

void Checkpoint::getRng(const std::string& name, std::mt19937_64& rng) const {
  std::istringstream in(find(name, kRng, "rng").blob);
  std::mt19937_64 restored;
  in >> restored;
  if (!in) fail("section " + inQuotes(name) + " does not hold a valid std::mt19937_64 state");
  rng = restored;
}

void Checkpoint::denseShape(const std::string& name, Eigen::Index& rows, Eigen::Index& cols) const {
  auto it = sections_.find(name);
  if (it == sections_.end()) fail("missing section " + inQuotes(name));
  const Section& s = it->second;
  if (s.type != kFloat && s.type != kDouble)
    fail("section " + inQuotes(name) + " holds " + typeName(s.type) + ", asked for a matrix");
  if (s.blob.size() < 16) fail("section " + inQuotes(name) + " is malformed (no shape)");
  const std::uint64_t r = getLE<std::uint64_t>(s.blob.data());
  const std::uint64_t c = getLE<std::uint64_t>(s.blob.data() + 8);
  const std::uint64_t scalar = s.type == kFloat ? 4 : 8;
  const std::uint64_t limit = std::numeric_limits<std::uint32_t>::max();
  if (r > limit || c > limit || s.blob.size() != 16 + r * c * scalar)
    fail("section " + inQuotes(name) + " is malformed (" + std::to_string(r) + " x " + std::to_string(c) +
         " does not match its " + std::to_string(s.blob.size()) + " bytes)");
  rows = static_cast<Eigen::Index>(r);
  cols = static_cast<Eigen::Index>(c);
}

template <typename Scalar>
Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> Checkpoint::getMatrix(const std::string& name) const {
  const char* want = sizeof(Scalar) == 4 ? "float matrix" : "double matrix";
  const std::string& blob = find(name, denseType<Scalar>(), want).blob;
  Eigen::Index rows = 0, cols = 0;
  denseShape(name, rows, cols);
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> m(rows, cols);
  const char* p = blob.data() + 16;
  for (Eigen::Index i = 0; i < rows * cols; ++i, p += sizeof(Scalar)) {
    const Bits<Scalar> bits = getLE<Bits<Scalar>>(p);
    std::memcpy(m.data() + i, &bits, sizeof bits);
  }
  return m;
}

template <typename Scalar>
Eigen::Matrix<Scalar, Eigen::Dynamic, 1> Checkpoint::getVector(const std::string& name) const {
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> m = getMatrix<Scalar>(name);
  if (m.cols() != 1)
    fail("section " + inQuotes(name) + " is a " + std::to_string(m.rows()) + " x " + std::to_string(m.cols()) +
         " matrix, asked for a vector");
  return m.col(0);
}

template Eigen::MatrixXf Checkpoint::getMatrix<float>(const std::string&) const;
template Eigen::MatrixXd Checkpoint::getMatrix<double>(const std::string&) const;
template Eigen::VectorXf Checkpoint::getVector<float>(const std::string&) const;
template Eigen::VectorXd Checkpoint::getVector<double>(const std::string&) const;

void Checkpoint::requireShape(const std::string& name, Eigen::Index rows, Eigen::Index cols,
                              const std::string& what, const std::string& detail) const {
  Eigen::Index r = 0, c = 0;
  denseShape(name, r, c);
  if (r != rows || c != cols)
    fail(what + " is " + std::to_string(r) + " x " + std::to_string(c) + " in the checkpoint, expected " +
         std::to_string(rows) + " x " + std::to_string(cols) + (detail.empty() ? "" : " " + detail) +
         " (section " + inQuotes(name) + ")");
}

void Checkpoint::requireInt(const std::string& name, std::int64_t expected, const std::string& what,
                            const std::string& detail) const {
  const std::int64_t found = getInt(name);
  if (found != expected)
    fail(what + " is " + std::to_string(found) + " in the checkpoint, expected " + std::to_string(expected) +
         (detail.empty() ? "" : " " + detail) + " (section " + inQuotes(name) + ")");
}

// --- file image ---

std::string Checkpoint::serialize() const {
  std::string payload;
  for (const auto& [name, s] : sections_) {
    putLE(payload, static_cast<std::uint32_t>(name.size()));
    payload += name;
    putLE(payload, static_cast<std::uint64_t>(1 + s.blob.size()));
    payload.push_back(static_cast<char>(s.type));
    payload += s.blob;
  }
  std::string image(kMagic, sizeof kMagic);
  putLE(image, kFormatVersion);
  putLE(image, static_cast<std::uint32_t>(sections_.size()));
  putLE(image, static_cast<std::uint64_t>(payload.size()));
  image += payload;
  putLE(image, crc32(image.data(), image.size()));
  return image;
}

Checkpoint Checkpoint::parse(const std::string& image, const std::string& source) {
  Checkpoint ck;
  ck.source_ = source;
  const std::size_t size = image.size();
  if (size < sizeof kMagic || std::memcmp(image.data(), kMagic, sizeof kMagic) != 0)
    ck.fail(size < sizeof kMagic && std::memcmp(image.data(), kMagic, size) == 0
                ? "truncated: " + std::to_string(size) + " bytes, shorter than the header"
                : "not a skillspace checkpoint (wrong magic number)");
  if (size < kHeaderSize + kCrcSize)
    ck.fail("truncated: " + std::to_string(size) + " bytes, shorter than the header");
  const std::uint32_t version = getLE<std::uint32_t>(image.data() + 8);
  const std::uint32_t count = getLE<std::uint32_t>(image.data() + 12);
  const std::uint64_t payload_size = getLE<std::uint64_t>(image.data() + 16);
  const bool crc_ok = size >= kCrcSize && crc32(image.data(), size - kCrcSize) ==
                                              getLE<std::uint32_t>(image.data() + size - kCrcSize);
  if (version != kFormatVersion)
    ck.fail("format version " + std::to_string(version) + " found, this build supports version " +
            std::to_string(kFormatVersion) +
            (crc_ok ? "" : " (the checksum does not match either: the file may be corrupt)"));
  // A flipped byte in the length field also lands here; the message names both numbers.
  const std::uint64_t expected = payload_size > size ? std::numeric_limits<std::uint64_t>::max()
                                                     : kHeaderSize + payload_size + kCrcSize;
  if (expected > size)
    ck.fail("truncated: " + std::to_string(size) + " bytes, the header announces " +
            (payload_size > size ? "a payload of " + std::to_string(payload_size) : std::to_string(expected)));
  if (expected < size)
    ck.fail(std::to_string(size) + " bytes, " + std::to_string(size - expected) +
            " more than the header announces (corrupt)");
  if (!crc_ok) ck.fail("checksum mismatch: the file is corrupt");

  // The checksum holds, so what follows only fails for a file written by a broken writer.
  std::size_t pos = kHeaderSize;
  const std::size_t end = size - kCrcSize;
  for (std::uint32_t i = 0; i < count; ++i) {
    if (end - pos < 4) ck.fail("malformed section table at section " + std::to_string(i));
    const std::uint32_t name_size = getLE<std::uint32_t>(image.data() + pos);
    pos += 4;
    if (name_size == 0 || name_size > kMaxNameSize || end - pos < name_size + 8u)
      ck.fail("malformed section table at section " + std::to_string(i));
    std::string name = image.substr(pos, name_size);
    pos += name_size;
    const std::uint64_t blob_size = getLE<std::uint64_t>(image.data() + pos);
    pos += 8;
    if (blob_size < 1 || blob_size > end - pos) ck.fail("malformed section " + inQuotes(name));
    if (ck.sections_.count(name)) ck.fail("duplicate section " + inQuotes(name));
    Section s;
    s.type = static_cast<std::uint8_t>(image[pos]);
    s.blob = image.substr(pos + 1, blob_size - 1);
    pos += blob_size;
    ck.sections_.emplace(std::move(name), std::move(s));
  }
  if (pos != end) ck.fail("malformed section table (" + std::to_string(end - pos) + " bytes left over)");
  return ck;
}

void Checkpoint::write(const std::string& path) const {
  const std::string image = serialize();
  // A unique hidden temporary beside `path` (reports::PendingFile: O_EXCL, removed unless committed), so two
  // writers of one path never share it and a user's own "<path>.tmp" is never touched.
  std::unique_ptr<reports::PendingFile> pending;
  try {
    pending = std::make_unique<reports::PendingFile>(path);
  } catch (const std::exception& e) {
    throw CheckpointError("checkpoint " + inQuotes(path) + ": " + e.what() + " (the previous checkpoint, if any, is unchanged)");
  }
  const std::string tmp = pending->path().string();
  auto failWrite = [&](const std::string& what, int fd) {
    const std::string reason = errnoText();
    if (fd >= 0) ::close(fd);
    throw CheckpointError("checkpoint " + inQuotes(path) + ": " + what + " " + inQuotes(tmp) + " failed: " + reason +
                          " (the previous checkpoint, if any, is unchanged)");
  };
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_TRUNC | O_CLOEXEC);
  if (fd < 0) failWrite("opening", -1);
  std::size_t done = 0;
  while (done < image.size()) {
    const ssize_t n = ::write(fd, image.data() + done, image.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      failWrite("writing", fd);
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) failWrite("syncing", fd);
  if (::close(fd) != 0) failWrite("closing", -1);
  try {
    pending->commit();
  } catch (const std::exception& e) {
    throw CheckpointError("checkpoint " + inQuotes(path) + ": " + e.what() + " (the previous checkpoint, if any, is unchanged)");
  }
  // Make the rename itself durable; a failure here is not an error (the data is in place).
  const std::size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

Checkpoint Checkpoint::read(const std::string& path) {
  {  // only a regular file: a FIFO would block the reader, a device (/dev/zero) never end
    struct stat st {};
    if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode))
      throw CheckpointError("checkpoint " + inQuotes(path) + ": not a regular file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CheckpointError("checkpoint " + inQuotes(path) + ": cannot open: " + errnoText());
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw CheckpointError("checkpoint " + inQuotes(path) + ": read error");
  return parse(buffer.str(), path);
}

}  // namespace skillspace::agent

#include "reports/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <random>
#include <sstream>
#include <stdexcept>
#include <system_error>

namespace skillspace::reports {

// PendingFile names: kTempPrefix, kTempLetters letters or digits, kTempSuffix.
namespace {
constexpr char kTempPrefix[] = ".skillspace-";
constexpr char kTempSuffix[] = ".tmp";
constexpr int kTempLetters = 8;

bool isPendingFileName(const std::string& name) {
  const std::size_t pre = sizeof kTempPrefix - 1, suf = sizeof kTempSuffix - 1;
  if (name.size() != pre + kTempLetters + suf || name.compare(0, pre, kTempPrefix) != 0 ||
      name.compare(pre + kTempLetters, suf, kTempSuffix) != 0)
    return false;
  for (std::size_t i = pre; i < pre + kTempLetters; ++i) {
    const char c = name[i];
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9'))) return false;
  }
  return true;
}
}  // namespace

AtomicOfstream::AtomicOfstream(std::filesystem::path path, std::ios::openmode mode)
    : path_(std::move(path)), pending_(path_) {
  out_.open(pending_.path(), mode | std::ios::out | std::ios::trunc);
  if (!out_) throw std::runtime_error("cannot write " + pending_.path().string() + " (for " + path_.string() +
                                      "): check that the directory is writable");
}

AtomicOfstream::~AtomicOfstream() = default;  // out_ closes, then pending_ removes an uncommitted temporary

void AtomicOfstream::commit() {
  out_.flush();
  if (!out_) throw std::runtime_error("writing " + pending_.path().string() + " (for " + path_.string() + ") failed (disk full?)");
  out_.close();
  pending_.commit();
}

PendingFile::PendingFile(std::filesystem::path target) : target_(std::move(target)) {
  static const char kAlphabet[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
  thread_local std::mt19937_64 rng(std::random_device{}() ^ (std::uint64_t(::getpid()) << 32));
  std::uniform_int_distribution<int> letter(0, int(sizeof kAlphabet) - 2);
  const std::filesystem::path dir = target_.parent_path();
  for (int attempt = 0; attempt < 100; ++attempt) {
    std::string name = kTempPrefix;
    for (int i = 0; i < kTempLetters; ++i) name += kAlphabet[letter(rng)];
    tmp_ = dir / (name + kTempSuffix);
    const int fd = ::open(tmp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0) {
      ::close(fd);
      return;
    }
    if (errno != EEXIST)
      throw std::runtime_error("cannot create a file in " + (dir.empty() ? std::string(".") : dir.string()) + " (for " +
                               target_.string() + "): " + std::generic_category().message(errno));
  }
  throw std::runtime_error("cannot find an unused temporary name beside " + target_.string());
}

PendingFile::~PendingFile() {
  if (!committed_) {
    std::error_code ec;
    std::filesystem::remove(tmp_, ec);
  }
}

void PendingFile::commit() {
  std::error_code ec;
  std::filesystem::rename(tmp_, target_, ec);
  if (ec) throw std::runtime_error("cannot rename " + tmp_.string() + " to " + target_.string() + ": " + ec.message());
  committed_ = true;
}

std::vector<std::filesystem::path> removeLeftoverTemporaries(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> removed;
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return removed;
  for (std::filesystem::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::filesystem::path& p = it->path();
    // symlink_status: a link named like a temporary is not one of ours (and is left alone)
    if (!std::filesystem::is_regular_file(std::filesystem::symlink_status(p, ec)) ||
        !isPendingFileName(p.filename().string()))
      continue;
    if (std::filesystem::remove(p, ec)) removed.push_back(p);
  }
  return removed;
}

void writeFileAtomic(const std::filesystem::path& path, const std::string& content) {
  AtomicOfstream f(path, std::ios::binary);
  f.stream() << content;
  f.commit();
}

std::string readFile(const std::filesystem::path& path, std::uintmax_t max_bytes) {
  // O_NONBLOCK: opening a FIFO does not wait for a writer; fstat then refuses anything but a regular file.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    if (err == ENOENT) throw UnreadableFileError("cannot read " + path.string() + ": no such file");
    if (err == ENAMETOOLONG) throw UnreadableFileError("cannot read " + path.string() + ": the file name is too long");
    if (err == ENOTDIR) throw UnreadableFileError("cannot read " + path.string() + ": a component of the path is not a directory");
    if (err == EACCES) throw UnreadableFileError("cannot read " + path.string() + ": permission denied");
    if (err == ELOOP) throw UnreadableFileError("cannot read " + path.string() + ": too many levels of symbolic links");
    throw std::runtime_error("cannot read " + path.string() + ": " + std::generic_category().message(err));
  }
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw std::runtime_error("cannot read " + path.string() + ": " + std::generic_category().message(errno));
  if (S_ISDIR(st.st_mode)) throw UnreadableFileError("cannot read " + path.string() + ": it is a directory, not a file");
  if (!S_ISREG(st.st_mode))
    throw UnreadableFileError("cannot read " + path.string() + ": not a regular file (" +
                              (S_ISFIFO(st.st_mode) ? "a FIFO" : S_ISCHR(st.st_mode) || S_ISBLK(st.st_mode) ? "a device" : S_ISSOCK(st.st_mode) ? "a socket" : "a special file") +
                              "); pass a regular file");
  auto tooLarge = [&] {
    return UnreadableFileError("cannot read " + path.string() + ": it is larger than the limit of " +
                               std::to_string(max_bytes) + " bytes");
  };
  if (static_cast<std::uintmax_t>(st.st_size) > max_bytes) throw tooLarge();
  std::string text;
  text.reserve(static_cast<std::size_t>(st.st_size));
  char buf[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error("cannot read " + path.string() + ": " + std::generic_category().message(errno));
    }
    if (n == 0) break;
    text.append(buf, static_cast<std::size_t>(n));
    if (text.size() > max_bytes) throw tooLarge();  // a file that grows while it is read
  }
  return text;
}

}  // namespace skillspace::reports

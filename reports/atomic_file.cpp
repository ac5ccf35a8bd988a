#include "reports/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <random>
#include <sstream>
#include <stdexcept>
#include <system_error>

namespace skillspace::reports {

AtomicOfstream::AtomicOfstream(std::filesystem::path path, std::ios::openmode mode)
    : path_(std::move(path)), tmp_(path_.string() + ".tmp") {
  out_.open(tmp_, mode | std::ios::out | std::ios::trunc);
  if (!out_) throw std::runtime_error("cannot write " + tmp_.string() + ": check that the directory exists and is writable");
}

AtomicOfstream::~AtomicOfstream() {
  if (!committed_) {
    out_.close();
    std::error_code ec;
    std::filesystem::remove(tmp_, ec);
  }
}

void AtomicOfstream::commit() {
  out_.flush();
  if (!out_) throw std::runtime_error("writing " + tmp_.string() + " failed (disk full?)");
  out_.close();
  std::error_code ec;
  std::filesystem::rename(tmp_, path_, ec);
  if (ec) throw std::runtime_error("cannot rename " + tmp_.string() + " to " + path_.string() + ": " + ec.message());
  committed_ = true;
}

PendingFile::PendingFile(std::filesystem::path target) : target_(std::move(target)) {
  static const char kAlphabet[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
  thread_local std::mt19937_64 rng(std::random_device{}() ^ (std::uint64_t(::getpid()) << 32));
  std::uniform_int_distribution<int> letter(0, int(sizeof kAlphabet) - 2);
  const std::filesystem::path dir = target_.parent_path();
  for (int attempt = 0; attempt < 100; ++attempt) {
    std::string name = ".skillspace-";
    for (int i = 0; i < 8; ++i) name += kAlphabet[letter(rng)];
    tmp_ = dir / (name + ".tmp");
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

void writeFileAtomic(const std::filesystem::path& path, const std::string& content) {
  AtomicOfstream f(path, std::ios::binary);
  f.stream() << content;
  f.commit();
}

std::string readFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace skillspace::reports

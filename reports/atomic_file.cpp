#include "reports/atomic_file.h"

#include <cstdio>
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

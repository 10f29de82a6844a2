#include "parallax/base/out_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>

namespace parallax {

namespace {
constexpr std::size_t kFlushAt = 64 * 1024;
}  // namespace

OutFile::OutFile(std::filesystem::path path, Mode mode) : path_(std::move(path)), mode_(mode) {
  tmp_ = mode_ == Mode::kAtomic ? std::filesystem::path(path_.string() + ".tmp") : path_;
  fd_ = ::open(tmp_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd_ < 0) throw IoError(path_.string(), errno);
}

OutFile::~OutFile() {
  release();
}

void OutFile::release() noexcept {
  if (fd_ < 0) return;
  if (mode_ == Mode::kStreaming) {
    try {
      flush();
    } catch (const IoError&) {  // nowhere to report it from a destructor; commit() reports
    }
  }
  discard();
}

OutFile::OutFile(OutFile&& o) noexcept
    : path_(std::move(o.path_)), tmp_(std::move(o.tmp_)), mode_(o.mode_), fd_(o.fd_), buf_(std::move(o.buf_)) {
  o.fd_ = -1;
}

OutFile& OutFile::operator=(OutFile&& o) noexcept {
  if (this != &o) {
    release();
    path_ = std::move(o.path_);
    tmp_ = std::move(o.tmp_);
    mode_ = o.mode_;
    fd_ = o.fd_;
    buf_ = std::move(o.buf_);
    o.fd_ = -1;
  }
  return *this;
}

void OutFile::write(std::string_view text) {
  buf_.append(text);
  maybe_flush();
}

void OutFile::maybe_flush() {
  if (buf_.size() < kFlushAt || fd_ < 0) return;
  if (mode_ == Mode::kAtomic) {
    write_out(buf_.size());
    return;
  }
  // Streaming: whole rows only, so that a killed writer leaves no half row behind.
  const auto eol = buf_.rfind('\n');
  if (eol != std::string::npos) write_out(eol + 1);
}

void OutFile::write_out(std::size_t n) {
  if (fd_ < 0) throw IoError(path_.string(), EBADF);
  std::size_t done = 0;
  while (done < n) {
    const ssize_t w = ::write(fd_, buf_.data() + done, n - done);
    if (w < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      buf_.erase(0, done);
      throw IoError(path_.string(), err);
    }
    done += static_cast<std::size_t>(w);
  }
  buf_.erase(0, n);
}

void OutFile::flush() {
  if (!buf_.empty()) write_out(buf_.size());
}

void OutFile::commit() {
  if (fd_ < 0) throw IoError(path_.string(), EBADF);
  try {
    flush();
  } catch (...) {
    discard();
    throw;
  }
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) {
    const int err = errno;
    if (mode_ == Mode::kAtomic) ::unlink(tmp_.c_str());
    throw IoError(path_.string(), err);
  }
  if (mode_ == Mode::kAtomic && ::rename(tmp_.c_str(), path_.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp_.c_str());
    throw IoError(path_.string(), err);
  }
}

void OutFile::discard() noexcept {
  if (fd_ < 0) return;
  ::close(fd_);
  fd_ = -1;
  buf_.clear();
  if (mode_ == Mode::kAtomic) ::unlink(tmp_.c_str());
}

void write_file_atomic(const std::filesystem::path& path, std::string_view content) {
  OutFile f = OutFile::atomic(path);
  f.write(content);
  f.commit();
}

}  // namespace parallax

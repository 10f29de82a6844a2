#pragma once
/// A real full filesystem for tests of what happens on ENOSPC: a small tmpfs mounted on a
/// fresh folder (needs root or CAP_SYS_ADMIN; ok() is false with the reason otherwise, for
/// GTEST_SKIP), filled up by fill() to the last byte. Unmounted (and the folder removed) by the
/// destructor, whatever the test did.
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <sys/mount.h>

namespace parallax::test {

class FullTmpfs {
 public:
  /// Mounts a tmpfs of `size_kb` KiB on `dir` (created).
  FullTmpfs(std::filesystem::path dir, int size_kb) : dir_(std::move(dir)) {
    std::error_code ec;
    std::filesystem::create_directories(dir_, ec);
    if (ec) {
      why_ = dir_.string() + ": " + ec.message();
      return;
    }
    const std::string opts = "size=" + std::to_string(size_kb) + "k";
    if (::mount("tmpfs", dir_.c_str(), "tmpfs", 0, opts.c_str()) != 0) {
      why_ = "cannot mount a tmpfs on " + dir_.string() + " (" + std::strerror(errno) + "; needs root)";
      return;
    }
    mounted_ = true;
  }
  ~FullTmpfs() {
    if (mounted_ && ::umount2(dir_.c_str(), MNT_DETACH) != 0) return;  // leave the folder of a busy mount
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  FullTmpfs(const FullTmpfs&) = delete;
  FullTmpfs& operator=(const FullTmpfs&) = delete;

  bool ok() const { return mounted_; }
  const std::string& why_not() const { return why_; }
  const std::filesystem::path& dir() const { return dir_; }

  /// Writes a filler file until the filesystem refuses a single byte more; true if it ended on
  /// ENOSPC. Folders to be written into must be made before.
  bool fill() const {
    const int fd = ::open((dir_ / ".filler").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) return false;
    std::vector<char> block(4096, 'x');
    int err = 0;
    for (std::size_t n = block.size(); n > 0;) {
      if (::write(fd, block.data(), n) < 0) {
        err = errno;
        if (err != ENOSPC) break;
        n /= 2;  // the last pages: ever smaller writes, down to one byte
      }
    }
    ::close(fd);
    return err == ENOSPC;
  }

 private:
  std::filesystem::path dir_;
  bool mounted_ = false;
  std::string why_;
};

}  // namespace parallax::test

// OutFile (parallax/base/out_file.hpp): every failure of a write, flush, close or rename is an
// IoError naming the file and the OS error — on a real full filesystem (a small tmpfs, root
// only) and on /dev/full — and neither mode leaves a half file behind.
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include <gtest/gtest.h>
#include <sys/wait.h>

#include "full_tmpfs.hpp"

#include "parallax/base/out_file.hpp"

namespace parallax {
namespace {

namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::path(PARALLAX_TEST_OUTPUT_DIR) / "out_file" / (name + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string text_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

/// The message of the IoError `f` throws ("" if it throws none).
template <class F>
std::string io_error(F&& f) {
  try {
    f();
  } catch (const IoError& e) {
    return e.what();
  }
  return "";
}

TEST(OutFile, AtomicWritesOnCommitOnly) {
  const fs::path d = fresh_dir("atomic");
  {
    OutFile f = OutFile::atomic(d / "a.json");
    f << "{\"n\": " << 42 << "}\n";
    f.print("{:.3f}\n", 1.5);
    EXPECT_FALSE(fs::exists(d / "a.json")) << "visible before commit";
    EXPECT_TRUE(fs::exists(d / "a.json.tmp"));
    f.commit();
  }
  EXPECT_EQ(text_of(d / "a.json"), "{\"n\": 42}\n1.500\n");
  EXPECT_FALSE(fs::exists(d / "a.json.tmp"));
}

TEST(OutFile, AtomicWithoutCommitKeepsTheOldFileAndRemovesTheTemp) {
  const fs::path d = fresh_dir("abandon");
  write_file_atomic(d / "m.csv", "old\n");
  {
    OutFile f = OutFile::atomic(d / "m.csv");
    f << std::string(100000, 'x');  // past the buffer: part of it is in the temp file already
  }
  EXPECT_EQ(text_of(d / "m.csv"), "old\n");
  EXPECT_FALSE(fs::exists(d / "m.csv.tmp"));
}

TEST(OutFile, MoveAssignmentFinishesTheFileItReplaces) {
  const fs::path d = fresh_dir("move");
  OutFile f = OutFile::streaming(d / "a.csv");
  f << "a\n";
  f = OutFile::atomic(d / "b.csv");  // a.csv: flushed and closed; b.csv pending
  f << "b\n";
  EXPECT_EQ(text_of(d / "a.csv"), "a\n");
  f.commit();
  EXPECT_EQ(text_of(d / "b.csv"), "b\n");
}

TEST(OutFile, OpenFailureNamesTheFileAndTheReason) {
  const fs::path d = fresh_dir("open");
  const std::string e = io_error([&] { OutFile::streaming(d / "no" / "such" / "f.csv"); });
  EXPECT_NE(e.find((d / "no" / "such" / "f.csv").string()), std::string::npos) << e;
  EXPECT_NE(e.find("No such file or directory"), std::string::npos) << e;
}

TEST(OutFile, StreamingToDevFullFailsOnFlush) {
  // /dev/full: every write fails with ENOSPC (no root needed).
  OutFile f = OutFile::streaming("/dev/full");
  f << "frame,stamp\n";
  EXPECT_EQ(io_error([&] { f.flush(); }), "/dev/full: No space left on device");
  OutFile g = OutFile::streaming("/dev/full");
  g << "row\n";
  EXPECT_EQ(io_error([&] { g.commit(); }), "/dev/full: No space left on device");
}

TEST(OutFile, StreamingRowsSurviveSigkill) {
  // A child writes and flushes rows, buffers one more without flushing, then is SIGKILLed:
  // the file holds exactly the flushed rows.
  const fs::path d = fresh_dir("kill");
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    OutFile f = OutFile::streaming(d / "frames.csv");
    f << "frame,value\n";
    for (int i = 0; i < 3; ++i) {
      f << i << ',' << i * i << '\n';
      f.flush();
    }
    f << "3,9";  // a row being built
    ::raise(SIGKILL);
    ::_exit(0);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  EXPECT_EQ(text_of(d / "frames.csv"), "frame,value\n0,0\n1,1\n2,4\n");
}

TEST(OutFile, StreamingAutoFlushWritesWholeRowsOnly) {
  const fs::path d = fresh_dir("rows");
  OutFile f = OutFile::streaming(d / "big.csv");
  const std::string row = std::string(999, 'r') + '\n';
  for (int i = 0; i < 70; ++i) f << row;  // 70,000 bytes: over the 64 KiB buffer
  f << "partial";
  const std::string on_disk = text_of(d / "big.csv");
  EXPECT_GT(on_disk.size(), 0u);
  EXPECT_EQ(on_disk.size() % row.size(), 0u) << "a row was cut";
  f << "\n";
  f.commit();
  EXPECT_EQ(text_of(d / "big.csv").size(), 70 * row.size() + 8);
}

TEST(OutFile, FullTmpfsAtomicFailsNamesTheFileAndKeepsTheOldVersion) {
  test::FullTmpfs fs_(fresh_dir("tmpfs-atomic") / "mnt", 64);
  if (!fs_.ok()) GTEST_SKIP() << fs_.why_not();
  const fs::path target = fs_.dir() / "metrics.json";
  write_file_atomic(target, "{\"version\": 1}\n");
  ASSERT_TRUE(fs_.fill());
  const std::string e = io_error([&] {
    OutFile f = OutFile::atomic(target);
    f << "{\"version\": 2, \"pad\": \"" << std::string(8192, 'p') << "\"}\n";
    f.commit();
  });
  EXPECT_EQ(e, target.string() + ": No space left on device");
  EXPECT_EQ(text_of(target), "{\"version\": 1}\n") << "the old complete version must survive";
  EXPECT_FALSE(fs::exists(target.string() + ".tmp"));
  // write_file_atomic too, for a file that did not exist: nothing is left.
  EXPECT_EQ(io_error([&] { write_file_atomic(fs_.dir() / "new.json", std::string(5000, 'n')); }),
            (fs_.dir() / "new.json").string() + ": No space left on device");
  EXPECT_FALSE(fs::exists(fs_.dir() / "new.json"));
  EXPECT_FALSE(fs::exists(fs_.dir() / "new.json.tmp"));
}

TEST(OutFile, FullTmpfsStreamingFailsOnTheFlushThatDoesNotFit) {
  test::FullTmpfs fs_(fresh_dir("tmpfs-stream") / "mnt", 64);
  if (!fs_.ok()) GTEST_SKIP() << fs_.why_not();
  const fs::path target = fs_.dir() / "frames.csv";
  OutFile f = OutFile::streaming(target);
  f << "frame\n";
  f.flush();
  ASSERT_TRUE(fs_.fill());
  f << std::string(8192, '1') << '\n';
  EXPECT_EQ(io_error([&] { f.flush(); }), target.string() + ": No space left on device");
}

}  // namespace
}  // namespace parallax

// af::OutputFile and friends: atomic replacement, symlinks followed, special files written
// through or refused, never replaced; a failed write leaves the target and its directory as they
// were. Never renames anything in /dev: /dev/null is checked through plan_output only.
#include "angioforce/output/output_file.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

namespace af {
namespace {

namespace fs = std::filesystem;

class Output : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("af_output_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string file(const std::string& name) const { return (dir_ / name).string(); }
  static std::string read(const std::string& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  static void put(const std::string& p, const std::string& text) {
    std::ofstream(p, std::ios::binary) << text;
  }
  // the names in the test directory (temporary files would show up here)
  std::vector<std::string> names() const {
    std::vector<std::string> v;
    for (const auto& e : fs::directory_iterator(dir_)) v.push_back(e.path().filename().string());
    std::sort(v.begin(), v.end());
    return v;
  }
  static std::string error_of(const std::function<void()>& f) {
    try {
      f();
    } catch (const OutputError& e) {
      return e.what();
    }
    return "";
  }
  fs::path dir_;
};

TEST_F(Output, NewFileIsWrittenAndNoTemporaryFileRemains) {
  write_file_atomic(file("a.txt"), "hello\n");
  EXPECT_EQ(read(file("a.txt")), "hello\n");
  EXPECT_EQ(names(), std::vector<std::string>{"a.txt"});
}

TEST_F(Output, ExistingFileIsReplacedAndKeepsItsPermissions) {
  put(file("a.txt"), "old contents that are longer\n");
  ASSERT_EQ(::chmod(file("a.txt").c_str(), 0640), 0);
  write_file_atomic(file("a.txt"), "new\n");
  EXPECT_EQ(read(file("a.txt")), "new\n");
  struct stat st;
  ASSERT_EQ(::stat(file("a.txt").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 07777, 0640u);
  EXPECT_EQ(names(), std::vector<std::string>{"a.txt"});
}

TEST_F(Output, LargeWritesAreComplete) {
  // more than the internal buffer, in pieces of several sizes
  std::string expect;
  {
    OutputFile f(file("big.csv"));
    for (int i = 0; i < 20000; ++i) {
      const std::string line =
          std::to_string(i) + std::string(static_cast<std::size_t>(i % 97), 'x') + "\n";
      f.write(line);
      expect += line;
    }
    const std::string chunk(200000, 'y');
    f.write(chunk);
    expect += chunk;
    f.commit();
  }
  EXPECT_EQ(read(file("big.csv")), expect);
}

TEST_F(Output, WithoutCommitTheTargetIsUntouched) {
  put(file("a.txt"), "old\n");
  {
    OutputFile f(file("a.txt"));
    f.write("half of a new");
  }
  EXPECT_EQ(read(file("a.txt")), "old\n");
  EXPECT_EQ(names(), std::vector<std::string>{"a.txt"});
}

TEST_F(Output, SymlinkStaysALinkAndItsTargetIsReplaced) {
  put(file("real.csv"), "old\n");
  fs::create_symlink("real.csv", file("link.csv"));
  const OutputPlan plan = plan_output(file("link.csv"));
  EXPECT_EQ(plan.mode, OutputPlan::Mode::kReplace);
  EXPECT_EQ(plan.target, fs::path(file("real.csv")));
  write_file_atomic(file("link.csv"), "new\n");
  EXPECT_TRUE(fs::is_symlink(file("link.csv")));
  EXPECT_EQ(fs::read_symlink(file("link.csv")), fs::path("real.csv"));
  EXPECT_EQ(read(file("real.csv")), "new\n");
  EXPECT_EQ(names(), (std::vector<std::string>{"link.csv", "real.csv"}));
}

TEST_F(Output, ChainOfSymlinksIntoAnotherDirectory) {
  fs::create_directories(dir_ / "sub");
  put(file("sub/real.csv"), "old\n");
  fs::create_symlink("sub/real.csv", file("l1"));
  fs::create_symlink(file("l1"), file("l2"));
  write_file_atomic(file("l2"), "new\n");
  EXPECT_TRUE(fs::is_symlink(file("l1")));
  EXPECT_TRUE(fs::is_symlink(file("l2")));
  EXPECT_EQ(read(file("sub/real.csv")), "new\n");
  EXPECT_EQ(fs::directory_iterator(dir_ / "sub")->path().filename(), "real.csv");
}

TEST_F(Output, DanglingSymlinkCreatesItsTarget) {
  fs::create_symlink("made.csv", file("link.csv"));
  write_file_atomic(file("link.csv"), "new\n");
  EXPECT_TRUE(fs::is_symlink(file("link.csv")));
  EXPECT_EQ(read(file("made.csv")), "new\n");
}

TEST_F(Output, SymlinkLoopIsAnError) {
  fs::create_symlink("b", file("a"));
  fs::create_symlink("a", file("b"));
  const std::string msg = error_of([&] { write_file_atomic(file("a"), "x"); });
  EXPECT_NE(msg.find(file("a") + ": cannot write: "), std::string::npos) << msg;
  EXPECT_NE(msg.find("symbolic links"), std::string::npos) << msg;
  EXPECT_TRUE(fs::is_symlink(file("a")));
  EXPECT_TRUE(fs::is_symlink(file("b")));
}

TEST_F(Output, FifoIsWrittenThroughAndStaysAFifo) {
  const std::string fifo = file("pipe");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_EQ(plan_output(fifo).mode, OutputPlan::Mode::kWriteThrough);
  // a reader that is already there (non-blocking open); the text fits in the pipe's buffer
  const int rd = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK);
  ASSERT_GE(rd, 0);
  write_file_atomic(fifo, "through the pipe\n");
  char buf[64] = {};
  const ssize_t n = ::read(rd, buf, sizeof buf);
  ::close(rd);
  EXPECT_EQ(std::string(buf, n > 0 ? static_cast<std::size_t>(n) : 0), "through the pipe\n");
  struct stat st;
  ASSERT_EQ(::lstat(fifo.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode));
  EXPECT_EQ(names(), std::vector<std::string>{"pipe"});
}

TEST_F(Output, FifoWithoutReaderIsRefusedNotWaitedFor) {
  const std::string fifo = file("pipe");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const std::string msg = error_of([&] { write_file_atomic(fifo, "x"); });
  EXPECT_EQ(msg, fifo + ": cannot write: it is a FIFO and nobody reads it");
  struct stat st;
  ASSERT_EQ(::lstat(fifo.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode));
}

TEST_F(Output, SymlinkToAFifoWritesThroughAndKeepsBoth) {
  const std::string fifo = file("pipe");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  fs::create_symlink("pipe", file("link"));
  const int rd = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK);
  ASSERT_GE(rd, 0);
  write_file_atomic(file("link"), "abc");
  char buf[8] = {};
  EXPECT_EQ(::read(rd, buf, sizeof buf), 3);
  ::close(rd);
  EXPECT_TRUE(fs::is_symlink(file("link")));
  EXPECT_TRUE(fs::is_fifo(fifo));
}

TEST_F(Output, DevNullIsPlannedAsWriteThroughNeverReplaced) {
  // path logic only: nothing here opens, renames or writes /dev/null
  const OutputPlan plan = plan_output("/dev/null");
  EXPECT_EQ(plan.mode, OutputPlan::Mode::kWriteThrough);
  EXPECT_EQ(plan.target, fs::path("/dev/null"));
  EXPECT_TRUE(plan.missing_dirs.empty());
  struct stat st;
  ASSERT_EQ(::lstat("/dev/null", &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode));
}

TEST_F(Output, ProcLinksAreWrittenThrough) {
  // /dev/stdout -> /proc/self/fd/1: whatever fd 1 is, it is never renamed over
  EXPECT_EQ(plan_output("/proc/self/fd/1").mode, OutputPlan::Mode::kWriteThrough);
  if (fs::exists("/dev/stdout")) {
    EXPECT_EQ(plan_output("/dev/stdout").mode, OutputPlan::Mode::kWriteThrough);
  }
}

TEST_F(Output, DirectoryIsRefused) {
  fs::create_directories(dir_ / "adir" / "x");
  const std::string msg = error_of([&] { write_file_atomic(file("adir"), "x"); });
  EXPECT_EQ(msg, file("adir") + ": cannot write: it is a directory");
  EXPECT_TRUE(fs::is_directory(dir_ / "adir" / "x"));
  EXPECT_EQ(names(), std::vector<std::string>{"adir"});
}

TEST_F(Output, SocketIsRefusedAndKept) {
  const std::string path = file("sock");
  const int s = ::socket(AF_UNIX, SOCK_STREAM, 0);
  ASSERT_GE(s, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  ASSERT_LT(path.size(), sizeof addr.sun_path);
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  ASSERT_EQ(::bind(s, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  const std::string msg = error_of([&] { write_file_atomic(path, "x"); });
  ::close(s);
  EXPECT_EQ(msg, path + ": cannot write: it is a socket");
  EXPECT_TRUE(fs::is_socket(path));
}

TEST_F(Output, MissingDirectoryIsAnErrorUnlessAskedToCreateIt) {
  const std::string p = file("no/such/dir/a.txt");
  const std::string msg = error_of([&] { write_file_atomic(p, "x"); });
  EXPECT_EQ(msg, p + ": cannot write: directory " + file("no/such/dir") + " does not exist");
  EXPECT_EQ(names(), std::vector<std::string>{});
  write_file_atomic(p, "x", true);
  EXPECT_EQ(read(p), "x");
}

TEST_F(Output, RegularFileWhereADirectoryIsNeeded) {
  put(file("plain"), "keep\n");
  const std::string msg = error_of([&] { check_output_dir(file("plain")); });
  EXPECT_EQ(msg, file("plain") + ": cannot write: " + file("plain") + " is a regular file");
  const std::string msg2 = error_of([&] { write_file_atomic(file("plain/sub/a.txt"), "x", true); });
  EXPECT_NE(msg2.find(file("plain") + " is a regular file"), std::string::npos) << msg2;
  EXPECT_EQ(read(file("plain")), "keep\n");
}

TEST_F(Output, SeveralFilesAreAllOrNothing) {
  put(file("plain"), "keep\n");
  put(file("w.json"), "old\n");
  // the second file's directory cannot exist: neither file is written, no directory is left
  const std::string msg = error_of([&] {
    write_files_atomic({{file("w.json"), "new\n"},
                        {file("rep/index.html"), "<html>"},
                        {file("plain/x.svg"), "<svg>"}},
                       true);
  });
  EXPECT_NE(msg.find(file("plain/x.svg") + ": cannot write: "), std::string::npos) << msg;
  EXPECT_EQ(read(file("w.json")), "old\n");
  EXPECT_EQ(names(), (std::vector<std::string>{"plain", "w.json"}));
  // all good: all written
  write_files_atomic({{file("w.json"), "new\n"}, {file("rep/index.html"), "<html>"}}, true);
  EXPECT_EQ(read(file("w.json")), "new\n");
  EXPECT_EQ(read(file("rep/index.html")), "<html>");
}

TEST_F(Output, StagingFailureRemovesTemporariesAndCreatedDirectories) {
  // a target that becomes a directory after planning: staging of that file fails at commit
  // time at the latest, and the files staged before it are not left behind
  put(file("w.json"), "old\n");
  {
    OutputFile a(file("rep/a.txt"), true);
    a.write("a");
    a.close();
    OutputFile b(file("w.json"));
    b.write("b");
    fs::remove(file("w.json"));
    fs::create_directories(dir_ / "w.json");
    EXPECT_NE(error_of([&] { b.commit(); }).find("became a directory"), std::string::npos);
  }
  EXPECT_TRUE(fs::is_directory(dir_ / "w.json"));
  EXPECT_EQ(names(), std::vector<std::string>{"w.json"});
}

TEST_F(Output, StreamOpensRegularFilesAndRefusesDirectories) {
  fs::create_symlink("rec.afrec", file("link.afrec"));
  const int fd = open_output_stream(file("link.afrec"));
  ASSERT_GE(fd, 0);
  EXPECT_EQ(::write(fd, "abc", 3), 3);
  ::close(fd);
  EXPECT_TRUE(fs::is_symlink(file("link.afrec")));
  EXPECT_EQ(read(file("rec.afrec")), "abc");
  fs::create_directories(dir_ / "d");
  EXPECT_EQ(error_of([&] { (void)open_output_stream(file("d")); }),
            file("d") + ": cannot write: it is a directory");
}

}  // namespace
}  // namespace af

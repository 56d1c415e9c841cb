// Output files: planning, atomic replacement and write-through (docs/output-files.md).
#include "angioforce/output/output_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <memory>
#include <system_error>

namespace af {
namespace {

namespace fs = std::filesystem;

constexpr int kMaxLinks = 40;                  // as the kernel's ELOOP limit
constexpr std::size_t kBufferBytes = 1 << 16;  // [B] written in chunks of this size

[[noreturn]] void fail_path(const std::string& path, const std::string& why) {
  throw OutputError(path + ": cannot write: " + why);
}

std::string errno_text(int e) { return std::strerror(e); }

// the directory holding `p` ("." for a bare file name)
fs::path dir_of(const fs::path& p) {
  const fs::path d = p.parent_path();
  return d.empty() ? fs::path(".") : d;
}

// what a stat says the file is, for messages
const char* kind_of(mode_t m) {
  if (S_ISDIR(m)) return "a directory";
  if (S_ISBLK(m)) return "a block device";
  if (S_ISSOCK(m)) return "a socket";
  if (S_ISCHR(m)) return "a character device";
  if (S_ISFIFO(m)) return "a FIFO";
  if (S_ISLNK(m)) return "a symbolic link";
  if (S_ISREG(m)) return "a regular file";
  return "a special file";
}

bool under_proc(const fs::path& p) {
  const std::string s = fs::absolute(p).lexically_normal().string();
  return s == "/proc" || s.rfind("/proc/", 0) == 0;
}

// Follows the symbolic links of the last path component to the file they name (which may not
// exist). `through_proc` is set when a link points into /proc (magic links: write through).
fs::path follow_links(const std::string& path, bool& through_proc) {
  fs::path p(path);
  through_proc = under_proc(p);
  for (int i = 0; i <= kMaxLinks; ++i) {
    struct stat st;
    if (::lstat(p.c_str(), &st) != 0) return p;  // missing: the caller creates it
    if (!S_ISLNK(st.st_mode)) return p;
    std::error_code ec;
    const fs::path t = fs::read_symlink(p, ec);
    if (ec) fail_path(path, "cannot read the symbolic link " + p.string() + ": " + ec.message());
    p = t.is_absolute() ? t : p.parent_path() / t;
    if (under_proc(p)) through_proc = true;
  }
  fail_path(path, "too many levels of symbolic links");
}

// for ENOTDIR: the nearest existing ancestor of `p`, which is what is not a directory
std::string not_a_directory(const fs::path& p) {
  for (fs::path d = dir_of(p);; d = dir_of(d)) {
    struct stat st;
    if (::stat(d.c_str(), &st) == 0) return d.string() + " is " + kind_of(st.st_mode);
    if (dir_of(d) == d) break;
  }
  return "a component of " + p.string() + " is not a directory";
}

// the directory `dir` must be, or become: an existing directory, or missing below one
void check_dir(const std::string& path, const fs::path& dir, bool create,
               std::vector<fs::path>* missing) {
  fs::path d = dir;
  std::vector<fs::path> todo;
  for (;;) {
    struct stat st;
    if (::stat(d.c_str(), &st) == 0) {
      if (!S_ISDIR(st.st_mode)) fail_path(path, d.string() + " is " + kind_of(st.st_mode));
      if (::access(d.c_str(), W_OK | X_OK) != 0) {
        fail_path(path, "directory " + d.string() + ": " + errno_text(errno));
      }
      break;
    }
    const int e = errno;
    if (e == ENOTDIR) fail_path(path, not_a_directory(d));
    if (e != ENOENT) fail_path(path, d.string() + ": " + errno_text(e));
    if (!create) fail_path(path, "directory " + d.string() + " does not exist");
    todo.push_back(d);
    const fs::path up = dir_of(d);
    if (up == d) fail_path(path, "directory " + d.string() + " does not exist");
    d = up;
  }
  if (missing) missing->assign(todo.rbegin(), todo.rend());
}

std::atomic<unsigned> g_tmp_counter{0};  // unique temporary names within the process

bool write_all(int fd, const char* p, std::size_t n, int& err) {
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      err = errno;
      return false;
    }
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

// opens a write-through target; a FIFO without a reader is refused rather than waited for
int open_through(const std::string& path, const OutputPlan& plan) {
  int flags = O_WRONLY | O_CLOEXEC | O_NOCTTY;
  if (plan.fifo) flags |= O_NONBLOCK;
  if (!plan.fifo && !plan.exists) flags |= O_CREAT;
  int fd = -1;
  do {
    fd = ::open(plan.target.c_str(), flags, 0666);
  } while (fd < 0 && errno == EINTR);
  if (fd < 0) {
    if (plan.fifo && errno == ENXIO) fail_path(path, "it is a FIFO and nobody reads it");
    fail_path(path, errno_text(errno));
  }
  if (plan.fifo) {
    const int fl = ::fcntl(fd, F_GETFL);
    if (fl < 0 || ::fcntl(fd, F_SETFL, fl & ~O_NONBLOCK) != 0) {
      const int e = errno;
      ::close(fd);
      fail_path(path, errno_text(e));
    }
  }
  return fd;
}

}  // namespace

OutputPlan plan_output(const std::string& path, bool create_dirs) {
  if (path.empty()) throw OutputError("output path is empty");
  OutputPlan plan;
  struct stat st;
  if (::stat(path.c_str(), &st) == 0) {
    // exists (links followed by the kernel)
    plan.exists = true;
    if (S_ISREG(st.st_mode)) {
      bool through_proc = false;
      plan.target = follow_links(path, through_proc);
      if (through_proc) {
        plan.mode = OutputPlan::Mode::kWriteThrough;
        plan.target = path;
        return plan;
      }
      check_dir(path, dir_of(plan.target), false, nullptr);
      return plan;
    }
    if (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode)) {
      plan.mode = OutputPlan::Mode::kWriteThrough;
      plan.target = path;
      plan.fifo = S_ISFIFO(st.st_mode);
      return plan;
    }
    fail_path(path, std::string("it is ") + kind_of(st.st_mode));
  }
  const int e = errno;
  if (e == ENOTDIR) fail_path(path, not_a_directory(fs::path(path)));
  if (e == ELOOP) fail_path(path, "too many levels of symbolic links");
  if (e != ENOENT) fail_path(path, errno_text(e));
  // missing: a new file, at the end of a dangling link if it is one
  bool through_proc = false;
  plan.target = follow_links(path, through_proc);
  if (through_proc) fail_path(path, "it names a file under /proc that does not exist");
  check_dir(path, dir_of(plan.target), create_dirs, &plan.missing_dirs);
  return plan;
}

void check_output_dir(const std::string& dir) {
  if (dir.empty()) throw OutputError("output directory is empty");
  check_dir(dir, fs::path(dir), true, nullptr);
}

OutputFile::OutputFile(const std::string& path, bool create_dirs)
    : path_(path), plan_(plan_output(path, create_dirs)) {
  buf_.reserve(kBufferBytes);
  if (plan_.mode == OutputPlan::Mode::kWriteThrough) {
    fd_ = open_through(path_, plan_);
    return;
  }
  // the directories the file needs
  for (const fs::path& d : plan_.missing_dirs) {
    if (::mkdir(d.c_str(), 0777) != 0 && errno != EEXIST) {
      const int err = errno;
      discard();
      fail_path(path_, "cannot create directory " + d.string() + ": " + errno_text(err));
    }
    created_dirs_.push_back(d);
  }
  // a fresh temporary file beside the target (O_EXCL: never an existing file or link)
  const fs::path dir = dir_of(plan_.target);
  const std::string base = plan_.target.filename().string();
  for (int attempt = 0; attempt < 100 && fd_ < 0; ++attempt) {
    tmp_ = (dir / ("." + base + ".tmp-" + std::to_string(::getpid()) + "-" +
                   std::to_string(g_tmp_counter.fetch_add(1))))
               .string();
    fd_ = ::open(tmp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd_ < 0 && errno != EEXIST && errno != EINTR) {
      const int err = errno;
      tmp_.clear();
      discard();
      fail_path(path_, errno_text(err));
    }
  }
  if (fd_ < 0) {
    tmp_.clear();
    discard();
    fail_path(path_, "cannot create a temporary file in " + dir.string());
  }
  // a replaced file keeps its permissions
  struct stat st;
  if (plan_.exists && ::stat(plan_.target.c_str(), &st) == 0) {
    (void)::fchmod(fd_, st.st_mode & 07777);
  }
}

OutputFile::~OutputFile() {
  if (!committed_) discard();
}

void OutputFile::discard() noexcept {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  if (!tmp_.empty()) {
    ::unlink(tmp_.c_str());
    tmp_.clear();
  }
  for (auto it = created_dirs_.rbegin(); it != created_dirs_.rend(); ++it) {
    ::rmdir(it->c_str());  // only when still empty
  }
  created_dirs_.clear();
}

void OutputFile::fail(const std::string& why) {
  discard();
  fail_path(path_, why);
}

void OutputFile::flush_buffer() {
  if (buf_.empty()) return;
  int err = 0;
  if (!write_all(fd_, buf_.data(), buf_.size(), err)) fail(errno_text(err));
  buf_.clear();
}

void OutputFile::write(std::string_view data) {
  if (fd_ < 0) fail("the file is already closed");
  if (buf_.size() + data.size() > kBufferBytes) {
    flush_buffer();
    if (data.size() >= kBufferBytes) {
      int err = 0;
      if (!write_all(fd_, data.data(), data.size(), err)) fail(errno_text(err));
      return;
    }
  }
  buf_.append(data);
}

void OutputFile::close() {
  if (fd_ < 0) return;
  flush_buffer();
  // devices and FIFOs cannot be fsync'ed (EINVAL); a regular file must reach the disk
  if (plan_.mode == OutputPlan::Mode::kReplace && ::fsync(fd_) != 0) fail(errno_text(errno));
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0 && errno != EINTR) fail(errno_text(errno));
}

void OutputFile::commit() {
  if (committed_) return;
  close();
  if (plan_.mode == OutputPlan::Mode::kReplace) {
    // the target may have changed since it was planned: never rename over a non-regular file
    struct stat st;
    if (::lstat(plan_.target.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
      fail(plan_.target.string() + " became " + kind_of(st.st_mode) + "; it was not replaced");
    }
    if (::rename(tmp_.c_str(), plan_.target.c_str()) != 0) fail(errno_text(errno));
    tmp_.clear();
    // the rename itself reaches the disk with the directory (best effort: not every file
    // system can fsync a directory)
    const int dfd = ::open(dir_of(plan_.target).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd >= 0) {
      (void)::fsync(dfd);
      ::close(dfd);
    }
  }
  created_dirs_.clear();
  committed_ = true;
}

void write_file_atomic(const std::string& path, std::string_view text, bool create_dirs) {
  OutputFile f(path, create_dirs);
  f.write(text);
  f.commit();
}

void write_files_atomic(const std::vector<OutputText>& files, bool create_dirs) {
  for (const OutputText& f : files) (void)plan_output(f.path, create_dirs);
  std::vector<std::unique_ptr<OutputFile>> staged;
  staged.reserve(files.size());
  try {
    for (const OutputText& f : files) {
      staged.push_back(std::make_unique<OutputFile>(f.path, create_dirs));
      staged.back()->write(f.text);
      staged.back()->close();
    }
  } catch (...) {
    // last staged first, so each file's directories are empty when it removes them
    while (!staged.empty()) staged.pop_back();
    throw;
  }
  for (auto& f : staged) f->commit();
}

int open_output_stream(const std::string& path) {
  const OutputPlan plan = plan_output(path, false);
  if (plan.mode == OutputPlan::Mode::kWriteThrough) return open_through(path, plan);
  int fd = -1;
  do {
    fd = ::open(plan.target.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOFOLLOW, 0666);
  } while (fd < 0 && errno == EINTR);
  if (fd < 0) fail_path(path, errno_text(errno));
  struct stat st;
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    fail_path(path, "it is not a regular file");
  }
  return fd;
}

}  // namespace af

#pragma once
/// Output files (docs/output-files.md): the one place that decides how a path given as `--out`,
/// `--report`, `--log` or `--record` is written.
///
/// - a new path or an existing regular file is replaced atomically: the text goes to a temporary
///   file in the same directory, is fsync'ed, and is renamed over the target; the rename's
///   result is checked and the temporary file is removed on any failure, so a reader (or a
///   failed command) never sees a half-written file;
/// - a symbolic link is followed to its final target, which is replaced as above (the link
///   stays a link); a dangling link creates its target;
/// - a character device (/dev/null, a terminal) or a FIFO is written through, never replaced
///   (a FIFO without a reader is refused instead of blocking); paths that resolve through
///   /proc (/dev/stdout, /proc/self/fd/N) are written through too;
/// - a directory, block device, socket or other special file is refused.
///
/// Nothing here renames over anything that is not a regular file.

#include <cstddef>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace af {

/// An output that cannot be written: one line "<path>: cannot write: <reason>".
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// How plan_output will write a path.
struct OutputPlan {
  enum class Mode {
    kReplace,       ///< temporary file + fsync + rename onto `target`
    kWriteThrough,  ///< open `target` for writing, no rename (devices, FIFOs, /proc links)
  };
  Mode mode = Mode::kReplace;
  std::filesystem::path target;  ///< the file written (symlinks followed for kReplace)
  bool exists = false;           ///< `target` exists now
  bool fifo = false;             ///< `target` is a FIFO (kWriteThrough)
  std::vector<std::filesystem::path> missing_dirs;  ///< to create, outermost first
};

/// Decides how `path` will be written and checks that it can be, without writing anything:
/// the path and its directory exist (or, with `create_dirs`, the nearest existing ancestor is
/// a directory) and the target is not a directory or a refused special file. Throws
/// OutputError naming `path`.
OutputPlan plan_output(const std::string& path, bool create_dirs = false);

/// Checks that `dir` can hold output files: an existing directory, or a path whose nearest
/// existing ancestor is a directory (it is created on write). Writes nothing. Throws
/// OutputError naming `dir`.
void check_output_dir(const std::string& dir);

/// A file being written as plan_output decided. Data is buffered; commit() makes it visible
/// (rename) or, for a write-through target, closes it. Destroyed without commit(), it removes
/// its temporary file and the directories it created, leaving the target as it was.
class OutputFile {
 public:
  /// Plans `path` (plan_output) and opens the temporary file or the write-through target.
  /// Throws OutputError.
  explicit OutputFile(const std::string& path, bool create_dirs = false);
  ~OutputFile();
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  /// Appends bytes. Throws OutputError when the file cannot be written.
  void write(std::string_view data);
  /// Writes the buffer, fsyncs and closes; nothing visible yet for kReplace. Throws OutputError.
  void close();
  /// close(), then renames the temporary file over the target (kReplace; the result is
  /// checked, and a target that stopped being a regular file meanwhile is not replaced).
  /// Throws OutputError; after a failure the target is as it was.
  void commit();

  const std::string& path() const noexcept { return path_; }
  const OutputPlan& plan() const noexcept { return plan_; }

 private:
  void flush_buffer();
  [[noreturn]] void fail(const std::string& why);
  void discard() noexcept;

  std::string path_;
  OutputPlan plan_;
  std::string tmp_;  // temporary file (kReplace)
  int fd_ = -1;
  bool committed_ = false;
  std::string buf_;
  std::vector<std::filesystem::path> created_dirs_;
};

/// Writes `text` to `path` as one OutputFile (atomically for regular files). Throws
/// OutputError.
void write_file_atomic(const std::string& path, std::string_view text, bool create_dirs = false);

/// One file of a command that writes several.
struct OutputText {
  std::string path;
  std::string text;
};

/// Writes several files as one result: every path is planned first (nothing written when one
/// cannot be), then every file is staged (temporary file written and fsync'ed); only when all
/// are staged are they renamed into place. A failure before the renames leaves none of them
/// written and removes the directories created for them. Throws OutputError.
void write_files_atomic(const std::vector<OutputText>& files, bool create_dirs = false);

/// Opens `path` for a stream that grows while a program runs (recordings: they must survive a
/// kill, so they are not renamed into place). Regular files, new paths and symlinks to them
/// are created or truncated at the link's target; devices and FIFOs are written through; the
/// rest is refused as in plan_output. Returns a file descriptor (O_CLOEXEC). Throws
/// OutputError.
int open_output_stream(const std::string& path);

}  // namespace af

#pragma once
/// \file
/// Writing output files atomically: the content goes to a temporary file in the same directory
/// (so the rename cannot cross file systems), is flushed and fsync'ed, and is then renamed over
/// the target. A reader never sees a half-written file, and an interrupted run leaves either
/// the old file or none. Errors are InputError naming the path and the system error.
///
/// The target: a symbolic link is written *through* (the file it points to is replaced, the
/// link stays); an existing target that is not a regular file (a directory, a character device
/// such as /dev/null, a FIFO, a socket) is refused, never replaced (write to stdout with "-"
/// instead).
///
/// Temporary files are named ".NAME.tmp.PID.XXXXXX". They are removed when the writer fails or
/// is destroyed without commit(), on SIGINT/SIGTERM/SIGHUP (install_temporary_cleanup), and, for
/// a writer killed outright (SIGKILL), by the next write to the same target, which removes the
/// temporaries of that target whose process no longer exists.
#include <string>
#include <string_view>

namespace qdecomp {

/// A file written in pieces and published atomically by commit().
class AtomicFile {
 public:
  explicit AtomicFile(const std::string& path);
  ~AtomicFile();  ///< without commit(): the temporary file is removed
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  void write(std::string_view data);
  /// fsync, close and rename over the target; afterwards the object is inert.
  void commit();
  const std::string& path() const { return path_; }

 private:
  void fail(const char* what);
  std::string path_;    ///< as given (for messages)
  std::string target_;  ///< the file replaced (the symbolic link's target, if any)
  std::string tmp_;
  int fd_ = -1;
  int slot_ = -1;  ///< in the registry of temporaries (for signal cleanup)
};

void write_file_atomically(const std::string& path, std::string_view content);

/// Creates the output directory `path` (and its parents) for option `option`, or throws an
/// InputError naming the option, the path and the reason (it exists and is not a directory,
/// or it cannot be created or written). Called before any work.
void create_output_directory(const std::string& option, const std::string& path);

/// Installs handlers for SIGINT, SIGTERM and SIGHUP that remove every temporary file of a live
/// AtomicFile, then end the process by the same signal (default action). Called by main.
void install_temporary_cleanup();

/// The handler itself (async-signal-safe), for commands that install their own handlers and
/// want the default cleanup back for a second signal.
extern "C" void remove_temporaries_and_die(int signal_number);

/// Writes to stdout and checks it: a failed write or flush (a full disk, a closed or broken
/// stdout) is an OutputError naming stdout and the system error.
void write_stdout(std::string_view data);
/// Flushes stdout (std::cout and C stdio) and throws OutputError on failure; main calls it
/// before exiting, so that no write error goes unreported.
void flush_stdout();

}  // namespace qdecomp

#include "qdecomp/mdp/atomic_file.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <vector>

#include "qdecomp/mdp/error.hpp"

namespace qdecomp {
namespace {

namespace fs = std::filesystem;

/// Registry of live temporary files, read by the signal handler: fixed storage (no allocation
/// in the handler), a slot is published by setting `used` after its path is written.
constexpr int kSlots = 64;
constexpr std::size_t kPathMax = 4096;
char g_paths[kSlots][kPathMax];
std::atomic<int> g_used[kSlots];
std::mutex g_registry_mutex;

int register_temporary(const std::string& path) {
  if (path.size() >= kPathMax) return -1;
  std::lock_guard<std::mutex> lock(g_registry_mutex);
  for (int i = 0; i < kSlots; ++i)
    if (g_used[i].load() == 0) {
      std::memcpy(g_paths[i], path.c_str(), path.size() + 1);
      g_used[i].store(1);
      return i;
    }
  return -1;  // full: the file is still removed by its owner, or swept later
}

void unregister_temporary(int slot) {
  if (slot < 0) return;
  std::lock_guard<std::mutex> lock(g_registry_mutex);
  g_used[slot].store(0);
}

/// Removes ".NAME.tmp.PID.*" files of `dir` whose process PID no longer exists (a writer that
/// was killed with SIGKILL, which no handler sees).
void sweep_stale(const fs::path& dir, const std::string& name) {
  const std::string prefix = "." + name + ".tmp.";
  DIR* d = ::opendir(dir.empty() ? "." : dir.c_str());
  if (!d) return;
  while (const dirent* e = ::readdir(d)) {
    const std::string f = e->d_name;
    if (f.rfind(prefix, 0) != 0) continue;
    const std::string rest = f.substr(prefix.size());
    const auto dot = rest.find('.');
    if (dot == std::string::npos || dot == 0) continue;
    long pid = 0;
    bool digits = true;
    for (std::size_t i = 0; i < dot; ++i) {
      if (rest[i] < '0' || rest[i] > '9') digits = false;
      pid = pid * 10 + (rest[i] - '0');
      if (pid > 1'000'000'000) digits = false;
    }
    if (!digits || pid <= 0 || pid == ::getpid()) continue;
    if (::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH)
      ::unlink((dir.empty() ? fs::path(f) : dir / f).c_str());
  }
  ::closedir(d);
}

const char* file_kind(mode_t m) {
  if (S_ISDIR(m)) return "a directory";
  if (S_ISCHR(m)) return "a character device";
  if (S_ISBLK(m)) return "a block device";
  if (S_ISFIFO(m)) return "a FIFO";
  if (S_ISSOCK(m)) return "a socket";
  return "not a regular file";
}

}  // namespace

AtomicFile::AtomicFile(const std::string& path) : path_(path), target_(path) {
  // Write through symbolic links (a chain of them): the file they point to is replaced.
  std::error_code ec;
  for (int hops = 0; fs::is_symlink(fs::symlink_status(target_, ec)); ++hops) {
    if (hops > 40) throw InputError(path + ": too many levels of symbolic links");
    fs::path link = fs::read_symlink(target_, ec);
    if (ec) throw InputError(path + ": cannot read the symbolic link: " + ec.message());
    target_ = (link.is_absolute() ? link : fs::path(target_).parent_path() / link).string();
  }
  struct stat st;
  if (::stat(target_.c_str(), &st) == 0 && !S_ISREG(st.st_mode))
    throw InputError(path + ": is " + std::string(file_kind(st.st_mode)) +
                     ", not a regular file: refusing to replace it (write to stdout with '-', or "
                     "give a file name)");
  const fs::path target(target_);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path();
  sweep_stale(dir, target.filename().string());
  std::string pattern =
      ((dir.empty() ? fs::path(".") : dir) /
       ("." + target.filename().string() + ".tmp." + std::to_string(::getpid()) + ".XXXXXX"))
          .string();
  std::vector<char> name(pattern.begin(), pattern.end());
  name.push_back('\0');
  fd_ = ::mkstemp(name.data());
  if (fd_ < 0) throw InputError(path + ": cannot create a temporary file: " + std::strerror(errno));
  tmp_ = name.data();
  slot_ = register_temporary(tmp_);
}

AtomicFile::~AtomicFile() {
  if (fd_ >= 0) {
    ::close(fd_);
    ::unlink(tmp_.c_str());
  }
  unregister_temporary(slot_);
}

void AtomicFile::fail(const char* what) {
  const int err = errno;
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  ::unlink(tmp_.c_str());
  unregister_temporary(slot_);
  slot_ = -1;
  throw InputError(path_ + ": " + what + ": " + std::strerror(err));
}

void AtomicFile::write(std::string_view data) {
  if (fd_ < 0) throw InputError(path_ + ": write after commit");
  std::size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::write(fd_, data.data() + done, data.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail("write failed");
    }
    done += static_cast<std::size_t>(n);
  }
}

void AtomicFile::commit() {
  if (fd_ < 0) throw InputError(path_ + ": commit twice");
  if (::fchmod(fd_, 0644) != 0) fail("chmod failed");
  if (::fsync(fd_) != 0) fail("fsync failed");
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) {
    errno = errno ? errno : EIO;
    fail("close failed");
  }
  if (std::rename(tmp_.c_str(), target_.c_str()) != 0) fail("rename failed");
  unregister_temporary(slot_);
  slot_ = -1;
}

void write_file_atomically(const std::string& path, std::string_view content) {
  AtomicFile f(path);
  f.write(content);
  f.commit();
}

void create_output_directory(const std::string& option, const std::string& path) {
  if (path.empty()) throw InputError(option + ": must not be empty");
  std::error_code ec;
  const fs::path dir(path);
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw InputError(option + ": " + path + " exists and is not a directory");
  fs::create_directories(dir, ec);
  if (ec) throw InputError(option + ": cannot create " + path + ": " + ec.message());
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    throw InputError(option + ": cannot write into " + path + ": " + std::strerror(errno));
}

extern "C" void remove_temporaries_and_die(int signal_number) {
  for (int i = 0; i < kSlots; ++i)
    if (g_used[i].load() != 0) ::unlink(g_paths[i]);
  std::signal(signal_number, SIG_DFL);
  std::raise(signal_number);
}

void install_temporary_cleanup() {
  for (int s : {SIGINT, SIGTERM, SIGHUP}) std::signal(s, remove_temporaries_and_die);
}

void write_stdout(std::string_view data) {
  std::cout.write(data.data(), static_cast<std::streamsize>(data.size()));
  std::cout.flush();
  if (!std::cout) {
    const int err = errno;
    throw OutputError(std::string("stdout: write failed") +
                      (err ? std::string(": ") + std::strerror(err) : std::string()));
  }
}

void flush_stdout() {
  errno = 0;
  std::cout.flush();
  const bool cxx_ok = static_cast<bool>(std::cout);
  const bool c_ok = std::fflush(stdout) == 0 && !std::ferror(stdout);
  if (!cxx_ok || !c_ok) {
    const int err = errno;
    throw OutputError(std::string("stdout: write failed") +
                      (err ? std::string(": ") + std::strerror(err) : std::string()));
  }
}

}  // namespace qdecomp

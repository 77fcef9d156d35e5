#include "core/files.hpp"

#include "core/process.hpp"

#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <mutex>
#include <random>

namespace core {

namespace fs = std::filesystem;

namespace {

// Built with append (not "'" + s + "'"): GCC 12 -O3 issues a false -Wrestrict on the latter.
std::string quoted(const fs::path& p) {
  std::string q;
  q.append(1, '\'').append(p.string()).append(1, '\'');
  return q;
}

// ---- registry of live temporaries, readable from a signal handler --------------------------
// A slot is free (0), being filled (1) or live (2); the handler unlinks live slots only. Paths
// are copied into fixed buffers so the handler touches no heap and calls only unlink().
struct Slot {
  std::atomic<int> state{0};
  char path[1024];  // longer paths are not registered (then not removed on a signal)
};
std::array<Slot, TempPath::kMaxTempPaths> g_slots;

int claim_slot(const fs::path& p) {
  const std::string s = p.string();
  if (s.size() >= sizeof(Slot::path)) return -1;
  for (int i = 0; i < TempPath::kMaxTempPaths; ++i) {
    int expected = 0;
    if (g_slots[static_cast<std::size_t>(i)].state.compare_exchange_strong(expected, 1)) {
      Slot& sl = g_slots[static_cast<std::size_t>(i)];
      std::memcpy(sl.path, s.c_str(), s.size() + 1);
      sl.state.store(2);
      return i;
    }
  }
  return -1;
}

void free_slot(int i) {
  if (i >= 0) g_slots[static_cast<std::size_t>(i)].state.store(0);
}

// While OutputDir::commit() renames (the calling thread holds the signals back, but another
// thread — an idle OpenMP worker — may receive one), the handler only records the signal;
// commit() raises it again when the set is complete.
std::atomic<int> g_committing{0};
std::atomic<int> g_deferred_signal{0};

extern "C" void remove_temporaries_and_die(int sig) {
  if (g_committing.load() != 0) {
    g_deferred_signal.store(sig);
    return;
  }
  kill_child_groups();
  for (auto& sl : g_slots)
    if (sl.state.load() == 2) ::unlink(sl.path);
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

std::string errno_text(int e) { return std::strerror(e); }

/// write(2) until done; returns 0 or the errno of the failure.
int write_all(int fd, std::string_view data) {
  std::size_t done = 0;
  while (done < data.size()) {
    const ssize_t w = ::write(fd, data.data() + done, data.size() - done);
    if (w < 0) {
      if (errno == EINTR) continue;
      return errno;
    }
    done += static_cast<std::size_t>(w);
  }
  return 0;
}

}  // namespace

fs::path unique_temp_path(const fs::path& target) {
  static std::mutex mu;
  static std::mt19937_64 rng{std::random_device{}()};
  unsigned long long r;
  {
    std::lock_guard<std::mutex> lock(mu);
    r = rng();
  }
  char suffix[64];
  std::snprintf(suffix, sizeof suffix, ".%ld-%012llx.tmp", static_cast<long>(::getpid()), r & 0xffffffffffffULL);
  std::string name;
  name.append(1, '.').append(target.filename().string()).append(suffix);
  return target.parent_path() / name;
}

TempPath::TempPath(const fs::path& target) : path_(unique_temp_path(target)), slot_(claim_slot(path_)) {}

TempPath::~TempPath() {
  if (slot_ < 0 && path_.empty()) return;
  if (!path_.empty()) ::unlink(path_.c_str());
  free_slot(slot_);
}

void TempPath::release() noexcept {
  free_slot(slot_);
  slot_ = -1;
  path_.clear();
}

namespace {
/// `content` into the temporary `tmp` (created exclusively), flushed. @throws IoError naming `path`.
void write_temporary(const TempPath& tmp, const fs::path& path, std::string_view content) {
  const int fd = ::open(tmp.path().c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) throw IoError("cannot write " + quoted(path) + ": " + errno_text(errno));
  int err = write_all(fd, content);
  if (err == 0 && ::fsync(fd) != 0 && errno != EINVAL) err = errno;  // EINVAL: e.g. /dev/shm-like files
  if (::close(fd) != 0 && err == 0) err = errno;
  if (err != 0) throw IoError("cannot write " + quoted(path) + ": " + errno_text(err));
}
}  // namespace

void write_file_atomic(const fs::path& path, std::string_view content) {
  TempPath tmp(path);
  write_temporary(tmp, path, content);
  if (::rename(tmp.path().c_str(), path.c_str()) != 0)
    throw IoError("cannot write " + quoted(path) + ": rename failed: " + errno_text(errno));
  tmp.release();
}

void install_signal_cleanup() {
  static std::once_flag once;
  std::call_once(once, [] {
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
      struct sigaction sa {};
      sa.sa_handler = remove_temporaries_and_die;
      sigemptyset(&sa.sa_mask);
      sa.sa_flags = SA_RESETHAND;
      ::sigaction(sig, &sa, nullptr);
    }
    // Over a file-size limit (ulimit -f, a quota) the kernel sends SIGXFSZ, whose default action
    // kills the process with the temporary left behind; ignored, the write fails with EFBIG and
    // the I/O error path (exit 4, temporaries removed) takes over.
    ::signal(SIGXFSZ, SIG_IGN);
    // Inherited as ignored, SIGCHLD would make waitpid() fail with ECHILD (children reaped by
    // the kernel): the isolated controller and the load probe need their exit status.
    ::signal(SIGCHLD, SIG_DFL);
  });
}

bool prepare_output_dir(const fs::path& dir, std::string_view option) {
  const std::string what = std::string(option) + " " + quoted(dir);
  if (dir.empty()) throw InputError(std::string(option) + ": the output directory must not be empty");
  std::error_code ec;
  const bool created = fs::create_directories(dir, ec);
  if (ec) throw InputError(what + ": cannot create the output directory: " + ec.message());
  if (!fs::is_directory(dir, ec)) throw InputError(what + ": exists and is not a directory");
  TempPath probe(dir / "qsfv-write-probe");
  const int fd = ::open(probe.path().c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) throw InputError(what + ": the output directory is not writable: " + errno_text(errno));
  ::close(fd);
  return created;
}

OutputDir::OutputDir(const fs::path& dir, std::string_view option) : dir_(dir) {
  created_ = prepare_output_dir(dir, option);
  started_ = fs::file_time_type::clock::now();
}

OutputDir::~OutputDir() {
  staged_.clear();  // removes the temporaries of a failed invocation
  if (committed_) return;
  for (const auto& f : written_) ::unlink(f.c_str());
  std::error_code ec;
  if (!stems_.empty()) {
    for (const auto& e : fs::directory_iterator(dir_, ec)) {
      const std::string name = e.path().filename().string();
      for (const auto& stem : stems_)
        if (name.rfind(stem + ".", 0) == 0 && e.is_regular_file(ec) && e.last_write_time(ec) >= started_)
          ::unlink(e.path().c_str());
    }
  }
  if (created_ && fs::is_empty(dir_, ec)) fs::remove(dir_, ec);
}

void OutputDir::stage(const fs::path& file, std::string_view content) {
  auto tmp = std::make_unique<TempPath>(file);
  write_temporary(*tmp, file, content);
  staged_.emplace_back(file, std::move(tmp));
}

void OutputDir::commit() {
  sigset_t held, before;
  sigemptyset(&held);
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&held, sig);
  ::pthread_sigmask(SIG_BLOCK, &held, &before);
  g_committing.store(1);
  int err = 0;
  std::string failed, replaced;
  for (auto& [target, tmp] : staged_) {
    if (::rename(tmp->path().c_str(), target.c_str()) != 0) {
      err = errno, failed = target.string();
      break;
    }
    replaced += (replaced.empty() ? "" : ", ") + target.filename().string();
    tmp->release();
  }
  staged_.clear();  // what was not renamed is removed
  committed_ = err == 0;
  g_committing.store(0);
  ::pthread_sigmask(SIG_SETMASK, &before, nullptr);
  if (const int sig = g_deferred_signal.exchange(0); sig != 0) ::raise(sig);  // after the set is complete
  if (err != 0)
    throw IoError("cannot write '" + failed + "': rename failed: " + errno_text(err) +
                  (replaced.empty() ? std::string() : "; " + std::string(OutputDir::kReplacedBeforeFailure) + ": " + replaced));
}

fs::path OutputDir::file(std::string_view name, std::string_view what) const {
  require_safe_name(name, what);
  return dir_ / std::string(name);
}

std::string not_a_regular_file(const fs::path& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    if (errno == ELOOP) return "is a symbolic link loop";
    return "cannot open file: " + errno_text(errno);
  }
  if (S_ISREG(st.st_mode)) return "";
  if (S_ISDIR(st.st_mode)) return "is a directory, not a file";
  if (S_ISFIFO(st.st_mode)) return "is a FIFO, not a file";
  if (S_ISCHR(st.st_mode) || S_ISBLK(st.st_mode)) return "is a device, not a file";
  if (S_ISSOCK(st.st_mode)) return "is a socket, not a file";
  return "is not a regular file";
}

std::string read_input_file(const fs::path& path, std::size_t max_bytes) {
  struct stat st {};
  if (const std::string why = not_a_regular_file(path); !why.empty()) throw InputError(path.string() + ": " + why);
  if (::stat(path.c_str(), &st) != 0) throw InputError(path.string() + ": cannot open file: " + errno_text(errno));
  if (static_cast<std::size_t>(st.st_size) > max_bytes)
    throw InputError(path.string() + ": file is larger than " + std::to_string(max_bytes >> 20) + " MiB");
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) throw InputError(path.string() + ": cannot open file: " + errno_text(errno));
  std::string out;
  char buf[65536];
  for (;;) {
    const ssize_t r = ::read(fd, buf, sizeof buf);
    if (r < 0) {
      if (errno == EINTR) continue;
      const int e = errno;
      ::close(fd);
      throw InputError(path.string() + ": read error: " + errno_text(e));
    }
    if (r == 0) break;
    out.append(buf, static_cast<std::size_t>(r));
    if (out.size() > max_bytes) {
      ::close(fd);
      throw InputError(path.string() + ": file is larger than " + std::to_string(max_bytes >> 20) + " MiB");
    }
  }
  ::close(fd);
  return out;
}

bool is_safe_name(std::string_view name) {
  if (name.empty() || name.size() > 100 || name.front() == '.' || name.front() == '-') return false;
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
                    c == '_' || c == '-' || c == '+';
    if (!ok) return false;
  }
  return true;
}

void require_safe_name(std::string_view name, std::string_view where) {
  if (!is_safe_name(name))
    throw InputError(std::string(where) + ": '" + std::string(name.substr(0, 120)) + (name.size() > 120 ? "…" : "") +
                     "' is not a safe file name (1-100 characters of A-Z a-z 0-9 . _ + -, not starting with . or -)");
}

std::filesystem::path source_dir() {
#ifdef QSFV_SOURCE_DIR
  return std::filesystem::path(QSFV_SOURCE_DIR);
#else
  return std::filesystem::current_path();
#endif
}

std::string shipped_path(const std::string& given) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path p(given);
  if (given.empty() || p.is_absolute() || fs::exists(p, ec)) return given;
  if (given.find("..") != std::string::npos) return given;  // only files inside the checkout
  const fs::path shipped = source_dir() / p;
  return fs::is_regular_file(shipped, ec) ? shipped.string() : given;
}

}  // namespace core

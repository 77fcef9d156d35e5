#include "core/process.hpp"

#include "core/files.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <iostream>
#include <streambuf>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

extern char** environ;

namespace core {

namespace fs = std::filesystem;

std::string find_executable(const std::string& name) {
  if (name.empty()) return {};
  auto executable = [](const fs::path& p) {
    std::error_code ec;
    return fs::is_regular_file(p, ec) && ::access(p.c_str(), X_OK) == 0;
  };
  if (name.find('/') != std::string::npos) return executable(name) ? name : std::string();
  const char* path = std::getenv("PATH");
  if (path == nullptr) return {};
  std::string_view pv(path);
  std::size_t i = 0;
  while (i <= pv.size()) {
    const std::size_t j = std::min(pv.find(':', i), pv.size());
    const fs::path dir(std::string(pv.substr(i, j - i)));
    const fs::path cand = (dir.empty() ? fs::path(".") : dir) / name;
    if (executable(cand)) return fs::absolute(cand).string();
    i = j + 1;
  }
  return {};
}

pid_t spawn_process(const std::vector<std::string>& argv_in, const fs::path& cwd, const fs::path& log) {
  if (argv_in.empty()) throw std::runtime_error("spawn_process: empty argv");
  const std::string exe = find_executable(argv_in[0]);
  if (exe.empty()) throw std::runtime_error("cannot start '" + argv_in[0] + "': not found on PATH");
  std::vector<std::string> args = argv_in;
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const fs::path log_abs = fs::absolute(log);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, log_abs.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  if (!cwd.empty()) posix_spawn_file_actions_addchdir_np(&fa, cwd.c_str());
  pid_t pid = -1;
  const int rc = ::posix_spawn(&pid, exe.c_str(), &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) throw std::runtime_error("cannot start '" + exe + "': " + std::strerror(rc));
  return pid;
}

namespace {
std::array<std::atomic<pid_t>, 64> g_child_groups{};

/// std::cout's buffer once keep_stdout_for_results() moved it: writes to one descriptor.
class FdBuf : public std::streambuf {
 public:
  explicit FdBuf(int fd) : fd_(fd) { setp(buf_, buf_ + sizeof buf_); }

 protected:
  int overflow(int c) override {
    if (sync() != 0) return traits_type::eof();
    if (c != traits_type::eof()) {
      *pptr() = static_cast<char>(c);
      pbump(1);
    }
    return traits_type::not_eof(c);
  }
  int sync() override {
    const char* p = pbase();
    while (p < pptr()) {
      const ssize_t w = ::write(fd_, p, static_cast<std::size_t>(pptr() - p));
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) return -1;
      p += w;
    }
    setp(buf_, buf_ + sizeof buf_);
    return 0;
  }

 private:
  int fd_;
  char buf_[8192];
};
}  // namespace

void register_child_group(pid_t pgid) noexcept {
  for (auto& g : g_child_groups) {
    pid_t free = 0;
    if (g.compare_exchange_strong(free, pgid)) return;
  }
}

void unregister_child_group(pid_t pgid) noexcept {
  for (auto& g : g_child_groups) {
    pid_t mine = pgid;
    if (g.compare_exchange_strong(mine, 0)) return;
  }
}

void kill_child_groups() noexcept {
  for (auto& g : g_child_groups) {
    const pid_t p = g.load();
    if (p > 0) ::kill(-p, SIGKILL);
  }
}

void keep_stdout_for_results() {
  static bool done = false;
  if (done) return;
  std::cout.flush();
  std::fflush(stdout);
  const int results = ::fcntl(STDOUT_FILENO, F_DUPFD_CLOEXEC, 3);
  if (results < 0 || ::dup2(STDERR_FILENO, STDOUT_FILENO) < 0)
    throw std::runtime_error(std::string("cannot separate stdout from the controller library: ") + std::strerror(errno));
  static FdBuf* buf = new FdBuf(results);  // never freed: std::cout flushes into it at exit
  std::cout.rdbuf(buf);
  done = true;
}

int wait_process(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) throw std::runtime_error(std::string("waitpid failed: ") + std::strerror(errno));
  }
  return status;
}

bool exited_ok(int status) { return WIFEXITED(status) && WEXITSTATUS(status) == 0; }

std::string describe_status(int status) {
  if (WIFEXITED(status)) return "exit " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return "killed by signal " + std::to_string(WTERMSIG(status));
  return "status " + std::to_string(status);
}

std::string shell_word(const std::string& word) {
  const bool plain = !word.empty() && word.find_first_not_of(
                                          "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-+=./:,@") == std::string::npos;
  if (plain) return word;
  std::string q = "'";
  for (const char c : word) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string job_command(const std::string& job) {
  if (const char* launcher = std::getenv("QSFV_LAUNCHER"); launcher && launcher[0] == '/') {
    struct stat st {};
    if (::stat(launcher, &st) == 0 && S_ISREG(st.st_mode)) return shell_word(launcher) + " " + job;
  }
  const std::string sibling = job_executable(job);
  return sibling.empty() ? job : shell_word(sibling);
}

std::string job_executable(const std::string& job) {
  std::array<char, 4096> buf{};
  const ssize_t n = ::readlink("/proc/self/exe", buf.data(), buf.size() - 1);
  if (n <= 0) return {};
  const std::string exe(buf.data(), static_cast<std::size_t>(n));
  const std::string sibling = exe.substr(0, exe.rfind('/') + 1) + job;
  return ::access(sibling.c_str(), X_OK) == 0 ? sibling : std::string();
}

std::string gnuplot_quote(std::string_view text) {
  // Double quotes: a single-quoted gnuplot string cannot hold two consecutive apostrophes (its ''
  // escape works once: 'x''''y' is a syntax error). Inside double quotes \ and " are escaped, and
  // a backquote, which gnuplot would run as a shell command there, is written as the octal escape
  // \140, so the script line itself never contains one.
  std::string out = "\"";
  for (const char c : text) {
    if (c == '\\' || c == '"') out += '\\', out += c;
    else if (c == '`') out += "\\140";
    else if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) out += ' ';
    else out += c;
  }
  return out + "\"";
}

namespace {

std::string head_of_file(const fs::path& p, std::size_t max) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  std::string s = ss.str();
  if (s.size() > max) s = s.substr(0, max) + "…";
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

}  // namespace

std::string render_gnuplot(const fs::path& out_file, std::string_view script) {
  const fs::path dir = out_file.has_parent_path() ? out_file.parent_path() : fs::path(".");
  TempPath img(out_file), gp(out_file.string() + ".gp"), log(out_file.string() + ".log");
  try {
    write_file_atomic(gp.path(), script);
  } catch (const IoError& e) {
    return e.what();
  }
  // gnuplot runs in `dir`: the script and the output are named relative to it.
  const std::vector<std::string> argv = {"gnuplot", "-e", "outfile = " + gnuplot_quote(img.path().filename().string()),
                                         gp.path().filename().string()};
  int status = 0;
  try {
    status = wait_process(spawn_process(argv, dir, log.path()));
  } catch (const std::exception& e) {
    return std::string("gnuplot: ") + e.what();
  }
  std::error_code ec;
  if (!exited_ok(status) || !fs::exists(img.path(), ec) || fs::file_size(img.path(), ec) == 0)
    return "gnuplot failed (" + describe_status(status) + "): " + head_of_file(log.path(), 600);
  if (::rename(img.path().c_str(), out_file.c_str()) != 0)
    return "cannot rename the figure to '" + out_file.string() + "': " + std::strerror(errno);
  img.release();
  return "";
}

}  // namespace core

// core/process.hpp — starting helper programs (gnuplot) without a shell.
//
// Programs are started with posix_spawn: arguments are passed as an argv array, never through
// a shell string, so no character in a path (', ;, $(), spaces) can run anything. The child's
// working directory is set by the spawn itself, so scripts refer to files by plain names.
// Text that must appear inside a gnuplot script goes through gnuplot_quote().
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace core {

/// The executable `name` would run as: `name` itself if it contains '/', else the first match
/// on PATH; "" when there is none.
std::string find_executable(const std::string& name);

/// Starts argv[0] (resolved with find_executable) with working directory `cwd`, stdin from
/// /dev/null and stdout+stderr to `log` (created/truncated). @throws std::runtime_error if the
/// program cannot be started.
pid_t spawn_process(const std::vector<std::string>& argv, const std::filesystem::path& cwd,
                    const std::filesystem::path& log);

/// Process groups SIGKILLed when qsfv dies of SIGINT/SIGTERM/SIGHUP (install_signal_cleanup): the
/// isolated controller's child and whatever it forked must not outlive verify. At most 64 at once.
void register_child_group(pid_t pgid) noexcept;
void unregister_child_group(pid_t pgid) noexcept;
/// SIGKILL every registered group (async-signal-safe; called by the signal handler).
void kill_child_groups() noexcept;

/// From now on file descriptor 1 is stderr and std::cout writes to the original stdout: text that
/// a loaded library prints (printf, puts, std::cout of its own) goes to stderr and can never mix
/// with qsfv's results (e.g. `--quiet` JSON) on stdout. Idempotent.
void keep_stdout_for_results();

/// Waits for `pid` (retrying on EINTR); returns the raw wait status.
int wait_process(pid_t pid);

/// True if a raw wait status means "exited with status 0".
bool exited_ok(int status);
/// "exit 3", "killed by signal 9", … for messages.
std::string describe_status(int status);

/// `word` as a POSIX shell reads it back: unchanged when it has only A-Z a-z 0-9 and _-+=./:,@,
/// else single-quoted (a ' inside becomes '\''). For commands printed for the user to paste.
std::string shell_word(const std::string& word);

/// How the user runs another qsfv job, as a command that works as printed from their directory
/// (for "next:" hints): the launcher script `qsfv JOB` when this job was started through it
/// (it exports QSFV_LAUNCHER, its absolute path), else the job binary beside this one
/// (/proc/self/exe's directory), absolute and shell-quoted; the bare job name if neither is known.
std::string job_command(const std::string& job);
/// The job binary beside this one (/proc/self/exe's directory), absolute; "" when there is none.
std::string job_executable(const std::string& job);

/// A gnuplot double-quoted string literal that gnuplot reads back as exactly `text`: backslash
/// and double quote are backslash-escaped, a backquote (command substitution inside double quotes)
/// becomes the octal escape 140, control characters become spaces (a newline would end the command).
std::string gnuplot_quote(std::string_view text);

/// Renders one figure: runs gnuplot on `script` in the directory of `out_file`. The script must
/// `set output outfile` (the variable is defined to a unique temporary name) and refer to its
/// data files by names relative to that directory. On success the temporary is renamed to
/// `out_file` and "" is returned; otherwise nothing is left and the reason (exit status and the
/// start of gnuplot's messages) is returned. Returns a reason too when gnuplot is not installed.
std::string render_gnuplot(const std::filesystem::path& out_file, std::string_view script);

}  // namespace core

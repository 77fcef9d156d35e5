// core/files.hpp — the one way qsfv reads inputs and writes results.
//
// Writes: every result file goes through write_file_atomic(): the bytes are written to a unique
// hidden temporary beside the target (`.NAME.<pid>-<random>.tmp`), flushed to disk, and renamed
// over the target. A reader therefore sees the old file or the complete new one, never a part;
// two processes writing the same target never share a temporary (last writer wins, each final
// file complete); a failed write (disk full, read-only, removed directory) removes the
// temporary and throws IoError naming the file and the reason.
//
// Signals: install_signal_cleanup() makes SIGINT/SIGTERM/SIGHUP remove every temporary that a
// TempPath still holds before the process dies with the signal, so an interrupted run leaves
// nothing behind.
//
// Reads: read_input_file() accepts regular files only (a FIFO would block forever, a directory
// reads as empty), bounded in size.
#pragma once

#include "core/errors.hpp"

#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace core {

/// A unique temporary path in the directory of `target`: `<dir>/.<name>.<pid>-<random>.tmp`.
std::filesystem::path unique_temp_path(const std::filesystem::path& target);

/// A temporary path registered for removal on SIGINT/SIGTERM/SIGHUP and removed when this
/// object dies unless release()d (after a successful rename). At most kMaxTempPaths at once.
class TempPath {
 public:
  static constexpr int kMaxTempPaths = 512;  // staged files of one invocation (2 per scenario) and more
  explicit TempPath(const std::filesystem::path& target);
  ~TempPath();
  TempPath(const TempPath&) = delete;
  TempPath& operator=(const TempPath&) = delete;
  const std::filesystem::path& path() const noexcept { return path_; }
  /// The file was renamed away: nothing to remove any more.
  void release() noexcept;

 private:
  std::filesystem::path path_;
  int slot_ = -1;
};

/// Writes `content` to `path` atomically (see the file comment). The parent directory must
/// exist. @throws IoError naming `path` and the system's reason.
void write_file_atomic(const std::filesystem::path& path, std::string_view content);

/// Installs the SIGINT/SIGTERM/SIGHUP handlers that remove registered temporaries (idempotent).
void install_signal_cleanup();

/// Creates `dir` (and parents) if missing and proves it writable by creating and removing a
/// temporary in it, before any work is done. @throws InputError "`option` 'dir': reason".
/// @returns true if it created the directory.
bool prepare_output_dir(const std::filesystem::path& dir, std::string_view option = "--out");

/// The output directory of one invocation and the result files it wrote. Created (and proven
/// writable) by the constructor, before any work. Unless commit() is called — i.e. when the
/// invocation fails — the destructor removes the files recorded with wrote() and, if the
/// constructor created the directory, the directory when it is empty again: a failed run
/// leaves no result file behind.
class OutputDir {
 public:
  /// @throws InputError "`option` 'dir': reason" (not creatable, not a directory, read-only).
  explicit OutputDir(const std::filesystem::path& dir, std::string_view option = "--out");
  ~OutputDir();
  OutputDir(const OutputDir&) = delete;
  OutputDir& operator=(const OutputDir&) = delete;
  const std::filesystem::path& path() const noexcept { return dir_; }
  /// `dir/name` after require_safe_name(name, what).
  std::filesystem::path file(std::string_view name, std::string_view what = "output file name") const;
  void wrote(const std::filesystem::path& file) { written_.push_back(file); }
  /// On failure, also remove the regular files `dir/stem.*` modified since construction (for
  /// writers that produce several files of one stem).
  void expect_stem(std::string stem) { stems_.push_back(std::move(stem)); }
  /// Writes `content` now to a hidden temporary beside `file` (checked, flushed) and renames it
  /// over `file` only at commit(): until then an earlier `file` stays as it was, so a failure or a
  /// signal before the commit leaves the previous results in place and no temporary.
  /// @throws IoError naming `file`.
  void stage(const std::filesystem::path& file, std::string_view content);
  /// The words commit()'s IoError uses when some files were already renamed (for callers that
  /// would otherwise say "nothing was kept").
  static constexpr const char* kReplacedBeforeFailure = "replaced before the failure (complete new files)";
  /// Renames every staged file over its target, in order, with SIGINT/SIGTERM/SIGHUP held back
  /// meanwhile (the new set is complete or the old one untouched), and keeps the files recorded
  /// with wrote(). @throws IoError if a rename fails (the files renamed before it are complete).
  void commit();

 private:
  std::filesystem::path dir_;
  bool created_ = false, committed_ = false;
  std::vector<std::filesystem::path> written_;
  std::vector<std::pair<std::filesystem::path, std::unique_ptr<TempPath>>> staged_;
  std::vector<std::string> stems_;
  std::filesystem::file_time_type started_;
};

/// Default bound on an input file (scenario, gains, objective, baseline): 16 MiB.
inline constexpr std::size_t kMaxInputBytes = std::size_t{16} << 20;

/// "" when `path` is a regular file (after symbolic links), else what it is instead, for a
/// message: "cannot open file: No such file or directory" (the system's reason), "is a directory,
/// not a file", "is a symbolic link loop", "is a FIFO, not a file", "is a device, not a file", ….
std::string not_a_regular_file(const std::filesystem::path& path);

/// The qsfv checkout this program was built from (absolute; its shipped campaigns, gains files,
/// objectives and example logs live there).
std::filesystem::path source_dir();
/// A file the user names: as given when it exists from where they are, or when it is absolute;
/// else, when the relative path names a file shipped in the checkout (verify/campaigns/…,
/// examples/…, gain_opt/examples/…), that file by absolute path — so commands with the README's
/// repository-relative paths work from any directory. Anything else is returned unchanged (the
/// job's own error then names it).
std::string shipped_path(const std::string& given);

/// The content of a regular file of at most `max_bytes`. @throws InputError naming the path
/// ("cannot open", "is a directory, not a file", "is not a regular file", "larger than …").
std::string read_input_file(const std::filesystem::path& path, std::size_t max_bytes = kMaxInputBytes);

/// True for a name usable as one file-name component inside an output directory: 1–100
/// characters from [A-Za-z0-9._+-], not starting with '.' or '-' (so never "..", never hidden,
/// never an option).
bool is_safe_name(std::string_view name);

/// Throws InputError("`where`: 'name' is not a safe file name …") unless is_safe_name(name).
void require_safe_name(std::string_view name, std::string_view where);

}  // namespace core

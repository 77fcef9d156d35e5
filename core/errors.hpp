// core/errors.hpp — the two error kinds every job maps to an exit code.
//
//   InputError  bad input or usage: a file, field or option with a value that cannot be used.
//               The message names the file (or option), the field and the value. Exit code 2.
//   IoError     the output could not be written (disk full, read-only, removed directory):
//               nothing partial is left under a final name. Exit code 4.
// Internal errors (a bug) remain std::exception and exit 3.
#pragma once

#include <exception>
#include <iosfwd>
#include <stdexcept>

namespace core {

struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct IoError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Exit codes shared by verify, domain, gain_opt and report (README "Exit codes").
enum ExitCode : int { kExitPass = 0, kExitCheckFailed = 1, kExitInput = 2, kExitInternal = 3, kExitIo = 4 };

/// The exit code of the exception `ep` — InputError (also a model's ParamError) 2, IoError 4, any
/// other 3 — and, when `print`, its message on stderr: "JOB: error: …" ("JOB: internal error: …"
/// for a bug). An IoError says that no result file of the invocation was kept, unless its message
/// already says which files were replaced (core::OutputDir::commit). `err`: std::cerr when null.
/// The one mapping every job uses.
int exit_code_of(const char* job, const std::exception_ptr& ep, bool print = true, std::ostream* err = nullptr);

}  // namespace core

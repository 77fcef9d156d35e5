// core/errors.cpp — the one mapping from an error to an exit code and a message (core/errors.hpp).
#include "core/errors.hpp"

#include "core/files.hpp"

#include <iostream>
#include <sstream>
#include <string>

namespace core {

int exit_code_of(const char* job, const std::exception_ptr& ep, bool print, std::ostream* err) {
  std::ostringstream msg;
  int code = kExitInternal;
  try {
    std::rethrow_exception(ep);
  } catch (const InputError& e) {
    msg << job << ": error: " << e.what(), code = kExitInput;
  } catch (const IoError& e) {
    const bool partly = std::string(e.what()).find(OutputDir::kReplacedBeforeFailure) != std::string::npos;
    msg << job << ": error: " << e.what() << (partly ? "" : " (no result file of this invocation was kept)"), code = kExitIo;
  } catch (const std::exception& e) {
    msg << job << ": internal error: " << e.what();
  } catch (...) {
    msg << job << ": internal error: an exception that is not a std::exception";
  }
  if (print) (err ? *err : std::cerr) << msg.str() << "\n";
  return code;
}

}  // namespace core

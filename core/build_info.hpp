// core/build_info.hpp — where this build came from (recorded in every result file).
#pragma once

namespace core {

/// `git describe --always --dirty --tags` of the checkout at configure time, or "unknown".
const char* git_describe();

}  // namespace core

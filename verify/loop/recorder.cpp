// verify/loop/recorder.cpp — the non-template parts of verify/loop/recorder.hpp.
#include "verify/loop/recorder.hpp"

namespace verify {

void accumulate(CvodeStats& a, const CvodeStats& b) {
  a.steps += b.steps, a.rhs_evals += b.rhs_evals, a.err_test_fails += b.err_test_fails;
  a.nonlin_iters += b.nonlin_iters, a.root_evals += b.root_evals;
}

void stop_on_error(RunData& run, const char* what, const std::exception& e, double t) {
  run.completed = false;
  run.stop_reason = std::string(what) + e.what() + " near t = " + std::to_string(t);
}

}  // namespace verify

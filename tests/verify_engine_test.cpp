// verify with the compiled QSF against verify with the generic evaluator (QSFV_QSF=reference), and
// the solver statistics that say where the QSF evaluations go.
//
//   SameRunBothEngines.<scenario>   every check value, the stop time and the integrator statistics
//                                   are identical (the compiled program rounds like the generic one)
//   EvaluationCounts                the per-caller counts add up to the total; the RHS count never
//                                   exceeds the integrator's RHS evaluations; the log count never
//                                   exceeds the samples
//   ParameterOverrideRunsReference  with --param the program does not match: the generic engine runs
#include "verify/run/run.hpp"
#include "verify/config/scenario.hpp"

#include <gtest/gtest.h>

#include <cstdlib>

namespace {

verify::RunData run(const std::string& model, const std::string& scenario, bool reference,
                    verify::RunOptions opt = {}) {
  if (reference) ::setenv("QSFV_QSF", "reference", 1);
  verify::RunData r = verify::run_scenario(verify::builtin_scenario(model, scenario), opt);
  ::unsetenv("QSFV_QSF");
  return r;
}

void expect_same_run(const std::string& model, const std::string& scenario) {
  const verify::RunData a = run(model, scenario, false), b = run(model, scenario, true);
  EXPECT_EQ(a.solver.qsf_engine, "compiled");
  EXPECT_EQ(b.solver.qsf_engine, "reference");
  EXPECT_EQ(a.t_end, b.t_end);
  EXPECT_EQ(a.solver.steps, b.solver.steps);
  EXPECT_EQ(a.solver.rhs_evals, b.solver.rhs_evals);
  EXPECT_EQ(a.solver.qsf_evals, b.solver.qsf_evals);
  ASSERT_EQ(a.checks.size(), b.checks.size());
  for (std::size_t i = 0; i < a.checks.size(); ++i) {
    EXPECT_EQ(a.checks[i].name, b.checks[i].name);
    EXPECT_EQ(a.checks[i].value, b.checks[i].value) << model << "/" << scenario << " " << a.checks[i].name;
  }
  EXPECT_EQ(a.u, b.u);
}

TEST(SameRunBothEngines, SlsStabilize) { expect_same_run("sls", "stabilize"); }
TEST(SameRunBothEngines, QuadrotorFigure8) { expect_same_run("quadrotor", "figure8"); }
TEST(SameRunBothEngines, PvtolCircle) { expect_same_run("pvtol", "circle"); }
TEST(SameRunBothEngines, CarThesisCircle) { expect_same_run("car", "thesis-circle"); }

TEST(EvaluationCounts, AddUpAndStayWithinTheirSources) {
  const verify::RunData r = run("sls", "stabilize", false);
  const auto& s = r.solver;
  EXPECT_EQ(s.qsf_evals_rhs + s.qsf_evals_roots + s.qsf_evals_log, s.qsf_evals);
  EXPECT_GT(s.qsf_evals_rhs, 0);
  EXPECT_LE(s.qsf_evals_rhs, s.rhs_evals);
  EXPECT_GT(s.qsf_evals_roots, 0);
  EXPECT_LE(s.qsf_evals_log, static_cast<long>(r.t.size()) + 1);  // + the initial-state check
}

TEST(EvaluationCounts, ParameterOverrideRunsReference) {
  verify::RunOptions opt;
  opt.params["m_L"] = 0.2;
  const verify::RunData r = run("sls", "stabilize", false, opt);
  EXPECT_EQ(r.solver.qsf_engine, "reference");
}

}  // namespace

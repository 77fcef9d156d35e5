// The hot paths allocate nothing: the QSF evaluator (both models) and the closed-loop right-hand
// side (QSF + reference jets + plant). Counted by replacing the global operator new.
// The replaced global operator new/delete below pair malloc with free on purpose.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

#include "qsf/gains.hpp"
#include "verify/loop/closed_loop.hpp"
#include "verify/loop/cvode.hpp"
#include "registry/registry.hpp"
#include "verify/config/scenario.hpp"

#include "registry/compiled.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

namespace {
std::atomic<long> g_allocations{0};
}

void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
// The nothrow forms too: the standard library (e.g. std::stable_sort's temporary buffer) pairs
// operator new(n, nothrow) with the plain operator delete, which is replaced above, so both
// sides of every pair must be ours (AddressSanitizer reports the mix as alloc-dealloc-mismatch).
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  ++g_allocations;
  return std::malloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return operator new(n, t); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }

namespace {

std::vector<Eigen::VectorXd> gains_for(const qsf::Structure& S, double pole) {
  std::vector<Eigen::VectorXd> g;
  for (int o : S.orders) g.push_back(qsf::chain_gains(qsf::ChainPoles(o, pole)));
  return g;
}

TEST(NoAlloc, CounterSeesAllocations) {
  const long before = g_allocations.load();
  auto* v = new std::vector<double>(100);
  EXPECT_GE(g_allocations.load() - before, 2);  // the vector object and its buffer
  delete v;
}

// Both engines: the generic Taylor-mode evaluator and the compiled program (registry/compiled.hpp).
class NoAllocEngine : public ::testing::TestWithParam<bool> {};

TEST_P(NoAllocEngine, SlsEvaluatorAllocatesNothing) {
  const models::SlungLoad model;
  const auto S = qsf::analyze(model);
  registry::Evaluator<models::SlungLoad> ev(model, S, gains_for(S, -1.5));
  if (GetParam()) {
    ASSERT_TRUE(registry::attach_compiled(ev));
  }
  Eigen::Matrix<double, 16, 1> x = Eigen::Matrix<double, 16, 1>::Zero();
  x(0) = 0.3, x(2) = -9.7, x(3) = 0.1, x(4) = -0.05, x(5) = 0.02, x(11) = 0.1;
  registry::Evaluator<models::SlungLoad>::RefDerivs yd = registry::Evaluator<models::SlungLoad>::RefDerivs::Zero();
  yd(2, 0) = -10;
  registry::Evaluator<models::SlungLoad>::Result r;
  ev.evaluate(x, yd, r);  // warm up
  const long before = g_allocations.load();
  for (int i = 0; i < 50; ++i) {
    x(6) = 0.001 * i;
    ev.evaluate(x, yd, r);
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_TRUE(std::isfinite(r.u(0)));
}

TEST_P(NoAllocEngine, CarEvaluatorAllocatesNothing) {
  const models::KinematicCar model;
  const auto S = qsf::analyze(model);
  registry::Evaluator<models::KinematicCar> ev(model, S, gains_for(S, -0.5));
  if (GetParam()) {
    ASSERT_TRUE(registry::attach_compiled(ev));
  }
  Eigen::Vector4d x(0.5, 0.5, 0.2, 0.1);
  registry::Evaluator<models::KinematicCar>::RefDerivs yd = registry::Evaluator<models::KinematicCar>::RefDerivs::Zero();
  yd(0, 1) = 1.0;
  registry::Evaluator<models::KinematicCar>::Result r;
  ev.evaluate(x, yd, r);
  const long before = g_allocations.load();
  for (int i = 0; i < 50; ++i) {
    x(2) = 0.2 + 0.001 * i;
    ev.evaluate(x, yd, r);
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
}

TEST_P(NoAllocEngine, ClosedLoopRightHandSideAllocatesNothing) {
  const verify::Scenario sc = verify::builtin_scenario("sls", "figure8");
  const models::SlungLoad model;
  const auto S = qsf::analyze(model);
  std::vector<Eigen::VectorXd> g;
  for (const auto& ch : sc.poles) g.push_back(qsf::chain_gains(ch));
  registry::Evaluator<models::SlungLoad> ev(model, S, g);
  if (GetParam()) {
    ASSERT_TRUE(registry::attach_compiled(ev));
  }
  verify::QsfController<models::SlungLoad, registry::ModelTrait<models::SlungLoad>::jet_order> ctrl(ev, sc.reference);
  verify::Actuator<4> act;
  verify::ClosedLoopSystem<models::SlungLoad, registry::ModelTrait<models::SlungLoad>::jet_order> sys(
      model, ctrl, act, registry::ModelTrait<models::SlungLoad>::indicators());
  std::vector<double> y(17, 0.0), dy(17), gr(16);
  for (int i = 0; i < 16; ++i) y[i] = sc.x0[i];
  sys.rhs(0.0, y.data(), dy.data());
  long before = g_allocations.load();
  for (int i = 1; i < 20; ++i) {
    sys.rhs(0.01 * i, y.data(), dy.data());
    sys.roots(0.01 * i + 0.005, y.data(), gr.data());
  }
  EXPECT_EQ(g_allocations.load() - before, 0);

  // The sampled loop's integrator (own Dormand–Prince, Method::erk) on this loop: steps, root
  // checks at step ends and the restart that takes the caller's root values allocate nothing
  // (no root is crossed here, so the root search itself is not exercised).
  verify::Cvode cv(sys, 0.0, y.data(), {.method = verify::Method::erk});
  cv.advance_to(0.01, y.data());  // warm up (the first step's size is chosen here)
  before = g_allocations.load();
  for (int k = 2; k <= 20; ++k) {
    sys.roots(0.01 * (k - 1), y.data(), gr.data());
    cv.reinit(0.01 * (k - 1), y, gr);
    ASSERT_FALSE(cv.advance_to(0.01 * k, y.data()).root_found());
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_GT(cv.stats().steps, 0);
}

// The rhs through PX4's allocation where it saturates (stabilize-aggressive at t = 0,
// rotor 1 asked for 1.24): the desaturation runs on fixed-size vectors.
TEST_P(NoAllocEngine, Px4AllocationInTheRightHandSideAllocatesNothing) {
  using M = models::SlungLoad;
  const verify::Scenario sc = verify::builtin_scenario("sls", "stabilize-aggressive");
  const M model;
  const auto S = qsf::analyze(model);
  std::vector<Eigen::VectorXd> g;
  for (const auto& ch : sc.poles) g.push_back(qsf::chain_gains(ch));
  registry::Evaluator<M> ev(model, S, g);
  if (GetParam()) {
    ASSERT_TRUE(registry::attach_compiled(ev));
  }
  verify::QsfController<M, registry::ModelTrait<M>::jet_order> ctrl(ev, sc.reference);
  verify::RotorAllocationActuator<M> act(registry::rotorcraft::RotorAllocation{true, models::Px4Airmode::roll_pitch_yaw});
  verify::ClosedLoopSystem<M, registry::ModelTrait<M>::jet_order> sys(model, ctrl, act, registry::ModelTrait<M>::indicators());
  std::vector<double> y(17, 0.0), dy(17), gr(16);
  for (int i = 0; i < 16; ++i) y[i] = sc.x0[i];
  Eigen::Vector4d u;
  ctrl.input_for(0.0, Eigen::Map<const Eigen::Matrix<double, 16, 1>>(y.data()), u, verify::QsfCaller::rhs);
  bool saturated = false;
  (void)registry::rotorcraft::allocated_input(registry::rotorcraft::iris_rotors(), u, {true, models::Px4Airmode::roll_pitch_yaw}, &saturated);
  ASSERT_TRUE(saturated);  // the allocation really desaturates here
  sys.rhs(0.0, y.data(), dy.data());
  const long before = g_allocations.load();
  for (int i = 1; i < 20; ++i) {
    sys.rhs(0.001 * i, y.data(), dy.data());
    sys.roots(0.001 * i + 0.0005, y.data(), gr.data());
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
}

INSTANTIATE_TEST_SUITE_P(Engines, NoAllocEngine, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "compiled" : "reference"; });

}  // namespace

// Integral action on the flat-output chains (issue 27): ξ_i = ∫ (y_i − y_d,i) dt joins chain i as its
// first entry, ζ_i = [ξ_i, e_i, …, e_i^(ρ_i−1)], and the QSF makes e_i^(ρ_i) = K_i ζ_i (qsf/evaluator.hpp).
//   ExactLoopSweep              the continuous ideal loop with integral action, over models, scenarios,
//                               integral poles and starts off and on the reference: ζ(t) = exp(A_aug t) ζ(0)
//                               (linearity ≤ 1e−6) and every check passes; ξ is really integrated
//                               (ξ(T) against the trapezoid rule of the logged e)
//   PlantedSignErrorFails       the integral gain applied with the wrong sign (the claim keeps the
//                               design): linearity and decay fail, with their values
//   SlsSlowModeIsTheRealLoopsSlowestEigenvalue  the drag-unaware loop's slow approach to rest is the
//                               slowest eigenvalue of its Jacobian at rest (≈ −0.2 1/s vs designed −1.5)
//   HoverOffset*                a quadrotor in steady wind with rotor drag the QSF does not know:
//                               offset (k₂/k₀) d w / m without integral action (closed form), 0 with it;
//                               the SLS's offset (larger than that formula: the rod) is reported, 0 with it
//   SlsOffsetIsTheLinearSteadyState  the SLS's 6.08 m explained without time integration: at a rest
//                               state the real ż̃ = DΦ·f_real = 0 while the exact linearization gives
//                               DΦ·f_model = A_cl z̃, so z̃* = −A_cl⁻¹ DΦ (f_real − f_model) (DΦ·Δf by
//                               central differences of the QSF's z̃ along Δf) — the logged rest state's
//                               z̃ against that prediction
//   SampledForwardEuler         in the sampled loop ξ_{k+1} = ξ_k + T e_k: the logged ξ against the sum
//                               of the logged errors at the control instants
//   BadIntegralFields           exit-2 errors naming the field
//   (tests/report_integral_test.cpp: the file and the report's ξ figure)
#include "test_util.hpp"
#include "qsf/evaluator.hpp"
#include "qsf/gains.hpp"
#include "qsf/qsfa.hpp"
#include "registry/sls.hpp"
#include "verify/robust/disturbance.hpp"
#include "verify/config/scenario.hpp"
#include "verify/run/run.hpp"


#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace {

using qsfv_test::check;

verify::RunData run(const std::string& model, const std::string& scenario, const verify::RunOptions& opt) {
  return verify::run_scenario(verify::builtin_scenario(model, scenario), opt);
}

/// Column of ξ_i in /z (chains of length ρ_j + 1).
Eigen::Index xi_column(const verify::RunData& r, std::size_t i) {
  Eigen::Index c = 0;
  for (std::size_t j = 0; j < i; ++j) c += r.chain_length(j);
  return c;
}

double final_error(const verify::RunData& r, int i) { return r.y(r.y.rows() - 1, i) - r.yd(r.yd.rows() - 1, i); }

struct Case {
  const char* model;
  const char* scenario;
  std::optional<double> pole;  ///< --integral-pole (none: the default, each chain's slowest pole)
};

TEST(Integral, ExactLoopSweep) {
  const Case cases[] = {{"sls", "stabilize", {}},       {"sls", "stabilize", -0.5}, {"sls", "figure8", {}},
                        {"quadrotor", "stabilize", {}}, {"quadrotor", "figure8", -3.0}, {"car", "circle-on-track", {}},
                        {"pvtol", "step", {}},          {"sls_pm", "setpoint", {}}, {"sls_pm", "track", -1.0}};
  for (const Case& c : cases) {
    verify::RunOptions opt;
    opt.integral = true;
    opt.integral_pole = c.pole;
    const verify::RunData r = run(c.model, c.scenario, opt);
    const std::string label = std::string(c.model) + "/" + c.scenario + (c.pole ? " pole " + std::to_string(*c.pole) : "");
    ASSERT_TRUE(r.completed) << label << ": " << r.stop_reason;
    ASSERT_EQ(r.integral_poles.size(), r.orders.size()) << label;
    EXPECT_EQ(r.z.cols(), r.Acl.rows()) << label;
    // The verdicts an exact loop must pass whatever the design (tracking_final, inputs and margins
    // judge the design: a slower integral pole settles later, a new pole changes every gain).
    for (const char* name : {"completed", "linearity", "decay", "energy"}) {
      if (std::string(c.model) == "car" && std::string(name) == "energy") continue;  // the car has no energy
      EXPECT_TRUE(check(r, name).pass) << label << ": " << name << " = " << check(r, name).value << " " << check(r, name).detail;
    }
    EXPECT_LT(check(r, "linearity").value, 1e-6) << label;
    // ξ_0 is ∫ e_0: the trapezoid rule over the log (100 Hz) agrees to its own error.
    double xi = 0, emax = 0;
    const Eigen::Index c0 = xi_column(r, 0);
    for (Eigen::Index k = 1; k < r.z.rows(); ++k) {
      const double h = r.t[static_cast<std::size_t>(k)] - r.t[static_cast<std::size_t>(k - 1)];
      xi += 0.5 * h * (r.z(k - 1, c0 + 1) + r.z(k, c0 + 1));
      emax = std::max(emax, std::abs(r.z(k, c0 + 1)));
    }
    const double xi_end = r.z(r.z.rows() - 1, c0);
    std::printf("%-34s linearity %.2e decay %.2e  xi_1(T) %.6g (trapezoid %.6g)\n", label.c_str(), check(r, "linearity").value,
                check(r, "decay").value, xi_end, xi);
    EXPECT_NEAR(xi_end, xi, 1e-3 * std::max(emax, 1e-3)) << label;
  }
}

TEST(Integral, OnTheReferenceEverythingStaysZero) {
  verify::Scenario sc = verify::builtin_scenario("sls", "figure8");
  sc.x0_on_reference = true;
  verify::RunOptions opt;
  opt.integral = true;
  const verify::RunData r = verify::run_scenario(sc, opt);
  ASSERT_TRUE(r.completed) << r.stop_reason;
  EXPECT_LT(r.z.cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_TRUE(check(r, "linearity").pass);
  EXPECT_TRUE(check(r, "tracking_final").pass);
}

TEST(Integral, PlantedSignErrorFails) {
  for (const char* model : {"sls", "quadrotor"}) {
    verify::RunOptions opt;
    opt.integral = true;
    opt.planted_integral_gain_scale = -1.0;  // k_I applied with the wrong sign; A_cl claims the design
    const verify::RunData r = run(model, "stabilize", opt);
    const auto& lin = check(r, "linearity");
    const auto& dec = check(r, "decay");
    std::printf("%s/stabilize, integral gain sign flipped: linearity %.3g (limit %.3g), decay %.3g (limit %.3g)\n", model,
                lin.value, lin.limit, dec.value, dec.limit);
    EXPECT_FALSE(lin.pass);
    EXPECT_GT(lin.value, 1e-3);
    EXPECT_FALSE(dec.pass);
  }
}

TEST(Integral, HoverOffsetOfTheQuadrotorAgainstTheClosedForm) {
  // Four poles at −1.5 (quadrotor stabilize): k₂/k₀ = 6/λ². Rotor drag d = 0.2 kg/s unknown to the QSF,
  // 1 m/s wind east, no body drag: the steady force is d w (across a thrust axis tilted by ~0.013 rad).
  const double lambda = 1.5, k2_k0 = 6.0 / (lambda * lambda), mass = 1.6, d = 0.2, w = 1.0;
  verify::RunOptions opt;
  opt.disturbance = {{"wind_speed", w}, {"wind_direction", 90.0}, {"drag_drone", 0.0}};
  opt.plant_params = {{"rotor_drag", d, false, "test"}};
  verify::Scenario sc = verify::builtin_scenario("quadrotor", "stabilize");
  sc.duration = 30;
  const verify::RunData plain = verify::run_scenario(sc, opt);
  ASSERT_TRUE(plain.completed) << plain.stop_reason;
  const double want = k2_k0 * d * w / mass;
  opt.integral = true;
  const verify::RunData integ = verify::run_scenario(sc, opt);
  ASSERT_TRUE(integ.completed) << integ.stop_reason;
  std::printf("quadrotor, rotor drag 0.2 kg/s in 1 m/s wind: offset %.6f m (closed form %.6f), with integral action %.3g m\n",
              final_error(plain, 1), want, final_error(integ, 1));
  EXPECT_NEAR(final_error(plain, 1), want, 2e-3 * want);
  EXPECT_LT(std::abs(final_error(integ, 1)), 1e-4);
  EXPECT_LT(std::abs(final_error(integ, 0)), 1e-4);
}

/// verify --model sls --scenario stabilize [--integral] --wind 2 --plant-param rotor_drag=0.23, flown
/// for 60 s: the drag-unaware loop has a slow mode (≈ 0.2 1/s), so 15 s leave the offset unsettled.
verify::RunData sls_in_wind(bool integral) {
  verify::Scenario sc = verify::builtin_scenario("sls", "stabilize");
  sc.duration = 60;
  verify::RunOptions opt;
  opt.disturbance = {{"wind_speed", 2.0}};
  opt.plant_params = {{"rotor_drag", 0.23, false, "test"}};
  opt.integral = integral;
  return verify::run_scenario(sc, opt);
}

TEST(Integral, HoverOffsetOfTheSlsInWindWithRotorDrag) {
  const verify::RunData plain = sls_in_wind(false), integ = sls_in_wind(true);
  ASSERT_TRUE(plain.completed) << plain.stop_reason;
  ASSERT_TRUE(integ.completed) << integ.stop_reason;
  // Steady horizontal force: rotor drag d w, body drag k_Q w² on the drone, k_L w² on the load. The
  // quadrotor's closed form (k₂/k₀) F/M is NOT the SLS's offset (a finding, docs/verify.md): the force
  // acts on the drone, the thrust tilts against the hanging rod, and the drag-free model reads that
  // as a pendulum acceleration (z̃₄ ≈ −2.9 m/s⁴ at rest), which the six-chain's k₄ weighs heavily.
  const double F = 0.23 * 2.0 + 0.025 * 4.0 + 0.003 * 4.0, M = 1.6 + 0.16 + 0.05, k2_k0 = 15.0 / (1.5 * 1.5);
  std::printf("sls stabilize 60 s, wind 2 m/s north, rotor drag 0.23 kg/s unknown: offset %.4f m ((k2/k0) F/M = %.4f m), "
              "z4 at rest %.3f; with integral action %.3g m\n",
              final_error(plain, 0), k2_k0 * F / M, plain.z(plain.z.rows() - 1, 4), final_error(integ, 0));
  EXPECT_GT(final_error(plain, 0), k2_k0 * F / M);  // downwind, and more than the quadrotor's formula
  EXPECT_FALSE(check(plain, "tracking_final").pass);
  EXPECT_LT(check(integ, "tracking_final").value, 1e-3);
}

/// The drag-unaware SLS at rest in steady wind (60 s, rotor drag 0.23 kg/s it does not know): the
/// logged run, the QSF it flew and the real plant with its aerodynamic forces.
struct SlsAtRest {
  using Sls = models::SlungLoad;
  using Ev = qsf::QsfEvaluator<Sls, 6>;
  using X = models::Vec<double, 16>;
  verify::RunData r = sls_in_wind(false);
  Sls model{}, plant = Sls{}.with_param("rotor_drag", 0.23);
  Ev ev{model, qsf::analyze(model), gains_of(r)};
  verify::AeroDisturbance<Sls> aero{wind(), 60.0};
  X xs = r.x.row(r.x.rows() - 1).transpose();

  static std::vector<Eigen::VectorXd> gains_of(const verify::RunData& run) {
    std::vector<Eigen::VectorXd> g;
    for (const auto& chain : run.poles) g.push_back(qsf::chain_gains(chain));
    return g;
  }
  static verify::DisturbanceSpec wind() {
    verify::DisturbanceSpec d;
    d.enabled = true;
    d.wind_speed = 2.0;
    return d;
  }
  /// The QSF at x for the set point [0, 0, −10, 0].
  Ev::Result qsf(const X& x) const {
    Ev::RefDerivs yd = Ev::RefDerivs::Zero();
    yd(2, 0) = -10.0;
    Ev::Result res;
    ev.evaluate(x, yd, res);
    return res;
  }
  /// The real plant's ẋ under input u (rotor drag and wind included).
  X f_real(const X& x, const models::Vec<double, 4>& u) const {
    X f = models::rhs(plant, x, u);
    double power = 0;
    aero.add(plant, 60.0, x, f, power);
    return f;
  }
};

TEST(Integral, SlsOffsetIsTheLinearSteadyState) {
  const SlsAtRest L;
  ASSERT_TRUE(L.r.completed) << L.r.stop_reason;
  auto z_of = [&](const SlsAtRest::X& x) { return Eigen::VectorXd(L.qsf(x).z.head(L.qsf(x).nz)); };
  const auto us = L.qsf(L.xs).u;
  const Eigen::VectorXd zs = z_of(L.xs);
  const SlsAtRest::X f_real = L.f_real(L.xs, us);
  const SlsAtRest::X df = f_real - models::rhs(L.model, L.xs, us);
  const double h = 1e-6 / df.norm();
  const Eigen::VectorXd dphi_df = (z_of(L.xs + h * df) - z_of(L.xs - h * df)) / (2 * h);
  const Eigen::VectorXd predicted = -L.r.Acl.fullPivLu().solve(dphi_df);
  std::printf("sls wind offset: logged e_P1 %.5f m, linear steady state %.5f m; |f_real(x*)| %.2e (at rest)\n", zs(0),
              predicted(0), f_real.norm());
  EXPECT_LT(f_real.norm(), 1e-3);  // the logged end state is at rest
  EXPECT_NEAR(zs(0), predicted(0), 5e-4 * std::abs(predicted(0)));  // (k₂/k₀) F/M = 2.11 m would be far off
  EXPECT_NEAR(zs(0), L.r.y(L.r.y.rows() - 1, 0) - L.r.yd(L.r.yd.rows() - 1, 0), 1e-12);
}

// Why the drag-unaware SLS loop needs long to settle (with or without integral action): the real
// closed loop x' = f_real(x, u_QSF(x)) linearized at its rest state has an eigenvalue near −0.2 1/s
// (the designed poles are all −1.5 and −2): its slowest mode, computed from the Jacobian without
// time integration, equals the rate fitted to the logged approach to rest.
TEST(Integral, SlsSlowModeIsTheRealLoopsSlowestEigenvalue) {
  const SlsAtRest L;
  ASSERT_TRUE(L.r.completed) << L.r.stop_reason;
  auto f_cl = [&](const SlsAtRest::X& x) { return L.f_real(x, L.qsf(x).u); };
  Eigen::Matrix<double, 16, 16> J;
  for (int k = 0; k < 16; ++k) {
    SlsAtRest::X e = SlsAtRest::X::Zero();
    e(k) = 1e-6;
    J.col(k) = (f_cl(L.xs + e) - f_cl(L.xs - e)) / 2e-6;
  }
  const Eigen::VectorXcd eig = J.eigenvalues();
  double slowest = -1e9;
  for (Eigen::Index k = 0; k < eig.size(); ++k) slowest = std::max(slowest, eig(k).real());
  // Fitted: |e(t) − e(∞)| ∝ e^{λ t} on the logged run, between 25 s and 40 s.
  const verify::RunData& r = L.r;
  auto dist = [&](double t) {
    const Eigen::Index k = static_cast<Eigen::Index>(std::lower_bound(r.t.begin(), r.t.end(), t) - r.t.begin());
    return std::abs(r.y(k, 0) - r.y(r.y.rows() - 1, 0));
  };
  const double fitted = std::log(dist(40) / dist(25)) / 15.0;
  std::printf("sls drag-unaware loop at rest: slowest eigenvalue %.4f 1/s, fitted from the log %.4f 1/s\n", slowest, fitted);
  EXPECT_LT(slowest, 0.0);
  EXPECT_GT(slowest, -0.5);  // far slower than the designed −1.5
  EXPECT_NEAR(fitted, slowest, 0.05 * std::abs(slowest));
}

TEST(Integral, SampledLoopIntegratesByForwardEuler) {
  verify::RunOptions opt;
  opt.integral = true;
  opt.control_rate = 50.0;  // log at 100 Hz: every other log sample is a control instant
  const verify::RunData r = run("quadrotor", "stabilize", opt);
  ASSERT_TRUE(r.completed) << r.stop_reason;
  const Eigen::Index c0 = xi_column(r, 0);
  double xi = 0, worst = 0, scale = 0;
  for (Eigen::Index k = 0; k + 2 < r.z.rows(); k += 2) {
    xi += 0.02 * r.z(k, c0 + 1);  // ξ_{k+1} = ξ_k + T e_k with e_k the error sampled at t_k
    worst = std::max(worst, std::abs(r.z(k + 2, c0) - xi));
    scale = std::max(scale, std::abs(xi));
  }
  std::printf("sampled 50 Hz: logged xi vs forward-Euler sum of the sampled errors: worst %.2e (|xi| up to %.3g)\n", worst, scale);
  EXPECT_LT(worst, 1e-12 * std::max(1.0, scale));
  EXPECT_GT(scale, 1e-3);
}

TEST(Integral, BadIntegralFields) {
  const std::string base = verify::builtin_scenario_text("sls", "stabilize");
  auto with = [&](const std::string& field) {
    std::string t = base;
    t.insert(t.find("\"duration\""), field + ",\n  ");
    return t;
  };
  const std::pair<std::string, std::string> bad[] = {
      {"\"integral\": {\"poles\": [-1, -1, -1]}", "integral.poles"},
      {"\"integral\": {\"poles\": [-1, -1, 0.5, -1]}", "integral.poles[2]"},
      {"\"integral\": {\"pole\": [-1, -1, -1, -1]}", "integral"},
      {"\"integral\": {\"poles\": {\"middle\": [-1, -1, -1, -1]}}", "integral.poles.middle"},
      {"\"integral\": [-1, -1, -1, -1]", "integral"},
  };
  for (const auto& [field, where] : bad) {
    try {
      verify::parse_scenario(with(field), "s.json");
      ADD_FAILURE() << "accepted: " << field;
    } catch (const core::InputError& e) {
      EXPECT_NE(std::string(e.what()).find(where), std::string::npos) << field << " -> " << e.what();
    }
  }
  EXPECT_EQ(verify::parse_scenario(with("\"integral\": {\"poles\": [-1, -1, -1, -2]}"), "s.json").integral_poles,
            (std::vector<double>{-1, -1, -1, -2}));
}

}  // namespace

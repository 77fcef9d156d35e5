// Disturbances in verify's closed loop (verify/robust/disturbance.hpp) and the rotor lag, against
// closed forms and the runs they must reproduce:
//   WindSteadyState        quadrotor hovering in a constant wind: the QSF trusts its drag-free
//                          model, so at rest z̃ = (e, 0, −F/m, 0) and v = −K z̃ = 0 give the offset
//                          e = (k₂/k₀) F/m downwind (k₂/k₀ = 6/λ² for four poles at −λ); quadratic
//                          body drag F = k_Q |w| w and linear rotor drag F = d w
//   ZeroDisturbance        a disturbance with zero wind and zero drag runs the aero path and
//                          departs from the ideal loop by nothing
//   EnergyBalance          SLS in wind and Dryden gusts: the energy check (power of thrust, torque
//                          and the drag forces) still holds to its limit
//   Seeds                  gusts and noise repeat with their seed and change with another
//   RotorLag*              the lag's closed form at one time constant; a tiny lag is the clipped run
//   GustAirspeed           the Dryden field is flown through at the planned airspeed: figure-8
//                          in 1 m/s wind, mean |ṗ_d − w̄| by an independent quadrature; a hover
//                          in calm air keeps the 1 m/s floor; the W20 of "gusts": 1 is MIL-F-8785C's
//                          log profile (2 m/s at 10 m → 1.8163 m/s); the gusts then differ
//   BadDisturbances        exit-2 errors naming the option or field
//   RotorDrag*             the plant parameter rotor_drag (issue 27): the SLS's centre of mass
//                          accelerates as g n3 + (thrust + drag)/M (linear momentum: the rod's
//                          internal forces cancel), the quadrotor's v̇ has −(d/m)(I − nnᵀ)v; the
//                          energy balance of a drag-aware run closes with the drag's work, which is
//                          large beside the residual; the old disturbance name is an exit-2 error
#include "test_util.hpp"
#include "qsf/flow.hpp"
#include "registry/quadrotor.hpp"
#include "registry/sls.hpp"
#include "verify/loop/closed_loop.hpp"
#include "verify/run/run.hpp"
#include "verify/config/scenario.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace {

using qsfv_test::check;

verify::RunData run(const std::string& model, const std::string& scenario, verify::RunOptions opt) {
  return verify::run_scenario(verify::builtin_scenario(model, scenario), opt);
}

double final_y(const verify::RunData& r, int i) { return r.y(r.y.rows() - 1, i) - r.yd(r.yd.rows() - 1, i); }

TEST(Disturbance, WindSteadyState) {
  const double lambda = 1.5, gain = 6.0 / (lambda * lambda), mass = 1.6;  // quadrotor stabilize: 4 poles at −1.5
  verify::RunOptions body;
  body.disturbance = {{"wind_speed", 1.0}};  // north, k_Q = 0.025 kg/m (no rotor drag: the models' default)
  const verify::RunData a = run("quadrotor", "stabilize", body);
  ASSERT_TRUE(a.completed) << a.stop_reason;
  const double expect_north = gain * 0.025 * 1.0 * 1.0 / mass;
  std::printf("body drag, 1 m/s north: offset %.6f m (closed form %.6f)\n", final_y(a, 0), expect_north);
  EXPECT_NEAR(final_y(a, 0), expect_north, 1e-3 * expect_north);
  EXPECT_NEAR(final_y(a, 1), 0.0, 1e-4);

  verify::RunOptions rotor;
  rotor.disturbance = {{"wind_speed", 1.0}, {"wind_direction", 90.0}, {"drag_drone", 0.0}};
  rotor.plant_params = {{"rotor_drag", 0.2, false, "test"}};  // the plant's parameter; the QSF has none
  const verify::RunData b = run("quadrotor", "stabilize", rotor);
  ASSERT_TRUE(b.completed) << b.stop_reason;
  const double expect_east = gain * 0.2 * 1.0 / mass;  // across a thrust axis tilted by ~0.013 rad
  std::printf("rotor drag, 1 m/s east: offset %.6f m (closed form %.6f)\n", final_y(b, 1), expect_east);
  EXPECT_NEAR(final_y(b, 1), expect_east, 2e-3 * expect_east);
  EXPECT_NEAR(final_y(b, 0), 0.0, 1e-3);
}

TEST(Disturbance, ZeroDisturbance) {
  verify::RunOptions opt;
  opt.disturbance = {{"wind_speed", 0.0}, {"drag_drone", 0.0}, {"drag_load", 0.0}};
  const verify::RunData r = run("sls", "stabilize", opt);
  ASSERT_TRUE(r.disturbance.enabled);
  EXPECT_FALSE(r.ideal);
  EXPECT_LT(check(r, "degradation").value, 1e-12);
  // Planted beside it: the smallest wind departs measurably.
  opt.disturbance[0].second = 0.1;
  opt.disturbance[1].second = 0.025;
  EXPECT_GT(check(run("sls", "stabilize", opt), "degradation").value, 1e-4);
}

TEST(Disturbance, EnergyBalance) {
  verify::RunOptions opt;
  opt.disturbance = {{"wind_speed", 2.0}, {"gust_w20", 2.0}};
  opt.plant_params = {{"rotor_drag", 0.23, false, "test"}};  // −d (I − nnᵀ) v in f(x), +d (I − nnᵀ) w from the wind
  const verify::RunData r = run("sls", "stabilize", opt);
  ASSERT_TRUE(r.completed) << r.stop_reason;
  const auto& e = check(r, "energy");
  std::printf("SLS in 2 m/s wind with gusts: energy residual %.3g (limit %.3g)\n", e.value, e.limit);
  EXPECT_TRUE(e.pass);
  EXPECT_LT(e.value, 1e-6);
  EXPECT_GT(check(r, "degradation").value, 1e-3);  // the wind did act
}

TEST(Disturbance, Seeds) {
  auto gusty = [](double seed, double noise) {
    verify::RunOptions opt;
    opt.control_rate = 100.0;
    opt.disturbance = {{"gust_w20", 3.0}, {"seed", seed}};
    if (noise > 0) opt.disturbance.emplace_back("noise_std", noise);
    return run("quadrotor", "stabilize", opt);
  };
  const auto a = gusty(1, 0), b = gusty(1, 0), c = gusty(2, 0);
  EXPECT_EQ((a.y - b.y).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_GT((a.y - c.y).cwiseAbs().maxCoeff(), 1e-4);
  const auto n1 = gusty(1, 1e-3), n2 = gusty(1, 1e-3);
  EXPECT_EQ((n1.y - n2.y).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_GT((n1.y - a.y).cwiseAbs().maxCoeff(), 1e-5);
}

TEST(RotorLag, ClosedFormAtOneTimeConstant) {
  using Act = verify::LaggedRotorActuator<models::SlungLoad>;
  using Trait = registry::ModelTrait<models::SlungLoad>;
  Act act(0.05, registry::rotorcraft::RotorAllocation{});
  const Eigen::Vector4d u1(14.0, 0.0, 0.0, 0.0), u2(16.0, 0.05, -0.05, 0.01);
  act.on_input_change(0.0, u1);
  act.on_input_change(1.0, u2);
  Eigen::Vector4d u;
  act.apply(1.05, u2, u);
  const Eigen::Vector4d c1 = Trait::rotors().commands(u1), c2 = Trait::rotors().commands(u2);
  ASSERT_TRUE((c1.array() > 0).all() && (c1.array() < 1).all() && (c2.array() > 0).all() && (c2.array() < 1).all());
  const Eigen::Vector4d expect = c2 + (c1 - c2) * std::exp(-1.0);
  EXPECT_LT((Trait::rotors().commands(u) - expect).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(RotorLag, TinyLagIsTheClippedRun) {
  verify::RunOptions opt;
  opt.control_rate = 100.0;
  opt.actuator = verify::ActuatorKind::px4;
  const verify::RunData clipped = run("sls", "stabilize", opt);
  opt.rotor_lag = 1e-7;
  const verify::RunData tiny = run("sls", "stabilize", opt);
  opt.rotor_lag = 0.05;
  const verify::RunData slow = run("sls", "stabilize", opt);
  const double d_tiny = (tiny.y - clipped.y).cwiseAbs().maxCoeff(), d_slow = (slow.y - clipped.y).cwiseAbs().maxCoeff();
  std::printf("rotor lag 1e-7 s departs %.3g m, 50 ms %.3g m\n", d_tiny, d_slow);
  EXPECT_LT(d_tiny, 1e-6);
  EXPECT_GT(d_slow, 1e-3);
}

TEST(Disturbance, GustAirspeedFollowsTheReference) {
  // figure8: ṗ_d = [3π/4 cos(πt/4), 1.5π/2 cos(πt/2), 0.5π/4 cos(πt/4)]; wind 1 m/s towards north.
  double sum = 0;
  const int K = 200000;
  for (int k = 0; k <= K; ++k) {
    const double t = 40.0 * k / K, a = M_PI / 4;
    const Eigen::Vector3d v(3 * a * std::cos(a * t) - 1.0, 1.5 * 2 * a * std::cos(2 * a * t), 0.5 * a * std::cos(a * t));
    sum += v.norm() * (k == 0 || k == K ? 0.5 : 1.0);
  }
  const double mean = sum / K;  // trapezoid over [0, 40] / 40
  verify::RunOptions o;
  o.disturbance = {{"wind_speed", 1.0}, {"gust_w20", 1.0}};
  const verify::RunData r = run("sls", "figure8", o);
  EXPECT_NEAR(r.gust_airspeed, mean, 2e-3 * mean);  // verify samples 201 instants
  EXPECT_GT(r.gust_airspeed, 2.0);                  // not the mean wind (1 m/s) of a hover
  EXPECT_NEAR(run_summary_json(r).at("loop").at("gust_airspeed_mps").get<double>(), r.gust_airspeed, 0);
  // A hover in calm air: the reference does not move, the floor of 1 m/s applies in WindField.
  verify::RunOptions h;
  h.disturbance = {{"gust_w20", 1.0}};
  EXPECT_NEAR(run("quadrotor", "stabilize", h).gust_airspeed, 0.0, 1e-12);
}

TEST(Disturbance, GustTimeScalesFollowTheAirspeed) {
  // The same seeded field flown through at 4 and 16 m/s: the u gust's correlation at a lag τ is
  // e^{−V τ / L_u} (Dryden, frozen field), L_u = 67.1 m at 10 m. 10⁴ s of gusts, τ = 4.19 s.
  verify::DisturbanceSpec d;
  verify::set_disturbance_field(d, "gust_w20", 2.0, "test");
  const double L_u = verify::dryden_low_altitude(10.0, 2.0, 1.0).L_u, tau = L_u / 16.0;
  for (double V : {4.0, 16.0}) {
    const verify::WindField w(d, 1e4, V);
    const auto& g = w.gusts().samples();
    const std::size_t lag = static_cast<std::size_t>(std::lround(tau / w.gusts().dt()));
    double c0 = 0, c1 = 0, m = 0;
    for (const auto& s : g) m += s(0);
    m /= static_cast<double>(g.size());
    for (std::size_t k = 0; k + lag < g.size(); ++k) c0 += (g[k](0) - m) * (g[k](0) - m), c1 += (g[k](0) - m) * (g[k + lag](0) - m);
    EXPECT_NEAR(c1 / c0, std::exp(-V * tau / L_u), 0.1) << "V = " << V;  // 0.78 at 4 m/s, 0.37 at 16 m/s
  }
}

TEST(Disturbance, GustsFromTheMeanWindUseTheLogProfile) {
  verify::DisturbanceSpec d;
  verify::set_disturbance_field(d, "wind_speed", 2.0, "test");
  verify::set_disturbance_field(d, "gusts", 1.0, "test");
  // W(h) = W20 ln(h/z0) / ln(20 ft/z0), z0 = 0.15 ft, h = 10 m = 32.8084 ft.
  const double expect = 2.0 * std::log(20.0 / 0.15) / std::log(10.0 / 0.3048 / 0.15);
  EXPECT_NEAR(verify::effective_w20(d), expect, 1e-12);
  EXPECT_NEAR(verify::effective_w20(d), 1.8163, 1e-4);
  verify::set_disturbance_field(d, "gust_w20", 3.0, "test");  // an explicit W20 wins
  EXPECT_EQ(verify::effective_w20(d), 3.0);
  verify::DisturbanceSpec calm;
  verify::set_disturbance_field(calm, "wind_speed", 2.0, "test");
  EXPECT_EQ(verify::effective_w20(calm), 0.0);  // no gusts unless asked for
  EXPECT_THROW(verify::set_disturbance_field(calm, "gusts", 0.5, "test"), verify::InputError);
  // The gusts are on: the run departs from the same run without them.
  verify::RunOptions with, without;
  with.disturbance = {{"wind_speed", 2.0}, {"gusts", 1.0}};
  without.disturbance = {{"wind_speed", 2.0}};
  const verify::RunData a = run("quadrotor", "stabilize", with), b = run("quadrotor", "stabilize", without);
  EXPECT_GT((a.y - b.y).cwiseAbs().maxCoeff(), 1e-4);
}

TEST(Disturbance, BadDisturbances) {
  auto fails = [](const std::string& model, const std::string& sc, verify::RunOptions opt, const std::string& what) {
    try {
      run(model, sc, opt);
      ADD_FAILURE() << "accepted: " << what;
    } catch (const verify::InputError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  verify::RunOptions wind;
  wind.disturbance = {{"wind_speed", 1.0}};
  fails("car", "thesis-circle", wind, "has none");
  verify::RunOptions neg;
  neg.disturbance = {{"wind_speed", -1.0}};
  fails("sls", "stabilize", neg, "wind_speed must be in [0, 50]");
  verify::RunOptions unknown;
  unknown.disturbance = {{"wind_sped", 1.0}};
  fails("sls", "stabilize", unknown, "unknown disturbance field 'wind_sped'");
  verify::RunOptions noise;
  noise.disturbance = {{"noise_std", 1e-3}};
  fails("sls", "stabilize", noise, "needs a sampled controller");
  verify::RunOptions lag;
  lag.rotor_lag = 0.02;
  lag.control_rate = 100.0;
  fails("sls", "stabilize", lag, "needs a rotor actuator (--actuator px4 or clip)");
}

TEST(RotorDrag, SlsCentreOfMassFollowsTheExternalForces) {
  const models::SlungLoad P = models::SlungLoad{}.with_param("rotor_drag", 0.23);
  const double M = P.total_mass(), c = P.L - P.S1() / M;  // p_com = p_Q + (S1/M) q = p_L − c q
  std::mt19937_64 rng(27);
  std::uniform_real_distribution<double> a(-0.4, 0.4), v(-2, 2), thrust(10, 25), tau(-0.2, 0.2);
  double worst = 0, drag_scale = 0;
  for (int trial = 0; trial < 50; ++trial) {
    models::Vec<double, 16> x;
    for (int i = 0; i < 16; ++i) x(i) = i < 8 ? a(rng) : v(rng);
    const models::Vec<double, 4> u(thrust(rng), tau(rng), tau(rng), tau(rng));
    typename qsf::FlowTypes<models::SlungLoad, 2>::XJ X;
    qsf::constant_input_flow<models::SlungLoad, 2>(P, x, u, 2, X);
    const auto q = models::SlungLoad::pendulum(X(3), X(4)).q;
    const auto pQ = (X.head<3>() - P.L * q).eval();  // jets: p_Q(t) along the flow
    const auto com = (X.head<3>() - c * q).eval();
    const Eigen::Vector3d n = models::thrust_axis(x(5), x(6), x(7));
    Eigen::Vector3d vQ, acc;
    for (int i = 0; i < 3; ++i) vQ(i) = pQ(i).derivative(1), acc(i) = com(i).derivative(2);
    const Eigen::Vector3d F_drag = -0.23 * (vQ - n.dot(vQ) * n);  // Faessler et al. 2018, d_x = d_y, d_z = 0
    const Eigen::Vector3d want = Eigen::Vector3d(0, 0, P.g) + (-u(0) * n + F_drag) / M;
    worst = std::max(worst, (acc - want).cwiseAbs().maxCoeff());
    drag_scale = std::max(drag_scale, F_drag.norm() / M);
  }
  std::printf("SLS with rotor drag 0.23 kg/s: centre-of-mass acceleration vs g n3 + F/M: worst %.2e m/s^2 "
              "(drag alone up to %.3f m/s^2)\n", worst, drag_scale);
  EXPECT_LT(worst, 1e-12);
  EXPECT_GT(drag_scale, 0.1);  // the drag is there to be seen
}

TEST(RotorDrag, QuadrotorAccelerationClosedForm) {
  const models::Quadrotor Q = models::Quadrotor{}.with_param("rotor_drag", 0.23);
  models::Vec<double, 12> x;
  x << 1, 2, -3, 0.3, -0.2, 1.1, 1.5, -0.7, 0.4, 0.1, 0.2, -0.3;
  const models::Vec<double, 4> u(17, 0.01, 0.02, 0.03);
  const models::Vec<double, 12> dx = models::rhs(Q, x, u);
  const Eigen::Vector3d n = models::thrust_axis(x(3), x(4), x(5)), v = x.segment<3>(6);
  const Eigen::Vector3d want = Eigen::Vector3d(0, 0, Q.g) - (u(0) / Q.mass) * n - (0.23 / Q.mass) * (v - n.dot(v) * n);
  EXPECT_LT((dx.segment<3>(6) - want).cwiseAbs().maxCoeff(), 1e-14);
  const double p_drag = registry::ModelTrait<models::Quadrotor>::power(Q, x, u) -
                        registry::ModelTrait<models::Quadrotor>::power(models::Quadrotor{}, x, u);
  EXPECT_NEAR(p_drag, -0.23 * (v - n.dot(v) * n).squaredNorm(), 1e-14);  // F·v = −d |(I − nnᵀ) v|²
}

TEST(RotorDrag, DragAwareRunClosesTheEnergyBalanceWithTheDragWork) {
  verify::RunOptions opt;
  opt.params = {{"rotor_drag", 0.23}};
  const verify::RunData r = run("sls", "figure8", opt);
  ASSERT_TRUE(r.completed) << r.stop_reason;
  const models::SlungLoad P = models::SlungLoad{}.with_param("rotor_drag", 0.23);
  double work = 0;  // ∫ F_drag·v_Q dt by the trapezoid rule over the log
  auto drag_power = [&](Eigen::Index k) {
    const models::Vec<double, 16> x = r.x.row(k).transpose();
    const Eigen::Vector3d vQ = P.drone_velocity(x), n = models::thrust_axis(x(5), x(6), x(7));
    return -0.23 * (vQ - n.dot(vQ) * n).squaredNorm();
  };
  for (Eigen::Index k = 1; k < r.x.rows(); ++k)
    work += 0.5 * (drag_power(k - 1) + drag_power(k)) * (r.t[static_cast<std::size_t>(k)] - r.t[static_cast<std::size_t>(k - 1)]);
  const auto& e = check(r, "energy");
  std::printf("drag-aware figure-8: drag work %.4f J, energy residual %.3g (relative), linearity %.3g\n", work, e.value,
              check(r, "linearity").value);
  EXPECT_TRUE(e.pass);
  EXPECT_LT(work, -1.0);  // omitting the drag's power would leave > 1 J unexplained
  EXPECT_LT(check(r, "linearity").value, 1e-6);
}

TEST(RotorDrag, OldDisturbanceNameSaysTheNewOne) {
  verify::RunOptions opt;
  opt.disturbance = {{"rotor_drag", 0.2}};
  try {
    run("sls", "stabilize", opt);
    ADD_FAILURE() << "the old field was accepted";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("plant.rotor_drag"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--plant-param rotor_drag"), std::string::npos) << e.what();
  }
}

}  // namespace

// `domain slice`: output shapes and file format, indicator and σ_rel values at hand-computed points,
// known curves where they belong, and bad input.
//
// Hand computations used below.
// SLS, centre output, at rest (rates zero), β = θ = ψ = 0: q = [0, −sα, cα], R n3 = [0, −sφ, cφ], so
//   q·R n3 = cos(α − φ). (P̈ − g n3) ∥ q gives P̈ − g n3 = (q·F) q / M with F = −ū R n3, hence
//   P̈3 = g − ū (q·R n3) q3 / M, and with the reference P̈3 = 0:  ū = g M / (cos(α − φ) cos α).
// Car (l = 1), (5.17)–(5.18): D° = diag(cos θ, δ1² / (cos²φ cos³θ)); D_ref = I at θ = φ = 0,
//   δ1 = 1, so σ_rel = min(|cos θ|, δ1² / |cos²φ cos³θ|).
#include "domain/domain.hpp"
#include "core/h5io.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>

namespace {

using domain::InputError;

double at(const domain::SliceResult& r, const std::vector<double>& g, std::size_t ix, std::size_t iy) {
  return g[iy * r.nx + ix];
}
std::size_t condition(const domain::SliceResult& r, const std::string& name) {
  for (std::size_t c = 0; c < r.header.conditions.size(); ++c)
    if (r.header.conditions[c].name == name) return c;
  ADD_FAILURE() << "no condition " << name;
  return 0;
}

TEST(DomainSlice, SlsDefaultSliceShapesAndFile) {
  domain::SliceOptions o;
  o.resolution = 7;
  const auto r = domain::slice_model({"sls", "", {}}, o);
  EXPECT_EQ(r.x, "phi");
  EXPECT_EQ(r.y, "alpha");
  ASSERT_EQ(r.nx, 7u);
  ASSERT_EQ(r.ny, 7u);
  EXPECT_DOUBLE_EQ(r.axis_x.front(), -std::numbers::pi);
  EXPECT_DOUBLE_EQ(r.axis_x.back(), std::numbers::pi);
  EXPECT_EQ(r.sigma.size(), 49u);
  EXPECT_EQ(r.indicators.size(), 7u);
  EXPECT_EQ(r.header.orders, (std::vector<int>{6, 6, 2, 2}));

  const std::string dir = testing::TempDir() + "/domain_slice_test";
  std::filesystem::remove_all(dir);
  const auto j = domain::write_slice(r, dir, "s", /*plot=*/true);
  core::h5::Reader f(dir + "/s.h5");
  EXPECT_EQ(f.attr_string("/", "format"), "qsfv-domain/1");
  EXPECT_EQ(f.attr_string("/", "model"), "sls");
  EXPECT_EQ(f.attr_string("/", "output"), "centre");
  EXPECT_EQ(f.attr_string("/", "mode"), "slice");
  const std::string heat = f.attr_string("/", "heatmap");
  EXPECT_EQ(heat, "sigma_rel");
  EXPECT_EQ(f.shape("/" + heat), (std::vector<std::size_t>{7, 7}));
  EXPECT_EQ(f.shape("/axis_x"), (std::vector<std::size_t>{7}));
  EXPECT_EQ(f.shape("/axis_y"), (std::vector<std::size_t>{7}));
  for (const char* d : {"/cond_rel", "/sigma_raw", "/cond_raw", "/status", "/explained", "/indicators/cos_phi",
                        "/indicators/thrust", "/indicators/cos_alpha"})
    EXPECT_EQ(f.shape(d), (std::vector<std::size_t>{7, 7})) << d;
  EXPECT_EQ(f.attr_ints("/structure", "orders"), (std::vector<int>{6, 6, 2, 2}));
  EXPECT_DOUBLE_EQ(f.attr_double("/params", "m_C"), 0.05);
  EXPECT_TRUE(f.has_attr("/conditions", "threshold_q_dot_Rn3"));
  EXPECT_DOUBLE_EQ(f.attr_double("/fixed", "v1_0_0"), 0.0);
  EXPECT_TRUE(std::filesystem::exists(dir + "/s.json"));
  if (!j.contains("plot_error")) {
    EXPECT_TRUE(std::filesystem::exists(dir + "/s.png"));
  }
  EXPECT_FALSE(std::filesystem::exists(dir + "/s.h5.tmp"));
  // The PNG's axes name the coordinates with the registry's units (issue 29: "phi", "alpha" bare).
  EXPECT_EQ(r.x_unit, "rad");
  EXPECT_EQ(r.y_unit, "rad");
  const std::string gp = domain::slice_script(r, "heat.dat", "curves.dat", {});
  EXPECT_NE(gp.find("set xlabel \"phi [rad]\""), std::string::npos) << gp;
  EXPECT_NE(gp.find("set ylabel \"alpha [rad]\""), std::string::npos) << gp;
}

TEST(DomainSlice, AxisUnitsOfInputsAndV1Entries) {
  domain::SliceOptions o;
  o.resolution = 3;
  o.x = "thrust";  // an alias of the pivot input u0
  o.y = "psi_dd";  // v1_1_0: the yaw output's r⟨0⟩ = 2nd derivative
  o.xr = domain::Range{1, 2};
  o.yr = domain::Range{-1, 1};
  const auto r = domain::slice_model({"sls", "", {}}, o);
  EXPECT_EQ(r.x_unit, "N");
  EXPECT_EQ(r.y_unit, "rad/s^2");
  EXPECT_EQ(domain::axis_label(r.x, r.x_unit), "thrust [N]");
  o.x = "acc3", o.y = "v1_0_1";  // P̈3 and its derivative
  const auto a = domain::slice_model({"sls", "", {}}, o);
  EXPECT_EQ(a.x_unit, "m/s^2");
  EXPECT_EQ(a.y_unit, "m/s^3");
  EXPECT_EQ(domain::axis_label("s", "-"), "s") << "dimensionless: no brackets";
  EXPECT_EQ(domain::axis_label("s", ""), "s");
}

TEST(DomainSlice, SlsIndicatorsAtHandComputedPoints) {
  domain::SliceOptions o;
  o.resolution = 9;
  o.x = "phi";
  o.y = "alpha";
  o.xr = domain::Range{-1.2, 1.2};
  o.yr = domain::Range{-1.0, 1.0};
  const auto r = domain::slice_model({"sls", "centre", {}}, o);
  const double g = 9.81, M = 1.6 + 0.16 + 0.05;
  const auto iq = condition(r, "q_dot_Rn3"), iu = condition(r, "thrust"), ig = condition(r, "g_minus_acc"),
             ip = condition(r, "cos_phi"), ia = condition(r, "cos_alpha"), ib = condition(r, "cos_beta");
  for (std::size_t iy = 0; iy < r.ny; ++iy)
    for (std::size_t ix = 0; ix < r.nx; ++ix) {
      const double phi = r.axis_x[ix], alpha = r.axis_y[iy];
      EXPECT_NEAR(at(r, r.indicators[iq], ix, iy), std::cos(alpha - phi), 1e-14);
      EXPECT_NEAR(at(r, r.indicators[ip], ix, iy), std::cos(phi), 1e-15);
      EXPECT_NEAR(at(r, r.indicators[ia], ix, iy), std::cos(alpha), 1e-15);
      EXPECT_NEAR(at(r, r.indicators[ib], ix, iy), 1.0, 1e-15);
      EXPECT_NEAR(at(r, r.indicators[ig], ix, iy), g, 1e-14);
      const double ubar = g * M / (std::cos(alpha - phi) * std::cos(alpha));
      EXPECT_NEAR(at(r, r.indicators[iu], ix, iy), ubar, 1e-11 * std::abs(ubar)) << "phi " << phi << " alpha " << alpha;
      EXPECT_EQ(at(r, r.status, ix, iy), 0.0);
    }
  // The centre of the grid is the reference state: σ_rel = 1, κ_rel = 1, hover thrust M g.
  EXPECT_NEAR(at(r, r.sigma, 4, 4), 1.0, 1e-12);
  EXPECT_NEAR(at(r, r.cond, 4, 4), 1.0, 1e-12);
  EXPECT_NEAR(at(r, r.indicators[iu], 4, 4), 17.7561, 1e-12);
}

TEST(DomainSlice, SlsThrustAxisAndPins) {
  // Thrust as a coordinate: at rest ū = 0 ⇔ P̈3 = g (the two conditions coincide without rod motion).
  domain::SliceOptions o;
  o.resolution = 5;
  o.x = "thrust";
  o.y = "gamma_alpha";
  o.xr = domain::Range{-2, 2};
  o.yr = domain::Range{-1, 1};
  const auto r = domain::slice_model({"sls", "", {}}, o);
  const auto iu = condition(r, "thrust"), ig = condition(r, "g_minus_acc");
  for (std::size_t iy = 0; iy < r.ny; ++iy)
    for (std::size_t ix = 0; ix < r.nx; ++ix) EXPECT_NEAR(at(r, r.indicators[iu], ix, iy), r.axis_x[ix], 1e-12);
  // ū = 0 column: D° singular for every rod rate; g − P̈3 = 0 only at γα = 0.
  for (std::size_t iy = 0; iy < r.ny; ++iy) EXPECT_LE(at(r, r.sigma, 2, iy), 1e-10);
  EXPECT_NEAR(at(r, r.indicators[ig], 2, 2), 0.0, 1e-12);
  EXPECT_GT(std::abs(at(r, r.indicators[ig], 2, 0)), 0.1);
  // Pins that fix the same quantity are rejected.
  domain::SliceOptions bad = o;
  bad.set = {{"acc3", 1.0}};
  EXPECT_THROW(domain::slice_model({"sls", "", {}}, bad), InputError);
}

TEST(DomainSlice, CarSigmaAtHandComputedPoints) {
  domain::SliceOptions o;
  o.resolution = 11;
  o.set = {{"phi", 0.4}};
  const auto r = domain::slice_model({"car", "", {}}, o);
  EXPECT_EQ(r.x, "theta");
  EXPECT_EQ(r.y, "delta1");
  const auto it = condition(r, "cos_theta"), id = condition(r, "delta1"), ip = condition(r, "cos_phi");
  for (std::size_t iy = 0; iy < r.ny; ++iy)
    for (std::size_t ix = 0; ix < r.nx; ++ix) {
      const double th = r.axis_x[ix], d1 = r.axis_y[iy], cp = std::cos(0.4);
      const double expect = std::min(std::abs(std::cos(th)), d1 * d1 / std::abs(cp * cp * std::pow(std::cos(th), 3)));
      EXPECT_NEAR(at(r, r.sigma, ix, iy), expect, 1e-12 * std::max(1.0, expect)) << th << " " << d1;
      EXPECT_NEAR(at(r, r.indicators[it], ix, iy), std::cos(th), 1e-15);
      EXPECT_NEAR(at(r, r.indicators[id], ix, iy), d1, 1e-12);
      EXPECT_NEAR(at(r, r.indicators[ip], ix, iy), cp, 1e-15);
    }
  // δ1 = 0 is the middle row: singular, explained by delta1.
  for (std::size_t ix = 0; ix < r.nx; ++ix) {
    EXPECT_EQ(at(r, r.sigma, ix, 5), 0.0);
    EXPECT_EQ(at(r, r.explained, ix, 5), static_cast<double>(id));
  }
}

TEST(DomainSlice, KnownCurvesLieOnTheConditions) {
  domain::SliceOptions o;
  o.resolution = 41;
  const auto r = domain::slice_model({"sls", "", {}}, o);
  const auto ip = condition(r, "cos_phi"), iq = condition(r, "q_dot_Rn3"), iu = condition(r, "thrust");
  ASSERT_FALSE(r.curves[ip].empty());
  for (const auto& s : r.curves[ip]) EXPECT_NEAR(std::abs(s.x0), std::numbers::pi / 2, 1e-4);
  ASSERT_FALSE(r.curves[iq].empty());
  for (const auto& s : r.curves[iq]) EXPECT_NEAR(std::cos(s.y0 - s.x0), 0.0, 1e-3);
  // ū changes sign only through poles (q·R n3 = 0, cos α = 0) here: nothing is traced.
  EXPECT_TRUE(r.curves[iu].empty());
  // Every near-singular point is explained by a known condition.
  for (double e : r.explained) EXPECT_NE(e, -2.0);
}

TEST(DomainSlice, BadInput) {
  domain::SliceOptions o;
  o.resolution = 4;
  o.x = "no_such_thing";
  EXPECT_THROW(domain::slice_model({"sls", "", {}}, o), InputError);
  o.x = "phi";
  o.y = "phi";
  EXPECT_THROW(domain::slice_model({"sls", "", {}}, o), InputError);
  o.y = "alpha";
  o.resolution = 1;
  EXPECT_THROW(domain::slice_model({"sls", "", {}}, o), InputError);
  o.resolution = 4;
  o.x = "v1_0_5";  // beyond K_u = 4
  EXPECT_THROW(domain::slice_model({"sls", "", {}}, o), InputError);
  o.x = "u1";  // a free input is not a coordinate
  EXPECT_THROW(domain::slice_model({"sls", "", {}}, o), InputError);
  EXPECT_THROW(domain::slice_model({"boat", "", {}}, domain::SliceOptions{}), InputError);
  EXPECT_THROW(domain::slice_model({"sls", "sideways", {}}, domain::SliceOptions{}), InputError);
  EXPECT_THROW(domain::slice_model({"sls", "", {{"m_X", 1.0}}}, domain::SliceOptions{}), InputError);
  EXPECT_THROW(domain::parse_range("1:1", "--x-range"), InputError);
  EXPECT_THROW(domain::parse_range("2:1", "--x-range"), InputError);
  EXPECT_THROW(domain::parse_range("a:1", "--x-range"), InputError);
  EXPECT_THROW(domain::parse_range("1", "--x-range"), InputError);
  const auto rr = domain::parse_range("-1.5:-0.5", "--x-range");
  EXPECT_DOUBLE_EQ(rr.lo, -1.5);
  EXPECT_DOUBLE_EQ(rr.hi, -0.5);
}

}  // namespace

// The compiled QSF (registry/compiled.hpp, qsf/codegen.hpp) against the generic Taylor-mode
// evaluator it was generated from — the reference.
//
//   Agreement.EveryShippedModel   per model ≥ 10⁴ seeded random states and 2·10³ states along a closed loop
//                            (RK4 of ẋ = f + G u_QSF from random starts): u, z̃, v₁, v₂, D° agree
//                            to ≤ 1e−13 relative (|a − b|_∞ / max(1, |a|_∞)), and every state where
//                            the reference throws (chart, singular D°) throws the same kind.
//   PlantedDefect            a program whose constrained stage is off by 1e−9 in one output: the
//                            same comparison fails, with the value.
//   Refusals                 the program is not used for other parameters, another output, another
//                            model, or with QSFV_QSF=reference.
#include "qsf/gains.hpp"
#include "registry/compiled.hpp"
#include "registry/registry.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <random>

namespace {

std::vector<Eigen::VectorXd> gains_for(const std::vector<int>& orders) {
  std::vector<Eigen::VectorXd> g;
  for (int r : orders) {
    qsf::ChainPoles p;
    for (int j = 0; j < r; ++j) p.push_back(-1.0 - 0.3 * j);
    g.push_back(qsf::chain_gains(p));
  }
  return g;
}

template <typename Model>
Model default_model() {
  using Trait = registry::ModelTrait<Model>;
  return Trait::with_output(Model{}, Trait::outputs().front());
}

template <typename Eval>
double rel(const Eigen::MatrixBase<Eval>& a, const Eigen::MatrixBase<Eval>& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1.0, a.cwiseAbs().maxCoeff());
}

struct Agreement {
  double worst = 0;       ///< over all compared states and quantities
  int compared = 0;       ///< states where both evaluated
  int throws_agree = 0;   ///< states where both threw the same kind
  int disagreements = 0;  ///< states where one threw and the other did not (or another kind)
};

/// Compares `fast` with `ref` at one state. The program performs the generic path's floating-point
/// operations in the same order (G(x) and the LU solve included), so the two agree to the bit;
/// the limit 1e−13 is the issue's.
template <typename Eval>
void compare_at(const Eval& ref, const Eval& fast, const typename Eval::VecN& x, const typename Eval::RefDerivs& yd,
                Agreement& a) {
  typename Eval::Result r, f;
  int kr = -1, kf = -1;
  try {
    ref.evaluate(x, yd, r);
  } catch (const qsf::QsfError& e) {
    kr = static_cast<int>(e.kind);
  }
  try {
    fast.evaluate(x, yd, f);
  } catch (const qsf::QsfError& e) {
    kf = static_cast<int>(e.kind);
  }
  if (kr != kf) {
    ++a.disagreements;
    return;
  }
  if (kr >= 0) {
    ++a.throws_agree;
    return;
  }
  const int ndep = static_cast<int>(ref.structure().dependent.size()), s0 = ref.structure().s0;
  double e = std::max({rel(r.u, f.u), rel(r.z.head(r.nz), f.z.head(r.nz)), rel(r.v1.topRows(s0), f.v1.topRows(s0)),
                       rel(r.D, f.D)});
  if (ndep > 0) e = std::max(e, rel(r.v2.head(ndep), f.v2.head(ndep)));
  a.worst = std::max(a.worst, e);
  ++a.compared;
}

/// 10⁴ random states (angles and rates in [−1, 1], references in [−1, 1]) and 2·10³ states of a
/// closed loop integrated with RK4 from random states within ±0.3 (restarted where it leaves the domain).
template <typename Model>
Agreement agreement(const registry::Evaluator<Model>& ref, const registry::Evaluator<Model>& fast, unsigned seed) {
  using Eval = registry::Evaluator<Model>;
  Agreement a;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(-1, 1);
  typename Eval::RefDerivs yd;
  for (int s = 0; s < 10000; ++s) {
    typename Eval::VecN x;
    for (int i = 0; i < Model::n; ++i) x(i) = U(rng);
    for (int i = 0; i < Model::m; ++i)
      for (int k = 0; k < Eval::kRefCols; ++k) yd(i, k) = U(rng);
    compare_at(ref, fast, x, yd, a);
  }
  const Model& model = ref.model();
  auto start = [&] {
    typename Eval::VecN x0;
    for (int i = 0; i < Model::n; ++i) x0(i) = 0.3 * U(rng);
    return x0;
  };
  typename Eval::VecN x = start();
  yd.setZero();
  yd(0, 1) = 0.5;  // a moving reference (the car's QSF is singular at standstill)
  auto u_at = [&](const typename Eval::VecN& xs) {
    typename Eval::Result r;
    ref.evaluate(xs, yd, r);
    return typename Eval::VecM(r.u);
  };
  auto F = [&](const typename Eval::VecN& xs) { return typename Eval::VecN(models::rhs(model, xs, u_at(xs))); };
  const double h = 0.005;
  for (int s = 0; s < 2000; ++s) {
    compare_at(ref, fast, x, yd, a);
    try {
      const auto k1 = F(x), k2 = F(x + 0.5 * h * k1), k3 = F(x + 0.5 * h * k2), k4 = F(x + h * k3);
      x += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    } catch (const qsf::QsfError&) {
      x = start();  // the loop left the domain: start again
    }
  }
  return a;
}

template <typename Model>
void expect_agreement(unsigned seed) {
  const Model model = default_model<Model>();
  const qsf::Structure S = qsf::analyze(model);
  const registry::Evaluator<Model> ref(model, S, gains_for(S.orders));
  registry::Evaluator<Model> fast(model, S, gains_for(S.orders));
  ASSERT_TRUE(registry::attach_compiled(fast)) << Model::name << ": the generated program was refused";
  ASSERT_EQ(ref.compiled(), nullptr);
  const Agreement a = agreement<Model>(ref, fast, seed);
  EXPECT_GE(a.compared, 10000) << Model::name;
  EXPECT_EQ(a.disagreements, 0) << Model::name;
  EXPECT_LE(a.worst, 1e-13) << Model::name;
  std::printf("%s: %d states compared, %d thrown alike, worst relative difference %.3g\n", Model::name, a.compared,
              a.throws_agree, a.worst);
}

// Every model of registry/models.cmake, so that a new model is held to its program without editing
// this file.
TEST(Agreement, EveryShippedModel) {
  unsigned seed = 11;
  for (const std::string& name : registry::model_names()) {
    SCOPED_TRACE(name);
    registry::visit_model(name, [&]<typename M>(std::type_identity<M>) { expect_agreement<M>(seed++); });
  }
  EXPECT_GE(registry::model_names().size(), 4u);  // at least the shipped car, pvtol, quadrotor, sls
}

// ---- planted defect: one output of the constrained stage off by 1e−9 --------------------------

const qsf::CompiledStages* g_original = nullptr;
void perturbed_constrained(const double* in, double* out) {
  g_original->constrained(in, out);
  out[0] += 1e-9;  // the first dependent row's value along the w = 0 flow
}

TEST(PlantedDefect, OneOutputOffBy1e9IsSeen) {
  using Model = models::SlungLoad;
  const Model model = default_model<Model>();
  const qsf::Structure S = qsf::analyze(model);
  g_original = registry::find_compiled("sls");
  ASSERT_NE(g_original, nullptr);
  qsf::CompiledStages planted = *g_original;
  planted.constrained = perturbed_constrained;
  const registry::Evaluator<Model> ref(model, S, gains_for(S.orders));
  registry::Evaluator<Model> bad(model, S, gains_for(S.orders));
  ASSERT_TRUE(bad.use_compiled(&planted));
  const Agreement a = agreement<Model>(ref, bad, 14);
  EXPECT_GT(a.worst, 1e-11);  // z̃ of that row shifts by 1e−9, u by gain × 1e−9
  EXPECT_LT(a.worst, 1e-5);
  std::printf("planted: worst relative difference %.3g (limit 1e-13)\n", a.worst);
}

// ---- refusals ---------------------------------------------------------------------------------

TEST(Refusals, OtherParametersOutputModelOrReferenceRequested) {
  using Sls = models::SlungLoad;
  const Sls nominal = default_model<Sls>();
  {
    const Sls heavier = nominal.with_param("m_L", 0.2);
    const qsf::Structure S = qsf::analyze(heavier);
    registry::Evaluator<Sls> ev(heavier, S, gains_for(S.orders));
    EXPECT_FALSE(registry::attach_compiled(ev)) << "parameters differ from the generated program's";
    EXPECT_EQ(ev.compiled(), nullptr);
  }
  {
    const Sls load = registry::ModelTrait<Sls>::with_output(Sls{}, "load");
    const qsf::Structure S = qsf::analyze(load);
    if (S.supported) {
      registry::Evaluator<Sls> ev(load, S, gains_for(S.orders));
      EXPECT_FALSE(registry::attach_compiled(ev)) << "another output";
    }
  }
  {
    const qsf::Structure S = qsf::analyze(nominal);
    registry::Evaluator<Sls> ev(nominal, S, gains_for(S.orders));
    EXPECT_FALSE(ev.use_compiled(registry::find_compiled("quadrotor"))) << "another model's program";
    EXPECT_FALSE(ev.use_compiled(nullptr));
    ::setenv("QSFV_QSF", "reference", 1);
    EXPECT_FALSE(registry::attach_compiled(ev));
    ::unsetenv("QSFV_QSF");
    EXPECT_TRUE(registry::attach_compiled(ev));
    EXPECT_STREQ(registry::qsf_engine(ev), "compiled");
  }
}

}  // namespace

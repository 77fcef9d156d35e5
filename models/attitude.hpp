// models/attitude.hpp — ZYX Euler angles η = (φ, θ, ψ) of a rigid body in the NED frame:
// R = R3(ψ) R2(θ) R1(φ) (body FRD to NED), the thrust axis R n3, and the Euler-angle rates
// η̇ = W(η)⁻¹ ω for body rates ω. Shared by the rotorcraft models (SLS, quadrotor).
#pragma once

#include "core/jet.hpp"
#include "models/model_base.hpp"

namespace models {

/// R n3 for R = R3(ψ) R2(θ) R1(φ): the body z axis (down) in NED; thrust acts along −R n3.
template <typename T>
Vec<T, 3> thrust_axis(const T& phi, const T& theta, const T& psi) {
  using core::sincos;
  T sf, cf, st, ct, sp, cp;
  sincos(phi, &sf, &cf);
  sincos(theta, &st, &ct);
  sincos(psi, &sp, &cp);
  Vec<T, 3> r;
  r << cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf;
  return r;
}

/// η̇ = W(η)⁻¹ ω for ZYX Euler angles (singular at cos θ = 0, the chart boundary).
template <typename T>
Vec<T, 3> euler_rates(const T& phi, const T& theta, const Vec<T, 3>& w) {
  using core::sincos;
  T sf, cf, st, ct;
  sincos(phi, &sf, &cf);
  sincos(theta, &st, &ct);
  const T tt = st / ct;
  Vec<T, 3> d;
  d << w(0) + sf * tt * w(1) + cf * tt * w(2), cf * w(1) - sf * w(2), (sf * w(1) + cf * w(2)) / ct;
  return d;
}

}  // namespace models

// qsf/jet.hpp — the engine's names for the jet type of the bottom layer (core/jet.hpp).
// Models use core::Jet directly (models/ does not include qsf/); the QSF engine and its users
// write qsf::Jet, which is the same type.
#pragma once

#include "core/jet.hpp"

namespace qsf {
using core::is_jet;
using core::is_jet_v;
using core::Jet;
using core::scalar_value;
using core::sincos;
// The elementary functions on jets (found by ADL anyway; named here for `using qsf::sin;`).
using core::abs;
using core::atan2;
using core::cos;
using core::derivative_series;
using core::exp;
using core::integral_series;
using core::isfinite;
using core::log;
using core::pow;
using core::sin;
using core::sqrt;
using core::square;
using core::tan;
}  // namespace qsf

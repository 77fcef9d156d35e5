// domain/space.hpp — the generalized state the QSF's decoupling matrix D° depends on, and its
// named coordinates (README of domain/, "Coordinates").
//
// D° = [[D̃_p, D̃_f], [0, B]] depends on the state x and, through B = D⟨1⟩, on v₁ and its
// derivatives: the commanded top derivatives of the independent outputs (thesis (6.10)–(6.13);
// for the SLS ỹ = [P₃, ψ], so v₁ = [P̈₃, ψ̈] and v₁^(k), k ≤ 4). The *generalized state* is
// ξ = (x, v₁, v̇₁, …, v₁^(K_u)), K_u = Structure::input_coefficients_needed(). Its coordinates are
//   - state components by the model's names (the model trait's state_names()),
//   - `v1_A_K` = v₁,A^(K) (A indexes the independent rows in elimination order, K ≤ K_u),
//   - `uJ` = the pivot input J implied by v₁ (v₁(0) = ã(x) + D̃(x) u with the free inputs at 0),
//   - model aliases (e.g. SLS `thrust` = u0, `acc3` = v1_0_0; car `delta1` = v1_0_0, `v` = u0).
// Setting an input coordinate rewrites v1_·_0 (that is what fixes it); therefore assignments are
// applied state first, then v₁, then inputs (apply_pins).
#pragma once

#include "registry/trait.hpp"
#include "core/errors.hpp"  // core::InputError (exit 2)

#include <string>
#include <utility>
#include <vector>

namespace domain {

using core::InputError;

enum class CoordKind { state = 0, v1 = 1, input = 2 };

/// One named coordinate of the generalized state.
struct Coordinate {
  std::string name;
  std::string description;
  CoordKind kind = CoordKind::state;
  int index = 0;  ///< state component, independent row A (v1), or model input J (input)
  int order = 0;  ///< derivative order K (v1 only)
};

using registry::Range;  ///< a closed interval [lo, hi]

/// "LO:HI" → Range; InputError (naming `where`) unless both are finite numbers with LO < HI.
Range parse_range(const std::string& text, const std::string& where);
/// "NAME=VALUE" → (NAME, VALUE); InputError naming `where` otherwise.
std::pair<std::string, double> parse_assignment(const std::string& text, const std::string& where);
/// "NAME=LO:HI" → (NAME, Range).
std::pair<std::string, Range> parse_box_entry(const std::string& text, const std::string& where);
/// A number, or InputError naming `where`.
double parse_number(const std::string& text, const std::string& where);

}  // namespace domain

// domain/traits.hpp — what `domain` knows about a model: by default its registry trait
// (registry/<name>.hpp: coordinate names, the known singular conditions with their indicators,
// how to place a generalized state exactly on each, default slices and boxes).
//
// A model used with `domain` only (e.g. a test model with a planted singularity) specializes
// domain::ModelTraits instead, with the same static members:
//   state_names(), aliases(), output_name(model), conditions() or conditions(model),
//   condition_values(model, x, u, v1, out), place_on(probe, name, state, rng), reference(),
//   default_slice(), default_box().
#pragma once

#include "domain/space.hpp"
#include "registry/trait.hpp"

namespace domain {

using registry::ConditionKind;
using registry::ConditionSpec;
using registry::SliceSpec;

template <typename Model>
struct ModelTraits : registry::ModelTrait<Model> {};

}  // namespace domain

// verify/structure_report.hpp — the QSFA structure as text and as JSON (`verify --analyze [--json]`).
#pragma once

#include "qsf/structure.hpp"

#include <nlohmann/json.hpp>

#include <ostream>
#include <string>
#include <vector>

namespace verify {

/// Keys: n, m, steps (array of {step, rows, indices, rank, matrix}), r0, r1, s0, s1, independent,
/// dependent, pivot_inputs, free_inputs, orders, order_sum, full_linearization, zero_dynamics_dim,
/// supported, diagnostic, generic_points.
nlohmann::json structure_json(const qsf::Structure& S);
/// The structure as text; rows and inputs by their coordinate names when given (the registry's
/// output and input names, e.g. "[P3, psi]"), else by 0-based index.
void print_structure(const qsf::Structure& S, std::ostream& os, const std::vector<std::string>& output_names = {},
                     const std::vector<std::string>& input_names = {});

}  // namespace verify

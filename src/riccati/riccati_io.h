#pragma once
// The `vsds riccati` files (interfaces.md): the problem it reads and the result it prints.
#include <Eigen/Dense>

#include "common/json_io.h"
#include "riccati/riccati.h"

namespace vsds::riccati {

// The problem file: {"A","Q","B","R"[,"S"]} or {"A","G","Q"}; an optional
// "format": "vsds.riccati/1" and free "name"/"source"/"X_exact" keys are accepted. Throws
// InputError naming the file and key for a missing, ill-typed or ill-shaped matrix.
RiccatiProblem RiccatiProblemFromJson(const JsonReader& reader);

// {"equation": "CARE"|"DARE", "X", "K"?, "residual_norm", "relative_residual",
//  "schur_residual_norm", "closed_loop_poles": [[re, im]...], "condition_estimate",
//  "stability_margin", "newton_steps", "extended_newton_steps", "forward_error_bound", "time_s",
//  "phase_times_s": {"checks", "qz", "newton", "condition"}}
Json RiccatiSummaryToJson(const RiccatiSummary& summary);

// [[re, im], ...]
Json ComplexVectorToJson(const Eigen::VectorXcd& v);

}  // namespace vsds::riccati

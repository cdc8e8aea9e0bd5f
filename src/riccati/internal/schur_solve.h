#pragma once
// Internal to the riccati stage: the stabilizing Riccati solution from the stable invariant
// (deflating) subspace of the Hamiltonian matrix / symplectic or extended pencil, on the scaled
// problem (method in riccati/riccati.h).
#include <Eigen/Dense>

#include "riccati/riccati.h"

namespace vsds::riccati::internal {

struct SchurSolution {
  Eigen::MatrixXd X;            // the (symmetric) solution of the original, unscaled problem
  double scaling_factor = 1.0;  // the scalar ρ with X = ρ X̃ in the scaled problem
};

// Scaling (options.balance), pencil, ordered Schur form / QZ, X = U₂ U₁⁻¹, unscaling. Throws
// ComputationError when the pencil has eigenvalues on the boundary, the stable/unstable split is
// not n/n or the stable subspace is not a graph [I; X].
SchurSolution SolveByOrderedSchur(const RiccatiProblem& p, bool discrete, const RiccatiOptions& o);

}  // namespace vsds::riccati::internal

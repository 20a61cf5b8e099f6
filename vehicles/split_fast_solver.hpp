#pragma once
// Fast split solver (PAPER-NOTES §4): (SplitProblem) => SplitSolution
// Exact primal active-set method on the bounds of
//     minimise  w‖r − G x‖² + ‖x‖²   subject to  lower ≤ x ≤ upper,   x ∈ R^{2N}.
// The free-variable subproblem is solved through its 6×6 dual form
//     (I6 + w G_F G_Fᵀ) y = r − G_A x_A,   x_F = w G_Fᵀ y,   y = r − G x,
// so one iteration costs O(36 + 6·2N) whatever N is; the 6×6 matrix is updated by
// rank-one terms when a bound enters or leaves the working set, and the final point is
// refined once against fresh residuals (result exact to rounding, ~1e-15 relative).
// Allocation-free (fixed-size Eigen only), deterministic, thread-safe (no state).
#include "vehicles/wrench_splitter.hpp"

namespace phui {

// Working-set changes allowed before reporting SolverFailure. Each change adds or
// removes one bound; a typical solve with 8 active sensors needs 0-4.
inline constexpr int kFastSplitMaxIterations = 8 * kMaxSplitVars;

// Status Ok with the optimum x, or SolverFailure (iteration cap hit / non-finite data).
SplitSolution solve_split_fast(const SplitProblem& problem);

}  // namespace phui

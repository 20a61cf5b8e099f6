#pragma once
// Fast split solver (PAPER-NOTES §4): (SplitProblem) => SplitSolution
// Exact primal active-set method on the bounds of
//     minimise  w‖r − G x‖² + ‖x‖²   subject to  lower ≤ x ≤ upper,   x ∈ R^{2N}.
// - Unbounded variables with identical columns (every t_i: its column is e6) are merged
//   exactly into one, so N sensors give N + 1 variables.
// - The free-variable subproblem of a face is solved through its dual form
//       (I + w G_F G_Fᵀ) y = r − G_A x_A,   x_F = w G_Fᵀ y,   y = r − G x,
//   a 6×6 system (fewer rows when rows of G are identically zero) whatever N is; the
//   matrix is updated by rank-one terms when a bound enters or leaves the working set.
// - Start: every bounded variable at a bound; the first face minimum releases all
//   violated bounds at once, later ones the worst only (finite termination).
// - The final point is refined once against a fresh residual: exact to rounding
//   (~1e-15 relative), the same optimum CGAL finds in exact arithmetic.
// Allocation-free (fixed-size arrays only), deterministic, thread-safe (no state).
#include "vehicles/wrench_splitter.hpp"

namespace phui {

// Faces solved before reporting SolverFailure (SplitSolution::iterations counts them); a
// solve with 8 active push buttons typically needs 2-4.
inline constexpr int kFastSplitMaxIterations = 8 * kMaxSplitVars;

// Status Ok with the optimum x, or SolverFailure (iteration cap hit / non-finite data).
SplitSolution solve_split_fast(const SplitProblem& problem);

}  // namespace phui

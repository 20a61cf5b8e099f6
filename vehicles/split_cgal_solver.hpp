#pragma once
// CGAL split solver, as in the paper (§5.2: "solved ... through the quadratic solver included
// in CGAL"): (SplitProblem, formulation) => SplitSolution, in exact arithmetic (CGAL::Gmpzf;
// the doubles of the problem are converted exactly, the solution is rounded to double).
//   Reduced: the eliminated 2N-variable problem of PAPER-NOTES §4 (same as the fast solver).
//   Paper:   the 6(N+1)-variable QP of eq. 36-37, λ = (Λ_dis^B, Λ_int_1^B, …, Λ_int_N^B),
//            D = blockdiag(w I6, I6, …), with the corrected J_i/J_dis of PAPER-NOTES §2 and
//            the activation constraint N_i·F_int_i ≥ F_sa_i of PAPER-NOTES §3.
// Both have the same optimum. Slow (0.2 ms to 100 ms per solve) and allocating: a reference
// and test oracle, not for the control loop. CGAL itself is only included by the .cpp.
#include "vehicles/wrench_splitter.hpp"

namespace phui {

// The paper form's own solution, for comparisons with the reduced form.
struct PaperSplitSolution {
  SplitStatus status = SplitStatus::SolverFailure;     // Ok or SolverFailure
  Vec6 lambda_dis_B = Vec6::Zero();                    // Λ̂_dis^B = (F̂_dis^B, τ̂_dis^B)
  std::array<Vec6, kMaxSensors> lambda_int_B{};        // Λ̂_int_i^B = (F̂_int_i^B, τ̂_int_i^B)
  double objective = 0.0;                              // λᵀDλ (eq. 36), exact then rounded
  int iterations = 0;                                  // CGAL pivots
};

// Reduced form: minimise w‖r − Gx‖² + ‖x‖² on the box, CGAL objective xᵀDx + cᵀx + c0 with
// D = wGᵀG + I, c = −2wGᵀr, c0 = w‖r‖².
SplitSolution solve_split_cgal_reduced(const SplitProblem& problem);

// Paper form (eq. 36-37, corrected):
//   A1 λ = r                 A1 = [J_dis J_1 … J_N]                          (eq. 26)
//   N_i × F_int_i = 0        the three rows of eq. 32 (rank 2; all-zero rows dropped)
//   N_i·F_int_i ≥ lower_i    (and ≤ upper_i for an m-bit box)      (PAPER-NOTES §3)
//   τ_int_x_i = τ_int_y_i = 0                                                (eq. 35)
PaperSplitSolution solve_split_cgal_paper(const SplitProblem& problem);

// Either form, read back as x = (f_i = N_i·F_int_i, t_i = τ_int_z_i). Never throws.
SplitSolution solve_split_cgal(const SplitProblem& problem, SplitFormulation formulation);

}  // namespace phui

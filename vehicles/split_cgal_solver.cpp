// CGAL's exact QP solver for the split (paper §5.2). The only file that includes CGAL.
#include "vehicles/split_cgal_solver.hpp"

#include <CGAL/Gmpzf.h>
#include <CGAL/QP_functions.h>
#include <CGAL/QP_models.h>

#include <cmath>
#include <exception>

namespace phui {

namespace {

using ET = CGAL::Gmpzf;                     // exact: every double is a Gmpzf
using Program = CGAL::Quadratic_program<ET>;
using Solution = CGAL::Quadratic_program_solution<ET>;

// Every variable free unless a bound is set; rows are equalities unless set otherwise.
Program make_program() { return Program(CGAL::EQUAL, false, ET(0), false, ET(0)); }

void set_bounds(Program& qp, int j, double lower, double upper) {
  qp.set_l(j, std::isfinite(lower), std::isfinite(lower) ? ET(lower) : ET(0));
  qp.set_u(j, std::isfinite(upper), std::isfinite(upper) ? ET(upper) : ET(0));
}

Solution solve(const Program& qp) { return CGAL::solve_quadratic_program(qp, ET()); }

}  // namespace

// (SplitProblem) => x: the eliminated problem of PAPER-NOTES §4 in CGAL's form
//   xᵀDx + cᵀx + c0,  D = wGᵀG + I,  c = −2wGᵀr,  c0 = w‖r‖²
// (CGAL's set_d takes the entries of 2D). D and c are formed exactly from the doubles of G.
SplitSolution solve_split_cgal_reduced(const SplitProblem& p) {
  SplitSolution out;
  const int n = p.n_vars();
  const ET w(p.w);
  Program qp = make_program();
  for (int j = 0; j < n; ++j) {
    set_bounds(qp, j, p.lower[j], p.upper[j]);
    for (int k = 0; k <= j; ++k) {
      ET gg(0);
      for (int m = 0; m < 6; ++m) gg += ET(p.G(m, j)) * ET(p.G(m, k));
      ET d = w * gg;
      if (j == k) d += ET(1);
      qp.set_d(j, k, ET(2) * d);  // lower triangle, k <= j
    }
    ET gr(0);
    for (int m = 0; m < 6; ++m) gr += ET(p.G(m, j)) * ET(p.r[m]);
    qp.set_c(j, ET(-2) * w * gr);
  }
  ET rr(0);
  for (int m = 0; m < 6; ++m) rr += ET(p.r[m]) * ET(p.r[m]);
  qp.set_c0(w * rr);

  const Solution s = solve(qp);
  if (s.status() != CGAL::QP_OPTIMAL) return out;
  int j = 0;
  for (auto it = s.variable_values_begin(); it != s.variable_values_end() && j < n; ++it, ++j) {
    out.x[j] = CGAL::to_double(*it);
  }
  if (j != n) return out;
  out.objective = CGAL::to_double(s.objective_value());
  out.iterations = s.number_of_iterations();
  out.status = SplitStatus::Ok;
  return out;
}

// (SplitProblem) => λ: the paper's 6(N+1)-variable QP (eq. 36-37), corrected constraints
PaperSplitSolution solve_split_cgal_paper(const SplitProblem& p) {
  PaperSplitSolution out;
  const int N = p.n_sensors;
  const int n = 6 * (N + 1);
  const ET w(p.w);
  auto F_var = [](int i, int k) { return 6 * (i + 1) + k; };    // F_int_i^B component k
  auto tau_var = [](int i, int k) { return 6 * (i + 1) + 3 + k; };  // τ_int_i^B component k

  Program qp = make_program();
  // objective λᵀDλ, D = blockdiag(w I6, I6, …)   (eq. 29, 36); set_d takes 2D.
  // Every variable is free (the program's default bounds).
  for (int j = 0; j < n; ++j) {
    qp.set_d(j, j, j < 6 ? ET(2) * w : ET(2));
  }

  int row = 0;
  // constraint 1: A1 λ = r, A1 = [J_dis J_1 … J_N]   (eq. 26, J's of PAPER-NOTES §2)
  //   force rows (H):  R_B^H F_dis + Σ R_B^H F_int_i = F_ext
  //   torque rows (B): τ_dis + Σ (p_i × F_int_i + τ_int_i) = τ_ext
  for (int a = 0; a < 3; ++a) {
    for (int k = 0; k < 3; ++k) {
      const ET R_ak(p.R_HB(a, k));
      qp.set_a(k, row + a, R_ak);
      for (int i = 0; i < N; ++i) qp.set_a(F_var(i, k), row + a, R_ak);
    }
    qp.set_b(row + a, ET(p.r[a]));
  }
  row += 3;
  for (int a = 0; a < 3; ++a) {
    qp.set_a(3 + a, row + a, ET(1));
    for (int i = 0; i < N; ++i) {
      const Mat3 P = skew(p.p_B_m[i]);  // p × F = [p]× F
      for (int k = 0; k < 3; ++k) qp.set_a(F_var(i, k), row + a, ET(P(a, k)));
      qp.set_a(tau_var(i, a), row + a, ET(1));
    }
    qp.set_b(row + a, ET(p.r[3 + a]));
  }
  row += 3;

  for (int i = 0; i < N; ++i) {
    const Vec3& Nv = p.N_B[i];  // direction cosines (cos α, cos β, cos γ), eq. 14
    // constraint 2: F_int_i ∥ N_i, the three rows of eq. 32. They are linearly dependent
    // (rank 2) and some are identically zero for axis-aligned normals: those are dropped;
    // CGAL does not need the remaining equalities to have full row rank.
    const double A2[3][3] = {{Nv.y(), -Nv.x(), 0.0}, {Nv.z(), 0.0, -Nv.x()}, {0.0, Nv.z(), -Nv.y()}};
    for (const auto& a2 : A2) {
      if (a2[0] == 0.0 && a2[1] == 0.0 && a2[2] == 0.0) continue;
      for (int k = 0; k < 3; ++k) qp.set_a(F_var(i, k), row, ET(a2[k]));
      qp.set_b(row, ET(0));
      ++row;
    }
    // constraint 3, corrected (PAPER-NOTES §3): f_i = N_i·F_int_i ≥ lower_i (≤ upper_i)
    if (std::isfinite(p.lower[2 * i])) {
      for (int k = 0; k < 3; ++k) qp.set_a(F_var(i, k), row, ET(Nv[k]));
      qp.set_r(row, CGAL::LARGER);
      qp.set_b(row, ET(p.lower[2 * i]));
      ++row;
    }
    if (std::isfinite(p.upper[2 * i])) {
      for (int k = 0; k < 3; ++k) qp.set_a(F_var(i, k), row, ET(Nv[k]));
      qp.set_r(row, CGAL::SMALLER);
      qp.set_b(row, ET(p.upper[2 * i]));
      ++row;
    }
    // constraint 4: τ_int_x_i = τ_int_y_i = 0   (eq. 35)
    for (int k = 0; k < 2; ++k) {
      qp.set_a(tau_var(i, k), row, ET(1));
      qp.set_b(row, ET(0));
      ++row;
    }
  }

  const Solution s = solve(qp);
  if (s.status() != CGAL::QP_OPTIMAL) return out;
  std::array<double, 6 * (kMaxSensors + 1)> lambda{};
  int j = 0;
  for (auto it = s.variable_values_begin(); it != s.variable_values_end() && j < n; ++it, ++j) {
    lambda[j] = CGAL::to_double(*it);
  }
  if (j != n) return out;
  for (int k = 0; k < 6; ++k) out.lambda_dis_B[k] = lambda[k];
  for (int i = 0; i < N; ++i) {
    for (int k = 0; k < 6; ++k) out.lambda_int_B[i][k] = lambda[6 * (i + 1) + k];
  }
  out.objective = CGAL::to_double(s.objective_value());
  out.iterations = s.number_of_iterations();
  out.status = SplitStatus::Ok;
  return out;
}

SplitSolution solve_split_cgal(const SplitProblem& p, SplitFormulation formulation) {
  try {
    if (formulation == SplitFormulation::Reduced) return solve_split_cgal_reduced(p);
    const PaperSplitSolution paper = solve_split_cgal_paper(p);
    SplitSolution out;
    if (paper.status != SplitStatus::Ok) return out;
    for (int i = 0; i < p.n_sensors; ++i) {
      out.x[2 * i] = p.N_B[i].dot(paper.lambda_int_B[i].head<3>());  // f_i
      out.x[2 * i + 1] = paper.lambda_int_B[i][5];                   // t_i
    }
    out.objective = paper.objective;
    out.iterations = paper.iterations;
    out.status = SplitStatus::Ok;
    return out;
  } catch (const std::exception&) {
    return SplitSolution{};  // CGAL precondition/assertion: report SolverFailure
  }
}

}  // namespace phui

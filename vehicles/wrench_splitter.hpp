#pragma once
// WrenchSplitter (paper §5.2, eq. 25-37, corrected per PAPER-NOTES §2-4):
// (ring, splitter params, Λ̂_ext, R_B^H, active sensors) => SplitResult
// Splits the estimated external wrench into a disturbance at the CoM and one
// interaction wrench per active sensor, F_int_i^B = f_i N_i, τ_int_i^B = (0, 0, t_i).
#include <array>
#include <cstdint>

#include "vehicles/linalg.hpp"
#include "vehicles/split_result.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui {

struct SplitInput {
  Vec6 r = Vec6::Zero();          // Λ̂_ext: F̂_ext in H (N), τ̂_ext in B (N·m)
  Mat3 R_HB = Mat3::Identity();   // R_B^H = R_y(θ) R_x(φ)
  int n_active = 0;
  std::array<int, kMaxSensors> active{};      // 0-based sensor indices, ascending
  std::array<uint8_t, kMaxSensors> level{};   // ForceSensor level q of each active sensor
};

// Allocation-free for SplitSolver::Fast. Never returns NaN: degenerate input gives
// "all disturbance" with status Degenerate.
// Status Ok: n_active/sensor/F_int_B/tau_int_z_B hold one entry per active sensor.
// Any other status: n_active = 0, interaction zero, Λ̂_dis = J_dis⁻¹ r (F_dis_B = R_B^Hᵀ F,
// tau_dis_B = τ); parts that cannot be computed without NaN (non-finite r or R) are zero.
SplitResult split_wrench(const RingParams& ring, const SplitterParams& params,
                         const SplitInput& input);

// ---- the eliminated problem of PAPER-NOTES §4 (shared by the solvers and the tests) ----

inline constexpr int kMaxSplitVars = 2 * kMaxSensors;  // x = (f_1, t_1, …, f_N, t_N)

// minimise  w‖r − G x‖² + ‖x‖²  subject to  lower ≤ x ≤ upper        (PAPER-NOTES §4)
// with G's columns 2i = J_i·(N_i, 0) = (R_B^H N_i, p_i × N_i) and 2i+1 = J_i·(0, e3) = e6,
// J_i = [[R_B^H, 0], [[p_i]×, I3]] (PAPER-NOTES §2). lower/upper may be ∓infinity.
// The per-sensor geometry is kept too: the paper's 6(N+1)-variable form needs it.
struct SplitProblem {
  int n_sensors = 0;                       // N active sensors
  double w = 50.0;                         // disturbance weight (eq. 29)
  Vec6 r = Vec6::Zero();                   // Λ̂_ext (F in H, τ in B)
  Mat3 R_HB = Mat3::Identity();            // R_B^H
  std::array<Vec3, kMaxSensors> N_B{};     // inward unit normal of active sensor i
  std::array<Vec3, kMaxSensors> p_B_m{};   // position of active sensor i (from the CoM)
  Eigen::Matrix<double, 6, kMaxSplitVars> G = Eigen::Matrix<double, 6, kMaxSplitVars>::Zero();
  std::array<double, kMaxSplitVars> lower{};
  std::array<double, kMaxSplitVars> upper{};
  int n_vars() const { return 2 * n_sensors; }
};

// What a solver returns: x (the same layout for every solver and formulation).
struct SplitSolution {
  SplitStatus status = SplitStatus::SolverFailure;  // Ok or SolverFailure
  std::array<double, kMaxSplitVars> x{};
  double objective = 0.0;  // w‖r − Gx‖² + ‖x‖² as the solver computed it
  int iterations = 0;      // faces solved (fast) or pivots (CGAL)
};

// Validation result: status Ok (problem built), NoneActive or Degenerate with a reason.
struct SplitCheck {
  SplitStatus status = SplitStatus::Ok;
  const char* reason = "";  // static string naming what is wrong ("" when Ok)
};

// (ring, params, input) => problem (only filled when the check is Ok). Rejects
// non-finite or absurd r (|r_k| > max_abs_residual), a non-rotation R_B^H, w not in
// (0, ∞), n_active out of 0..min(ring size, kMaxSensors), indices out of range or not
// strictly ascending, sensors with a non-unit/non-finite normal, non-finite position,
// bad threshold/quantum, or a ForceSensor level above 2^bits - 1.
// Bounds: PushButton f_i ≥ F_sa_i; ForceSensor level q: q·Δ ≤ f_i ≤ (q+1)·Δ, the top
// level q = 2^bits - 1 (saturated reading) only f_i ≥ q·Δ; t_i free (Remark 2).
SplitCheck build_split_problem(const RingParams& ring, const SplitterParams& params,
                               const SplitInput& input, SplitProblem& problem);

// w‖r − Gx‖² + ‖x‖² evaluated in double precision.
double split_objective(const SplitProblem& problem, const std::array<double, kMaxSplitVars>& x);

}  // namespace phui

#include "vehicles/wrench_splitter.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "vehicles/split_cgal_solver.hpp"
#include "vehicles/split_fast_solver.hpp"

namespace phui {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// A normal within this of unit length is accepted (and normalised); anything else is a
// configuration error, not a direction.
constexpr double kUnitNormalTolerance = 1e-6;

bool valid_weight(double w) { return std::isfinite(w) && w > 0.0; }

// Everything is disturbance: Λ̂_dis^B = J_dis⁻¹ r = (R_B^Hᵀ F, τ)  (PAPER-NOTES §2, §4).
// Parts that cannot be formed without NaN (non-finite r, non-rotation R) are left zero.
// `checked`: the input passed check_split_input (r finite, R_B^H a rotation).
SplitResult all_disturbance(const SplitInput& in, const SplitterParams& params, SplitStatus status,
                            bool checked = false) {
  SplitResult res;
  res.status = status;
  if (checked || all_finite(in.r)) {
    res.tau_dis_B = in.r.tail<3>();
    if (checked || is_rotation(in.R_HB)) res.F_dis_B = in.R_HB.transpose() * in.r.head<3>();
  }
  const double w = valid_weight(params.w) ? params.w : 0.0;
  res.objective = w * (res.F_dis_B.squaredNorm() + res.tau_dis_B.squaredNorm());
  if (!std::isfinite(res.objective)) res.objective = 0.0;
  return res;
}

// (ring, params, input) => the checks that do not look at the active sensors: Ok,
// NoneActive (nothing pressed) or Degenerate with the reason
SplitCheck check_split_input(const RingParams& ring, const SplitterParams& params, const SplitInput& in) {
  if (!all_finite(in.r)) return {SplitStatus::Degenerate, "residual r is not finite"};
  // written negated so that a NaN limit also counts as exceeded
  if (!(in.r.cwiseAbs().maxCoeff() <= params.max_abs_residual)) {
    return {SplitStatus::Degenerate, "residual r exceeds max_abs_residual"};
  }
  if (!is_rotation(in.R_HB)) return {SplitStatus::Degenerate, "R_B^H is not a finite rotation matrix"};
  if (!valid_weight(params.w)) return {SplitStatus::Degenerate, "weight w must be finite and > 0"};
  const int n_ring = static_cast<int>(ring.sensors.size());
  if (n_ring > kMaxSensors) return {SplitStatus::Degenerate, "ring has more than kMaxSensors sensors"};
  if (in.n_active < 0 || in.n_active > n_ring) {
    return {SplitStatus::Degenerate, "n_active out of range 0..ring size"};
  }
  if (in.n_active == 0) return {SplitStatus::NoneActive, ""};
  return {SplitStatus::Ok, ""};
}

}  // namespace

// (ring, params, input) => SplitProblem: validation, G and the bounds (PAPER-NOTES §2-4)
SplitCheck build_split_problem(const RingParams& ring, const SplitterParams& params,
                               const SplitInput& in, SplitProblem& problem) {
  if (const SplitCheck c = check_split_input(ring, params, in); c.status != SplitStatus::Ok) return c;
  const int n_ring = static_cast<int>(ring.sensors.size());

  problem.n_sensors = in.n_active;
  problem.w = params.w;
  problem.r = in.r;
  problem.R_HB = in.R_HB;
  for (int i = 0; i < in.n_active; ++i) {
    const int idx = in.active[i];
    if (idx < 0 || idx >= n_ring) return {SplitStatus::Degenerate, "active sensor index out of range"};
    if (i > 0 && idx <= in.active[i - 1]) {
      return {SplitStatus::Degenerate, "active sensor indices not strictly ascending"};
    }
    const SensorParams& s = ring.sensors[idx];
    const double norm = s.normal_B.norm();
    if (!std::isfinite(norm) || std::abs(norm - 1.0) > kUnitNormalTolerance) {
      return {SplitStatus::Degenerate, "sensor normal is not a finite unit vector"};
    }
    if (!all_finite(s.position_B_m)) return {SplitStatus::Degenerate, "sensor position is not finite"};
    const Vec3 N = s.normal_B / norm;
    const Vec3& p = s.position_B_m;
    problem.N_B[i] = N;
    problem.p_B_m[i] = p;

    // columns of G: J_i·(N_i, 0) and J_i·(0, e3), J_i = [[R_B^H, 0], [[p_i]×, I3]]  (§2)
    auto g_f = problem.G.col(2 * i);
    g_f.head<3>() = in.R_HB * N;
    g_f.tail<3>() = p.cross(N);
    auto g_t = problem.G.col(2 * i + 1);
    g_t.setZero();
    g_t[5] = 1.0;

    // bounds on f_i (constraints 2-3 in the form of PAPER-NOTES §3); t_i free (Remark 2)
    double lo = 0.0, hi = kInf;
    if (s.kind == SensorKind::PushButton) {
      if (!(std::isfinite(s.activation_N) && s.activation_N >= 0.0)) {
        return {SplitStatus::Degenerate, "sensor activation_N must be finite and >= 0"};
      }
      lo = s.activation_N;
    } else {
      if (!(std::isfinite(s.quantum_N) && s.quantum_N > 0.0)) {
        return {SplitStatus::Degenerate, "sensor quantum_N must be finite and > 0"};
      }
      if (s.bits < 1 || s.bits > 30) return {SplitStatus::Degenerate, "sensor bits must be in 1..30"};
      const long q = in.level[i];
      const long q_max = (1L << s.bits) - 1;
      if (q > q_max) return {SplitStatus::Degenerate, "ForceSensor level above 2^bits - 1"};
      lo = static_cast<double>(q) * s.quantum_N;
      // the top level is a saturated reading: the force may be anything above it
      hi = q == q_max ? kInf : static_cast<double>(q + 1) * s.quantum_N;
    }
    problem.lower[2 * i] = lo;
    problem.upper[2 * i] = hi;
    problem.lower[2 * i + 1] = -kInf;
    problem.upper[2 * i + 1] = kInf;
  }
  return {SplitStatus::Ok, ""};
}

double split_objective(const SplitProblem& problem, const std::array<double, kMaxSplitVars>& x) {
  Vec6 residual = problem.r;
  double x_sq = 0.0;
  for (int j = 0; j < problem.n_vars(); ++j) {
    residual.noalias() -= problem.G.col(j) * x[j];
    x_sq += x[j] * x[j];
  }
  return problem.w * residual.squaredNorm() + x_sq;
}

// (ring, params, Λ̂_ext, R_B^H, active sensors) => SplitResult   (paper §5.2, eq. 25-37)
SplitResult split_wrench(const RingParams& ring, const SplitterParams& params, const SplitInput& in) {
  if (in.n_active == 0) {  // nothing pressed (most ticks): no problem to build
    const SplitCheck check = check_split_input(ring, params, in);
    if (check.status == SplitStatus::NoneActive) return all_disturbance(in, params, check.status, true);
    return all_disturbance(in, params, check.status == SplitStatus::Ok ? SplitStatus::NoneActive : check.status);
  }
  SplitProblem problem;
  const SplitCheck check = build_split_problem(ring, params, in, problem);
  if (check.status != SplitStatus::Ok) return all_disturbance(in, params, check.status);

  // solve for x = (f_1, t_1, …, f_N, t_N)
  const SplitSolution sol = params.solver == SplitSolver::Fast
                                ? solve_split_fast(problem)
                                : solve_split_cgal(problem, params.formulation);
  if (sol.status != SplitStatus::Ok) {
    SplitResult res = all_disturbance(in, params, SplitStatus::SolverFailure);
    res.iterations = sol.iterations;
    return res;
  }

  // Λ̂_dis^B = J_dis⁻¹ (r − G x), J_dis = blockdiag(R_B^H, I3) orthonormal  (eq. 26)
  Vec6 residual = in.r;
  for (int j = 0; j < problem.n_vars(); ++j) residual.noalias() -= problem.G.col(j) * sol.x[j];
  SplitResult res;
  res.status = SplitStatus::Ok;
  res.F_dis_B = in.R_HB.transpose() * residual.head<3>();
  res.tau_dis_B = residual.tail<3>();
  res.n_active = in.n_active;
  res.iterations = sol.iterations;
  double interaction_sq = 0.0;
  for (int i = 0; i < in.n_active; ++i) {
    const double f = sol.x[2 * i], t = sol.x[2 * i + 1];
    res.sensor[i] = in.active[i];
    res.F_int_B[i] = f * problem.N_B[i];  // constraint 2: along N_i
    res.tau_int_z_B[i] = t;               // constraint 4: τ_x = τ_y = 0
    res.F_int_H += in.R_HB * res.F_int_B[i];
    res.tau_int_B += problem.p_B_m[i].cross(res.F_int_B[i]) + Vec3(0.0, 0.0, t);
    interaction_sq += f * f + t * t;
  }
  res.objective = params.w * (res.F_dis_B.squaredNorm() + res.tau_dis_B.squaredNorm()) + interaction_sq;

  // defensive: a result must never carry NaN
  bool finite = all_finite(res.F_dis_B) && all_finite(res.tau_dis_B) && all_finite(res.F_int_H) &&
                all_finite(res.tau_int_B) && std::isfinite(res.objective);
  for (int i = 0; i < res.n_active; ++i) {
    finite = finite && all_finite(res.F_int_B[i]) && std::isfinite(res.tau_int_z_B[i]);
  }
  if (!finite) return all_disturbance(in, params, SplitStatus::SolverFailure);
  return res;
}

}  // namespace phui

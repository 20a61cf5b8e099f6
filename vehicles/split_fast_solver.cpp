#include "vehicles/split_fast_solver.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace phui {

namespace {

enum class Bound : uint8_t { Free, Lower, Upper };

// Optimality of a variable held at a bound is decided with this relative slack, so that
// rounding noise in a zero multiplier cannot make the working set oscillate. A bound
// released with a multiplier above it moves its variable into the interior by far more
// than kFeasibleSlack, so the next step cannot bounce straight back on it.
constexpr double kMultiplierSlack = 1e-11;
constexpr double kFeasibleSlack = 1e-15;

// The 6×6 dual matrix M = I6 + w Σ_free g_j g_jᵀ, restricted to the m rows of G that are
// not identically zero (on the paper's planar radial ring τ_x and τ_y never are, and F_z
// is zero at hover): on the other rows M is the identity and y equals the right-hand
// side. Factorised as M = L D Lᵀ (unit L, no square roots). m is a template parameter so
// that every loop is unrolled: at this size loop overhead, not arithmetic, is the cost
// (Eigen's general LLT takes ~4× longer on a 6×6). M ⪰ I, so every pivot is ≥ 1.
template <int m>
class DualSystem {
 public:
  explicit DualSystem(const int* rows) {
    for (int a = 0; a < m; ++a) {
      rows_[a] = rows[a];
      for (int b = 0; b < m; ++b) M_[a][b] = a == b ? 1.0 : 0.0;
    }
  }

  // M += s·g gᵀ (lower triangle, used rows only); g is a column of G (6 contiguous doubles)
  void add(double s, const double* g) {
    double gc[m];
    for (int a = 0; a < m; ++a) gc[a] = g[rows_[a]];
#pragma GCC unroll 6
    for (int b = 0; b < m; ++b) {
      const double sg = s * gc[b];
#pragma GCC unroll 6
      for (int a = b; a < m; ++a) M_[a][b] += sg * gc[a];
    }
  }

  bool factor() {
#pragma GCC unroll 6
    for (int j = 0; j < m; ++j) {
      double v[m];  // L_jk d_k
      double d = M_[j][j];
      for (int k = 0; k < j; ++k) {
        v[k] = L_[j][k] * d_[k];
        d -= L_[j][k] * v[k];
      }
      if (!(d > 0.0)) return false;  // also rejects NaN
      d_[j] = d;
      inv_d_[j] = 1.0 / d;
#pragma GCC unroll 6
      for (int i = j + 1; i < m; ++i) {
        double l = M_[i][j];
        for (int k = 0; k < j; ++k) l -= L_[i][k] * v[k];
        L_[i][j] = l * inv_d_[j];
      }
    }
    return true;
  }

  // y = M⁻¹ b = L⁻ᵀ D⁻¹ L⁻¹ b on the used rows, y = b on the others
  Vec6 solve(const Vec6& b) const {
    Vec6 y = b;
    double z[m];
#pragma GCC unroll 6
    for (int i = 0; i < m; ++i) {
      double v = b[rows_[i]];
      for (int k = 0; k < i; ++k) v -= L_[i][k] * z[k];
      z[i] = v;  // z = L⁻¹ b
    }
    for (int i = 0; i < m; ++i) z[i] *= inv_d_[i];
#pragma GCC unroll 6
    for (int i = m - 1; i >= 0; --i) {
      double v = z[i];
      for (int k = i + 1; k < m; ++k) v -= L_[k][i] * z[k];
      z[i] = v;
      y[rows_[i]] = v;
    }
    return y;
  }

 private:
  int rows_[m];
  double M_[m][m];
  double L_[m][m];
  double d_[m];
  double inv_d_[m];
};

// The problem the active set runs on. Unbounded variables with identical columns of G
// are merged exactly: for fixed s = Σ t_i over such a group of k, Σ t_i² is smallest at
// equal t_i = s/k, so the group is one variable u = s/√k with column √k·g and penalty u².
// Every t_i column of the split is e6 (PAPER-NOTES §4), so N sensors give N + 1
// variables instead of 2N.
struct CompactProblem {
  int n = 0;
  Eigen::Matrix<double, 6, kMaxSplitVars> C;  // columns 0..n-1 used
  std::array<double, kMaxSplitVars> lower, upper;
  std::array<int, kMaxSplitVars> var_of;      // original variable j -> compact variable
  std::array<double, kMaxSplitVars> scale;    // x_j = scale_j · u_{var_of[j]}
  int n_rows = 0;                             // rows of C not identically zero ...
  int rows[6] = {};                           // ... and which (at least one listed)
};

void compact(const SplitProblem& p, CompactProblem& c) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::array<int, kMaxSplitVars> group_size;  // > 0: an unbounded (mergeable) variable
  std::array<int, kMaxSplitVars> first_of;    // original column it was created from
  c.n = 0;
  for (int j = 0; j < p.n_vars(); ++j) {
    const bool unbounded = p.lower[j] == -kInf && p.upper[j] == kInf;
    int v = -1;
    if (unbounded) {
      for (int u = 0; u < c.n && v < 0; ++u) {
        if (group_size[u] > 0 && p.G.col(first_of[u]) == p.G.col(j)) v = u;
      }
    }
    if (v >= 0) {
      ++group_size[v];
    } else {
      v = c.n++;
      c.C.col(v) = p.G.col(j);
      c.lower[v] = p.lower[j];
      c.upper[v] = p.upper[j];
      group_size[v] = unbounded ? 1 : 0;
      first_of[v] = j;
    }
    c.var_of[j] = v;
  }
  bool used[6] = {};
  for (int v = 0; v < c.n; ++v) {
    if (group_size[v] > 1) c.C.col(v) *= std::sqrt(static_cast<double>(group_size[v]));
    for (int row = 0; row < 6; ++row) used[row] = used[row] || c.C(row, v) != 0.0;
  }
  c.n_rows = 0;
  for (int row = 0; row < 6; ++row) {
    if (used[row]) c.rows[c.n_rows++] = row;
  }
  if (c.n_rows == 0) c.rows[c.n_rows++] = 0;  // G = 0: a trivial 1×1 identity block
  std::array<double, kMaxSplitVars> var_scale;
  for (int v = 0; v < c.n; ++v) {
    var_scale[v] = group_size[v] > 1 ? 1.0 / std::sqrt(static_cast<double>(group_size[v])) : 1.0;
  }
  for (int j = 0; j < p.n_vars(); ++j) c.scale[j] = var_scale[c.var_of[j]];
}

// Primal active set on the bounds of min w‖r − C u‖² + ‖u‖² (m: rows of C in use).
// `iterations` counts the faces solved. Strictly convex: the optimum is unique.
template <int m>
bool active_set(const CompactProblem& c, const Vec6& r, double w, std::array<double, kMaxSplitVars>& x,
                int& iterations) {
  const int n = c.n;
  const auto& G = c.C;
  std::array<double, kMaxSplitVars> x_hat;
  std::array<Bound, kMaxSplitVars> state;
  std::array<bool, kMaxSplitVars> fixed;  // lower == upper: never leaves its bound

  // feasible start: every bounded variable held at a bound (the lower one if finite),
  // only the unbounded ones (the t_i) free. With many buttons active and one push most
  // f_i end at F_sa, so this is closer to the optimum than the projection of the
  // unconstrained minimum (which spreads the push over every button).
  // M = I + w Σ_free g_j g_jᵀ is formed for that working set.
  DualSystem<m> M(c.rows);
  for (int j = 0; j < n; ++j) {
    fixed[j] = c.lower[j] == c.upper[j];
    if (std::isfinite(c.lower[j])) {
      state[j] = Bound::Lower;
      x[j] = c.lower[j];
    } else if (std::isfinite(c.upper[j])) {
      state[j] = Bound::Upper;
      x[j] = c.upper[j];
    } else {
      state[j] = Bound::Free;
      M.add(w, G.col(j).data());
    }
  }

  Vec6 y = Vec6::Zero();  // residual r − G x̂ of the current subproblem's minimiser
  // the subproblem of the current working set: y = M⁻¹ (r − G_A x_A), x̂_F = w G_Fᵀ y
  auto solve_subproblem = [&]() -> bool {
    Vec6 r_free = r;
    for (int j = 0; j < n; ++j) {
      if (state[j] != Bound::Free) r_free.noalias() -= G.col(j) * x[j];
    }
    if (!M.factor()) return false;
    y = M.solve(r_free);
    if (!all_finite(y)) return false;
    for (int j = 0; j < n; ++j) {
      if (state[j] == Bound::Free) x_hat[j] = w * G.col(j).dot(y);
    }
    return true;
  };
  int updates = 0;  // rank-one changes of M since it was formed
  auto hold_at = [&](int j, Bound b) {
    state[j] = b;
    x[j] = b == Bound::Lower ? c.lower[j] : c.upper[j];
    M.add(-w, G.col(j).data());
    ++updates;
  };
  auto release = [&](int j) {
    state[j] = Bound::Free;
    M.add(w, G.col(j).data());
    ++updates;
  };

  // the KKT tests, with slacks so that rounding noise cannot make the working set oscillate:
  // a free x̂_j outside its box returns the bound it crossed; a held variable whose
  // gradient of ½·objective, x_j − w g_jᵀ(r − Gx), has the wrong sign (< 0 at a lower,
  // > 0 at an upper bound) returns the size of the violation
  auto crossed_bound = [&](int j) {
    const double lo = c.lower[j], hi = c.upper[j];
    if (x_hat[j] < lo - kFeasibleSlack * (1.0 + std::abs(lo))) return Bound::Lower;
    if (x_hat[j] > hi + kFeasibleSlack * (1.0 + std::abs(hi))) return Bound::Upper;
    return Bound::Free;
  };
  auto multiplier_violation = [&](int j, double y_norm1) {
    const double grad = x[j] - w * G.col(j).dot(y);
    const double violation = state[j] == Bound::Lower ? -grad : grad;
    const double slack =
        kMultiplierSlack * (1.0 + std::abs(x[j]) + w * G.col(j).lpNorm<Eigen::Infinity>() * y_norm1);
    return violation > slack ? violation : 0.0;
  };

  // Primal active set (finite for a strictly convex problem): solve on the current face;
  // step from x toward its minimiser x̂ until the first bound blocks and hold that bound;
  // at a face minimum release the bound with the most violated multiplier -- at the first
  // face minimum every violated bound at once (the pushed buttons leave F_sa together).
  // A single multiple release keeps the objective strictly decreasing between later face
  // minima, hence finite termination.
  bool first_face = true;
  iterations = 0;
  while (true) {
    if (iterations >= kFastSplitMaxIterations) return false;
    if (!solve_subproblem()) return false;
    ++iterations;

    double alpha = 1.0;
    int blocking = -1;
    Bound blocking_bound = Bound::Free;
    for (int j = 0; j < n; ++j) {
      if (state[j] != Bound::Free) continue;
      const Bound b = crossed_bound(j);
      if (b == Bound::Free) continue;
      const double bound = b == Bound::Lower ? c.lower[j] : c.upper[j];
      const double a = (bound - x[j]) / (x_hat[j] - x[j]);
      if (a < alpha) alpha = a, blocking = j, blocking_bound = b;
    }
    if (blocking >= 0) {
      alpha = std::max(alpha, 0.0);
      for (int j = 0; j < n; ++j) {
        if (state[j] == Bound::Free) x[j] += alpha * (x_hat[j] - x[j]);
      }
      hold_at(blocking, blocking_bound);
      continue;
    }

    // x̂ is feasible: it minimises the objective on the current face
    for (int j = 0; j < n; ++j) {
      if (state[j] == Bound::Free) x[j] = std::clamp(x_hat[j], c.lower[j], c.upper[j]);
    }
    const double y_norm1 = y.lpNorm<1>();
    int worst = -1;
    double worst_violation = 0.0;
    for (int j = 0; j < n; ++j) {
      if (state[j] == Bound::Free || fixed[j]) continue;
      const double violation = multiplier_violation(j, y_norm1);
      if (violation <= 0.0) continue;
      if (first_face) release(j);
      if (violation > worst_violation) worst = j, worst_violation = violation;
    }
    if (worst < 0) break;  // KKT holds: optimal
    if (!first_face) release(worst);
    first_face = false;
  }

  if (updates > 0) {
    // one step of iterative refinement on the final face against a fresh residual,
    // δ_F = −H_FF⁻¹ ∇_F with H_FF⁻¹ v = v − w G_Fᵀ M⁻¹ (G_F v) (Woodbury): removes the
    // rounding that the rank-one updates of M accumulated
    Vec6 residual = r;
    for (int j = 0; j < n; ++j) residual.noalias() -= G.col(j) * x[j];
    std::array<double, kMaxSplitVars> grad;
    Vec6 G_grad = Vec6::Zero();
    for (int j = 0; j < n; ++j) {
      if (state[j] != Bound::Free) continue;
      grad[j] = x[j] - w * G.col(j).dot(residual);
      G_grad.noalias() += G.col(j) * grad[j];
    }
    const Vec6 z = M.solve(G_grad);
    for (int j = 0; j < n; ++j) {
      if (state[j] != Bound::Free) continue;
      x[j] = std::clamp(x[j] - grad[j] + w * G.col(j).dot(z), c.lower[j], c.upper[j]);
    }
  }
  return true;
}

}  // namespace

// (SplitProblem) => SplitSolution   (PAPER-NOTES §4)
SplitSolution solve_split_fast(const SplitProblem& p) {
  SplitSolution out;
  CompactProblem c;
  compact(p, c);
  std::array<double, kMaxSplitVars> u;
  bool solved = false;
  switch (c.n_rows) {
    case 1: solved = active_set<1>(c, p.r, p.w, u, out.iterations); break;
    case 2: solved = active_set<2>(c, p.r, p.w, u, out.iterations); break;
    case 3: solved = active_set<3>(c, p.r, p.w, u, out.iterations); break;
    case 4: solved = active_set<4>(c, p.r, p.w, u, out.iterations); break;
    case 5: solved = active_set<5>(c, p.r, p.w, u, out.iterations); break;
    default: solved = active_set<6>(c, p.r, p.w, u, out.iterations); break;
  }
  if (!solved) return out;
  for (int j = 0; j < p.n_vars(); ++j) out.x[j] = c.scale[j] * u[c.var_of[j]];
  out.objective = split_objective(p, out.x);
  if (!std::isfinite(out.objective)) return out;
  out.status = SplitStatus::Ok;
  return out;
}

}  // namespace phui

#include "vehicles/mixer.hpp"

#include <algorithm>
#include <cmath>

namespace phui {

MixerModel make_mixer_model(const VehicleParams& p) {
  MixerModel m;
  for (int i = 0; i < kNumRotors; ++i) {
    const Vec3& r = p.rotors[i].position_B_m;
    const double s = p.rotors[i].spin >= 0 ? 1.0 : -1.0;
    m.A(0, i) = p.k_f_N_per_radps2;
    m.A(1, i) = p.k_f_N_per_radps2 * r.y();
    m.A(2, i) = -p.k_f_N_per_radps2 * r.x();
    m.A(3, i) = -s * p.k_m_Nm_per_radps2;
  }
  Eigen::FullPivLU<Mat4> lu(m.A);
  m.invertible = lu.isInvertible();
  if (m.invertible) {
    m.A_inv = lu.inverse();
  } else {
    // a degenerate layout (e.g. all rotors spinning the same way): least-squares mixing
    m.A_inv = m.A.completeOrthogonalDecomposition().pseudoInverse();
  }
  const double w_min = std::max(0.0, p.omega_min_radps);
  const double w_max = std::max(w_min, p.omega_max_radps);
  m.u_min = w_min * w_min;
  m.u_max = w_max * w_max;
  return m;
}

namespace {

// Largest β in [0, 1] with u_min <= base_i + β d_i <= u_max for all i, given that
// base itself is feasible (up to rounding).
double max_feasible_scale(const Vec4& base, const Vec4& d, double u_min, double u_max) {
  double beta = 1.0;
  for (int i = 0; i < 4; ++i) {
    if (d[i] > 0.0) {
      beta = std::min(beta, (u_max - base[i]) / d[i]);
    } else if (d[i] < 0.0) {
      beta = std::min(beta, (u_min - base[i]) / d[i]);
    }
  }
  return std::clamp(beta, 0.0, 1.0);
}

}  // namespace

MixerOutput mix(const MixerModel& model, double thrust_N, const Vec3& torque_B_Nm) {
  MixerOutput out;
  bool bad = false;
  if (!std::isfinite(thrust_N)) {
    thrust_N = 0.0;
    bad = true;
  }
  Vec3 tau = torque_B_Nm;
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(tau[k])) {
      tau[k] = 0.0;
      bad = true;
    }
  }

  // 1. collective thrust: u_T = A⁻¹ (ρ, 0, 0, 0), clamped so that every rotor is in range
  const Vec4 c_T = model.A_inv.col(0);
  Vec4 u_T = c_T * thrust_N;
  {
    // for a symmetric layout c_T is uniform; in general clamp along c_T
    double lo = -INFINITY, hi = INFINITY;
    for (int i = 0; i < 4; ++i) {
      if (c_T[i] > 0.0) {
        lo = std::max(lo, model.u_min / c_T[i]);
        hi = std::min(hi, model.u_max / c_T[i]);
      }
    }
    if (lo <= hi) {
      const double rho = std::clamp(thrust_N, lo, hi);
      if (rho != thrust_N) out.thrust_clamped = true;
      u_T = c_T * rho;
    }
  }

  // 2. roll/pitch at that thrust
  const Vec4 d_rp = model.A_inv.col(1) * tau.x() + model.A_inv.col(2) * tau.y();
  out.roll_pitch_scale = max_feasible_scale(u_T, d_rp, model.u_min, model.u_max);
  const Vec4 u_rp = u_T + out.roll_pitch_scale * d_rp;

  // 3. yaw with what is left
  const Vec4 d_y = model.A_inv.col(3) * tau.z();
  out.yaw_scale = max_feasible_scale(u_rp, d_y, model.u_min, model.u_max);
  Vec4 u = u_rp + out.yaw_scale * d_y;

  // rounding can leave u a hair outside the range
  for (int i = 0; i < 4; ++i) u[i] = std::clamp(u[i], model.u_min, model.u_max);

  for (int i = 0; i < 4; ++i) out.rotor_speed_radps[i] = std::sqrt(u[i]);
  const Vec4 w = model.A * u;
  out.thrust_N = w[0];
  out.torque_B_Nm = w.tail<3>();
  constexpr double kScaleTol = 1.0 - 1e-12;
  out.saturated = bad || out.thrust_clamped || out.roll_pitch_scale < kScaleTol ||
                  out.yaw_scale < kScaleTol;
  return out;
}

Vec4 wrench_from_rotor_speeds(const MixerModel& model,
                              const std::array<double, kNumRotors>& rotor_speed_radps) {
  Vec4 u;
  for (int i = 0; i < 4; ++i) u[i] = rotor_speed_radps[i] * rotor_speed_radps[i];
  return model.A * u;
}

}  // namespace phui

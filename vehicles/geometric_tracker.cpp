#include "vehicles/geometric_tracker.hpp"

#include <algorithm>
#include <cmath>

namespace phui {

namespace {

constexpr double kMaxOmegaDesired_radps = 10.0;  // clamp of the raw finite difference

Vec3 finite_or_zero(const Vec3& v) { return all_finite(v) ? v : Vec3::Zero(); }

// clamp each component to ±limit; true if any was clamped
bool clamp_components(Vec3& v, double limit) {
  bool clamped = false;
  for (int k = 0; k < 3; ++k) {
    if (v[k] > limit) {
      v[k] = limit;
      clamped = true;
    } else if (v[k] < -limit) {
      v[k] = -limit;
      clamped = true;
    }
  }
  return clamped;
}

}  // namespace

void GeometricTracker::reset() {
  int_e_p_.setZero();
  int_e_R_.setZero();
  R_d_prev_.setIdentity();
  have_R_d_prev_ = false;
  omega_d_.setZero();
}

TrackerOutput GeometricTracker::step(const VehicleParams& p, const TrackerInput& in, double dt_s) {
  TrackerOutput out;
  const TrackerParams& k = p.tracker;
  const double m = p.mass_kg;
  const double g = p.gravity_mps2;
  const Vec3 I_B = p.inertia_diag_kgm2;
  const Vec3 e3 = Vec3::UnitZ();
  const bool can_step = dt_s > 0.0 && std::isfinite(dt_s);

  // tracking errors (eq. 41: e_p = p_W − p_a, e_v = ṗ_W − ṗ_a)
  if (in.position_valid) {
    out.e_p_W_m = finite_or_zero(in.p_W_m - in.p_a_W_m);
    out.e_v_W_mps = finite_or_zero(in.v_W_mps - in.v_a_W_mps);
  }
  Vec3 e_p_sat = out.e_p_W_m;
  const double e_p_max = std::max(k.max_position_error_m, 0.0);
  if (e_p_sat.norm() > e_p_max) e_p_sat *= e_p_max / e_p_sat.norm();

  // desired force, corrected sign of gravity (eq. 41, PAPER-NOTES §6)
  Vec3 f_d = m * finite_or_zero(in.a_a_W_mps2) - k.K_d.cwiseProduct(out.e_v_W_mps) -
             k.K_p.cwiseProduct(e_p_sat) - k.K_i.cwiseProduct(int_e_p_) + m * g * e3;
  if (k.feedforward_force) f_d -= finite_or_zero(in.F_dis_W_N);

  // tilt limit: keep the vertical part, scale the horizontal part
  const double max_tilt = std::clamp(k.max_tilt_rad, 1e-3, 0.5 * kPi - 1e-3);
  const double f_z_min = 1e-3 * m * g;  // f_d pointing down cannot be flown: thrust ~ 0
  Vec3 f_h(f_d.x(), f_d.y(), 0.0);
  double f_z = f_d.z();
  if (f_z < f_z_min) {
    f_z = f_z_min;
    out.tilt_limited = true;
  }
  if (max_tilt != tilt_cached_) {
    tan_tilt_ = std::tan(max_tilt);
    tilt_cached_ = max_tilt;
  }
  const double f_h_max = f_z * tan_tilt_;
  if (f_h.norm() > f_h_max) {
    f_h *= f_h_max / f_h.norm();
    out.tilt_limited = true;
  }
  out.f_d_W_N = f_h + f_z * e3;

  // desired attitude (eq. 42-43)
  const Vec3 z_d = out.f_d_W_N.normalized();
  const double yaw_d = std::isfinite(in.yaw_d_rad) ? in.yaw_d_rad : 0.0;
  if (yaw_d != yaw_cached_) {
    cos_yaw_ = std::cos(yaw_d);
    sin_yaw_ = std::sin(yaw_d);
    yaw_cached_ = yaw_d;
  }
  const Vec3 x_c(cos_yaw_, sin_yaw_, 0.0);
  const Vec3 y_d = z_d.cross(x_c).normalized();  // z_d is within max_tilt < 90° of e3
  const Vec3 x_d = y_d.cross(z_d);
  Mat3 R_d;
  R_d.col(0) = x_d;
  R_d.col(1) = y_d;
  R_d.col(2) = z_d;
  out.R_WB_desired = R_d;

  // thrust: projection of f_d on the current body z axis (eq. 41)
  const Mat3& R = in.R_WB;
  out.thrust_N = std::max(0.0, out.f_d_W_N.dot(R.col(2)));

  // desired body rate ω_d from the finite difference of R_d, low-passed
  if (can_step) {
    Vec3 w = Vec3::Zero();
    if (have_R_d_prev_) {
      w = so3_log(R_d_prev_.transpose() * R_d) / dt_s;
      if (!all_finite(w)) w.setZero();
      if (w.norm() > kMaxOmegaDesired_radps) w *= kMaxOmegaDesired_radps / w.norm();
    }
    if (dt_s != beta_dt_) {
      beta_ = std::exp(-dt_s / kOmegaDesiredFilter_s);
      beta_dt_ = dt_s;
    }
    omega_d_ = beta_ * omega_d_ + (1.0 - beta_) * w;
    R_d_prev_ = R_d;
    have_R_d_prev_ = true;
  }
  out.omega_B_desired_radps = omega_d_;

  // attitude errors (eq. 44-45)
  const Vec3 omega = finite_or_zero(in.omega_B_radps);
  const Mat3 RtRd = R.transpose() * R_d;
  out.e_R = 0.5 * vee(R_d.transpose() * R - RtRd);
  out.e_omega_radps = omega - RtRd * omega_d_;

  // integrators with anti-windup
  if (can_step && in.integrate) {
    if (in.position_valid && !out.tilt_limited && out.e_p_W_m.norm() <= kIntegralBand_m)
      int_e_p_ += e_p_sat * dt_s;
    if (out.e_R.norm() <= kAttitudeIntegralBand_rad) int_e_R_ += out.e_R * dt_s;
  }
  out.integrator_clamped = clamp_components(int_e_p_, std::max(k.max_integral_m_s, 0.0));
  out.integrator_clamped = clamp_components(int_e_R_, std::max(k.max_integral_R_s, 0.0)) ||
                           out.integrator_clamped;
  out.int_e_p_W_ms = int_e_p_;
  out.int_e_R_s = int_e_R_;

  // torque (eq. 46), ω̇_d = 0
  const Vec3 Iw = I_B.cwiseProduct(omega);
  Vec3 tau = -k.K_w.cwiseProduct(out.e_omega_radps) - k.K_r.cwiseProduct(out.e_R) -
             k.K_ir.cwiseProduct(int_e_R_) + omega.cross(Iw) -
             I_B.cwiseProduct(omega.cross(RtRd * omega_d_));
  if (k.feedforward_torque) tau -= finite_or_zero(in.tau_dis_B_Nm);
  out.torque_B_Nm = finite_or_zero(tau);
  return out;
}

}  // namespace phui

#pragma once
// GeometricTracker (paper §6.2, eq. 41-46, Lee et al. 2010; corrected sign of
// PAPER-NOTES §6): SE(3) trajectory tracking with disturbance-wrench feedforward.
// (vehicle params, measured state, reference p_a/ṗ_a/p̈_a, ψ_d, F̂_dis^W, τ̂_dis, dt)
//   => (ρ, τ, R_Bd^W, ω_Bd, errors)
//
//   e_p = p_W − p_a,  e_v = ṗ_W − ṗ_a
//   f_d = m p̈_a − K_d e_v − K_p sat(e_p) − K_i ∫sat(e_p) + m g e3 − F̂_dis^W     (eq. 41)
//   ρ   = f_d · R_B^W e3                                                        (eq. 41)
//   z_Bd = f_d/‖f_d‖ (tilt-limited), x_c = (cos ψ_d, sin ψ_d, 0),
//   y_Bd = z_Bd × x_c/‖·‖, x_Bd = y_Bd × z_Bd                                    (eq. 42-43)
//   e_R = ½[R_dᵀR − RᵀR_d]∨,  e_ω = ω − RᵀR_d ω_d                              (eq. 44-45)
//   τ = −K_ω e_ω − K_r e_R − K_ir ∫e_R + ω×Iω − I([ω]× RᵀR_d ω_d − RᵀR_d ω̇_d) − τ̂_dis (eq. 46)
// with F̂_dis^W = R_z(ψ) R_B^H F̂_dis^B = R_B^W F̂_dis^B (the caller rotates it).
//
// Choices the paper leaves open:
// - sat(e_p): e_p is limited to ‖e_p‖ <= max_position_error_m (direction kept), so a
//   far setpoint cannot ask for more than K_p·max_position_error of horizontal force.
// - Anti-windup: ∫e_p and ∫e_R are clamped per axis to max_integral_m_s /
//   max_integral_R_s (raising integrator_clamped); ∫e_p does not integrate while the
//   tilt limit is active (the force it would ask for cannot be delivered anyway) nor
//   while ‖e_p‖ > kIntegralBand_m. The paper's K_i/K_p = 0.08/s makes the integral the
//   slowest mode of the loop: whatever it collects during a large transient (a 1 m
//   step) would take ~12 s to bleed off; it is meant for the small steady errors that
//   remain (a 2 N disturbance leaves F/K_p = 8 cm). Likewise ∫e_R integrates only
//   while ‖e_R‖ <= kAttitudeIntegralBand_rad: a large e_R is the transient of a new tilt
//   command (the attitude loop needs ~0.5 s to tilt by 0.6 rad), not a steady torque
//   error, and K_ir/K_r = 0.17/s would take ~6 s to unwind what it collected.
// - Tilt limit: when the angle between f_d and e3 exceeds max_tilt_rad (or f_d points
//   down), the horizontal part of f_d is scaled so that the tilt is exactly max_tilt and
//   the vertical part is kept (altitude has priority); ρ and R_d use the limited f_d.
// - ω_d, ω̇_d: ω_d is the body rate of R_d, from the finite difference
//   ω_d = log(R_d,prevᵀ R_d)∨/dt, low-passed with time constant kOmegaDesiredFilter_s.
//   With this mass/inertia and the paper's attitude gains the loop is only stable WITH
//   this term (a linearised analysis gives a pole pair at +0.81 ± 3.3i without it).
//   ω̇_d is taken as 0: a second numerical derivative of R_d (which contains the measured
//   velocity through e_v) would mostly be noise; its torque I·ω̇_d is small for the
//   trajectories here.
#include "vehicles/linalg.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui {

struct TrackerInput {
  Vec3 p_W_m = Vec3::Zero();          // measured state
  Vec3 v_W_mps = Vec3::Zero();
  Mat3 R_WB = Mat3::Identity();
  Vec3 omega_B_radps = Vec3::Zero();
  Vec3 p_a_W_m = Vec3::Zero();        // reference (admittance output)
  Vec3 v_a_W_mps = Vec3::Zero();
  Vec3 a_a_W_mps2 = Vec3::Zero();
  double yaw_d_rad = 0.0;             // ψ_d
  Vec3 F_dis_W_N = Vec3::Zero();      // F̂_dis^W (used when feedforward_force)
  Vec3 tau_dis_B_Nm = Vec3::Zero();   // τ̂_dis^B (used when feedforward_torque)
  bool position_valid = true;  // false: e_p = e_v = 0 and ∫e_p frozen (attitude hold)
  bool integrate = true;       // false: integrators frozen (disarmed, on the ground)
};

struct TrackerOutput {
  double thrust_N = 0.0;                 // ρ (>= 0)
  Vec3 torque_B_Nm = Vec3::Zero();       // τ
  Vec3 f_d_W_N = Vec3::Zero();           // desired force after the tilt limit
  Mat3 R_WB_desired = Mat3::Identity();  // R_Bd^W
  Vec3 omega_B_desired_radps = Vec3::Zero();  // ω_d
  Vec3 e_p_W_m = Vec3::Zero();           // p − p_a (before saturation)
  Vec3 e_v_W_mps = Vec3::Zero();
  Vec3 e_R = Vec3::Zero();
  Vec3 e_omega_radps = Vec3::Zero();
  Vec3 int_e_p_W_ms = Vec3::Zero();      // ∫sat(e_p)
  Vec3 int_e_R_s = Vec3::Zero();         // ∫e_R
  bool tilt_limited = false;
  bool integrator_clamped = false;
};

class GeometricTracker {
 public:
  static constexpr double kOmegaDesiredFilter_s = 0.02;  // ω_d low-pass time constant
  static constexpr double kIntegralBand_m = 0.15;         // ∫e_p integrates within this
  static constexpr double kAttitudeIntegralBand_rad = 0.1;  // ∫e_R integrates within this

  // Integrators zeroed, ω_d history cleared.
  void reset();

  // One control step; dt_s > 0 (otherwise integrators and ω_d are not updated).
  // Never returns NaN for finite input.
  TrackerOutput step(const VehicleParams& p, const TrackerInput& in, double dt_s);

 private:
  Vec3 int_e_p_ = Vec3::Zero();
  Vec3 int_e_R_ = Vec3::Zero();
  Mat3 R_d_prev_ = Mat3::Identity();
  bool have_R_d_prev_ = false;
  Vec3 omega_d_ = Vec3::Zero();
  double beta_dt_ = -1.0, beta_ = 0.0;  // exp(−dt/kOmegaDesiredFilter_s) cache
  double tilt_cached_ = -1.0, tan_tilt_ = 0.0;  // tan(max tilt) cache
  double yaw_cached_ = 0.0, cos_yaw_ = 1.0, sin_yaw_ = 0.0;  // cos, sin of the desired yaw
};

}  // namespace phui

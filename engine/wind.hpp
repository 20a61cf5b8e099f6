#pragma once
// Wind: the air velocity a vehicle sees, and the drag it causes.
// (dt) => (v_wind_W = mean + Dryden turbulence + 1−cos gusts)
// (v_wind_W, v_W, R_WB, ω_B) => (drag force F_W, drag torque τ_B)
//
// Turbulence: the Dryden form of MIL-F-8785C (§3.7.2), low-altitude model (h < 1000 ft):
//   L_w = h,  L_u = L_v = h / (0.177 + 0.000823 h)^1.2            (h, L in feet)
//   σ_w = 0.1 W20,  σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4    (W20: wind at 20 ft = 6 m)
//   H_u(s) = σ_u √(2 L_u/(π V)) · 1 / (1 + (L_u/V) s)
//   H_v(s) = σ_v √(L_v/(π V)) · (1 + √3 (L_v/V) s) / (1 + (L_v/V) s)²     (w: same with L_w)
// Time from space by Taylor's frozen field: T = L/V. A hovering vehicle has no airspeed,
// so V is the speed at which the air moves past it: V = max(|mean wind|, min_advection).
// u is along the horizontal mean wind (x_W if there is none), v horizontal across it
// (left, z × u), w along z_W.
// Discretisation: exact (zero-order-hold-free) sampling of the continuous shaping filters
// driven by white noise — u is an Ornstein–Uhlenbeck process,
//   u(k+1) = e^(−Δt/T) u(k) + σ_u √(1 − e^(−2Δt/T)) n,
// and v, w use the exact transition matrix and noise covariance of their two-state
// realisation (see wind.cpp). The samples have exactly the Dryden autocorrelation for any
// Δt: stationary variance σ², R_u(τ) = σ² e^(−τ/T), R_v(τ) = σ² (1 − τ/(2T)) e^(−τ/T).
// The scales are evaluated at a fixed altitude (params), clamped to min_altitude_m, where
// the low-altitude formulas degenerate (L_w = h → 0).
//
// Gusts: the discrete "1 − cosine" gust, v(t) = A/2 (1 − cos(2π (t − t0)/d)) on
// [t0, t0 + d] (peak A at mid-gust); with hold = true the MIL-F-8785C ramp form
// v = A/2 (1 − cos(π (t − t0)/d)) on [t0, t0 + d], then A.
//
// Deterministic given the seed; allocation-free in step(). Not thread-safe.
#include <cstdint>
#include <string>
#include <vector>

#include "engine/rng.hpp"
#include "vehicles/linalg.hpp"

namespace phui {

inline constexpr int kMaxGusts = 16;

struct Gust {
  double start_s = 0.0;
  double duration_s = 1.0;
  Vec3 amplitude_W_mps = Vec3::Zero();  // peak gust velocity, world frame
  bool hold = false;                    // false: rise and fall; true: rise and stay
};

struct WindParams {
  Vec3 mean_W_mps = Vec3::Zero();          // steady wind (0: still air)
  double wind_speed_at_6m_mps = 0.0;       // W20: sets the turbulence intensity (0: none)
  double altitude_m = 1.5;                 // altitude for the Dryden scales (chosen: hover)
  double min_altitude_m = 3.048;           // 10 ft clamp (chosen)
  double min_advection_speed_mps = 1.0;    // Taylor speed floor without mean wind (chosen)
  std::vector<Gust> gusts;                 // at most kMaxGusts
};

// "" when valid, else what is wrong, e.g. "wind.altitude_m: must be in [0, 304.8] (got -1)".
std::string validate_wind_params(const WindParams& p);

// Dryden intensities and scale lengths (SI) at the params' altitude (derived; for tests).
struct DrydenScales {
  Vec3 sigma_mps = Vec3::Zero();  // (σ_u, σ_v, σ_w)
  Vec3 length_m = Vec3::Zero();   // (L_u, L_v, L_w)
  double advection_speed_mps = 0.0;  // V
  Vec3 time_constant_s() const { return length_m / advection_speed_mps; }
};
DrydenScales dryden_scales(const WindParams& p);

class Wind {
 public:
  // Throws std::invalid_argument with validate_wind_params()'s message.
  // seed: typically derive_seed(world_seed, stream::kWind, vehicle_key).
  Wind(const WindParams& params, uint64_t seed, double t0_s = 0.0);

  // Advances the wind clock by dt and returns the wind velocity at the new time.
  // dt <= 0 or non-finite: nothing advances, the current wind is returned.
  const Vec3& step(double dt_s);

  double time_s() const { return t_s_; }
  const Vec3& wind_W_mps() const { return wind_W_; }
  Vec3 turbulence_uvw_mps() const { return Vec3(u_, v_, w_); }  // along the (u, v, w) axes
  const Mat3& R_W_uvw() const { return R_W_uvw_; }  // columns: u, v, w axes in W
  Vec3 gust_W_mps(double t_s) const;  // sum of the gusts at t
  const WindParams& params() const { return params_; }
  const DrydenScales& scales() const { return scales_; }

 private:
  // exact discretisation for one Δt (recomputed only when Δt changes)
  struct Coeffs {
    double dt = -1.0;
    double a_u = 0.0, s_u = 0.0;  // u: decay and noise σ
    // v, w: x(k+1) = e^(−Δt/T) [[1, 0], [Δt, 1]] x(k) + chol(Q_d) n,  y = c·x
    double decay[2] = {0.0, 0.0};
    double l11[2] = {0.0, 0.0}, l21[2] = {0.0, 0.0}, l22[2] = {0.0, 0.0};
  };
  void update_coeffs(double dt);

  WindParams params_;
  DrydenScales scales_;
  Mat3 R_W_uvw_ = Mat3::Identity();  // columns: u, v, w axes in W
  Rng rng_;
  Coeffs c_;
  double t_s_ = 0.0;
  double u_ = 0.0, v_ = 0.0, w_ = 0.0;  // turbulence outputs
  Eigen::Vector2d x_v_ = Eigen::Vector2d::Zero(), x_w_ = Eigen::Vector2d::Zero();  // filter states
  Eigen::Vector2d c_v_ = Eigen::Vector2d::Zero(), c_w_ = Eigen::Vector2d::Zero();  // y = c·x
  Vec3 wind_W_ = Vec3::Zero();
};

// ---- drag ---------------------------------------------------------------------------------

// Quadratic drag of the airframe: F_B = ½ ρ |v_rel| diag(C_d A_h, C_d A_h, C_d A_v) v_rel_B,
// v_rel = v_wind − v_vehicle, expressed in B (so a tilted vehicle shows more top area to
// horizontal wind); torque τ_B = r_cp × F_B − c_ω ⊙ ω_B (both zero by default).
// Rotor drag (linear in speed, from blade flapping) belongs to the rotor model, not here.
struct DragParams {
  double air_density_kgpm3 = 1.225;          // ISA sea level
  double drag_coefficient = 1.0;             // C_d (chosen: bluff body)
  double area_horizontal_m2 = 0.05;          // frontal area for flow along x_B, y_B (chosen)
  double area_vertical_m2 = 0.15;            // top area for flow along z_B (chosen)
  Vec3 center_of_pressure_B_m = Vec3::Zero();    // r_cp from the CoM
  Vec3 rotational_damping_Nms = Vec3::Zero();    // c_ω per body axis
};

std::string validate_drag_params(const DragParams& p);

struct DragWrench {
  Vec3 F_W_N = Vec3::Zero();
  Vec3 tau_B_Nm = Vec3::Zero();  // about the CoM
};

DragWrench aerodynamic_drag(const DragParams& p, const Vec3& v_wind_W_mps, const Vec3& v_W_mps,
                            const Mat3& R_WB, const Vec3& omega_B_radps);

}  // namespace phui

#pragma once
// VehicleParams: what a vehicle *is* — constant during a step, loaded from
// configs/vehicles/*.json (vehicle_params_json.hpp) and validated in one place.
// Defaults reproduce the paper (Rajappa et al. 2017); values the paper omits are marked
// "chosen" and documented in docs/vehicle-params.md.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "vehicles/linalg.hpp"

namespace phui {

// Fixed capacities (Jolt-style): the stack allocates nothing inside a step.
inline constexpr int kMaxSensors = 16;  // sensors on one ring
inline constexpr int kNumRotors = 4;    // quadrotor

enum class SensorKind : uint8_t {
  PushButton,  // 1-bit: active when the force along N_i exceeds activation_N (paper §2.2)
  ForceSensor  // m-bit: level q means q·quantum_N <= f < (q+1)·quantum_N (PAPER-NOTES §3)
};

// One push-button / force sensor of the ring, in body frame B (from the CoM).
struct SensorParams {
  Vec3 position_B_m = Vec3::Zero();   // p_si
  Vec3 normal_B = Vec3::UnitX();      // inward unit normal N_i (direction it measures)
  double activation_N = 0.5;          // F_sa_i (chosen: the paper does not give it)
  SensorKind kind = SensorKind::PushButton;
  int bits = 1;                       // m for ForceSensor (levels 0 .. 2^m - 1)
  double quantum_N = 0.5;             // Δ_i, quantisation step of a ForceSensor
  double hysteresis_N = 0.0;          // release when f < activation_N - hysteresis_N
  double debounce_s = 0.0;            // a state change must persist this long

  bool operator==(const SensorParams&) const = default;
};

// The sensor ring of paper §4: n buttons on a floating ring around the propellers.
struct RingParams {
  std::vector<SensorParams> sensors;  // at most kMaxSensors
  double radius_m = 0.34;             // L: ring radius at the buttons' plane
  double tube_radius_m = 0.01;        // ring cross-section radius (collision shape)
  double mass_kg = 0.0;               // ring mass is part of the vehicle mass
  double readout_rate_Hz = 1000.0;    // how often the button states are sampled

  bool operator==(const RingParams&) const = default;
};

// Paper §4 ring: 8 push buttons, p_si = R_z(π(i-1)/4)·L·e1, N_i = -R_z(π(i-1)/4)·e1.
RingParams paper_ring(double radius_m = 0.34, double activation_N = 0.5);

enum class RotorLayout : uint8_t { X, Plus };

struct RotorParams {
  Vec3 position_B_m = Vec3::Zero();
  int spin = 1;  // +1: rotor turns counter-clockwise seen from above (reaction torque -z)

  bool operator==(const RotorParams&) const = default;
};

struct ObserverParams {
  Vec6 K_I = Vec6::Constant(5.0);  // residual gains, 1/s (paper Remark 1: h = 5)
  bool use_measured_wrench = false;  // subtract the wrench the rotors really produced
                                     // (Measurement::applied) instead of the commanded one

  bool operator==(const ObserverParams&) const = default;
};

enum class SplitSolver : uint8_t { Fast, Cgal };
enum class SplitFormulation : uint8_t { Reduced, Paper };

struct SplitterParams {
  double w = 50.0;  // weight of the disturbance in the objective (paper eq. 29)
  SplitSolver solver = SplitSolver::Fast;
  SplitFormulation formulation = SplitFormulation::Reduced;  // Paper only with Cgal
  double max_abs_residual = 1e4;  // |r| above this (N or N·m) is treated as degenerate

  bool operator==(const SplitterParams&) const = default;
};

// Axis-aligned box in W (a geofence).
struct Box3 {
  Vec3 min_W_m = Vec3(-5.0, -5.0, 0.0);
  Vec3 max_W_m = Vec3(5.0, 5.0, 4.0);

  bool operator==(const Box3&) const = default;
};

struct AdmittanceParams {
  Vec3 mu_kg = Vec3::Constant(1.0);        // virtual mass μ (chosen: the paper omits it)
  Vec3 delta_Nspm = Vec3::Constant(1.0);   // damping Δ = δ·I3 (paper eq. 40, δ = 1)
  Vec3 sigma_Npm = Vec3::Constant(0.0);    // stiffness Σ = σ·I3 (σ = 0 in §9.1)
  double t_f_s = 0.35;                     // second-order low-pass time constant (§6.1)
  double max_speed_mps = 1.0;              // |ṗ_a| limit
  double max_accel_mps2 = 2.0;             // |p̈_a| limit
  double max_offset_m = 3.0;               // |p_a - p_d| limit
  Box3 geofence;                           // p_a always stays inside

  bool operator==(const AdmittanceParams&) const = default;
};

struct TrackerParams {
  Vec3 K_p = Vec3::Constant(25.0);   // paper §9
  Vec3 K_d = Vec3::Constant(5.0);
  Vec3 K_i = Vec3::Constant(2.0);
  Vec3 K_r = Vec3::Constant(1.2);
  Vec3 K_w = Vec3::Constant(0.5);
  Vec3 K_ir = Vec3::Constant(0.2);
  double max_position_error_m = 1.0;   // e_p saturation (far setpoints must not swamp gravity)
  double max_integral_m_s = 1.0;       // |∫e_p| anti-windup bound per axis
  double max_integral_R_s = 0.5;       // |∫e_R| anti-windup bound per axis
  double max_tilt_rad = 0.6;           // desired tilt limit
  bool feedforward_force = true;       // subtract F̂_dis (eq. 41)
  bool feedforward_torque = true;      // subtract τ̂_dis (eq. 46)

  bool operator==(const TrackerParams&) const = default;
};

struct VehicleParams {
  std::string name = "mk-quadro";
  double mass_kg = 1.6;                                // chosen: MK-Quadro + ring + Odroid
  Vec3 inertia_diag_kgm2 = Vec3(0.030, 0.030, 0.055);  // chosen (eq. 8, diagonal)
  double gravity_mps2 = kGravity_mps2;

  RotorLayout layout = RotorLayout::X;
  double arm_length_m = 0.25;          // rotor distance from the CoM
  double k_f_N_per_radps2 = 1.5e-5;    // thrust = k_f ω²  (10" propeller, chosen)
  double k_m_Nm_per_radps2 = 2.4e-7;   // drag torque = k_m ω²
  double motor_tau_s = 0.03;           // first-order motor lag
  double omega_min_radps = 100.0;
  double omega_max_radps = 900.0;
  std::array<RotorParams, kNumRotors> rotors{};  // derived from layout + arm_length

  RingParams ring = paper_ring();
  ObserverParams observer;
  SplitterParams splitter;
  AdmittanceParams admittance;
  TrackerParams tracker;
  double control_rate_Hz = 500.0;      // stack update rate (paper: ~8 ms estimator step)

  // field by field, here and in the parts above (a NaN makes two params unequal)
  bool operator==(const VehicleParams&) const = default;
};

// Paper defaults with rotors laid out (the reference vehicle of this project).
VehicleParams default_vehicle_params();

// Rotor positions and spins for a layout; rotor i at angle (X: 45°+90°i, Plus: 90°i).
std::array<RotorParams, kNumRotors> rotor_layout(RotorLayout layout, double arm_length_m);

}  // namespace phui

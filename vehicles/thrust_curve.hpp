#pragma once
// ThrustCurve: normalised autopilot outputs <=> physical thrust, for the hardware link.
// (VehicleParams, ThrustCurveParams) => ρ ↔ normalised collective thrust, motor output ↔ ω
//
// Model (one per vehicle, calibrated as docs/hardware.md describes): a rotor driven with
// normalised motor output u ∈ [0, 1] gives thrust  f(u) = f_max · u^k,  so with all four
// rotors at u the collective thrust is  ρ = ρ_max · u^k,  ρ_max = 4 f_max, and
//     thrust_norm(ρ) = clamp((ρ / ρ_max)^(1/k), 0, 1)        (SET_ATTITUDE_TARGET.thrust)
//     ω(u) = ω_top · u^(k/2),  ω_top = sqrt(f_max / k_f)      (so that k_f ω² = f_max u^k)
// k = 2: thrust ∝ u² (PX4 THR_MDL_FAC = 0, ESC speed ∝ output: ω ∝ u);
// k = 1: PX4 already linearises thrust (THR_MDL_FAC = 1).
// ρ_max defaults to 4 k_f ω_max² from VehicleParams; calibrate it from the hover output
// u_h (PX4 MPC_THR_HOVER, or a log): ρ_max = m g / u_h^k.
// SERVO_OUTPUT_RAW pulses map linearly: u = (pwm − pwm_min) / (pwm_max − pwm_min).
// Outputs are numbered as the autopilot numbers its motors; output_to_rotor maps them to
// VehicleParams::rotors (default: PX4 quad X, outputs 1..4 = front-right, back-left,
// front-left, back-right → rotors 3, 1, 0, 2 of rotor_layout(X)).
// Pure functions, no allocation.
#include <array>
#include <string>

#include "vehicles/vehicle_params.hpp"

namespace phui {

struct ThrustCurveParams {
  double exponent = 2.0;        // k (> 0)
  double rho_max_N = 0.0;       // collective thrust at full output; 0: 4 k_f ω_max²
  double pwm_min_us = 1000.0;   // SERVO_OUTPUT_RAW: pulse at u = 0
  double pwm_max_us = 2000.0;   // pulse at u = 1
  std::array<int, kNumRotors> output_to_rotor{3, 1, 0, 2};  // output j (0-based) drives rotor
};

// "" or what is wrong ("thrust_curve.exponent: must be > 0 (got 0)").
std::string validate_thrust_curve(const ThrustCurveParams& p);

class ThrustCurve {
 public:
  ThrustCurve() = default;
  ThrustCurve(const VehicleParams& vehicle, const ThrustCurveParams& params);

  double rho_max_N() const { return rho_max_N_; }
  double omega_top_radps() const { return omega_top_; }
  const ThrustCurveParams& params() const { return p_; }

  // collective: ρ (N) <-> normalised thrust (non-finite input → 0)
  double thrust_norm_from_rho(double rho_N) const;
  double rho_from_thrust_norm(double thrust_norm) const;
  // one rotor: normalised output <-> rotor speed
  double omega_from_output(double u) const;
  double output_from_omega(double omega_radps) const;
  double output_from_pwm(double pwm_us) const;
  double pwm_from_output(double u) const;

  // autopilot outputs (its numbering) <-> rotor speeds (VehicleParams::rotors numbering)
  std::array<double, kNumRotors> rotor_speeds_from_outputs(const std::array<double, kNumRotors>& u) const;
  std::array<double, kNumRotors> outputs_from_rotor_speeds(const std::array<double, kNumRotors>& omega) const;

 private:
  ThrustCurveParams p_;
  double rho_max_N_ = 0.0;
  double omega_top_ = 0.0;
  double k_f_ = 0.0;
};

}  // namespace phui

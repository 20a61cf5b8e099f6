// ThrustCurve: normalised autopilot outputs <=> thrust and rotor speed (vehicles/thrust_curve.hpp).
#include <gtest/gtest.h>

#include <cmath>

#include "vehicles/mixer.hpp"
#include "vehicles/thrust_curve.hpp"

using namespace phui;

TEST(ThrustCurve, CollectiveThrustRoundTripsAndClamps) {
  const VehicleParams v = default_vehicle_params();
  for (const double k : {1.0, 2.0, 1.5}) {
    ThrustCurveParams p;
    p.exponent = k;
    const ThrustCurve c(v, p);
    EXPECT_DOUBLE_EQ(c.rho_max_N(), 4.0 * v.k_f_N_per_radps2 * v.omega_max_radps * v.omega_max_radps);
    for (const double rho : {0.5, 5.0, 15.7, 40.0})
      EXPECT_NEAR(c.rho_from_thrust_norm(c.thrust_norm_from_rho(rho)), rho, 1e-9 * rho);
    EXPECT_EQ(c.thrust_norm_from_rho(-1.0), 0.0);
    EXPECT_EQ(c.thrust_norm_from_rho(1e6), 1.0);
    EXPECT_EQ(c.thrust_norm_from_rho(std::nan("")), 0.0);
  }
}

TEST(ThrustCurve, HoverCalibrationFromTheHoverOutput) {
  // a vehicle that hovers at u_h = 0.45 with k = 2: ρ_max = m g / u_h²
  VehicleParams v = default_vehicle_params();
  ThrustCurveParams p;
  p.exponent = 2.0;
  p.rho_max_N = v.mass_kg * v.gravity_mps2 / (0.45 * 0.45);
  const ThrustCurve c(v, p);
  EXPECT_NEAR(c.thrust_norm_from_rho(v.mass_kg * v.gravity_mps2), 0.45, 1e-12);
  // per rotor: four rotors at u_h give m g through k_f ω²
  const double w = c.omega_from_output(0.45);
  EXPECT_NEAR(4.0 * v.k_f_N_per_radps2 * w * w, v.mass_kg * v.gravity_mps2, 1e-9);
}

TEST(ThrustCurve, OutputsMapToRotorsInAutopilotOrder) {
  const VehicleParams v = default_vehicle_params();
  const ThrustCurve c(v, ThrustCurveParams{});
  // PX4 quad X output 1 = front-right: our rotor 3 sits at -45° (x > 0, y < 0)
  EXPECT_GT(v.rotors[3].position_B_m.x(), 0.0);
  EXPECT_LT(v.rotors[3].position_B_m.y(), 0.0);
  const std::array<double, 4> u{0.9, 0.1, 0.2, 0.3};
  const auto w = c.rotor_speeds_from_outputs(u);
  EXPECT_NEAR(w[3], c.omega_from_output(0.9), 1e-12);
  EXPECT_NEAR(w[1], c.omega_from_output(0.1), 1e-12);
  EXPECT_NEAR(w[0], c.omega_from_output(0.2), 1e-12);
  EXPECT_NEAR(w[2], c.omega_from_output(0.3), 1e-12);
  const auto back = c.outputs_from_rotor_speeds(w);
  for (int j = 0; j < 4; ++j) EXPECT_NEAR(back[j], u[j], 1e-12);
  EXPECT_NEAR(c.output_from_pwm(1500.0), 0.5, 1e-12);
  EXPECT_NEAR(c.pwm_from_output(0.25), 1250.0, 1e-12);
}

TEST(ThrustCurve, ValidationNamesTheKey) {
  ThrustCurveParams p;
  p.exponent = 0.0;
  EXPECT_NE(validate_thrust_curve(p).find("exponent"), std::string::npos);
  p = {};
  p.output_to_rotor = {0, 1, 2, 2};
  EXPECT_NE(validate_thrust_curve(p).find("output_to_rotor[3]"), std::string::npos);
  p = {};
  p.pwm_max_us = 900.0;
  EXPECT_NE(validate_thrust_curve(p).find("pwm_max_us"), std::string::npos);
  EXPECT_EQ(validate_thrust_curve(ThrustCurveParams{}), "");
}

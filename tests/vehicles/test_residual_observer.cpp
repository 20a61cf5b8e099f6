// ResidualObserver (paper §5.1, PAPER-NOTES §1) against an ideal rigid body (RK4).
// The observer is a first-order low-pass K_I/(s + K_I) of the true external wrench
// (eq. 22). Its discretisation is exact for a wrench held over a step, so for a step
// wrench on a non-rotating body the only error left is floating point (≪ 1e-6 N); for
// a rotating body the trapezoidal rule for ρ R e3 and ω×Iω adds O((ω dt)²/12).
#include <gtest/gtest.h>

#include <cmath>

#include "tests/vehicles/rigid_body_sim.hpp"
#include "vehicles/residual_observer.hpp"

namespace phui {
namespace {

using test::RigidBodySim;

ObserverInput input_from(const RigidBodySim& sim) {
  ObserverInput in;
  in.v_W_mps = sim.v_W;
  in.R_WB = sim.R_WB;
  in.omega_B_radps = sim.omega_B;
  sim.applied_wrench(in.thrust_N, in.torque_B_Nm);  // Drive::Wrench: the held (ρ, τ)
  return in;
}

RigidBodySim hovering_body(const VehicleParams& p) {
  RigidBodySim sim(p, /*motor_lag=*/false);
  sim.drive = RigidBodySim::Drive::Wrench;
  sim.thrust_N = p.mass_kg * p.gravity_mps2;
  sim.p_W = Vec3(0, 0, 1);
  return sim;
}

class ResidualObserverStep : public ::testing::TestWithParam<double> {};

// A force in H switched on at t_s: F̂(t_s + t) = F (1 − e^{−K_I t}) at every sample,
// 63.2 % at 1/K_I and > 99 % at 5/K_I, for the paper's 8 ms step as for 2 ms.
TEST_P(ResidualObserverStep, ForceStepInHasFirstOrderResponse) {
  const double dt = GetParam();
  const VehicleParams p = default_vehicle_params();
  const double K = p.observer.K_I[0];
  RigidBodySim sim = hovering_body(p);
  ResidualObserver obs;
  obs.reset(p, input_from(sim));

  const Vec3 F_H(1.5, -2.0, 0.8);
  const int n_on = static_cast<int>(std::lround(0.1 / dt));  // step at a sample instant
  const int n_tau = static_cast<int>(std::lround(1.0 / K / dt));
  const int n_total = n_on + static_cast<int>(std::lround(5.0 / K / dt));
  double max_err = 0.0;
  for (int k = 1; k <= n_total; ++k) {
    sim.F_ext_H = (k > n_on) ? F_H : Vec3::Zero();  // acts over the step ending at sample k
    sim.step(dt);
    ASSERT_TRUE(obs.step(p, input_from(sim), dt));
    const double t_on = (k - n_on) * dt;
    const Vec3 expected = (k > n_on) ? Vec3(F_H * (1.0 - std::exp(-K * t_on))) : Vec3::Zero();
    const Vec6 r = obs.estimate();
    max_err = std::max(max_err, (r.head<3>() - expected).norm());
    EXPECT_LT(r.tail<3>().norm(), 1e-9) << "no torque acts";
    if (k == n_on + n_tau) {
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(r[a] / F_H[a], 1.0 - std::exp(-1.0), 1e-6) << "axis " << a;
    }
    if (k == n_total) {
      for (int a = 0; a < 3; ++a) EXPECT_GT(r[a] / F_H[a], 0.99) << "axis " << a;
    }
  }
  // exact discretisation: only rounding remains (the body has reached ~1 m/s)
  EXPECT_LT(max_err, 1e-6 * F_H.norm());
}

INSTANTIATE_TEST_SUITE_P(ControlRates, ResidualObserverStep, ::testing::Values(0.002, 0.008));

// Torques about all axes on a body spinning at 3 rad/s about z (ω×Iω ≠ 0 as soon as the
// torque tips the spin axis): the torque estimate in B follows 1 − e^{−K_I t}. Tolerance:
// the trapezoidal rule on ω×Iω and ρR e3 errs by O((|ω| dt)²/12) ≈ 3e-6 relative per
// step; 1e-3 of the step keeps a wide margin and is far below the 63 %/99 % marks.
TEST(ResidualObserver, TorqueStepOnSpinningBody) {
  const double dt = 0.002;
  const VehicleParams p = default_vehicle_params();
  const double K = p.observer.K_I[3];
  RigidBodySim sim = hovering_body(p);
  sim.omega_B = Vec3(0.0, 0.0, 3.0);
  ResidualObserver obs;
  obs.reset(p, input_from(sim));

  const Vec3 tau_ext(0.02, -0.015, 0.01);
  sim.tau_ext_B = tau_ext;
  double max_err = 0.0;
  double max_gyro = 0.0;
  const int n = static_cast<int>(std::lround(5.0 / K / dt));
  for (int k = 1; k <= n; ++k) {
    sim.step(dt);
    ASSERT_TRUE(obs.step(p, input_from(sim), dt));
    const Vec3 expected = tau_ext * (1.0 - std::exp(-K * k * dt));
    const Vec6 r = obs.estimate();
    max_err = std::max(max_err, (r.tail<3>() - expected).norm());
    EXPECT_LT(r.head<3>().norm(), 1e-3) << "no external force acts (t = " << k * dt << ")";
    max_gyro = std::max(max_gyro, sim.omega_B.cross(p.inertia_diag_kgm2.cwiseProduct(sim.omega_B)).norm());
  }
  // the gyroscopic term was really exercised (comparable to the torque itself)
  EXPECT_GT(max_gyro, 0.2 * tau_ext.norm());
  EXPECT_LT(max_err, 1e-3 * tau_ext.norm());
  const Vec6 r = obs.estimate();
  for (int a = 0; a < 3; ++a) EXPECT_GT(r[3 + a] / tau_ext[a], 0.99);
}

// The world-frame form (PAPER-NOTES §1): a vehicle yawing at 1 rad/s while it moves,
// with a constant force in W, has an unbiased estimate in H (R_z(ψ)ᵀ F_W). The paper's
// H-frame form, integrating m ṗ_H with ρR_B^H e3 − mg e3, drops −m ψ̇ e3 × ṗ_H and is
// biased by about m ψ̇ |ṗ_H| (here > 1.6 N): computed alongside to show it.
TEST(ResidualObserver, YawingVehicleHasUnbiasedForceInH) {
  const double dt = 0.002;
  const VehicleParams p = default_vehicle_params();
  const double K = p.observer.K_I[0];
  const double m = p.mass_kg;
  RigidBodySim sim = hovering_body(p);
  sim.omega_B = Vec3(0.0, 0.0, 1.0);  // yaw rate 1 rad/s, principal axis: stays constant
  sim.v_W = Vec3(1.0, 0.5, 0.0);
  const Vec3 F_W(2.0, -1.0, 0.0);
  sim.F_ext_W = F_W;

  ResidualObserver obs;
  obs.reset(p, input_from(sim));
  // naive H-frame residual with the same exact first-order discretisation
  Vec3 r_naive = Vec3::Zero();
  Vec3 Q_H_prev = m * R_WH_of(sim.R_WB).transpose() * sim.v_W;
  Vec3 z_H_prev = R_HB_of(sim.R_WB).col(2);

  double max_err_W_form = 0.0, min_err_naive = 1e9;
  for (int k = 1; k <= 2000; ++k) {  // 4 s
    sim.step(dt);
    ASSERT_TRUE(obs.step(p, input_from(sim), dt));
    const Mat3 R_WH = R_WH_of(sim.R_WB);
    const Vec3 Q_H = m * R_WH.transpose() * sim.v_W;
    const Vec3 z_H = R_HB_of(sim.R_WB).col(2);
    const Vec3 U = dt * (sim.thrust_N * 0.5 * (z_H_prev + z_H) - m * p.gravity_mps2 * Vec3::UnitZ());
    const double beta = std::exp(-K * dt);
    r_naive = beta * r_naive + (1.0 - beta) * (Q_H - Q_H_prev - U) / dt;
    Q_H_prev = Q_H;
    z_H_prev = z_H;
    if (k * dt >= 2.0) {  // e^{−K t} < 5e-5: the start-up transient is gone
      const Vec3 F_H_true = R_WH.transpose() * F_W;
      max_err_W_form = std::max(max_err_W_form, (obs.estimate().head<3>() - F_H_true).norm());
      const double bias_expected = m * 1.0 * (R_WH.transpose() * sim.v_W).head<2>().norm();
      const double err_naive = (r_naive - F_H_true).norm();
      min_err_naive = std::min(min_err_naive, err_naive);
      // the naive form is off by roughly m ψ̇ |ṗ_H| (filter lag: within 25 %)
      EXPECT_NEAR(err_naive, bias_expected, 0.25 * bias_expected) << "t = " << k * dt;
    }
  }
  // remaining start-up transient e^{-10}|F| ≈ 1e-4 N, trapezoid error ≪ that
  EXPECT_LT(max_err_W_form, 2e-4);
  EXPECT_GT(min_err_naive, 1.6);
}

// Eq. 20 with Q(0) subtracted: a body that is already moving and spinning (and carrying
// its thrust around) gives no transient; an observer that assumed Q(0) = 0 would start
// with an impulse of m·v0 / (1/K_I) ≈ K_I m v0.
TEST(ResidualObserver, ResetSubtractsInitialMomentum) {
  const double dt = 0.002;
  const VehicleParams p = default_vehicle_params();
  RigidBodySim sim = hovering_body(p);
  sim.v_W = Vec3(1.0, -2.0, 0.5);
  sim.omega_B = Vec3(0.3, -0.2, 1.0);

  ResidualObserver obs;
  obs.reset(p, input_from(sim));
  ResidualObserver obs_zero_q0;  // the same, but as if Q(0) were 0
  ObserverInput at_rest = input_from(sim);
  at_rest.v_W_mps.setZero();
  at_rest.omega_B_radps.setZero();
  obs_zero_q0.reset(p, at_rest);

  double max_F = 0.0, max_tau = 0.0;
  for (int k = 1; k <= 500; ++k) {
    sim.step(dt);
    obs.step(p, input_from(sim), dt);
    obs_zero_q0.step(p, input_from(sim), dt);
    max_F = std::max(max_F, obs.estimate().head<3>().norm());
    max_tau = std::max(max_tau, obs.estimate().tail<3>().norm());
    if (k == 1) {
      EXPECT_GT(obs_zero_q0.estimate().head<3>().norm(), 1.0);
    }
  }
  // trapezoid error of ρ R e3 on a body tumbling at ~1 rad/s: ρ (|ω| dt)²/12 ≈ 5e-6 N
  EXPECT_LT(max_F, 1e-4);
  EXPECT_LT(max_tau, 1e-5);
}

// Bad input never corrupts the state.
TEST(ResidualObserver, RejectsNonFiniteInputAndBadStep) {
  const VehicleParams p = default_vehicle_params();
  RigidBodySim sim = hovering_body(p);
  ResidualObserver obs;
  ObserverInput in = input_from(sim);
  EXPECT_FALSE(obs.step(p, in, 0.002)) << "not initialised";
  obs.reset(p, in);
  sim.F_ext_W = Vec3(1, 0, 0);
  for (int k = 0; k < 50; ++k) {
    sim.step(0.002);
    obs.step(p, input_from(sim), 0.002);
  }
  const Vec6 before = obs.estimate();
  ObserverInput bad = input_from(sim);
  bad.v_W_mps.x() = std::nan("");
  EXPECT_FALSE(obs.step(p, bad, 0.002));
  EXPECT_FALSE(obs.step(p, input_from(sim), 0.0));
  EXPECT_FALSE(obs.step(p, input_from(sim), -1.0));
  EXPECT_EQ(obs.estimate(), before);
  EXPECT_TRUE(obs.estimate().allFinite());
}

}  // namespace
}  // namespace phui

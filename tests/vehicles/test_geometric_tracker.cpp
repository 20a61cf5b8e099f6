// GeometricTracker (paper §6.2, eq. 41-46) in closed loop on the ideal rigid body,
// through the mixer and a first-order motor lag (τ_m = 30 ms), at the 500 Hz control
// rate, with the default vehicle (1.6 kg, I = diag(0.03, 0.03, 0.055)) and the paper's
// §9 gains. Bounds are set from the measured behaviour of this loop with a margin of
// about 2 (the numbers are printed as [metric] lines); the physical reasoning for each is
// next to it.
#include <gtest/gtest.h>

#include <cmath>

#include "tests/vehicles/rigid_body_sim.hpp"
#include "vehicles/geometric_tracker.hpp"
#include "vehicles/mixer.hpp"
#include "vehicles/residual_observer.hpp"
#include "vehicles/stack.hpp"
#include "vehicles/trajectory_generator.hpp"

namespace phui {
namespace {

using test::RigidBodySim;

constexpr double kDt = 0.002;

double tilt_of(const Mat3& R) { return std::acos(std::clamp(R(2, 2), -1.0, 1.0)); }

struct Reference {
  Vec3 p = Vec3::Zero(), v = Vec3::Zero(), a = Vec3::Zero();
  double yaw = 0.0;
};

// One closed loop: measurement → tracker → mixer → motors → rigid body.
struct Loop {
  VehicleParams p = default_vehicle_params();
  RigidBodySim sim{p, /*motor_lag=*/true};
  GeometricTracker tracker;
  MixerModel mixer = make_mixer_model(p);
  TrackerOutput last;
  double max_tilt = 0.0;

  explicit Loop(const VehicleParams& params = default_vehicle_params())
      : p(params), sim(params, true), mixer(make_mixer_model(params)) {
    sim.set_hover_rotors();
  }

  void step(const Reference& ref, const Vec3& F_dis_W = Vec3::Zero(), const Vec3& tau_dis_B = Vec3::Zero()) {
    TrackerInput in;
    in.p_W_m = sim.p_W;
    in.v_W_mps = sim.v_W;
    in.R_WB = sim.R_WB;
    in.omega_B_radps = sim.omega_B;
    in.p_a_W_m = ref.p;
    in.v_a_W_mps = ref.v;
    in.a_a_W_mps2 = ref.a;
    in.yaw_d_rad = ref.yaw;
    in.F_dis_W_N = F_dis_W;
    in.tau_dis_B_Nm = tau_dis_B;
    last = tracker.step(p, in, kDt);
    const MixerOutput mo = mix(mixer, last.thrust_N, last.torque_B_Nm);
    sim.rotor_cmd = mo.rotor_speed_radps;
    sim.step(kDt);
    max_tilt = std::max(max_tilt, tilt_of(sim.R_WB));
  }
};

// Eq. 41 with the corrected sign (PAPER-NOTES §6): at rest on the reference the desired
// force is +m g e3 (the printed "− m g e3" would ask for −15.7 N), the disturbance is
// subtracted, and ρ is its projection on the body z axis.
TEST(GeometricTracker, DesiredForceHasCorrectedGravitySignAndFeedforward) {
  const VehicleParams p = default_vehicle_params();
  GeometricTracker tr;
  TrackerInput in;
  in.p_W_m = in.p_a_W_m = Vec3(1, 2, 3);
  TrackerOutput o = tr.step(p, in, kDt);
  const double mg = p.mass_kg * p.gravity_mps2;
  EXPECT_NEAR((o.f_d_W_N - Vec3(0, 0, mg)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(o.thrust_N, mg, 1e-12);
  EXPECT_NEAR(o.torque_B_Nm.norm(), 0.0, 1e-12);
  EXPECT_NEAR((o.R_WB_desired - Mat3::Identity()).norm(), 0.0, 1e-12);
  // a 1 N disturbance along +x is cancelled by leaning into it: f_d,x = −1 N
  in.F_dis_W_N = Vec3(1.0, 0.0, 0.0);
  in.tau_dis_B_Nm = Vec3(0.0, 0.0, 0.02);
  tr.reset();
  o = tr.step(p, in, kDt);
  EXPECT_NEAR((o.f_d_W_N - Vec3(-1.0, 0, mg)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(o.torque_B_Nm.z(), -0.02, 1e-12) << "−τ̂_dis feedforward (eq. 46)";
  EXPECT_LT(o.R_WB_desired(0, 2), 0.0) << "z_Bd leans towards −x";
  // thrust is the projection on the current body axis: a body rolled by 0.3 rad gives
  // ρ = f_d · R e3
  in.F_dis_W_N.setZero();
  in.R_WB = Rx(0.3);
  tr.reset();
  o = tr.step(p, in, kDt);
  EXPECT_NEAR(o.thrust_N, mg * std::cos(0.3), 1e-12);
  // switched off: no feedforward
  VehicleParams q = p;
  q.tracker.feedforward_force = q.tracker.feedforward_torque = false;
  in.R_WB.setIdentity();
  in.F_dis_W_N = Vec3(1, 1, 1);
  in.tau_dis_B_Nm = Vec3(1, 1, 1);
  tr.reset();
  o = tr.step(q, in, kDt);
  EXPECT_NEAR((o.f_d_W_N - Vec3(0, 0, mg)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(o.torque_B_Nm.norm(), 0.0, 1e-12);
}

// A desired force far outside the tilt cone: R_d is tilted by exactly max_tilt towards
// it, the vertical force is kept, and the flag is raised. Downward demands too.
TEST(GeometricTracker, TiltLimitKeepsVerticalForce) {
  const VehicleParams p = default_vehicle_params();
  GeometricTracker tr;
  TrackerInput in;
  in.p_a_W_m = Vec3(0, 0, 1);
  in.p_W_m = Vec3(0, 0, 1);
  in.a_a_W_mps2 = Vec3(-30.0, 40.0, 0.0);  // 50 m/s² sideways
  TrackerOutput o = tr.step(p, in, kDt);
  EXPECT_TRUE(o.tilt_limited);
  const double tilt = std::acos(o.R_WB_desired(2, 2));
  EXPECT_NEAR(tilt, p.tracker.max_tilt_rad, 1e-12);
  EXPECT_NEAR(o.f_d_W_N.z(), p.mass_kg * p.gravity_mps2, 1e-9);
  const Vec3 z_d = o.R_WB_desired.col(2);
  EXPECT_NEAR(std::atan2(z_d.y(), z_d.x()), std::atan2(40.0, -30.0), 1e-12);
  EXPECT_NEAR((o.R_WB_desired.transpose() * o.R_WB_desired - Mat3::Identity()).norm(), 0.0, 1e-12);
  in.a_a_W_mps2 = Vec3(0, 0, -30.0);  // "fall faster than g"
  tr.reset();
  o = tr.step(p, in, kDt);
  EXPECT_TRUE(o.tilt_limited);
  EXPECT_GE(o.thrust_N, 0.0);
  EXPECT_LT(o.thrust_N, 0.01 * p.mass_kg * p.gravity_mps2);
  EXPECT_TRUE(o.torque_B_Nm.allFinite() && o.R_WB_desired.allFinite());
}

// Anti-windup: a persistent small error makes ∫e_p and ∫e_R saturate at their bounds
// (and say so); a large one (outside the integration bands) does not integrate at all.
TEST(GeometricTracker, IntegratorsClampAndStayOutsideBands) {
  const VehicleParams p = default_vehicle_params();
  GeometricTracker tr;
  TrackerInput in;
  in.p_a_W_m = Vec3(0, 0, 1);
  in.p_W_m = Vec3(0.1, -0.05, 1.0);  // inside the band: integrates
  TrackerOutput o = tr.step(p, in, kDt);
  for (int k = 0; k < 20000; ++k) {  // 40 s of the same error, attitude on its target
    in.R_WB = o.R_WB_desired;
    o = tr.step(p, in, kDt);
  }
  EXPECT_TRUE(o.integrator_clamped);
  EXPECT_NEAR(o.int_e_p_W_ms.x(), p.tracker.max_integral_m_s, 1e-12);
  EXPECT_NEAR(o.int_e_p_W_ms.y(), -p.tracker.max_integral_m_s, 1e-12);
  tr.reset();
  in.p_W_m = in.p_a_W_m;
  in.R_WB = Rx(0.05);  // small attitude error: integrates
  for (int k = 0; k < 20000; ++k) o = tr.step(p, in, kDt);
  EXPECT_TRUE(o.integrator_clamped);
  EXPECT_NEAR(o.int_e_R_s.x(), p.tracker.max_integral_R_s, 1e-12);
  tr.reset();
  in.p_W_m = Vec3(0.5, 0.0, 1.0);  // outside both bands
  in.R_WB = Rx(0.3);
  for (int k = 0; k < 1000; ++k) o = tr.step(p, in, kDt);
  EXPECT_EQ(o.int_e_p_W_ms, Vec3::Zero());
  EXPECT_EQ(o.int_e_R_s, Vec3::Zero());
  EXPECT_FALSE(o.integrator_clamped);
  // e_p is saturated: a 10 m error asks for no more than K_p·max_position_error
  VehicleParams wide = p;
  wide.tracker.max_tilt_rad = 1.3;  // keep the tilt limit out of it
  tr.reset();
  in.R_WB.setIdentity();
  in.p_W_m = Vec3(10.0, 0.0, 1.0);
  o = tr.step(wide, in, kDt);
  EXPECT_NEAR(o.e_p_W_m.x(), 10.0, 1e-12);
  EXPECT_FALSE(o.tilt_limited);
  EXPECT_NEAR(o.f_d_W_N.x(), -p.tracker.K_p.x() * p.tracker.max_position_error_m, 1e-9);
}

// 1 m away from a hover setpoint (far enough for the position-error saturation and the
// tilt limit to act): back within 1 cm after 4 s (the fast modes decay at ~1.6/s; the
// integrators, which would bleed off at 0.08/s, do not wind up thanks to the bands), and
// the body never tilts beyond max_tilt (plus 0.05 rad of attitude overshoot).
TEST(GeometricTracker, RecoversFromOneMetreOffset) {
  Loop loop;
  const Reference ref{Vec3(0, 0, 1.5)};
  loop.sim.p_W = ref.p + Vec3(0.6, -0.48, 0.64);  // |offset| = 1 m
  bool tilt_limited = false;
  double err_after_4s = 0.0;
  for (int k = 0; k < 5000; ++k) {  // 10 s
    loop.step(ref);
    tilt_limited = tilt_limited || loop.last.tilt_limited;
    if (k * kDt >= 4.0) err_after_4s = std::max(err_after_4s, (loop.sim.p_W - ref.p).norm());
  }
  std::printf("[metric] 1 m offset: max |e_p| after 4 s %.4g m, max tilt %.3f rad\n", err_after_4s,
              loop.max_tilt);
  EXPECT_TRUE(tilt_limited);
  EXPECT_LT(err_after_4s, 0.01);
  EXPECT_LT(loop.max_tilt, loop.p.tracker.max_tilt_rad + 0.05);
  EXPECT_LT((loop.sim.p_W - ref.p).norm(), 0.002);
}

// 30° roll at a hover setpoint: the body levels, never tilts further than it started,
// is within 2° of level after 3 s, and the sideways drift it caused (g·sin 30° of
// acceleration until it levels, ~0.26 m) is gone (< 1 cm) after 4 s.
TEST(GeometricTracker, RecoversFromThirtyDegreeTilt) {
  Loop loop;
  const Reference ref{Vec3(0, 0, 1.5)};
  loop.sim.p_W = ref.p;
  loop.sim.R_WB = R_from_rpy(30.0 * kPi / 180.0, 0.0, 0.0);
  double tilt_after_3s = 0.0, err_after_4s = 0.0, max_err = 0.0;
  for (int k = 0; k < 5000; ++k) {
    loop.step(ref);
    if (k * kDt >= 3.0) tilt_after_3s = std::max(tilt_after_3s, tilt_of(loop.sim.R_WB));
    if (k * kDt >= 4.0) err_after_4s = std::max(err_after_4s, (loop.sim.p_W - ref.p).norm());
    max_err = std::max(max_err, (loop.sim.p_W - ref.p).norm());
  }
  std::printf("[metric] 30 deg tilt: max tilt after 3 s %.4g rad, max |e_p| after 4 s %.4g m, "
              "max drift %.3f m\n", tilt_after_3s, err_after_4s, max_err);
  EXPECT_LT(loop.max_tilt, 30.0 * kPi / 180.0 + 1e-3) << "never tilts further than it started";
  EXPECT_LT(tilt_after_3s, 2.0 * kPi / 180.0);
  EXPECT_LT(err_after_4s, 0.01);
  EXPECT_LT((loop.sim.p_W - ref.p).norm(), 0.002);
}

// A 90° yaw change along the generator's smooth yaw profile (peak rate 0.5 rad/s):
// followed within 2° (the yaw loop, ω_n = √(K_r/I_zz) = 4.7 rad/s, lags by ~ψ̇·2ζ/ω_n
// without the ω_d feedforward: 0.2 rad; with it the lag is far smaller), and settled to
// 0.3° after 8 s.
TEST(GeometricTracker, TracksYawChange) {
  Loop loop;
  TrajectoryGenerator gen;
  gen.reset(Vec3(0, 0, 1.5), 0.0);
  loop.sim.p_W = Vec3(0, 0, 1.5);
  TrajectorySpec s;
  s.kind = TrajectoryKind::Hover;
  s.position_W_m = Vec3(0, 0, 1.5);
  s.yaw_rad = 0.5 * kPi;
  ASSERT_EQ(gen.set(s, 0.0), "");
  double max_yaw_err = 0.0;
  for (int k = 0; k < 4000; ++k) {
    const DesiredState d = gen.evaluate(k * kDt);
    loop.step(Reference{d.p_W_m, d.v_W_mps, d.a_W_mps2, d.yaw_rad});
    max_yaw_err = std::max(max_yaw_err, std::abs(std::remainder(yaw_of(loop.sim.R_WB) - d.yaw_rad, 2 * kPi)));
  }
  std::printf("[metric] yaw 90 deg: max yaw error %.4g rad\n", max_yaw_err);
  EXPECT_LT(max_yaw_err, 2.0 * kPi / 180.0);
  EXPECT_NEAR(yaw_of(loop.sim.R_WB), 0.5 * kPi, 0.3 * kPi / 180.0);
  EXPECT_LT((loop.sim.p_W - Vec3(0, 0, 1.5)).norm(), 0.002);
}

// Paper §9.2 circle (3 m diameter, 0.3 m/s). Without any feedforward the radial error
// would be the static error of the centripetal force, m v²/R / K_p = 3.8 mm. With the
// m p̈_d feedforward of eq. 41 only the lag of the attitude loop remains: the required
// force turns at Ω = v/R = 0.2 rad/s, so a lag τ ≈ 0.35 s leaves ≈ m·Ω·(v²/R)·τ/K_p
// = 0.27 mm, and ω_d removes most of that lag. Bound: 0.5 mm radial, 1 mm total.
TEST(GeometricTracker, TracksPaperCircle) {
  Loop loop;
  TrajectoryGenerator gen;
  const Vec3 c(0, 0, 1.5);
  gen.reset(c + Vec3(1.5, 0, 0), 0.0);
  loop.sim.p_W = c + Vec3(1.5, 0, 0);
  TrajectorySpec s;
  s.kind = TrajectoryKind::Circle;
  s.position_W_m = c;
  ASSERT_EQ(gen.set(s, 0.0), "");
  double max_radial = 0.0, max_err = 0.0;
  for (int k = 0; k < 20000; ++k) {  // 40 s, more than a lap (31.4 s)
    const DesiredState d = gen.evaluate(k * kDt);
    loop.step(Reference{d.p_W_m, d.v_W_mps, d.a_W_mps2, d.yaw_rad});
    if (k * kDt >= 10.0) {
      const DesiredState now = gen.evaluate((k + 1) * kDt);
      const Vec3 rel = loop.sim.p_W - c;
      max_radial = std::max(max_radial, std::abs(std::hypot(rel.x(), rel.y()) - 1.5));
      max_err = std::max(max_err, (loop.sim.p_W - now.p_W_m).norm());
    }
  }
  std::printf("[metric] circle: max radial error %.4g m, max |e_p| %.4g m\n", max_radial, max_err);
  EXPECT_LT(max_radial, 0.0005);
  EXPECT_LT(max_err, 0.001);
}

// A constant 2 N external force in x. Integrator only: the error starts at F/K_p = 8 cm
// and is removed by ∫e_p, slowly (the integral pole is near −K_i/K_p = −0.08/s).
// With feedforward of the disturbance estimated by the residual observer it is removed
// with the observer's time constant 1/K_I = 0.2 s. Compare ∫|e_p| dt over 10 s.
TEST(GeometricTracker, DisturbanceFeedforwardBeatsIntegratorAlone) {
  const Vec3 F_ext(2.0, 0.0, 0.0);
  const Reference ref{Vec3(0, 0, 1.5)};
  auto run = [&](bool feedforward, bool perfect) {
    VehicleParams p = default_vehicle_params();
    p.tracker.feedforward_force = feedforward;
    Loop loop(p);
    loop.sim.p_W = ref.p;
    ResidualObserver obs;
    auto obs_in = [&] {
      ObserverInput in;
      in.v_W_mps = loop.sim.v_W;
      in.R_WB = loop.sim.R_WB;
      in.omega_B_radps = loop.sim.omega_B;
      loop.sim.applied_wrench(in.thrust_N, in.torque_B_Nm);
      return in;
    };
    obs.reset(p, obs_in());
    double integral = 0.0;
    for (int k = 0; k < 5000; ++k) {
      loop.sim.F_ext_W = k * kDt >= 0.5 ? F_ext : Vec3::Zero();
      const Vec3 F_dis = perfect ? loop.sim.F_ext_W : obs.F_ext_W();
      loop.step(ref, F_dis);
      obs.step(p, obs_in(), kDt);
      integral += (loop.sim.p_W - ref.p).norm() * kDt;
    }
    return std::make_pair(integral, (loop.sim.p_W - ref.p).norm());
  };
  const auto [int_only, final_int_only] = run(false, false);
  const auto [ff_est, final_ff_est] = run(true, false);
  const auto [ff_true, final_ff_true] = run(true, true);
  std::printf("[metric] 2 N force: integral |e_p| dt over 10 s: integrator only %.4g, ff(observer) %.4g, "
              "ff(true) %.4g m s; final |e_p| %.3g / %.3g / %.3g m\n",
              int_only, ff_est, ff_true, final_int_only, final_ff_est, final_ff_true);
  // the integrator alone leaves F/K_p = 8 cm for seconds; the feedforward removes it within
  // ~1/K_I = 0.2 s (what remains is the attitude loop tilting into the force)
  EXPECT_LT(ff_est, 0.2 * int_only);
  EXPECT_LT(ff_true, 0.2 * int_only);
  EXPECT_GT(final_int_only, 0.01) << "after 10 s the integrator alone has not finished";
  EXPECT_LT(final_ff_est, 0.002);
}

// The whole Stack (observer → split with no button pressed: everything is disturbance
// → feedforward) rejects the same constant force.
TEST(GeometricTracker, FullStackRejectsConstantForce) {
  VehicleParams p = default_vehicle_params();
  RigidBodySim sim(p, true);
  sim.set_hover_rotors();
  sim.p_W = Vec3(0, 0, 1.5);
  Stack stack(p);
  stack.reset(sim.measurement());
  stack.set_armed(true);
  double integral = 0.0, max_late = 0.0;
  for (int k = 0; k < 5000; ++k) {
    sim.F_ext_W = k * kDt >= 0.5 ? Vec3(2.0, 0.0, 0.0) : Vec3::Zero();
    const Command& c = stack.step(sim.measurement(), kDt);
    sim.rotor_cmd = c.rotor_speed_radps;
    sim.step(kDt);
    integral += (sim.p_W - Vec3(0, 0, 1.5)).norm() * kDt;
    if (k * kDt >= 3.0) max_late = std::max(max_late, (sim.p_W - Vec3(0, 0, 1.5)).norm());
  }
  const StackTelemetry& t = stack.telemetry();
  std::printf("[metric] Stack, 2 N force: integral |e_p| dt %.4g m s, max |e_p| after 3 s %.4g m\n", integral,
              max_late);
  EXPECT_NEAR(t.F_dis_W.x(), 2.0, 0.01);
  EXPECT_NEAR(t.F_dis_W.tail<2>().norm(), 0.0, 0.01);
  EXPECT_EQ(t.split.status, SplitStatus::NoneActive);
  EXPECT_LT(max_late, 0.01);
  EXPECT_LT(integral, 0.1);  // integrator alone: ~0.5 m s (test above)
}

}  // namespace
}  // namespace phui

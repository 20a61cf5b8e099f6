// World physics: the Bullet plant against closed-form mechanics, contact forces read from
// Bullet against Newton, ring buttons against the statics model, ground truth against the
// nominal-model definition, determinism by hash.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "engine/wind.hpp"
#include "engine/world.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui {
namespace {

constexpr double kG = kGravity_mps2;

WorldDef zero_g_world() {
  WorldDef w;
  w.gravity_W_mps2 = Vec3::Zero();
  w.ground = false;
  return w;
}

// A vehicle driven directly by rotor commands, seeing the exact state, without drag.
VehicleDef manual_vehicle(const std::string& name, const Vec3& p, bool rotors_at_hover) {
  VehicleDef d;
  d.name = name;
  d.p_W_m = p;
  d.control = VehicleControl::Manual;
  d.sensors.mode = SensorMode::Truth;
  d.airframe_drag = false;
  d.plant_def.start_rotors_at_hover = rotors_at_hover;
  return d;
}

// One step, then Bullet's own velocity change against the World's acceleration from
// forces (ground truth): for a free body Bullet integrates v += dt·F/m exactly, so the two
// agree to rounding; any contact impulse read wrongly (sign, friction, point) breaks it.
struct NewtonCheck {
  double max_lin_err = 0.0;  // |Δv/dt − a|   (m/s²)
  double max_ang_err = 0.0;  // |Δω/dt − ω̇| relative to (1 + |ω̇|)
  void step(World& w, VehicleId id) {
    const VehicleSnapshot& s = w.vehicle(id);
    const Vec3 v0 = s.v_W_mps;
    const Vec3 w0_W = s.R_WB * s.omega_B_radps;
    const Mat3 R0 = s.R_WB;
    w.step();
    const double dt = w.dt_s();
    const Vec3 a_bullet = (s.v_W_mps - v0) / dt;
    max_lin_err = std::max(max_lin_err, (a_bullet - s.a_W_mps2).norm());
    const Vec3 wdot_bullet_B = R0.transpose() * (s.R_WB * s.omega_B_radps - w0_W) / dt;
    max_ang_err = std::max(max_ang_err, (wdot_bullet_B - s.omega_dot_B_radps2).norm() /
                                            (1.0 + s.omega_dot_B_radps2.norm()));
  }
};

// ---- free rigid body ----------------------------------------------------------------------

TEST(WorldPhysics, FreeFallIsSemiImplicitEulerOfHalfGTSquared) {
  WorldDef wd;
  wd.ground = false;
  World w(wd);
  VehicleDef d = manual_vehicle("faller", Vec3(0.0, 0.0, 10.0), /*rotors_at_hover=*/false);
  const auto id = w.add_vehicle(d);
  ASSERT_TRUE(id) << id.error();
  ASSERT_EQ(w.set_manual_rotor_speeds(id.value(), {0.0, 0.0, 0.0, 0.0}, false), "");
  const double dt = w.dt_s();
  NewtonCheck newton;
  const int n = 1000;
  for (int k = 0; k < n; ++k) newton.step(w, id.value());
  const VehicleSnapshot& s = w.vehicle(id.value());
  const double t = n * dt;
  // Bullet: v_k+1 = v_k − g dt, z_k+1 = z_k + dt v_k+1  =>  z_n = z_0 − g dt² n(n+1)/2
  EXPECT_NEAR(s.v_W_mps.z(), -kG * t, 1e-9);
  EXPECT_NEAR(s.p_W_m.z(), 10.0 - kG * dt * dt * n * (n + 1) / 2.0, 1e-9);
  // ... which differs from ½ g t² by exactly ½ g dt t (first-order integration error)
  const double err = std::abs(s.p_W_m.z() - (10.0 - 0.5 * kG * t * t));
  EXPECT_NEAR(err, 0.5 * kG * dt * t, 1e-9);
  EXPECT_NEAR(s.p_W_m.head<2>().norm(), 0.0, 1e-12);
  EXPECT_NEAR(s.a_W_mps2.z(), -kG, 1e-12);
  EXPECT_LT(newton.max_lin_err, 1e-9);
}

TEST(WorldPhysics, VehicleAtHoverThrustHovers) {
  World w;  // gravity, ground at z = 0 (the vehicle at 1 m does not touch it)
  const auto id = w.add_vehicle(manual_vehicle("hover", Vec3(0.3, -0.2, 1.0), true));
  ASSERT_TRUE(id) << id.error();
  const VehicleParams p = default_vehicle_params();
  const double omega_h = std::sqrt(p.mass_kg * kG / (4.0 * p.k_f_N_per_radps2));
  const VehicleSnapshot& s = w.vehicle(id.value());
  for (double wi : s.rotor_speed_radps) EXPECT_NEAR(wi, omega_h, 1e-9 * omega_h);
  NewtonCheck newton;
  for (int k = 0; k < 2000; ++k) newton.step(w, id.value());
  // The net force is zero up to rounding (ρ = 4 k_f ω_h² = m g to ~1e-16 relative) and the
  // rotor torques cancel by symmetry, so the only error is rounding: |a| ~ 1e-15 g gives
  // |Δz| ~ ½·1e-15·g·t² ≈ 2e-14 m over 2 s. 1e-9 m leaves five orders of margin and still
  // catches any real force (a 1 µN error would move it 1.25 µm).
  EXPECT_LT((s.p_W_m - Vec3(0.3, -0.2, 1.0)).norm(), 1e-9);
  EXPECT_LT(s.v_W_mps.norm(), 1e-9);
  EXPECT_LT((s.R_WB - Mat3::Identity()).norm(), 1e-9);
  EXPECT_NEAR(s.thrust_applied_N, p.mass_kg * kG, 1e-9);
  EXPECT_LT(newton.max_lin_err, 1e-9);
  EXPECT_LT(s.ext_true.as_vec6().norm(), 1e-9) << "nothing external acts";
}

TEST(WorldPhysics, MotorLagIsExactFirstOrderWithSpeedLimits) {
  World w(zero_g_world());
  const auto id = w.add_vehicle(manual_vehicle("motors", Vec3::Zero(), false));
  ASSERT_TRUE(id);
  const VehicleParams p = default_vehicle_params();
  const double alpha = std::exp(-w.dt_s() / p.motor_tau_s);
  const double wc = 600.0;
  ASSERT_EQ(w.set_manual_rotor_speeds(id.value(), {wc, wc, wc, wc}), "");
  const VehicleSnapshot& s = w.vehicle(id.value());
  for (int k = 1; k <= 200; ++k) {
    w.step();
    const double expected = wc * (1.0 - std::pow(alpha, k));  // ω_k = ω_c (1 − e^{−k dt/τ})
    ASSERT_NEAR(s.rotor_speed_radps[0], expected, 1e-9 * wc) << "step " << k;
    ASSERT_NEAR(s.thrust_applied_N, 4.0 * p.k_f_N_per_radps2 * expected * expected, 1e-9);
  }
  // commands are clamped to [ω_min, ω_max]
  ASSERT_EQ(w.set_manual_rotor_speeds(id.value(), {5000.0, 10.0, 5000.0, 10.0}), "");
  w.step_for(1.0);  // 33 time constants
  EXPECT_NEAR(s.rotor_speed_radps[0], p.omega_max_radps, 1e-6);
  EXPECT_NEAR(s.rotor_speed_radps[1], p.omega_min_radps, 1e-6);
  // motors off: spin down toward 0 through the same lag
  ASSERT_EQ(w.set_manual_rotor_speeds(id.value(), {0.0, 0.0, 0.0, 0.0}, false), "");
  w.step_for(1.0);
  EXPECT_LT(s.rotor_speed_radps[0], p.omega_max_radps * std::pow(alpha, 999));
}

TEST(WorldPhysics, DifferentialRotorSpeedsGivePureYawTorque) {
  World w(zero_g_world());
  const auto id = w.add_vehicle(manual_vehicle("yaw", Vec3::Zero(), false));
  ASSERT_TRUE(id);
  const VehicleParams p = default_vehicle_params();
  const VehicleSnapshot& s = w.vehicle(id.value());
  const double wh = 500.0;
  const double dw = 40.0;
  // rotors 0, 2 (spin +1) faster, 1, 3 (spin −1) slower: τ_x = τ_y = 0 by symmetry,
  // τ_z = −Σ s_i k_m ω_i² = −2 k_m ((ω_h+δ)² − (ω_h−δ)²) < 0
  ASSERT_EQ(w.set_manual_rotor_speeds(id.value(), {wh + dw, wh - dw, wh + dw, wh - dw}), "");
  NewtonCheck newton;
  double omega_z = 0.0;
  for (int k = 0; k < 300; ++k) {
    newton.step(w, id.value());
    const auto& om = s.rotor_speed_radps;
    double tau_z = 0.0;
    for (int i = 0; i < 4; ++i) tau_z += -p.rotors[i].spin * p.k_m_Nm_per_radps2 * om[i] * om[i];
    EXPECT_NEAR(s.torque_applied_B_Nm.z(), tau_z, 1e-12);
    EXPECT_NEAR(s.torque_applied_B_Nm.head<2>().norm(), 0.0, 1e-12);
    omega_z += tau_z / p.inertia_diag_kgm2.z() * w.dt_s();  // ω about a principal axis: no ω×Iω
  }
  EXPECT_LT(s.torque_applied_B_Nm.z(), 0.0);
  EXPECT_NEAR(s.omega_B_radps.z(), omega_z, 1e-9);
  EXPECT_NEAR(s.omega_B_radps.head<2>().norm(), 0.0, 1e-9);
  EXPECT_LT(newton.max_ang_err, 1e-9);
}

// ---- ground truth ---------------------------------------------------------------------------

TEST(WorldPhysics, MassAndInertiaMismatchAppearAsExternalWrench) {
  World w;
  VehicleDef d = manual_vehicle("heavy", Vec3(0.0, 0.0, 2.0), true);
  VehicleParams plant = d.nominal;
  plant.mass_kg = 1.8;                       // the plant is 200 g heavier than believed
  plant.inertia_diag_kgm2.z() = 0.06;        // and 9 % more inertia in yaw
  d.plant = plant;
  const auto id = w.add_vehicle(d);
  ASSERT_TRUE(id) << id.error();
  const VehicleSnapshot& s = w.vehicle(id.value());
  const double wh = s.rotor_speed_radps[0];  // the plant's hover speed
  ASSERT_EQ(w.set_manual_rotor_speeds(id.value(), {wh + 30, wh - 30, wh + 30, wh - 30}), "");
  for (int k = 0; k < 50; ++k) {
    w.step();
    // Λ_F = m_n a + m_n g e3 − ρ R e3 with a = (ρ R e3)/m_t − g e3: (m_n/m_t − 1) ρ R e3
    const Vec3 F_expected = (d.nominal.mass_kg / plant.mass_kg - 1.0) * s.thrust_applied_N * Vec3::UnitZ();
    // Λ_τ = I_n ω̇ − τ with ω̇ = τ/I_t about z (ω ∥ z: no gyroscopic term)
    const double tau_z = s.torque_applied_B_Nm.z();
    const double tau_expected = (d.nominal.inertia_diag_kgm2.z() / plant.inertia_diag_kgm2.z() - 1.0) * tau_z;
    ASSERT_NEAR((s.ext_true.F_W_N - F_expected).norm(), 0.0, 1e-9) << k;
    ASSERT_NEAR(s.ext_true.tau_B_Nm.z(), tau_expected, 1e-12) << k;
    ASSERT_NEAR((s.ext_true.as_vec6() - s.dis_true.as_vec6()).norm(), 0.0, 1e-15) << "no interaction";
  }
  // in hover the mismatch is the missing weight, (m_n − m_t) g ≈ −1.96 N
  EXPECT_NEAR(s.ext_true.F_H_N.z(), (d.nominal.mass_kg / plant.mass_kg - 1.0) * s.thrust_applied_N, 1e-9);
  EXPECT_LT(s.ext_true.F_H_N.z(), -1.9);
}

TEST(WorldPhysics, ConstantDisturbanceInHIsTheTrueDisturbance) {
  WorldDef wd;
  wd.ground = false;
  World w(wd);  // gravity as the stack believes it, rotors at hover: nothing else acts
  VehicleDef d = manual_vehicle("pushed", Vec3::Zero(), true);
  d.R_WB = Rz(0.7);  // yawed: H differs from W
  ConstantWrench cw;
  cw.F_N = Vec3(2.0, -2.0, 0.0);  // paper §7
  cw.frame = ForceFrame::H;
  cw.tau_B_Nm = Vec3(0.0, 0.0, 0.05);
  cw.start_s = 0.1;
  d.disturbances.push_back(cw);
  const auto id = w.add_vehicle(d);
  ASSERT_TRUE(id) << id.error();
  NewtonCheck newton;
  for (int k = 0; k < 100; ++k) newton.step(w, id.value());  // until t = 0.1
  const VehicleSnapshot& s = w.vehicle(id.value());
  EXPECT_LT(s.ext_true.as_vec6().norm(), 1e-9) << "not yet active";
  for (int k = 0; k < 200; ++k) newton.step(w, id.value());
  EXPECT_NEAR((s.ext_true.F_H_N - Vec3(2.0, -2.0, 0.0)).norm(), 0.0, 1e-9);
  EXPECT_NEAR((s.ext_true.tau_B_Nm - Vec3(0.0, 0.0, 0.05)).norm(), 0.0, 1e-9);
  EXPECT_NEAR((s.dis_true.as_vec6() - s.ext_true.as_vec6()).norm(), 0.0, 1e-15);
  EXPECT_LT(newton.max_lin_err, 1e-9);
  EXPECT_LT(newton.max_ang_err, 1e-6);
}

TEST(WorldPhysics, RotorDragAndGroundEffectAreRealForcesTheVehicleDoesNotKnow) {
  // rotor drag: F_i = −k_rd ω_i (I − z zᵀ) v_rel at each hub; equal rotors, v ∥ x_B:
  // F = −k_rd Σω_i v, no moment (Σ p_i = 0)
  {
    World w(zero_g_world());
    VehicleDef d = manual_vehicle("drag", Vec3::Zero(), false);
    d.v_W_mps = Vec3(1.0, 0.0, 0.0);
    d.plant_def.rotor_drag = true;
    const auto id = w.add_vehicle(d);
    ASSERT_TRUE(id) << id.error();
    const VehicleSnapshot& s = w.vehicle(id.value());
    const double wr = 500.0;
    // start at 500 rad/s: hold the command there from the first step
    ASSERT_EQ(w.set_manual_rotor_speeds(id.value(), {wr, wr, wr, wr}), "");
    w.step_for(0.3);  // motors settle (10 time constants)
    NewtonCheck newton;
    newton.step(w, id.value());
    double sum_w = 0.0;
    for (double wi : s.rotor_speed_radps) sum_w += wi;
    const Vec3 v_prev = s.v_W_mps - s.a_W_mps2 * w.dt_s();  // the velocity the drag saw
    const Vec3 F_expected = -d.plant_def.rotor_drag_Ns_per_m_radps * sum_w * Vec3(v_prev.x(), v_prev.y(), 0.0);
    EXPECT_NEAR((s.phys_true.F_W_N - F_expected).norm(), 0.0, 1e-9);
    EXPECT_LT(s.phys_true.tau_B_Nm.norm(), 1e-9);
    // matched plant: ext = phys, except the gravity the stack believes in and this world
    // lacks: m_n a + m_n g_n e3 − ρ R e3 = F_phys + m_n g_n e3
    EXPECT_NEAR((s.ext_true.F_W_N - s.phys_true.F_W_N - d.nominal.mass_kg * d.nominal.gravity_mps2 * Vec3::UnitZ()).norm(),
                0.0, 1e-9);
    EXPECT_NEAR(s.thrust_applied_N, 4.0 * d.nominal.k_f_N_per_radps2 * s.rotor_speed_radps[0] * s.rotor_speed_radps[0],
                1e-6) << "the applied wrench (Measurement::applied) excludes the drag";
    EXPECT_LT(newton.max_lin_err, 1e-9);
  }
  // ground effect: thrust gain 1/(1 − (R_p/4z)²) at hub height z (Cheeseman & Bennett)
  {
    World w;  // ground at z = 0
    const double z = 0.2;
    VehicleDef d = manual_vehicle("low", Vec3(0.0, 0.0, z), true);
    d.plant_def.ground_effect = true;
    const auto id = w.add_vehicle(d);
    ASSERT_TRUE(id) << id.error();
    w.step();
    const VehicleSnapshot& s = w.vehicle(id.value());
    const double q = d.plant_def.prop_radius_m / (4.0 * z);
    const double gain = 1.0 / (1.0 - q * q);
    EXPECT_NEAR(s.phys_true.F_W_N.z(), (gain - 1.0) * s.thrust_applied_N, 1e-9);
    EXPECT_NEAR(s.ext_true.F_H_N.z(), (gain - 1.0) * s.thrust_applied_N, 1e-9) << "a disturbance for the stack";
    EXPECT_GT(s.a_W_mps2.z(), 0.0) << "at hover thrust the surplus lifts the vehicle";
    EXPECT_EQ(s.n_contacts, 0);
  }
}

// ---- contacts on the ring ---------------------------------------------------------------------

struct PushResult {
  std::array<double, kMaxSensors> f_mean{};  // mean pressing force per button in the window
  Vec3 F_ring_mean_W = Vec3::Zero();         // mean avatar force on the vehicle
  std::array<bool, kMaxSensors> ever_active{};
  double max_other_over_f = 0.0;             // largest unexpected button force / main one
  NewtonCheck newton;
  int samples = 0;
  bool pressed = false;
};

// Zero-g: a free vehicle (motors off) and one avatar performing `action`; averages over
// [phase start + t_from, phase start + t_to] of the given phase.
PushResult run_push(AvatarAction action, AvatarPhase phase, const Vec3& home, double t_from, double t_to,
                    int main_button) {
  World w(zero_g_world());
  const auto v = w.add_vehicle(manual_vehicle("target", Vec3::Zero(), false));
  EXPECT_TRUE(v);
  EXPECT_EQ(w.set_manual_rotor_speeds(v.value(), {0, 0, 0, 0}, false), "");
  AvatarDef ad;
  ad.name = "hand";
  ad.home_W_m = home;
  const auto a = w.add_avatar(ad);
  EXPECT_TRUE(a);
  action.vehicle = v.value();
  EXPECT_EQ(w.act(a.value(), action), "");
  PushResult r;
  double t_phase = -1.0;
  for (int k = 0; k < 6000; ++k) {
    r.newton.step(w, v.value());
    const AvatarSnapshot& as = w.avatar(a.value());
    const VehicleSnapshot& vs = w.vehicle(v.value());
    if (as.phase == phase && t_phase < 0.0) t_phase = w.time_s();
    for (int i = 0; i < vs.n_sensors; ++i) r.ever_active[i] = r.ever_active[i] || vs.ring_reading[i].active;
    if (t_phase < 0.0) continue;
    const double tp = w.time_s() - t_phase;
    if (tp < t_from) continue;
    if (tp > t_to) break;
    r.pressed = true;
    ++r.samples;
    for (int i = 0; i < vs.n_sensors; ++i) r.f_mean[i] += vs.ring_force_N[i];
    r.F_ring_mean_W += vs.int_true.F_W_N;
    const double f_main = vs.ring_force_N[main_button];
    for (int i = 0; i < vs.n_sensors; ++i) {
      if (i != main_button && f_main > 0.0) r.max_other_over_f = std::max(r.max_other_over_f, vs.ring_force_N[i] / f_main);
    }
  }
  if (r.samples > 0) {
    for (auto& f : r.f_mean) f /= r.samples;
    r.F_ring_mean_W /= r.samples;
  }
  return r;
}

// Steady push of a free-floating vehicle (mass m_v) by a following hand (mass m_h, arm
// stiffness K, contact stiffness k_c, target force F): both accelerate together at a,
// the contact carries F_c = m_v a and the arm F_arm = (m_h + m_v) a. The arm's target is
// F (1/K + 1/k_c) beyond the touching point and the hand sits F_c/k_c into the contact, so
// F_arm = F (1 + K/k_c) − (K/k_c) F_c, hence  F_c = F (1 + K/k_c) / ((m_h + m_v)/m_v + K/k_c).
double predicted_steady_push(double F, const AvatarDef& ad, double m_v, double k_series) {
  const double beta = (ad.hand_mass_kg + m_v) / m_v;
  const double q = ad.stiffness_Npm / k_series;
  return F * (1.0 + q) / (beta + q);
}

TEST(WorldPhysics, PushAtS3TowardTheCoMPressesOnlyS3) {
  AvatarAction act;
  act.kind = AvatarActionKind::PushSensor;
  act.sensor = 3;
  act.force_N = 2.0;
  act.duration_s = 2.0;
  act.follow = true;
  // the arm loop (K = 300 N/m on hand + vehicle, 2.1 kg, ζ ≈ 0.34) settles as e^{−ζωt},
  // ζω ≈ 4 /s: average over 1.2–1.9 s into the press (residual < 1 %)
  const PushResult r = run_push(act, AvatarPhase::Press, Vec3(0.0, 0.6, 0.0), 1.2, 1.9, 2);
  ASSERT_TRUE(r.pressed);
  const AvatarDef ad;
  const double m_v = default_vehicle_params().mass_kg;
  const double F_pred = predicted_steady_push(2.0, ad, m_v, ad.contact_stiffness_Npm);
  // contact solved by Bullet: within 2 % of the Newton prediction (the residual arm
  // oscillation and the soft contact's damping are below 1 %)
  EXPECT_NEAR(r.f_mean[2], F_pred, 0.02 * F_pred);
  // direction: the contact normal is radial up to GJK's precision
  EXPECT_LT(r.max_other_over_f, 1e-6);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(r.ever_active[i], i == 2) << "s" << i + 1;
  // the button force is the in-plane contact force along N_3 = −y (ring model, exact)
  EXPECT_NEAR(r.f_mean[2], -r.F_ring_mean_W.y(), 1e-9 * F_pred);
  // Bullet's momentum change equals the contact impulses we read, step by step
  EXPECT_LT(r.newton.max_lin_err, 1e-9);
  EXPECT_LT(r.newton.max_ang_err, 1e-6);
}

TEST(WorldPhysics, PushBetweenS3AndS4PressesBothInTheSineRuleRatio) {
  AvatarAction act;
  act.kind = AvatarActionKind::PushAngle;
  const double phi = 11.25 * kPi / 180.0;  // 11.25° past s3: a ring segment centre
  act.angle_rad = kPi / 2 + phi;
  act.force_N = 2.0;
  act.duration_s = 2.0;
  act.follow = true;
  const Vec3 u(std::cos(act.angle_rad), std::sin(act.angle_rad), 0.0);
  const PushResult r = run_push(act, AvatarPhase::Press, 0.6 * u, 1.2, 1.9, 2);
  ASSERT_TRUE(r.pressed);
  // f_4 / f_3 = sin φ / sin(45° − φ)
  const double ratio = std::sin(phi) / std::sin(kPi / 4 - phi);
  EXPECT_NEAR(r.f_mean[3] / r.f_mean[2], ratio, 1e-6);
  const AvatarDef ad;
  const double F_pred = predicted_steady_push(2.0, ad, default_vehicle_params().mass_kg, ad.contact_stiffness_Npm);
  EXPECT_NEAR(r.f_mean[2], F_pred * std::sin(kPi / 4 - phi) / std::sin(kPi / 4), 0.02 * F_pred);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(r.ever_active[i], i == 2 || i == 3) << "s" << i + 1;
  EXPECT_LT(r.newton.max_lin_err, 1e-9);
}

TEST(WorldPhysics, PullOutwardAtS3PressesS7) {
  AvatarAction act;
  act.kind = AvatarActionKind::Pull;
  act.angle_rad = kPi / 2;  // s3's location
  act.force_N = 2.0;
  act.duration_s = 2.0;
  act.follow = true;
  const PushResult r = run_push(act, AvatarPhase::Hold, Vec3(0.0, 0.6, 0.0), 1.2, 1.9, 6);
  ASSERT_TRUE(r.pressed);
  // same balance as a push with the grip spring in series (K_grip instead of k_c)
  const AvatarDef ad;
  const double F_pred = predicted_steady_push(2.0, ad, default_vehicle_params().mass_kg, ad.grip_stiffness_Npm);
  EXPECT_NEAR(r.f_mean[6], F_pred, 0.02 * F_pred);
  EXPECT_NEAR(r.F_ring_mean_W.y(), r.f_mean[6], 1e-9) << "the pull is along +y = N_7";
  for (int i = 0; i < 8; ++i) EXPECT_EQ(r.ever_active[i], i == 6) << "s" << i + 1;
  EXPECT_LT(r.newton.max_lin_err, 1e-9);
}

TEST(WorldPhysics, VerticalPushOnTheRingGivesTorqueButNoButton) {
  AvatarAction act;
  act.kind = AvatarActionKind::PushPoint;
  const double L = default_vehicle_params().ring.radius_m;
  const double tube = default_vehicle_params().ring.tube_radius_m;
  act.point_W_m = Vec3(L, 0.0, tube);  // top of the ring at s1
  act.direction_W = -Vec3::UnitZ();
  act.force_N = 2.0;
  act.duration_s = 0.3;
  act.follow = true;
  World w(zero_g_world());
  const auto v = w.add_vehicle(manual_vehicle("target", Vec3::Zero(), false));
  ASSERT_TRUE(v);
  ASSERT_EQ(w.set_manual_rotor_speeds(v.value(), {0, 0, 0, 0}, false), "");
  AvatarDef ad;
  ad.name = "hand";
  ad.home_W_m = Vec3(L, 0.0, 0.3);
  const auto a = w.add_avatar(ad);
  ASSERT_TRUE(a);
  act.vehicle = v.value();
  ASSERT_EQ(w.act(a.value(), act), "");
  NewtonCheck newton;
  int in_contact = 0;
  double max_button_ratio = 0.0;
  bool pressed = false;
  for (int k = 0; k < 3000; ++k) {
    newton.step(w, v.value());
    const VehicleSnapshot& s = w.vehicle(v.value());
    const AvatarSnapshot& as = w.avatar(a.value());
    if (as.phase == AvatarPhase::Press) pressed = true;
    if (pressed && as.phase != AvatarPhase::Press) break;  // afterwards the free vehicle tumbles
    const double F = s.int_true.F_W_N.norm();
    if (F < 0.05) continue;
    ++in_contact;
    for (int i = 0; i < 8; ++i) max_button_ratio = std::max(max_button_ratio, s.ring_force_N[i] / F);
    // a downward force at s1 (x_B = L) pitches the vehicle nose-down: τ_y = L·|F_z| > 0
    EXPECT_GT(s.int_true.tau_B_Nm.y(), 0.0);
    EXPECT_NEAR(s.int_true.tau_B_Nm.y(), L * std::abs(s.int_true.F_W_N.z()), 0.05 * L * F)
        << "moment arm L (the contact stays within a few mm of the ring top at s1)";
  }
  EXPECT_GT(in_contact, 250) << "0.3 s of contact";
  // vertical loads go to the mounts: the buttons feel only the in-plane part, i.e. the
  // friction of the ring sliding under the hand as the vehicle pitches (at most
  // μ = μ_hand · μ_vehicle of the normal force) plus the normal's tilt (the following hand
  // turns its push with the vehicle: below 1 %)
  const double mu = ad.hand_friction * VehicleDef{}.plant_def.friction;
  EXPECT_LT(max_button_ratio, mu + 0.01);
  // Bullet's momentum changes match the force and torque we read (angular: 1e-6, Bullet's
  // implicit gyroscopic term vs our explicit −ω×Iω differ by O(|ω|² dt))
  EXPECT_LT(newton.max_lin_err, 1e-9);
  EXPECT_LT(newton.max_ang_err, 1e-6);
}

// ---- stack in the loop ------------------------------------------------------------------------

TEST(WorldPhysics, StackControlledVehicleHoldsItsSetpoint) {
  World w;
  VehicleDef d;
  d.name = "uav";
  d.p_W_m = Vec3(0.0, 0.0, 1.0);
  d.sensors.mode = SensorMode::Truth;
  d.trajectory.position_W_m = Vec3(0.0, 0.0, 1.0);
  const auto id = w.add_vehicle(d);
  ASSERT_TRUE(id) << id.error();
  w.step_for(3.0);
  const VehicleSnapshot& s = w.vehicle(id.value());
  // exact sensing, no disturbance, matched plant: the only error source is the motor lag
  // the stack does not model, whose effect decays with the loop; 1 mm is generous
  EXPECT_LT((s.p_W_m - Vec3(0.0, 0.0, 1.0)).norm(), 1e-3);
  EXPECT_LT(s.telemetry.residual.head<3>().norm(), 0.05) << "residual ≈ 0 without external force";
  EXPECT_EQ(s.telemetry.flags & kFlagBadMeasurement, 0u);
}

// With simulated sensors the estimator starts at the known initial state (start_at), so
// the first motion-capture poses do not turn their noise into a velocity jump, and the
// stack does not answer one with a burst of saturated rotor commands (before start_at, the
// first pose moved v̂ by ~0.3 m/s and about one vehicle in eleven saturated its mixer for a
// few ticks). Bound: the accelerometer's turn-on bias (σ 0.1 m/s², up to 0.4 at 4σ) over
// the ~50 ms the filter takes to find it (0.02 m/s), plus 4× its steady-state velocity σ
// (~4 mm/s): 0.05 m/s per axis.
TEST(WorldPhysics, SimulatedSensorsStartWithoutATransient) {
  World w;
  std::vector<VehicleId> ids;
  for (int i = 0; i < 32; ++i) {  // 32 noise streams
    VehicleDef d;
    d.name = "uav" + std::to_string(i);
    d.p_W_m = Vec3(1.5 * (i % 8), 1.5 * (i / 8), 1.5);
    d.trajectory.position_W_m = d.p_W_m;
    d.sensors.mode = SensorMode::Simulated;
    const auto id = w.add_vehicle(d);
    ASSERT_TRUE(id) << id.error();
    ids.push_back(id.value());
  }
  double max_v_err = 0.0;
  int saturated_ticks = 0, ticks = 0;
  for (int k = 0; k < 500; ++k) {
    w.step();
    for (const VehicleId id : ids) {
      const VehicleSnapshot& s = w.vehicle(id);
      if (!s.control_tick) continue;
      ++ticks;
      ASSERT_TRUE(s.measurement.pose_valid);
      max_v_err = std::max(max_v_err, (s.measurement.v_W_mps - s.v_W_mps).cwiseAbs().maxCoeff());
      saturated_ticks += (s.telemetry.flags & kFlagMixerSaturated) != 0;
    }
  }
  EXPECT_EQ(ticks, 32 * 250);
  EXPECT_LT(max_v_err, 0.05);
  EXPECT_EQ(saturated_ticks, 0);
}

TEST(WorldPhysics, ControlRateMustBeAnIntegerNumberOfPhysicsSteps) {
  World w;
  VehicleDef d;
  d.name = "odd";
  d.nominal.control_rate_Hz = 300.0;  // 1000/300 steps per tick
  const auto id = w.add_vehicle(d);
  ASSERT_FALSE(id);
  EXPECT_NE(id.error().find("control_rate_Hz"), std::string::npos) << id.error();
  EXPECT_NE(id.error().find("integer"), std::string::npos) << id.error();
  d.nominal.control_rate_Hz = 250.0;  // 4 steps per tick
  EXPECT_TRUE(w.add_vehicle(d));
}

TEST(WorldPhysics, BadInputIsRejectedWithAMessage) {
  EXPECT_THROW(World(WorldDef{.physics_dt_s = 0.0}), std::invalid_argument);
  World w;
  VehicleDef d;
  d.name = "a";
  ASSERT_TRUE(w.add_vehicle(d));
  const auto dup = w.add_vehicle(d);
  ASSERT_FALSE(dup);
  EXPECT_NE(dup.error().find("exists"), std::string::npos);
  d.name = "b";
  d.R_WB(0, 0) = 2.0;
  EXPECT_FALSE(w.add_vehicle(d));
  d.R_WB = Mat3::Identity();
  d.p_W_m.x() = std::nan("");
  EXPECT_FALSE(w.add_vehicle(d));
  const VehicleId stale{7, 1};
  EXPECT_THROW(w.vehicle(stale), std::invalid_argument);
  EXPECT_EQ(w.find_vehicle(stale), nullptr);
  EXPECT_NE(w.set_armed(stale, true), "");
  AvatarDef ad;
  const auto a = w.add_avatar(ad);
  ASSERT_TRUE(a);
  AvatarAction act;
  act.vehicle = *w.vehicle_by_name("a");
  act.sensor = 9;
  EXPECT_NE(w.act(a.value(), act).find("sensor"), std::string::npos);
  act.sensor = 3;
  act.force_N = -1.0;
  EXPECT_NE(w.act(a.value(), act).find("force_N"), std::string::npos);
  // removed ids become stale
  const VehicleId va = *w.vehicle_by_name("a");
  EXPECT_TRUE(w.remove_vehicle(va));
  EXPECT_FALSE(w.has_vehicle(va));
  d.p_W_m = Vec3::Zero();
  const auto reused = w.add_vehicle(d);
  ASSERT_TRUE(reused);
  EXPECT_EQ(reused.value().index, va.index) << "slot reused";
  EXPECT_NE(reused.value(), va) << "generation differs";
  w.step_for(0.01);
}

// ---- determinism ------------------------------------------------------------------------------

uint64_t run_scene(uint64_t seed, bool noise) {
  WorldDef wd;
  wd.seed = seed;
  World w(wd);
  for (int i = 0; i < 2; ++i) {
    VehicleDef d;
    d.name = "uav" + std::to_string(i);
    d.p_W_m = Vec3(1.5 * i, 0.0, 1.0);
    d.trajectory.position_W_m = d.p_W_m;
    d.sensors.mode = SensorMode::Simulated;
    d.sensors.noise = noise;
    EXPECT_TRUE(w.add_vehicle(d));
  }
  AvatarDef ad;
  ad.name = "h";
  ad.home_W_m = Vec3(0.0, 0.6, 1.0);
  const auto a = w.add_avatar(ad);
  AvatarAction act;
  act.kind = AvatarActionKind::PushSensor;
  act.vehicle = *w.vehicle_by_name("uav0");
  act.sensor = 3;
  act.start_s = 0.5;
  act.duration_s = 1.0;
  act.follow = true;
  EXPECT_EQ(w.act(a.value(), act), "");
  w.step_for(3.0);
  return w.state_hash();
}

TEST(WorldPhysics, SameSeedIsBitIdenticalAndSeedsMatterWithNoise) {
  const uint64_t h1 = run_scene(42, true);
  const uint64_t h2 = run_scene(42, true);
  EXPECT_EQ(h1, h2);
  EXPECT_NE(run_scene(43, true), h1);
  // without noise the seed has nothing to act on
  EXPECT_EQ(run_scene(1, false), run_scene(2, false));
}

// Stacks of vehicles with equal nominal params share one VehicleModel (one copy in cache
// for a swarm); a vehicle with other params, or tuned to other params, gets its own, and
// the shared one is not changed for the others. Sharing changes no result: the same
// vehicle flies the same whether its model is shared or not.
TEST(WorldPhysics, EachVehicleFeelsItsOwnAirframeDrag) {
  // The World keeps one copy of equal drag parameters for all vehicles that have them. In a
  // steady wind, with no gravity, the only non-rotor force on a vehicle at rest is its
  // airframe drag (the truth's F_phys): each must feel its own (the drag is linear in C_d),
  // none where it is off, and two with equal parameters the same, bit for bit.
  WorldDef wd = zero_g_world();
  wd.wind.mean_W_mps = Vec3(4.0, -1.0, 0.5);
  World w(wd);
  auto in_wind = [](const std::string& name, double x, bool drag, double c_d) {
    VehicleDef d = manual_vehicle(name, Vec3(x, 0.0, 1.0), false);
    d.airframe_drag = drag;
    d.drag.drag_coefficient = c_d;
    return d;
  };
  const VehicleDef defs[] = {in_wind("cd1", 0.0, true, 1.0), in_wind("cd2", 3.0, true, 2.0),
                             in_wind("off", 6.0, false, 1.0), in_wind("cd1_again", 9.0, true, 1.0)};
  std::vector<VehicleId> ids;
  for (const VehicleDef& d : defs) {
    const auto id = w.add_vehicle(d);
    ASSERT_TRUE(id) << id.error();
    ids.push_back(id.value());
  }
  w.step();
  auto F_phys = [&](size_t i) { return w.vehicle(ids[i]).phys_true.F_W_N; };
  for (size_t i = 0; i < ids.size(); ++i) {
    const Vec3 F_expected = defs[i].airframe_drag ? aerodynamic_drag(defs[i].drag, wd.wind.mean_W_mps, Vec3::Zero(),
                                                                      Mat3::Identity(), Vec3::Zero()).F_W_N
                                                  : Vec3::Zero();
    EXPECT_NEAR((F_phys(i) - F_expected).norm(), 0.0, 1e-12 * (1.0 + F_expected.norm())) << defs[i].name;
  }
  EXPECT_GT(F_phys(0).norm(), 0.01) << "the wind must push";
  EXPECT_NEAR((F_phys(1) - 2.0 * F_phys(0)).norm(), 0.0, 1e-12 * F_phys(0).norm());
  EXPECT_EQ(F_phys(2), Vec3::Zero());
  EXPECT_EQ(F_phys(3), F_phys(0));
}

TEST(WorldPhysics, StacksOfEqualParamsShareOneModel) {
  auto hover = [](const std::string& name, const Vec3& p) {
    VehicleDef d;
    d.name = name;
    d.p_W_m = p;
    d.trajectory.position_W_m = p;
    d.sensors.mode = SensorMode::Truth;
    return d;
  };
  World w;
  std::vector<VehicleId> ids;
  for (int i = 0; i < 5; ++i) ids.push_back(w.add_vehicle(hover(std::string("v").append(std::to_string(i)), Vec3(2.0 * i, 0, 1))).value());
  EXPECT_EQ(w.vehicle_model_count(), 1);
  VehicleDef heavy = hover("heavy", Vec3(0, 4, 1));
  heavy.nominal.mass_kg = 1.8;
  const VehicleId h = w.add_vehicle(heavy).value();
  EXPECT_EQ(w.vehicle_model_count(), 2);
  VehicleParams tuned = default_vehicle_params();
  tuned.tracker.K_p = Vec3::Constant(20.0);
  ASSERT_EQ(w.set_params(ids[0], tuned), "");
  w.step();
  EXPECT_EQ(w.vehicle_model_count(), 3);
  ASSERT_TRUE(w.remove_vehicle(h));
  ASSERT_EQ(w.set_params(ids[0], default_vehicle_params()), "");
  w.step();
  EXPECT_EQ(w.vehicle_model_count(), 1);
  for (int k = 0; k < 500; ++k) w.step();

  World alone;  // the same vehicle with a model of its own
  const VehicleId a = alone.add_vehicle(hover("v1", Vec3(2.0, 0, 1))).value();
  for (int k = 0; k < 502; ++k) alone.step();
  EXPECT_EQ(w.vehicle(ids[1]).command.rotor_speed_radps, alone.vehicle(a).command.rotor_speed_radps);
  EXPECT_EQ(w.vehicle(ids[1]).p_W_m, alone.vehicle(a).p_W_m);
}

}  // namespace
}  // namespace phui

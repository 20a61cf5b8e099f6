// Disturbances (constant wrenches, hanging weights: the paper's §7 and §8 set-ups) and
// wind (Dryden turbulence statistics, gusts, drag).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "engine/disturbance.hpp"
#include "engine/wind.hpp"

namespace phui {
namespace {

constexpr double g = kGravity_mps2;

// ---- ConstantWrench -------------------------------------------------------------------------

TEST(ConstantWrench, ForceInHFollowsTheYawOnly) {
  // §7: F_ext = (2, −2, 0) N in H from 8.5 s on
  ConstantWrench c;
  c.F_N = Vec3(2, -2, 0);
  c.frame = ForceFrame::H;
  c.start_s = 8.5;
  // yaw 90°: x_H = +y_W, y_H = −x_W → F_W = R_z(90°)(2, −2, 0) = (2, 2, 0);
  // roll and pitch do not change H
  const Mat3 R = R_from_rpy(0.2, -0.15, kPi / 2);
  const DisturbanceWrench w = disturbance_wrench(c, 10.0, R);
  EXPECT_TRUE(w.active);
  EXPECT_NEAR((w.F_W_N - Vec3(2, 2, 0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((w.F_H_N - Vec3(2, -2, 0)).norm(), 0.0, 1e-12);  // truth, as the observer reports it
  EXPECT_EQ(w.point_B_m, Vec3::Zero());
  EXPECT_NEAR(w.torque_about_com_B_Nm.norm(), 0.0, 1e-12);  // at the CoM: no torque
}

TEST(ConstantWrench, ForceInWIgnoresAttitudeAndTorqueIsInB) {
  ConstantWrench c;
  c.F_N = Vec3(1, 0, -0.5);
  c.frame = ForceFrame::W;
  c.tau_B_Nm = Vec3(0, 0, 0.1);
  const Mat3 R = R_from_rpy(0.3, 0.1, 2.0);
  const DisturbanceWrench w = disturbance_wrench(c, 0.0, R);
  EXPECT_EQ(w.F_W_N, c.F_N);
  EXPECT_NEAR((w.F_H_N - Rz(2.0).transpose() * c.F_N).norm(), 0.0, 1e-12);
  EXPECT_EQ(w.tau_B_Nm, c.tau_B_Nm);
  EXPECT_EQ(w.torque_about_com_B_Nm, c.tau_B_Nm);
}

TEST(ConstantWrench, ActiveOnItsClosedOpenInterval) {
  ConstantWrench c;
  c.F_N = Vec3(2, -2, 0);
  c.start_s = 8.5;
  c.end_s = 20.0;
  EXPECT_FALSE(disturbance_wrench(c, 8.4999, Mat3::Identity()).active);
  EXPECT_EQ(disturbance_wrench(c, 8.4999, Mat3::Identity()).F_W_N, Vec3::Zero());
  EXPECT_TRUE(disturbance_wrench(c, 8.5, Mat3::Identity()).active);
  EXPECT_TRUE(disturbance_wrench(c, 19.999, Mat3::Identity()).active);
  EXPECT_FALSE(disturbance_wrench(c, 20.0, Mat3::Identity()).active);
  c.end_s = INFINITY;  // default: forever
  EXPECT_TRUE(disturbance_wrench(c, 1e9, Mat3::Identity()).active);
}

// ---- HangingWeight ---------------------------------------------------------------------------

TEST(HangingWeight, Section8WeightsAlongZ) {
  // §8: 87 g, 221 g, 443 g → 0.85 N, 2.17 N, 4.35 N (paper, rounded); tension m·g down
  const double masses[3] = {0.087, 0.221, 0.443};
  const double paper_N[3] = {0.85, 2.17, 4.35};
  for (int i = 0; i < 3; ++i) {
    HangingWeight w;
    w.mass_kg = masses[i];
    const DisturbanceWrench d = disturbance_wrench(w, 1.0, R_from_rpy(0.05, -0.03, 0.4));
    EXPECT_NEAR((d.F_W_N - Vec3(0, 0, -masses[i] * g)).norm(), 0.0, 1e-12);
    EXPECT_NEAR(d.F_W_N.norm(), paper_N[i], 0.005);  // within the paper's rounding
    EXPECT_NEAR(d.F_H_N.z(), -masses[i] * g, 1e-12);
    EXPECT_NEAR(d.torque_about_com_B_Nm.norm(), 0.0, 1e-12);  // attached at the CoM
  }
}

TEST(HangingWeight, Section8PulleyForcesAtAzimuthMinus60) {
  for (const double F : {0.22, 1.19, 2.53}) {
    const HangingWeight w = pulley_weight(mass_for_force(F), -kPi / 3.0);
    const DisturbanceWrench d = disturbance_wrench(w, 0.0, Mat3::Identity());
    EXPECT_NEAR(d.F_W_N.norm(), F, 1e-12);
    EXPECT_NEAR(d.F_W_N.x(), F * 0.5, 1e-12);                  // cos(−60°)
    EXPECT_NEAR(d.F_W_N.y(), -F * std::sqrt(3.0) / 2.0, 1e-12);  // sin(−60°)
    EXPECT_EQ(d.F_W_N.z(), 0.0);
  }
}

TEST(HangingWeight, Section8TorqueAboutX) {
  // 27 g at 37.5 cm along −Y, pulling down: τ = r × F = (0, −0.375, 0) × (0, 0, −m g)
  //   τ_x = r_y F_z = 0.375 · 0.027 · 9.81 = 0.0993 N·m (paper: 0.099)
  HangingWeight w;
  w.mass_kg = 0.027;
  w.attachment_B_m = Vec3(0, -0.375, 0);
  const DisturbanceWrench d = disturbance_wrench(w, 0.0, Mat3::Identity());
  EXPECT_NEAR(d.torque_about_com_B_Nm.x(), 0.375 * 0.027 * g, 1e-12);
  EXPECT_NEAR(d.torque_about_com_B_Nm.x(), 0.099, 0.0005);
  EXPECT_NEAR(d.torque_about_com_B_Nm.y(), 0.0, 1e-12);
  EXPECT_NEAR(d.torque_about_com_B_Nm.z(), 0.0, 1e-12);
  EXPECT_EQ(d.point_B_m, w.attachment_B_m);  // the World applies F there
  EXPECT_NEAR((d.F_W_N - Vec3(0, 0, -0.027 * g)).norm(), 0.0, 1e-12);
  // the vehicle yawed: the rope still pulls straight down in W, the torque stays about x_B
  const DisturbanceWrench dy = disturbance_wrench(w, 0.0, Rz(1.0));
  EXPECT_NEAR((dy.torque_about_com_B_Nm - d.torque_about_com_B_Nm).norm(), 0.0, 1e-12);
  // pitched by θ: the lever arm along y_B is unchanged, gravity gains an x_B component,
  // τ = r_B × (R_y(θ)ᵀ F_W) = (0, −L, 0) × m g (sin θ, 0, −cos θ) → (L m g cos θ, 0, L m g sin θ)
  const double th = 0.2;
  const DisturbanceWrench dp = disturbance_wrench(w, 0.0, Ry(th));
  EXPECT_NEAR((dp.torque_about_com_B_Nm - 0.375 * 0.027 * g * Vec3(std::cos(th), 0, std::sin(th))).norm(), 0.0,
              1e-12);
}

TEST(HangingWeight, Section8TorqueAboutZ) {
  // 27 g at 37.5 cm along +X, a horizontal pull tangential (+Y) through a pulley:
  //   τ_z = r_x F_y = 0.0993 N·m
  const HangingWeight w = pulley_weight(0.027, kPi / 2.0, Vec3(0.375, 0, 0));
  const DisturbanceWrench d = disturbance_wrench(w, 0.0, Mat3::Identity());
  EXPECT_NEAR(d.torque_about_com_B_Nm.z(), 0.375 * 0.027 * g, 1e-12);
  EXPECT_NEAR(d.torque_about_com_B_Nm.z(), 0.099, 0.0005);
  EXPECT_NEAR(d.torque_about_com_B_Nm.head<2>().norm(), 0.0, 1e-12);
  EXPECT_NEAR(d.F_H_N.y(), 0.027 * g, 1e-12);
}

TEST(HangingWeight, AddAndRemoveTimes) {
  // §8: 222 g removed at 69 s
  HangingWeight w;
  w.mass_kg = 0.222;
  w.add_s = 57.0;
  w.remove_s = 69.0;
  const Disturbance d = w;  // through the variant, as the World stores them
  EXPECT_FALSE(disturbance_wrench(d, 56.99, Mat3::Identity()).active);
  EXPECT_TRUE(disturbance_wrench(d, 57.0, Mat3::Identity()).active);
  EXPECT_NEAR(disturbance_wrench(d, 60.0, Mat3::Identity()).F_W_N.z(), -0.222 * g, 1e-12);
  EXPECT_FALSE(disturbance_wrench(d, 69.0, Mat3::Identity()).active);
  EXPECT_EQ(disturbance_wrench(d, 70.0, Mat3::Identity()).F_W_N, Vec3::Zero());
}

TEST(Disturbance, ValidationNamesTheField) {
  HangingWeight w;
  w.mass_kg = -0.1;
  EXPECT_NE(validate_disturbance(w).find("hanging_weight.mass_kg"), std::string::npos);
  w.mass_kg = 0.1;
  w.pull_direction_W = Vec3(1, 1, 0);
  EXPECT_NE(validate_disturbance(w).find("hanging_weight.pull_direction_W"), std::string::npos);
  w.pull_direction_W = -Vec3::UnitZ();
  w.add_s = 5.0;
  w.remove_s = 4.0;
  EXPECT_NE(validate_disturbance(w).find("hanging_weight.add_s/remove_s"), std::string::npos);
  ConstantWrench c;
  c.F_N = Vec3(NAN, 0, 0);
  EXPECT_NE(validate_disturbance(c).find("constant_wrench.F_N"), std::string::npos);
  EXPECT_EQ(validate_disturbance(ConstantWrench{}), "");
  EXPECT_EQ(validate_disturbance(pulley_weight(0.1, 0.3)), "");
}

// ---- Drag ------------------------------------------------------------------------------------

TEST(Drag, SignAndMagnitude) {
  const DragParams p;  // ρ 1.225, C_d 1, A_h 0.05 m², A_v 0.15 m²
  const double v = 5.0;
  const double F_h = 0.5 * 1.225 * 1.0 * 0.05 * v * v;  // 0.766 N
  // wind from behind pushes along the wind
  const DragWrench a = aerodynamic_drag(p, Vec3(v, 0, 0), Vec3::Zero(), Mat3::Identity(), Vec3::Zero());
  EXPECT_NEAR((a.F_W_N - Vec3(F_h, 0, 0)).norm(), 0.0, 1e-12);
  // flying through still air: drag opposes the motion, same magnitude
  const DragWrench b = aerodynamic_drag(p, Vec3::Zero(), Vec3(0, v, 0), Rz(0.3), Vec3::Zero());
  EXPECT_NEAR((b.F_W_N - Vec3(0, -F_h, 0)).norm(), 0.0, 1e-12);
  // moving with the wind: no relative air, no drag
  EXPECT_EQ(aerodynamic_drag(p, Vec3(1, 2, 0), Vec3(1, 2, 0), Mat3::Identity(), Vec3::Zero()).F_W_N, Vec3::Zero());
  // climbing: the top area acts
  const DragWrench c = aerodynamic_drag(p, Vec3::Zero(), Vec3(0, 0, 2.0), Mat3::Identity(), Vec3::Zero());
  EXPECT_NEAR(c.F_W_N.z(), -0.5 * 1.225 * 0.15 * 4.0, 1e-12);
  // pitched 90°: horizontal wind meets the top area
  const DragWrench d = aerodynamic_drag(p, Vec3(v, 0, 0), Vec3::Zero(), Ry(kPi / 2), Vec3::Zero());
  EXPECT_NEAR((d.F_W_N - Vec3(0.5 * 1.225 * 0.15 * v * v, 0, 0)).norm(), 0.0, 1e-9);
  // quadratic: twice the speed, four times the force
  const DragWrench e = aerodynamic_drag(p, Vec3(2 * v, 0, 0), Vec3::Zero(), Mat3::Identity(), Vec3::Zero());
  EXPECT_NEAR(e.F_W_N.x() / a.F_W_N.x(), 4.0, 1e-12);
  EXPECT_EQ(a.tau_B_Nm, Vec3::Zero());  // no drag torque by default
}

TEST(Drag, OptionalTorqueFromCentreOfPressureAndDamping) {
  DragParams p;
  p.center_of_pressure_B_m = Vec3(0, 0, 0.1);  // above the CoM
  p.rotational_damping_Nms = Vec3(0.01, 0.01, 0.02);
  const DragWrench a = aerodynamic_drag(p, Vec3(5, 0, 0), Vec3::Zero(), Mat3::Identity(), Vec3(1, 0, -2));
  const double F = 0.5 * 1.225 * 0.05 * 25.0;
  // τ = r_cp × F_B − c ⊙ ω = (0, 0.1 F, 0) − (0.01, 0, −0.04)
  EXPECT_NEAR((a.tau_B_Nm - Vec3(-0.01, 0.1 * F, 0.04)).norm(), 0.0, 1e-12);
}

// ---- Wind: gusts -------------------------------------------------------------------------------

TEST(Wind, OneMinusCosineGusts) {
  WindParams p;
  p.mean_W_mps = Vec3(1, 0, 0);
  p.gusts = {Gust{2.0, 1.0, Vec3(0, 3, 0), false}, Gust{5.0, 2.0, Vec3(0, 0, 1), true}};
  const Wind w(p, 1);
  EXPECT_EQ(w.gust_W_mps(1.99), Vec3::Zero());
  EXPECT_NEAR((w.gust_W_mps(2.5) - Vec3(0, 3, 0)).norm(), 0.0, 1e-12);  // peak at mid-gust
  EXPECT_NEAR((w.gust_W_mps(2.25) - Vec3(0, 1.5, 0)).norm(), 0.0, 1e-12);  // half way up
  EXPECT_NEAR(w.gust_W_mps(3.0).norm(), 0.0, 1e-12);
  EXPECT_EQ(w.gust_W_mps(3.5), Vec3::Zero());
  // ramp-and-hold form: half at t0 + d/2, full from t0 + d on
  EXPECT_NEAR((w.gust_W_mps(6.0) - Vec3(0, 0, 0.5)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((w.gust_W_mps(100.0) - Vec3(0, 0, 1)).norm(), 0.0, 1e-12);
  // without turbulence the wind is exactly mean + gusts
  Wind w2(p, 1);
  for (int k = 0; k < 250; ++k) w2.step(0.01);
  EXPECT_NEAR((w2.wind_W_mps() - Vec3(1, 3, 0)).norm(), 0.0, 1e-9);
}

// ---- Wind: Dryden turbulence -------------------------------------------------------------------

TEST(Wind, DrydenScalesFollowMilF8785C) {
  WindParams p;
  p.wind_speed_at_6m_mps = 10.0;
  p.altitude_m = 304.8;  // 1000 ft: 0.177 + 0.000823·1000 = 1 → L_u = L_v = L_w = h, σ_u = σ_w
  DrydenScales s = dryden_scales(p);
  EXPECT_NEAR(s.length_m.x(), 304.8, 1e-9);
  EXPECT_NEAR(s.length_m.z(), 304.8, 1e-9);
  EXPECT_NEAR(s.sigma_mps.x(), 1.0, 1e-12);  // σ_w = 0.1·W20
  EXPECT_NEAR(s.sigma_mps.z(), 1.0, 1e-12);
  // below the clamp the scales are those of 10 ft: L_w = 3.048 m,
  // L_u = 10 ft / 0.18523^1.2 = 75.6 ft = 23.0 m, σ_u = σ_w / 0.18523^0.4 = 1.963 σ_w
  p.altitude_m = 1.0;
  s = dryden_scales(p);
  EXPECT_NEAR(s.length_m.z(), 3.048, 1e-9);
  EXPECT_NEAR(s.length_m.x(), 23.05, 0.01);
  EXPECT_NEAR(s.sigma_mps.x() / s.sigma_mps.z(), 1.963, 0.001);
  EXPECT_EQ(s.sigma_mps.x(), s.sigma_mps.y());
  // Taylor speed: the mean wind, floored
  EXPECT_EQ(s.advection_speed_mps, p.min_advection_speed_mps);
  p.mean_W_mps = Vec3(3, 4, 0);
  EXPECT_NEAR(dryden_scales(p).advection_speed_mps, 5.0, 1e-12);
}

struct Moments {
  Vec3 mean = Vec3::Zero(), sigma = Vec3::Zero(), rho_at_T = Vec3::Zero();
  Vec3 lag_s = Vec3::Zero();  // the lag actually used: round(T/dt)·dt
};

// Runs the turbulence for T_run at dt and estimates mean, σ and the autocorrelation at the
// lag of each axis's time constant L/V (streaming: a ring of the last `lag` samples).
Moments dryden_moments(const WindParams& p, uint64_t seed, double T_run, double dt) {
  Wind w(p, seed);
  const int64_t n = static_cast<int64_t>(std::llround(T_run / dt));
  const Vec3 T = w.scales().time_constant_s();
  int64_t lag[3];
  std::vector<double> ring[3];
  for (int i = 0; i < 3; ++i) {
    lag[i] = std::llround(T[i] / dt);
    ring[i].assign(static_cast<size_t>(lag[i]), 0.0);
  }
  Vec3 S = Vec3::Zero(), S2 = Vec3::Zero(), Sxy = Vec3::Zero(), S_first = Vec3::Zero(), S_last = Vec3::Zero();
  for (int64_t k = 0; k < n; ++k) {
    w.step(dt);
    const Vec3 x = w.turbulence_uvw_mps();
    S += x;
    S2 += x.cwiseAbs2();
    for (int i = 0; i < 3; ++i) {
      double& slot = ring[i][static_cast<size_t>(k % lag[i])];  // holds x[k − lag]
      if (k >= lag[i]) Sxy[i] += slot * x[i];
      if (k < lag[i]) S_first[i] += x[i];
      if (k >= n - lag[i]) S_last[i] += x[i];
      slot = x[i];
    }
  }
  Moments m;
  m.mean = S / static_cast<double>(n);
  const Vec3 var = S2 / static_cast<double>(n) - m.mean.cwiseAbs2();
  m.sigma = var.cwiseSqrt();
  for (int i = 0; i < 3; ++i) {
    // Σ_{k<n−lag} (x_k − m)(x_{k+lag} − m) from the raw sums
    const double nl = static_cast<double>(n - lag[i]);
    const double Sa = S[i] - S_last[i], Sb = S[i] - S_first[i];
    const double c = (Sxy[i] - m.mean[i] * (Sa + Sb) + nl * m.mean[i] * m.mean[i]) / nl;
    m.rho_at_T[i] = c / var[i];
    m.lag_s[i] = static_cast<double>(lag[i]) * dt;
  }
  return m;
}

TEST(Wind, DrydenStatisticsMatchTheSpectrum) {
  // W20 = 6 m/s at the 10 ft clamp, mean wind 6 m/s: σ_w = 0.6 m/s, σ_u = σ_v = 1.18 m/s,
  // T_u = T_v = 23.05/6 = 3.84 s, T_w = 3.048/6 = 0.51 s.
  // Sampling errors of a run of length T_run (correlated samples):
  //   Var(mean) = σ² ∫ρ / T_run,   Var(ŝ²)/σ⁴ = 2 ∫ρ² / T_run   (integrals over all lags)
  //   u: ρ = e^(−|τ|/T):               ∫ρ = 2T, ∫ρ² = T
  //   v, w: ρ = (1 − |τ|/2T) e^(−|τ|/T): ∫ρ = T,  ∫ρ² = (5/8) T
  // and the autocorrelation estimate at lag T has a standard error ≲ √(2 ∫ρ² / T_run).
  // The expected autocorrelation at lag T: u: e^−1 = 0.368; v, w: ½ e^−1 = 0.184 (evaluated
  // at the lag actually used, round(T/Δt)·Δt: at Δt = 0.2 s that is 0.6 s for w).
  WindParams p;
  p.mean_W_mps = Vec3(6, 0, 0);
  p.wind_speed_at_6m_mps = 6.0;
  const DrydenScales s = dryden_scales(p);
  const Vec3 T = s.time_constant_s();
  const double T_run = 40000.0;
  for (const double dt : {0.02, 0.2}) {  // exact discretisation: the same statistics at any step
    const Moments m = dryden_moments(p, 11, T_run, dt);
    std::printf("[ dryden dt %.2f s ] sigma (%.3f %.3f %.3f) m/s vs (%.3f %.3f %.3f); rho at lag (%.3f %.3f %.3f)\n", dt,
                m.sigma.x(), m.sigma.y(), m.sigma.z(), s.sigma_mps.x(), s.sigma_mps.y(), s.sigma_mps.z(),
                m.rho_at_T.x(), m.rho_at_T.y(), m.rho_at_T.z());
    const double int_rho[3] = {2 * T[0], T[1], T[2]};
    const double int_rho2[3] = {T[0], 0.625 * T[1], 0.625 * T[2]};
    auto rho_u = [](double tau, double Tc) { return std::exp(-tau / Tc); };
    auto rho_vw = [](double tau, double Tc) { return (1.0 - tau / (2.0 * Tc)) * std::exp(-tau / Tc); };
    const double rho_expected[3] = {rho_u(m.lag_s[0], T[0]), rho_vw(m.lag_s[1], T[1]), rho_vw(m.lag_s[2], T[2])};
    for (int i = 0; i < 3; ++i) {
      const double se_mean = s.sigma_mps[i] * std::sqrt(int_rho[i] / T_run);
      const double se_sigma_rel = 0.5 * std::sqrt(2.0 * int_rho2[i] / T_run);  // s from s²
      const double se_rho = std::sqrt(2.0 * int_rho2[i] / T_run);
      EXPECT_NEAR(m.mean[i], 0.0, 4.0 * se_mean) << "axis " << i << " dt " << dt;
      EXPECT_NEAR(m.sigma[i] / s.sigma_mps[i], 1.0, 4.0 * se_sigma_rel) << "axis " << i << " dt " << dt;
      EXPECT_NEAR(m.rho_at_T[i], rho_expected[i], 4.0 * se_rho) << "axis " << i << " dt " << dt;
    }
  }
}

TEST(Wind, TurbulenceAxesFollowTheMeanWind) {
  // mean wind towards +y: u along +y, v = z × u = −x, w = +z
  WindParams p;
  p.mean_W_mps = Vec3(0, 4, 0);
  p.wind_speed_at_6m_mps = 5.0;
  Wind w(p, 2);
  EXPECT_NEAR((w.R_W_uvw().col(0) - Vec3(0, 1, 0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((w.R_W_uvw().col(1) - Vec3(-1, 0, 0)).norm(), 0.0, 1e-12);
  w.step(0.01);
  EXPECT_NEAR((w.wind_W_mps() - (p.mean_W_mps + w.R_W_uvw() * w.turbulence_uvw_mps())).norm(), 0.0, 1e-12);
}

TEST(Wind, DeterministicPerSeed) {
  WindParams p;
  p.mean_W_mps = Vec3(3, 1, 0);
  p.wind_speed_at_6m_mps = 5.0;
  Wind a(p, 7), b(p, 7), c(p, 8);
  bool differs = false;
  for (int k = 0; k < 1000; ++k) {
    const Vec3 va = a.step(0.001), vb = b.step(0.001), vc = c.step(0.001);
    ASSERT_EQ(va, vb);
    differs = differs || va != vc;
  }
  EXPECT_TRUE(differs);
  EXPECT_NEAR(a.time_s(), 1.0, 1e-9);
  // a bad step changes nothing
  const Vec3 before = a.wind_W_mps();
  EXPECT_EQ(a.step(-1.0), before);
  EXPECT_EQ(a.step(NAN), before);
  EXPECT_NEAR(a.time_s(), 1.0, 1e-9);
}

TEST(Wind, ValidationNamesTheField) {
  WindParams p;
  p.altitude_m = 500.0;  // above the low-altitude model
  EXPECT_NE(validate_wind_params(p).find("wind.altitude_m"), std::string::npos);
  EXPECT_THROW(Wind(p, 1), std::invalid_argument);
  p = WindParams{};
  p.gusts = {Gust{0.0, 0.0, Vec3::Zero(), false}};
  EXPECT_NE(validate_wind_params(p).find("wind.gusts[0].duration_s"), std::string::npos);
  DragParams d;
  d.area_vertical_m2 = -1.0;
  EXPECT_NE(validate_drag_params(d).find("drag.area_vertical_m2"), std::string::npos);
}

}  // namespace
}  // namespace phui

// Admittance (paper §6.1, eq. 38-40) and its second-order low-pass (PAPER-NOTES §5).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <vector>

#include "vehicles/admittance.hpp"
#include "vehicles/low_pass_filter.hpp"

namespace phui {
namespace {

AdmittanceInput hover_at(const Vec3& p_d, const Vec3& F = Vec3::Zero()) {
  AdmittanceInput in;
  in.p_d_W_m = p_d;
  in.F_int_W_N = F;
  return in;
}

// 1/(t_f s + 1)²: step response y(t) = 1 − e^{−t/t_f}(1 + t/t_f), i.e. 1 − 2/e at t = t_f,
// monotonic (critically damped: no overshoot). Exact discretisation: the same at every
// sample for any dt.
TEST(LowPassFilter, CriticallyDampedSecondOrderStepResponse) {
  for (const double dt : {0.002, 0.007}) {
    const double t_f = 0.35;
    LowPassFilter f;
    f.reset(Vec3::Zero());
    const Vec3 u(1.0, -2.0, 0.5);
    double prev = 0.0;
    const int n_tf = static_cast<int>(std::lround(t_f / dt));
    for (int k = 1; k <= 20 * n_tf; ++k) {
      const Vec3& y = f.step(t_f, u, dt);
      const double t = k * dt;
      const double expected = 1.0 - std::exp(-t / t_f) * (1.0 + t / t_f);
      ASSERT_NEAR(y.x(), expected, 1e-12) << "dt " << dt << " t " << t;
      ASSERT_NEAR(y.y(), -2.0 * expected, 1e-12);
      EXPECT_GE(y.x(), prev - 1e-15) << "monotonic";
      EXPECT_LE(y.x(), 1.0 + 1e-15) << "no overshoot";
      prev = y.x();
      if (k == n_tf) {
        EXPECT_NEAR(y.x(), 1.0 - 2.0 / std::exp(1.0), 1e-12);
      }
    }
  }
}

TEST(LowPassFilter, ResetToValueIsSteadyState) {
  LowPassFilter f;
  f.reset(Vec3(3, 4, 5));
  for (int k = 0; k < 100; ++k) f.step(0.35, Vec3(3, 4, 5), 0.002);
  EXPECT_NEAR((f.value() - Vec3(3, 4, 5)).norm(), 0.0, 1e-12);
}

// σ = 0: μ ë + δ ė = F_a. Constant F: steady velocity F/δ once t ≫ μ/δ and t_f, the
// position ramps at that speed.
TEST(Admittance, ZeroStiffnessConstantForceGivesSteadyVelocity) {
  AdmittanceParams ap;  // μ = 1, δ = 1, σ = 0, t_f = 0.35
  ap.max_offset_m = 100.0;  // the reference travels ~9 m: keep offset/geofence out of it
  ap.geofence.min_W_m = Vec3::Constant(-100.0);
  ap.geofence.max_W_m = Vec3::Constant(100.0);
  const double dt = 0.002;
  const Vec3 p_d(0, 0, 1);
  const Vec3 F(0.5, -0.3, 0.2);  // |F|/δ = 0.62 m/s < max_speed
  Admittance a;
  a.reset(p_d, Vec3::Zero(), hover_at(p_d));
  AdmittanceOutput o;
  Vec3 p_at_10 = Vec3::Zero();
  for (int k = 1; k <= 7500; ++k) {  // 15 s
    o = a.step(ap, hover_at(p_d, F), dt);
    if (k == 5000) p_at_10 = o.p_a_W_m;
  }
  // transients ~ e^{−10 δ/μ} and (1 + t/t_f) e^{−t/t_f}: far below 1e-4
  EXPECT_NEAR((o.v_a_W_mps - F.cwiseQuotient(ap.delta_Nspm)).norm(), 0.0, 1e-4);
  EXPECT_NEAR((o.F_a_W_N - F).norm(), 0.0, 1e-9);
  EXPECT_NEAR((o.p_a_W_m - p_at_10 - 5.0 * F).norm(), 0.0, 1e-3);
  EXPECT_LT(o.a_a_W_mps2.norm(), 1e-4);
  EXPECT_FALSE(o.limited);
}

// σ > 0: steady offset F/σ under a constant force, and back to p_d once it is removed.
TEST(Admittance, PositiveStiffnessReturnsToDesired) {
  AdmittanceParams ap;
  ap.sigma_Npm = Vec3::Constant(0.5);  // paper §9.2's stiffest case
  const double dt = 0.002;
  const Vec3 p_d(1, 2, 1.5);
  const Vec3 F(0.4, 0.0, -0.2);
  Admittance a;
  a.reset(p_d, Vec3::Zero(), hover_at(p_d));
  AdmittanceOutput o;
  double max_dev = 0.0;
  for (int k = 1; k <= 20000; ++k) {  // 40 s pushed
    o = a.step(ap, hover_at(p_d, F), dt);
    max_dev = std::max(max_dev, (o.p_a_W_m - p_d).norm());
  }
  // ω_n = √(σ/μ) = 0.71 rad/s, ζ = δ/(2√(σμ)) = 0.71: decays as e^{−0.5 t}
  EXPECT_NEAR((o.p_a_W_m - p_d - F / 0.5).norm(), 0.0, 1e-4);
  EXPECT_LT(max_dev, ap.max_offset_m);
  for (int k = 1; k <= 20000; ++k) o = a.step(ap, hover_at(p_d), dt);  // 40 s released
  EXPECT_NEAR((o.p_a_W_m - p_d).norm(), 0.0, 1e-4);
  EXPECT_NEAR(o.v_a_W_mps.norm(), 0.0, 1e-4);
}

// Per-axis gains: each axis is its own 1-D system with its own transition, also where the
// axes share one (equal μ, δ, σ): every axis of an anisotropic admittance is, bit for bit,
// that axis of an isotropic one with its gains (the limits kept out of the way).
TEST(Admittance, EachAxisIntegratesWithItsOwnGains) {
  AdmittanceParams ap;
  ap.mu_kg = Vec3(2.0, 1.0, 2.0);        // x and z equal: they share a transition
  ap.delta_Nspm = Vec3(1.0, 3.0, 1.0);
  ap.sigma_Npm = Vec3(0.5, 0.0, 0.5);
  ap.max_speed_mps = ap.max_accel_mps2 = ap.max_offset_m = 1e6;
  ap.geofence.min_W_m = Vec3::Constant(-1e6);
  ap.geofence.max_W_m = Vec3::Constant(1e6);
  const double dt = 0.002;
  const Vec3 p_d(0, 0, 1);
  const Vec3 F(0.4, -0.3, 0.2);
  Admittance a;
  a.reset(p_d, Vec3::Zero(), hover_at(p_d));
  std::array<Admittance, 3> iso;
  std::array<AdmittanceParams, 3> iso_p;
  for (int k = 0; k < 3; ++k) {
    iso_p[k] = ap;
    iso_p[k].mu_kg = Vec3::Constant(ap.mu_kg[k]);
    iso_p[k].delta_Nspm = Vec3::Constant(ap.delta_Nspm[k]);
    iso_p[k].sigma_Npm = Vec3::Constant(ap.sigma_Npm[k]);
    iso[k].reset(p_d, Vec3::Zero(), hover_at(p_d));
  }
  for (int n = 1; n <= 2000; ++n) {
    const AdmittanceOutput o = a.step(ap, hover_at(p_d, F), dt);
    for (int k = 0; k < 3; ++k) {
      const AdmittanceOutput oi = iso[k].step(iso_p[k], hover_at(p_d, F), dt);
      ASSERT_EQ(o.p_a_W_m[k], oi.p_a_W_m[k]) << "axis " << k << " step " << n;
      ASSERT_EQ(o.v_a_W_mps[k], oi.v_a_W_mps[k]) << "axis " << k << " step " << n;
    }
  }
  // and the gains matter: x (μ = 2, δ = 1, σ = 0.5) and y (μ = 1, δ = 3, σ = 0) part ways
  EXPECT_GT(std::abs(a.output().p_a_W_m.x() / F.x() - a.output().p_a_W_m.y() / F.y()), 0.1);
}

TEST(Admittance, RetunedGainsAndStepsActAtOnce) {
  // Live tuning: after steps with other gains (or another dt) and a reset, an Admittance
  // behaves exactly like a fresh one with the new gains: nothing of the old ones is kept.
  // Each change below touches one number (one axis of μ, δ or σ, or dt).
  AdmittanceParams base;
  base.mu_kg = Vec3(2.0, 1.0, 2.0);
  base.delta_Nspm = Vec3(1.0, 3.0, 1.0);
  base.sigma_Npm = Vec3(0.5, 0.0, 0.5);
  const Vec3 p_d(0, 0, 1);
  const Vec3 F(0.4, -0.3, 0.2);
  struct Change {
    const char* what;
    AdmittanceParams params;
    double dt;
  };
  std::vector<Change> changes;
  for (int k = 0; k < 3; ++k) {
    Change c{"mu", base, 0.002};
    c.params.mu_kg[k] = 3.0;
    changes.push_back(c);
    c = Change{"delta", base, 0.002};
    c.params.delta_Nspm[k] = 2.0;
    changes.push_back(c);
    c = Change{"sigma", base, 0.002};
    c.params.sigma_Npm[k] = 4.0;
    changes.push_back(c);
  }
  changes.push_back(Change{"dt", base, 0.001});
  for (const Change& c : changes) {
    Admittance used;
    used.reset(p_d, Vec3::Zero(), hover_at(p_d));
    for (int n = 0; n < 50; ++n) used.step(base, hover_at(p_d, F), 0.002);
    used.reset(p_d, Vec3::Zero(), hover_at(p_d));
    Admittance fresh;
    fresh.reset(p_d, Vec3::Zero(), hover_at(p_d));
    bool moved = false;
    for (int n = 1; n <= 500; ++n) {
      const AdmittanceOutput a = used.step(c.params, hover_at(p_d, F), c.dt);
      const AdmittanceOutput b = fresh.step(c.params, hover_at(p_d, F), c.dt);
      ASSERT_EQ(a.p_a_W_m, b.p_a_W_m) << c.what << " step " << n;
      ASSERT_EQ(a.v_a_W_mps, b.v_a_W_mps) << c.what << " step " << n;
      ASSERT_EQ(a.a_a_W_mps2, b.a_a_W_mps2) << c.what << " step " << n;
      moved = moved || a.p_a_W_m != p_d;
    }
    EXPECT_TRUE(moved) << c.what;
  }
}

// No force: the reference IS the desired trajectory, even one faster than max_speed
// (the speed limit is never below the trajectory's own speed).
TEST(Admittance, FollowsDesiredTrajectoryExactlyWithoutForce) {
  AdmittanceParams ap;
  const double dt = 0.002;
  Admittance a;
  auto desired = [](double t) {
    AdmittanceInput in;
    in.p_d_W_m = Vec3(-4.0 + 1.5 * t, std::sin(t), 1.0);  // 1.5 m/s > max_speed
    in.v_d_W_mps = Vec3(1.5, std::cos(t), 0.0);
    in.a_d_W_mps2 = Vec3(0.0, -std::sin(t), 0.0);
    return in;
  };
  a.reset(desired(0).p_d_W_m, desired(0).v_d_W_mps, desired(0));
  for (int k = 1; k <= 2500; ++k) {
    const AdmittanceInput in = desired(k * dt);
    const AdmittanceOutput& o = a.step(ap, in, dt);
    ASSERT_NEAR((o.p_a_W_m - in.p_d_W_m).norm(), 0.0, 1e-12);
    ASSERT_NEAR((o.v_a_W_mps - in.v_d_W_mps).norm(), 0.0, 1e-12);
    ASSERT_NEAR((o.a_a_W_mps2 - in.a_d_W_mps2).norm(), 0.0, 1e-12);
    ASSERT_FALSE(o.limited);
  }
}

// Absurd, infinite and NaN forces, in every direction: the reference stays within every
// limit at every step, its velocity never changes faster than max_accel, nothing is NaN.
TEST(Admittance, LimitsHoldUnderAbsurdForces) {
  AdmittanceParams ap;
  ap.max_speed_mps = 1.0;
  ap.max_accel_mps2 = 2.0;
  ap.max_offset_m = 3.0;
  ap.geofence.min_W_m = Vec3(-5, -5, 0);
  ap.geofence.max_W_m = Vec3(5, 5, 4);
  const double dt = 0.002;
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Vec3 forces[] = {Vec3(1e6, 0, 0),   Vec3(0, -1e6, 0),  Vec3(0, 0, -1e6),  Vec3(0, 0, 1e6),
                         Vec3(1e6, 1e6, 1e6), Vec3(inf, 0, 0),  Vec3(nan, 1, 0),   Vec3(-inf, inf, nan),
                         Vec3(1e300, -1e300, 1e300)};
  for (const double sigma : {0.0, 0.5}) {
    ap.sigma_Npm = Vec3::Constant(sigma);
    for (const Vec3& F : forces) {
      // p_d near the floor and a wall, so that geofence and offset limits both act
      const Vec3 p_d(3.5, -4.0, 1.0);
      Admittance a;
      a.reset(p_d, Vec3::Zero(), hover_at(p_d));
      Vec3 v_prev = Vec3::Zero();
      bool limited_seen = false, bad_seen = false;
      for (int k = 1; k <= 5000; ++k) {  // 10 s
        const AdmittanceOutput& o = a.step(ap, hover_at(p_d, F), dt);
        ASSERT_TRUE(o.p_a_W_m.allFinite() && o.v_a_W_mps.allFinite() && o.a_a_W_mps2.allFinite() &&
                    o.F_a_W_N.allFinite())
            << "F " << F.transpose() << " step " << k;
        ASSERT_LE(o.v_a_W_mps.norm(), ap.max_speed_mps * (1 + 1e-12));
        ASSERT_LE(o.a_a_W_mps2.norm(), ap.max_accel_mps2 * (1 + 1e-12));
        ASSERT_LE((o.v_a_W_mps - v_prev).norm(), ap.max_accel_mps2 * dt * (1 + 1e-6) + 1e-12)
            << "F " << F.transpose() << " step " << k;
        ASSERT_LE((o.p_a_W_m - p_d).norm(), ap.max_offset_m * (1 + 1e-12));
        for (int i = 0; i < 3; ++i) {
          ASSERT_GE(o.p_a_W_m[i], ap.geofence.min_W_m[i]);
          ASSERT_LE(o.p_a_W_m[i], ap.geofence.max_W_m[i]);
        }
        limited_seen = limited_seen || o.limited;
        bad_seen = bad_seen || o.bad_input;
        v_prev = o.v_a_W_mps;
      }
      EXPECT_TRUE(limited_seen) << F.transpose();
      EXPECT_EQ(bad_seen, !F.allFinite()) << F.transpose();
    }
  }
}

// A push towards the floor: the reference stops at the geofence at rest (it brakes in
// time instead of hitting it), and leaves it again when pushed the other way.
TEST(Admittance, GeofenceStopsReferenceAtWall) {
  AdmittanceParams ap;
  const double dt = 0.002;
  const Vec3 p_d(0, 0, 1);
  Admittance a;
  a.reset(p_d, Vec3::Zero(), hover_at(p_d));
  AdmittanceOutput o;
  for (int k = 1; k <= 5000; ++k) o = a.step(ap, hover_at(p_d, Vec3(0, 0, -0.8)), dt);
  EXPECT_NEAR(o.p_a_W_m.z(), ap.geofence.min_W_m.z(), 1e-6);
  EXPECT_NEAR(o.v_a_W_mps.z(), 0.0, 1e-6);
  EXPECT_TRUE(o.limited);
  for (int k = 1; k <= 1000; ++k) o = a.step(ap, hover_at(p_d, Vec3(0, 0, 0.8)), dt);
  EXPECT_GT(o.p_a_W_m.z(), 0.2);
}

// Disarmed: the reference sits at the measured position; hold() keeps it at rest.
TEST(Admittance, FollowAndHold) {
  AdmittanceParams ap;
  Admittance a;
  const Vec3 p_d(0, 0, 1);
  a.reset(p_d, Vec3::Zero(), hover_at(p_d));
  const AdmittanceOutput& f = a.follow(Vec3(0.3, -0.2, 0.05), hover_at(p_d));
  EXPECT_EQ(f.p_a_W_m, Vec3(0.3, -0.2, 0.05));
  EXPECT_EQ(f.v_a_W_mps, Vec3::Zero());
  // after arming (σ = 0) the reference stays there: no jump towards p_d
  const AdmittanceOutput& s = a.step(ap, hover_at(p_d), 0.002);
  EXPECT_NEAR((s.p_a_W_m - Vec3(0.3, -0.2, 0.05)).norm(), 0.0, 1e-12);
  const Vec3 held = s.p_a_W_m;
  const AdmittanceOutput& h = a.hold(hover_at(Vec3(5, 5, 5)));
  EXPECT_EQ(h.p_a_W_m, held);
  EXPECT_EQ(h.v_a_W_mps, Vec3::Zero());
}

}  // namespace
}  // namespace phui

// TrajectoryGenerator: each trajectory reaches its target, is smooth (ṗ_d and p̈_d are
// the derivatives of p_d), and stays continuous when replaced mid-flight.
#include <gtest/gtest.h>

#include <cmath>

#include "vehicles/trajectory_generator.hpp"

namespace phui {
namespace {

// Central differences of p_d and ṗ_d match ṗ_d and p̈_d. With h = 1 ms the truncation
// error is h²/6·|d³p| (jerk ≤ a few m/s³ here): < 1e-5; segment joints (where p̈ is
// continuous but jerk jumps) are included. Also checks continuity of p, ṗ between samples.
void expect_consistent_derivatives(const TrajectoryGenerator& g, double t0, double t1,
                                   double v_bound, double a_bound) {
  const double h = 1e-3;
  for (double t = t0 + h; t < t1 - h; t += 0.01) {
    const DesiredState m = g.evaluate(t - h), c = g.evaluate(t), p = g.evaluate(t + h);
    ASSERT_TRUE(c.p_W_m.allFinite() && c.v_W_mps.allFinite() && c.a_W_mps2.allFinite());
    ASSERT_NEAR(((p.p_W_m - m.p_W_m) / (2 * h) - c.v_W_mps).norm(), 0.0, 1e-5) << "t " << t;
    ASSERT_NEAR(((p.v_W_mps - m.v_W_mps) / (2 * h) - c.a_W_mps2).norm(), 0.0, 1e-4) << "t " << t;
    ASSERT_NEAR((p.yaw_rad - m.yaw_rad) / (2 * h), c.yaw_rate_radps, 1e-5) << "t " << t;
    ASSERT_LE(c.v_W_mps.norm(), v_bound) << "t " << t;
    ASSERT_LE(c.a_W_mps2.norm(), a_bound) << "t " << t;
  }
}

void expect_same_state(const DesiredState& a, const DesiredState& b, double tol = 1e-12) {
  EXPECT_NEAR((a.p_W_m - b.p_W_m).norm(), 0.0, tol);
  EXPECT_NEAR((a.v_W_mps - b.v_W_mps).norm(), 0.0, tol);
  EXPECT_NEAR((a.a_W_mps2 - b.a_W_mps2).norm(), 0.0, tol);
  EXPECT_NEAR(a.yaw_rad, b.yaw_rad, tol);
  EXPECT_NEAR(a.yaw_rate_radps, b.yaw_rate_radps, tol);
}

TEST(TrajectoryGenerator, TakeoffReachesHeightSmoothly) {
  TrajectoryGenerator g;
  g.reset(Vec3(0.5, -0.5, 0.0), 0.0);
  TrajectorySpec s;
  s.kind = TrajectoryKind::Takeoff;
  s.position_W_m = Vec3(9, 9, 1.5);  // only z is used: straight up
  s.duration_s = 3.0;
  ASSERT_EQ(g.set(s, 10.0), "");
  expect_same_state(g.evaluate(10.0), DesiredState{Vec3(0.5, -0.5, 0.0)});
  EXPECT_FALSE(g.evaluate(12.9).done);
  const DesiredState end = g.evaluate(13.0);
  EXPECT_NEAR((end.p_W_m - Vec3(0.5, -0.5, 1.5)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(end.v_W_mps.norm(), 0.0, 1e-12);
  EXPECT_TRUE(end.done);
  // minimum jerk: peak speed 1.875·1.5/3, peak accel 5.77·1.5/9
  expect_consistent_derivatives(g, 9.0, 14.0, 1.875 * 0.5 + 1e-9, 5.7735 * 1.5 / 9.0 + 1e-6);
  double z_prev = -1;
  for (double t = 10; t <= 13; t += 0.01) {
    EXPECT_GE(g.evaluate(t).p_W_m.z(), z_prev - 1e-12) << "monotonic climb";
    z_prev = g.evaluate(t).p_W_m.z();
  }
}

TEST(TrajectoryGenerator, LandDescendsAtSpeedToGroundThenDone) {
  TrajectoryGenerator g;
  g.reset(Vec3(1, 2, 1.2), 0.3);
  TrajectorySpec s;
  s.kind = TrajectoryKind::Land;
  s.speed_mps = 0.3;
  s.duration_s = 3.0;
  s.yaw_rad = 0.3;
  ASSERT_EQ(g.set(s, 0.0), "");
  const double T = 1.875 * 1.2 / 0.3;  // peak descent speed = speed_mps
  double v_peak = 0;
  for (double t = 0; t <= T; t += 0.005) v_peak = std::max(v_peak, -g.evaluate(t).v_W_mps.z());
  EXPECT_NEAR(v_peak, 0.3, 1e-4);
  EXPECT_FALSE(g.evaluate(T - 0.01).done);
  const DesiredState end = g.evaluate(T);
  EXPECT_TRUE(end.done);
  EXPECT_NEAR((end.p_W_m - Vec3(1, 2, 0)).norm(), 0.0, 1e-12);
  EXPECT_TRUE(g.evaluate(T + 100).done);
  expect_consistent_derivatives(g, 0.0, T + 1, 0.3 + 1e-6, 1.0);
}

// Paper §9.2: 3 m diameter at 0.3 m/s. Steady state: radius 1.5, speed 0.3, centripetal
// acceleration v²/R = 0.06 m/s², period 2πR/v; the ramp bounds |p̈_d| by
// v²/R + 1.5 v/T_ramp.
TEST(TrajectoryGenerator, CircleOfPaperHasRadiusSpeedAndDirection) {
  for (const bool cw : {false, true}) {
    TrajectoryGenerator g;
    const Vec3 c(0.5, -0.5, 1.0);
    g.reset(c + Vec3(1.5, 0, 0), 0.0);  // on the circle, at rest
    TrajectorySpec s;
    s.kind = TrajectoryKind::Circle;
    s.position_W_m = c;
    s.diameter_m = 3.0;
    s.speed_mps = 0.3;
    s.clockwise = cw;
    ASSERT_EQ(g.set(s, 0.0), "");
    const double T_ramp = 1.5 * 0.3 / TrajectoryGeneratorParams{}.nominal_accel_mps2;
    expect_consistent_derivatives(g, 0.0, 40.0, 0.3 + 1e-12, 0.06 + 1.5 * 0.3 / T_ramp + 1e-9);
    for (double t = T_ramp; t < 80.0; t += 0.37) {
      const DesiredState d = g.evaluate(t);
      ASSERT_NEAR((d.p_W_m - c).norm(), 1.5, 1e-12);
      ASSERT_NEAR(d.v_W_mps.norm(), 0.3, 1e-12);
      ASSERT_NEAR(d.a_W_mps2.norm(), 0.06, 1e-12);
      const double Lz = (d.p_W_m - c).cross(d.v_W_mps).z();
      ASSERT_EQ(Lz > 0, !cw) << "counter-clockwise seen from above unless clockwise";
      ASSERT_FALSE(d.done);
    }
    // one lap after the ramp takes 2πR/v
    const double period = 2 * kPi * 1.5 / 0.3;
    const DesiredState a = g.evaluate(T_ramp + 1.0), b = g.evaluate(T_ramp + 1.0 + period);
    EXPECT_NEAR((a.p_W_m - b.p_W_m).norm(), 0.0, 1e-9);
  }
}

// Started away from the circle (at its centre), the reference first moves to the entry
// point and comes to rest, then circles.
TEST(TrajectoryGenerator, CircleEnteredFromCentre) {
  TrajectoryGenerator g;
  const Vec3 c(0, 0, 1);
  g.reset(c, 0.0);
  TrajectorySpec s;
  s.kind = TrajectoryKind::Circle;
  s.position_W_m = c;
  ASSERT_EQ(g.set(s, 0.0), "");
  expect_consistent_derivatives(g, 0.0, 30.0, 0.3 + 1e-9, 1.0);
  const DesiredState d = g.evaluate(30.0);
  EXPECT_NEAR((d.p_W_m - c).norm(), 1.5, 1e-12);
}

TEST(TrajectoryGenerator, WaypointsVisitedInOrderAtCruiseSpeed) {
  TrajectoryGenerator g;
  g.reset(Vec3(0, 0, 1), 0.0);
  TrajectorySpec s;
  s.kind = TrajectoryKind::Waypoints;
  s.speed_mps = 0.5;
  s.waypoints_W_m = {Vec3(2, 0, 1), Vec3(2, 2, 1.5), Vec3(2, 2, 1.5), Vec3(0, 0, 1)};
  ASSERT_EQ(g.set(s, 0.0), "");
  // segment durations 1.875·d/v
  const double d1 = 2.0, d2 = std::sqrt(4.0 + 0.25), d3 = std::sqrt(8.0 + 0.25);
  const double t1 = 1.875 * d1 / 0.5, t2 = t1 + 1.875 * d2 / 0.5, t3 = t2 + 1.875 * d3 / 0.5;
  EXPECT_NEAR((g.evaluate(t1).p_W_m - Vec3(2, 0, 1)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(g.evaluate(t1).v_W_mps.norm(), 0.0, 1e-12);
  EXPECT_NEAR((g.evaluate(t2).p_W_m - Vec3(2, 2, 1.5)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((g.evaluate(t3).p_W_m - Vec3(0, 0, 1)).norm(), 0.0, 1e-12);
  EXPECT_FALSE(g.evaluate(t3 - 0.01).done);
  EXPECT_TRUE(g.evaluate(t3).done);
  expect_consistent_derivatives(g, 0.0, t3 + 1.0, 0.5 + 1e-9, 1.0);
}

TEST(TrajectoryGenerator, HoverMovesToPointAndYawTakesShortestWay) {
  TrajectoryGenerator g;
  g.reset(Vec3(0, 0, 1), 3.0);
  TrajectorySpec s;
  s.kind = TrajectoryKind::Hover;
  s.position_W_m = Vec3(1, 1, 2);
  s.speed_mps = 0.4;
  s.yaw_rad = -3.0;  // 0.283 rad away through ±π, not 6 rad the other way
  ASSERT_EQ(g.set(s, 0.0), "");
  expect_consistent_derivatives(g, 0.0, 10.0, 0.4 + 1e-9, 1.0);
  const DesiredState d = g.evaluate(20.0);
  EXPECT_NEAR((d.p_W_m - Vec3(1, 1, 2)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(std::remainder(d.yaw_rad - (-3.0), 2 * kPi), 0.0, 1e-12);
  for (double t = 0; t < 5; t += 0.05) {
    EXPECT_GE(g.evaluate(t).yaw_rad, 3.0 - 1e-12);  // increasing through π
    EXPECT_LE(g.evaluate(t).yaw_rad, 2 * kPi - 3.0 + 1e-12);
  }
}

// Replacing a trajectory mid-flight keeps p_d, ṗ_d, p̈_d, ψ_d, ψ̇_d continuous.
TEST(TrajectoryGenerator, SwitchingMidFlightIsContinuous) {
  TrajectoryGenerator g;
  g.reset(Vec3(1.5, 0, 1), 0.0);
  TrajectorySpec circle;
  circle.kind = TrajectoryKind::Circle;
  circle.position_W_m = Vec3(0, 0, 1);
  ASSERT_EQ(g.set(circle, 0.0), "");
  TrajectorySpec wps;
  wps.kind = TrajectoryKind::Waypoints;
  wps.waypoints_W_m = {Vec3(0, 0, 2), Vec3(-1, 0, 1)};
  wps.yaw_rad = 1.0;
  TrajectorySpec land;
  land.kind = TrajectoryKind::Land;
  TrajectorySpec hover;
  hover.kind = TrajectoryKind::Hover;
  hover.position_W_m = Vec3(0.5, 0.5, 0.5);
  const TrajectorySpec* sequence[] = {&wps, &circle, &land, &hover};
  double t = 7.3;  // on the circle, at speed
  for (const TrajectorySpec* s : sequence) {
    const DesiredState before = g.evaluate(t);
    ASSERT_EQ(g.set(*s, t), "");
    expect_same_state(g.evaluate(t), before);
    expect_consistent_derivatives(g, t, t + 4.0, 1.0, 2.0);
    t += 2.9;  // switch again while still moving
  }
}

TEST(TrajectoryGenerator, InvalidSpecIsRejectedAndOldTrajectoryKept) {
  TrajectoryGenerator g;
  g.reset(Vec3(0, 0, 1), 0.0);
  TrajectorySpec s;
  s.kind = TrajectoryKind::Circle;
  s.diameter_m = -1.0;
  EXPECT_EQ(g.set(s, 0.0), "circle: diameter_m must be > 0 (got -1)");
  s.diameter_m = 3.0;
  s.speed_mps = std::nan("");
  EXPECT_NE(g.set(s, 0.0).find("speed_mps"), std::string::npos);
  TrajectorySpec w;
  w.kind = TrajectoryKind::Waypoints;
  EXPECT_EQ(g.set(w, 0.0), "waypoints: waypoints_W_m must not be empty");
  w.waypoints_W_m = {Vec3(0, 0, 1), Vec3(0, std::numeric_limits<double>::infinity(), 1)};
  EXPECT_EQ(g.set(w, 0.0), "waypoints: waypoints_W_m[1] must be 3 finite numbers");
  TrajectorySpec t;
  t.kind = TrajectoryKind::Takeoff;
  t.duration_s = 0.0;
  EXPECT_NE(validate_trajectory_spec(t).find("duration_s"), std::string::npos);
  EXPECT_EQ(g.kind(), TrajectoryKind::Hover);
  EXPECT_NEAR((g.evaluate(5.0).p_W_m - Vec3(0, 0, 1)).norm(), 0.0, 1e-15);
}

}  // namespace
}  // namespace phui

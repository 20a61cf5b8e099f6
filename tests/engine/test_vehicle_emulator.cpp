// VehicleEmulator: the PX4-like flight controller on the Bullet plant, without sockets.
// Offboard rules (no stream → no offboard, no arming), the attitude loop, the own failsafe
// on setpoint loss, forced disarm, and the ring as the companion reports it.
#include <gtest/gtest.h>

#include <cmath>

#include "engine/vehicle_emulator.hpp"

using namespace phui;

namespace {

VehicleEmulatorDef airborne_def() {
  VehicleEmulatorDef d;
  d.start_landed = false;  // armed, holding position at vehicle.p_W_m (as a pilot left it)
  d.vehicle.p_W_m = Vec3(0.0, 0.0, 1.5);
  return d;
}

double hover_thrust_norm(const VehicleEmulator& e, const VehicleParams& v) {
  return e.thrust_curve().thrust_norm_from_rho(v.mass_kg * v.gravity_mps2);
}

// streams one attitude setpoint every period_s while stepping to t_end
void stream_setpoints(VehicleEmulator& e, const Mat3& R, double thrust, double period_s, double t_end) {
  while (e.time_s() < t_end - 1e-9) {
    e.on_attitude_setpoint(R, thrust);
    e.step_to(std::min(t_end, e.time_s() + period_s));
  }
}

double roll_of(const Mat3& R) { return std::atan2(R(2, 1), R(2, 2)); }

}  // namespace

TEST(VehicleEmulator, NoSetpointStreamNoOffboardNoArming) {
  VehicleEmulatorDef d;
  VehicleEmulator e(d);
  e.step_to(1.0);
  EXPECT_FALSE(e.armed());
  EXPECT_EQ(e.arm(), EmulatorResult::Denied);
  EXPECT_EQ(e.set_offboard(), EmulatorResult::Denied);
  // 1 Hz is not "more than 2 Hz over the last second"
  stream_setpoints(e, Mat3::Identity(), 0.0, 1.0, 4.0);
  EXPECT_EQ(e.arm(), EmulatorResult::Denied);
  EXPECT_EQ(e.set_offboard(), EmulatorResult::Denied);
  // 2 s of nothing: the emulator never arms by itself, the vehicle stays on the ground
  e.step_to(6.0);
  EXPECT_FALSE(e.armed());
  EXPECT_TRUE(e.landed());
  for (const double u : e.outputs()) EXPECT_EQ(u, 0.0);
  // 5 Hz for a second: accepted
  stream_setpoints(e, Mat3::Identity(), 0.0, 0.2, 7.1);
  EXPECT_EQ(e.set_offboard(), EmulatorResult::Accepted);
  EXPECT_EQ(e.arm(), EmulatorResult::Accepted);
  EXPECT_EQ(e.mode(), EmulatorMode::Offboard);
  EXPECT_EQ(e.px4_custom_mode(), 6u << 16);
}

TEST(VehicleEmulator, HoverThrustHoldsAltitudeAndTheAttitudeLoopTracks) {
  const VehicleEmulatorDef d = airborne_def();
  VehicleEmulator e(d);
  const double T_h = hover_thrust_norm(e, d.vehicle.nominal);
  stream_setpoints(e, Mat3::Identity(), T_h, 0.01, 1.0);
  ASSERT_EQ(e.set_offboard(), EmulatorResult::Accepted);
  // level at the hover thrust of the curve: ρ = m g, so no vertical acceleration (the
  // curve the emulator uses is the one the link inverts)
  const double z0 = e.truth().p_W_m.z(), vz0 = e.truth().v_W_mps.z();
  stream_setpoints(e, Mat3::Identity(), T_h, 0.01, 2.0);
  EXPECT_NEAR(e.truth().v_W_mps.z() - vz0, 0.0, 0.02);
  EXPECT_NEAR(e.truth().p_W_m.z(), z0 + vz0 * 1.0, 0.02);
  // roll step of 0.15 rad: attitude P 6.5/s over a 20/s rate loop → within 2 % after
  // 0.8 s (≈ 5 time constants), overshoot small
  const Mat3 R_sp = Rx(0.15);
  double max_roll = 0.0;
  const double t_step = e.time_s();
  while (e.time_s() < t_step + 0.8 - 1e-9) {
    e.on_attitude_setpoint(R_sp, T_h / std::sqrt(std::cos(0.15)));
    e.step_to(e.time_s() + 0.01);
    max_roll = std::max(max_roll, roll_of(e.truth().R_WB));
  }
  EXPECT_NEAR(roll_of(e.truth().R_WB), 0.15, 0.003);
  EXPECT_LT(max_roll, 0.15 * 1.15);
  // rolled +x (left side up) the thrust pushes toward -y (east): a_y < 0
  EXPECT_LT(e.truth().v_W_mps.y(), -0.1);
}

TEST(VehicleEmulator, SetpointLossHoldsThenLandsThenDisarms) {
  const VehicleEmulatorDef d = airborne_def();
  VehicleEmulator e(d);
  const double T_h = hover_thrust_norm(e, d.vehicle.nominal);
  stream_setpoints(e, Mat3::Identity(), T_h, 0.01, 1.0);
  ASSERT_EQ(e.set_offboard(), EmulatorResult::Accepted);
  stream_setpoints(e, Mat3::Identity(), T_h, 0.01, 2.0);
  const double t_stop = e.time_s() - e.setpoint_age_s();  // the last setpoint
  std::vector<EmulatorEvent> ev;
  e.drain_events(ev);
  ev.clear();
  // COM_OF_LOSS_T = 1 s: still offboard just before, holding just after
  e.step_to(t_stop + 0.99);
  EXPECT_EQ(e.mode(), EmulatorMode::Offboard);
  e.step_to(t_stop + 1.01);
  EXPECT_EQ(e.mode(), EmulatorMode::Hold);
  const Vec3 p_hold = e.truth().p_W_m;
  // the hold keeps the vehicle where the stream stopped (it drifted little in 1 s)
  double max_dev = 0.0;
  while (e.time_s() < t_stop + 2.99) {
    e.step_to(e.time_s() + 0.01);
    max_dev = std::max(max_dev, (e.truth().p_W_m - p_hold).norm());
  }
  EXPECT_LT(max_dev, 0.1);
  EXPECT_EQ(e.mode(), EmulatorMode::Hold);
  e.step_to(t_stop + 3.02);
  EXPECT_EQ(e.mode(), EmulatorMode::Land);
  // a returning stream does not bring offboard back by itself (as in PX4)
  stream_setpoints(e, Mat3::Identity(), T_h, 0.01, t_stop + 3.5);
  EXPECT_EQ(e.mode(), EmulatorMode::Land);
  // descends at ~0.5 m/s and disarms on the ground
  e.step_to(t_stop + 3.5 + 1.0);
  EXPECT_NEAR(e.truth().v_W_mps.z(), -d.offboard.land_speed_mps, 0.1);
  e.step_to(t_stop + 8.0);
  EXPECT_TRUE(e.landed());
  EXPECT_FALSE(e.armed());
  e.drain_events(ev);
  ASSERT_GE(ev.size(), 3u);
  EXPECT_EQ(ev[0].what.rfind("mode hold", 0), 0u);
  EXPECT_NEAR(ev[0].t_s - t_stop, 1.0, 0.003);
}

TEST(VehicleEmulator, DisarmInFlightOnlyWhenForced) {
  const VehicleEmulatorDef d = airborne_def();
  VehicleEmulator e(d);
  e.step_to(0.5);
  ASSERT_TRUE(e.armed());
  EXPECT_EQ(e.disarm(false), EmulatorResult::Denied);
  EXPECT_TRUE(e.armed());
  EXPECT_EQ(e.disarm(true), EmulatorResult::Accepted);
  EXPECT_FALSE(e.armed());
  e.step_to(0.6);
  for (const double u : e.outputs()) EXPECT_EQ(u, 0.0);
  // motors stopped: free fall (after the 30 ms motor lag has spun them down)
  const double vz = e.truth().v_W_mps.z();
  e.step_to(0.8);
  EXPECT_LT(e.truth().v_W_mps.z() - vz, -0.8 * 9.81 * 0.2);
}

TEST(VehicleEmulator, RingPushShowsInTheButtonState) {
  VehicleEmulatorDef d = airborne_def();
  d.avatar.home_W_m = d.vehicle.p_W_m + Vec3(0.0, 0.6, 0.0);
  VehicleEmulator e(d);
  e.step_to(0.5);
  EXPECT_EQ(e.button_state(), 0);
  AvatarAction a;
  a.kind = AvatarActionKind::PushSensor;
  a.sensor = 3;
  a.force_N = 2.0;
  a.duration_s = 1.0;
  a.start_s = 0.6;
  ASSERT_EQ(e.schedule_push(a), "");
  uint8_t seen = 0;
  double first = -1.0;
  while (e.time_s() < 3.5) {
    e.step_to(e.time_s() + 0.01);
    seen = static_cast<uint8_t>(seen | e.button_state());
    if (first < 0 && e.button_state()) first = e.buttons_last_change_s();
  }
  EXPECT_TRUE(seen & (1u << 2)) << "sensor 3 is bit 2";
  EXPECT_EQ(seen & ~(1u << 2) & 0xFF, 0) << "only s3 (a push straight along its normal)";
  EXPECT_GT(first, 0.6);
  EXPECT_EQ(e.button_state(), 0);  // released after the press
}

// World::add_button_override: the hardware-in-the-loop presses of paper §7 — a button
// reads active while no force acts on the ring, and the stack's split books the external
// force along that button's normal as interaction.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "engine/world.hpp"

namespace phui {
namespace {

// A hovering stack vehicle that sees the true state, under F = (0, -2, 0) N in H.
VehicleDef pushed_vehicle() {
  VehicleDef d;
  d.name = "uav";
  d.p_W_m = Vec3(0.0, 0.0, 1.0);
  d.trajectory.position_W_m = d.p_W_m;
  d.sensors.mode = SensorMode::Truth;
  d.airframe_drag = false;
  ConstantWrench c;
  c.F_N = Vec3(0.0, -2.0, 0.0);
  c.frame = ForceFrame::H;
  d.disturbances.push_back(c);
  return d;
}

TEST(WorldButtonOverride, ForcedS3ReadsActiveWithoutForceAndTheSplitBooksTheForceAsInteraction) {
  World w;
  const auto id = w.add_vehicle(pushed_vehicle());
  ASSERT_TRUE(id) << id.error();
  ASSERT_EQ(w.add_button_override(id.value(), 1u << 2, 1.0, 2.0), "");  // s3 on [1, 2)

  std::vector<WorldEvent> events;
  while (w.time_s() < 2.5 - 1e-9) {
    w.step();
    const VehicleSnapshot& s = w.vehicle(id.value());
    const double t = s.t_s;
    const bool pressed = t >= 1.0 - 1e-12 && t < 2.0 - 1e-12;
    // the true ring force is untouched: no contact at all
    for (int i = 0; i < s.n_sensors; ++i) ASSERT_EQ(s.ring_force_N[i], 0.0) << "t " << t;
    for (int i = 0; i < s.n_sensors; ++i)
      ASSERT_EQ(s.ring_reading[i].active, pressed && i == 2) << "sensor " << i + 1 << " at t " << t;
    if (!s.control_tick) continue;
    ASSERT_EQ(s.measurement.ring[2].active, pressed) << "t " << t;
    if (pressed) {
      ASSERT_EQ(s.telemetry.split.n_active, 1);
      ASSERT_EQ(s.telemetry.split.sensor[0], 2);
    } else {
      ASSERT_EQ(s.telemetry.split.n_active, 0) << "t " << t;
    }
    // residual settled (1/K_I = 0.2 s: e^-7 after 1.4 s): -2 N along y, s3's normal is -y,
    // so f3 = w/(w+1)·2 N = 1.96 N (PAPER-NOTES §4, w = 50) and nothing along x
    if (t > 1.4 && pressed) {
      EXPECT_NEAR(s.telemetry.split.F_int_H.y(), -2.0 * 50.0 / 51.0, 0.03) << "t " << t;
      EXPECT_NEAR(s.telemetry.split.F_int_H.x(), 0.0, 1e-9) << "t " << t;
    }
    w.drain_events(events);
  }
  // exactly two button events for s3: on at the first step with t >= 1, off at t >= 2
  std::vector<WorldEvent> buttons;
  for (const WorldEvent& e : events)
    if (e.kind == WorldEventKind::ButtonChanged) buttons.push_back(e);
  ASSERT_EQ(buttons.size(), 2u);
  EXPECT_EQ(buttons[0].sensor, 3);
  EXPECT_TRUE(buttons[0].active);
  EXPECT_NEAR(buttons[0].t_s, 1.0, 1e-9);
  EXPECT_EQ(buttons[1].sensor, 3);
  EXPECT_FALSE(buttons[1].active);
  EXPECT_NEAR(buttons[1].t_s, 2.0, 1e-9);
}

TEST(WorldButtonOverride, ForceSensorLevelIsClampedToItsRange) {
  VehicleDef d = pushed_vehicle();
  for (SensorParams& s : d.nominal.ring.sensors) {
    s.kind = SensorKind::ForceSensor;
    s.bits = 2;  // levels 0..3
  }
  World w;
  const auto id = w.add_vehicle(d);
  ASSERT_TRUE(id) << id.error();
  ASSERT_EQ(w.add_button_override(id.value(), 0b11, 0.0, 1.0, 9), "");
  w.step();
  const VehicleSnapshot& s = w.vehicle(id.value());
  EXPECT_TRUE(s.ring_reading[0].active);
  EXPECT_EQ(s.ring_reading[0].level, 3);
  EXPECT_EQ(s.ring_reading[1].level, 3);
  EXPECT_FALSE(s.ring_reading[2].active);
}

TEST(WorldButtonOverride, ClearedOverridesStopForcing) {
  World w;
  const auto id = w.add_vehicle(pushed_vehicle());
  ASSERT_TRUE(id) << id.error();
  ASSERT_EQ(w.add_button_override(id.value(), 1u, 0.0, 10.0), "");
  w.step();
  EXPECT_TRUE(w.vehicle(id.value()).ring_reading[0].active);
  ASSERT_EQ(w.clear_button_overrides(id.value()), "");
  w.step();
  EXPECT_FALSE(w.vehicle(id.value()).ring_reading[0].active);
}

TEST(WorldButtonOverride, BadRequestsAreRejectedWithAMessage) {
  World w;
  const auto id = w.add_vehicle(pushed_vehicle());
  ASSERT_TRUE(id) << id.error();
  EXPECT_EQ(w.add_button_override(VehicleId{7, 1}, 1u, 0.0, 1.0),
            "add_button_override: unknown or removed vehicle id 7");
  EXPECT_EQ(w.add_button_override(id.value(), 0u, 0.0, 1.0),
            "add_button_override: mask must name sensors 1..8 (got 0x0)");
  EXPECT_EQ(w.add_button_override(id.value(), 1u << 8, 0.0, 1.0),
            "add_button_override: mask must name sensors 1..8 (got 0x100)");
  EXPECT_EQ(w.add_button_override(id.value(), 1u, 2.0, 1.0),
            "add_button_override: need a finite from_s before to_s (got 2, 1)");
  EXPECT_EQ(w.add_button_override(id.value(), 1u, std::nan(""), 1.0),
            "add_button_override: need a finite from_s before to_s (got nan, 1)");
  EXPECT_EQ(w.add_button_override(id.value(), 1u, 0.0, 1.0, 0), "add_button_override: level must be >= 1");
  EXPECT_EQ(w.clear_button_overrides(VehicleId{7, 1}), "clear_button_overrides: unknown or removed vehicle id 7");
  w.step();
  EXPECT_FALSE(w.vehicle(id.value()).ring_reading[0].active);  // nothing was installed
}

}  // namespace
}  // namespace phui

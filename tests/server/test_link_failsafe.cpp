// LinkFailsafe and assess_health: the safety rules of the hardware link as pure logic
// (docs/hardware.md "Safety model"), driven with synthetic link status and measurements.
#include <gtest/gtest.h>

#include "server/mavlink/hardware_link.hpp"
#include "server/mavlink/link_failsafe.hpp"

using namespace phui;
using namespace phui::mavlink;

namespace {

LinkStatus fresh() {
  LinkStatus s;
  s.connected = true;
  s.link_age_s = 0.01;
  s.heartbeat_age_s = 0.5;
  s.pose_age_s = 0.01;
  return s;
}

Measurement hovering() {
  Measurement m;
  m.p_W_m = Vec3(0.0, 0.0, 1.0);
  m.pose_valid = true;
  m.n_sensors = 8;
  return m;
}

std::vector<LinkEventKind> kinds(LinkFailsafe& f) {
  std::vector<LinkEvent> ev;
  f.drain_events(ev);
  std::vector<LinkEventKind> k;
  for (const auto& e : ev) k.push_back(e.kind);
  return k;
}

}  // namespace

TEST(LinkHealth, NamesTheFirstFailingCheck) {
  const LinkFailsafeParams p;
  const VehicleParams v = default_vehicle_params();
  EXPECT_TRUE(assess_health(p, v, fresh(), hovering()).healthy());
  LinkStatus s = fresh();
  s.link_age_s = 0.6;
  auto h = assess_health(p, v, s, hovering());
  EXPECT_FALSE(h.link_ok);
  EXPECT_NE(h.reason.find("link silent"), std::string::npos);
  s = fresh();
  s.heartbeat_age_s = 3.5;
  EXPECT_NE(assess_health(p, v, s, hovering()).reason.find("HEARTBEAT"), std::string::npos);
  Measurement m = hovering();
  m.pose_valid = false;
  EXPECT_NE(assess_health(p, v, fresh(), m).reason.find("pose"), std::string::npos);
  m = hovering();
  m.p_W_m.x() = v.admittance.geofence.max_W_m.x() + p.geofence_margin_m + 0.01;
  EXPECT_NE(assess_health(p, v, fresh(), m).reason.find("geofence"), std::string::npos);
  m = hovering();
  m.R_WB = Rx(1.1);
  EXPECT_NE(assess_health(p, v, fresh(), m).reason.find("tilt"), std::string::npos);
  m = hovering();
  m.p_W_m.y() = std::nan("");
  EXPECT_FALSE(assess_health(p, v, fresh(), m).state_sane);
}

TEST(LinkFailsafe, SilentLinkHoldsThenLands) {
  const LinkFailsafeParams p;
  LinkFailsafe f(p, default_vehicle_params());
  const Measurement m = hovering();
  f.update(1.0, fresh(), m, 0.0);
  EXPECT_EQ(f.state(), FailsafeState::Nominal);
  LinkStatus s = fresh();
  s.link_age_s = 0.49;
  f.update(1.49, s, m, 0.0);
  EXPECT_EQ(f.state(), FailsafeState::Nominal);
  s.link_age_s = 0.51;
  f.update(1.51, s, m, 0.0);
  EXPECT_EQ(f.state(), FailsafeState::Hold);
  s.link_age_s = 0.51 + p.hold_to_land_s - 0.01;
  f.update(1.51 + p.hold_to_land_s - 0.01, s, m, 0.0);
  EXPECT_EQ(f.state(), FailsafeState::Hold);
  s.link_age_s = 0.51 + p.hold_to_land_s + 0.001;
  f.update(1.51 + p.hold_to_land_s + 0.001, s, m, 0.0);
  EXPECT_EQ(f.state(), FailsafeState::Land);
  EXPECT_EQ(kinds(f), (std::vector<LinkEventKind>{LinkEventKind::HoldEntered, LinkEventKind::LandEntered}));
  // in any failsafe every button reads released (the reference does not move)
  Measurement pressed = hovering();
  pressed.ring[2].active = true;
  f.apply_mask(pressed);
  EXPECT_FALSE(pressed.ring[2].active);
  // Land is not left by a returning link
  f.update(6.0, fresh(), m, 0.0);
  EXPECT_EQ(f.state(), FailsafeState::Land);
}

TEST(LinkFailsafe, HoldIsLatchedUntilTheOperatorResumesWithAHealthyLink) {
  LinkFailsafe f(LinkFailsafeParams{}, default_vehicle_params());
  LinkStatus s = fresh();
  s.link_age_s = 0.6;
  f.update(1.0, s, hovering(), 0.0);
  ASSERT_EQ(f.state(), FailsafeState::Hold);
  f.update(1.1, fresh(), hovering(), 0.0);  // the link is back
  EXPECT_EQ(f.state(), FailsafeState::Hold);
  LinkHealth bad;
  EXPECT_FALSE(f.resume(1.1, bad));
  EXPECT_TRUE(f.resume(1.1, assess_health(LinkFailsafeParams{}, default_vehicle_params(), fresh(), hovering())));
  EXPECT_EQ(f.state(), FailsafeState::Nominal);
}

TEST(LinkFailsafe, PoseLossLands) {
  LinkFailsafe f(LinkFailsafeParams{}, default_vehicle_params());
  Measurement m = hovering();
  m.pose_valid = false;
  f.update(1.0, fresh(), m, 0.0);
  EXPECT_EQ(f.state(), FailsafeState::Land);
  EXPECT_TRUE(f.pose_lost());
  EXPECT_EQ(kinds(f), (std::vector<LinkEventKind>{LinkEventKind::LandEntered}));
}

TEST(LinkFailsafe, LeavingTheGeofenceLandsAndIsReported) {
  const VehicleParams v = default_vehicle_params();
  LinkFailsafe f(LinkFailsafeParams{}, v);
  Measurement m = hovering();
  m.p_W_m.z() = v.admittance.geofence.max_W_m.z() + 0.6;
  f.update(1.0, fresh(), m, 0.0);
  EXPECT_EQ(f.state(), FailsafeState::Land);
  EXPECT_EQ(kinds(f), (std::vector<LinkEventKind>{LinkEventKind::GeofenceViolation, LinkEventKind::LandEntered}));
}

TEST(LinkFailsafe, StuckButtonWithoutResidualIsMaskedAndReleased) {
  const LinkFailsafeParams p;  // 2 s, F_sa of the paper ring 0.5 N
  const VehicleParams v = default_vehicle_params();
  LinkFailsafe f(p, v);
  Measurement m = hovering();
  m.ring[4].active = true;  // s5 reads pressed, but nothing pushes (|F̂_ext| = 0.1 N)
  double t = 0.0;
  for (; t < p.stuck_button_s - 0.01; t += 0.002) f.update(t, fresh(), m, 0.1);
  EXPECT_EQ(f.button_mask(), 0u);
  for (; t < p.stuck_button_s + 0.01; t += 0.002) f.update(t, fresh(), m, 0.1);
  EXPECT_EQ(f.button_mask(), 1u << 4);
  Measurement seen = m;
  f.apply_mask(seen);
  EXPECT_FALSE(seen.ring[4].active);
  std::vector<LinkEvent> ev;
  f.drain_events(ev);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].kind, LinkEventKind::ButtonMasked);
  EXPECT_EQ(ev[0].sensor, 5);
  EXPECT_EQ(f.state(), FailsafeState::Nominal);  // masking is not a failsafe
  // released: unmasked, reported
  m.ring[4].active = false;
  f.update(t, fresh(), m, 0.1);
  EXPECT_EQ(f.button_mask(), 0u);
  f.drain_events(ev);
  EXPECT_EQ(ev.back().kind, LinkEventKind::ButtonUnmasked);
}

TEST(LinkFailsafe, APressTheResidualExplainsIsNeverMasked) {
  const LinkFailsafeParams p;
  LinkFailsafe f(p, default_vehicle_params());
  Measurement m = hovering();
  m.ring[2].active = true;
  // a long push: the residual shows ~2 N after the observer's 0.2 s rise
  for (double t = 0.0; t < 3 * p.stuck_button_s; t += 0.002) f.update(t, fresh(), m, t < 0.2 ? 0.2 : 2.0);
  EXPECT_EQ(f.button_mask(), 0u);
}

TEST(LinkFailsafe, KillIsTerminalUntilReset) {
  LinkFailsafe f(LinkFailsafeParams{}, default_vehicle_params());
  f.kill(1.0);
  EXPECT_EQ(f.state(), FailsafeState::Killed);
  f.land(1.1);
  LinkStatus s = fresh();
  s.link_age_s = 1.0;
  f.update(1.2, s, hovering(), 0.0);
  EXPECT_EQ(f.state(), FailsafeState::Killed);
  EXPECT_EQ(kinds(f), (std::vector<LinkEventKind>{LinkEventKind::Killed}));
  f.reset(2.0);
  EXPECT_EQ(f.state(), FailsafeState::Nominal);
}

TEST(HardwareOps, ParseTheServerOps) {
  EXPECT_EQ(parse_hardware_op("backend", "hardware"), HardwareOp::SwitchToHardware);
  EXPECT_EQ(parse_hardware_op("backend", "sim"), HardwareOp::SwitchToSim);
  EXPECT_EQ(parse_hardware_op("arm"), HardwareOp::Arm);
  EXPECT_EQ(parse_hardware_op("disarm"), HardwareOp::Disarm);
  EXPECT_EQ(parse_hardware_op("land"), HardwareOp::Land);
  EXPECT_EQ(parse_hardware_op("kill"), HardwareOp::Kill);
  EXPECT_FALSE(parse_hardware_op("backend", "moon").has_value());
  EXPECT_FALSE(parse_hardware_op("launch").has_value());
  EXPECT_NE(validate_link_failsafe_params(LinkFailsafeParams{.link_silent_s = 0.0}).find("link_silent_s"),
            std::string::npos);
}

// End to end over UDP on loopback (127.0.0.1 only): the ground side's HardwareLink
// (MavlinkBackend + the paper's Stack + failsafe) flies the vehicle emulator (Bullet plant
// + PX4-like flight controller + ring companion + motion capture), in lockstep sim time.
#include <gtest/gtest.h>

#include <cmath>

#include "engine/world.hpp"
#include "tests/server/hardware_rig.hpp"

using namespace phui;
using mavlink::LinkEventKind;
namespace mav = phui::mavlink::mav;

namespace {

// switch + arm + take-off to 1 m + settle: returns the hover point
Vec3 take_off(test::HardwareRig& rig) {
  rig.run_for(1.5);  // link up, setpoints (zero thrust) streaming, mocap flowing
  const auto health = rig.hw->health(rig.t);
  EXPECT_TRUE(health.healthy()) << health.reason;
  EXPECT_TRUE(rig.hw->request("backend", "hardware", rig.t).ok);
  const auto arm = rig.hw->request("arm", "", rig.t);
  EXPECT_TRUE(arm.ok) << arm.message;
  rig.run_for(7.0);
  return rig.emu->truth().p_W_m;
}

}  // namespace

TEST(HardwareE2e, ArmingRefusedWithoutOperatorCommand) {
  test::HardwareRig rig;
  rig.run_for(3.0);
  // three seconds of a healthy link: setpoints streamed, no arming/mode command sent
  EXPECT_GT(rig.elink->stats().setpoints_rx, 200u);
  EXPECT_EQ(rig.elink->stats().commands_rx, 0u);
  EXPECT_EQ(rig.hw->backend().commands_sent(), 0u);
  EXPECT_FALSE(rig.emu->armed());
  EXPECT_NEAR(rig.emu->truth().p_W_m.z(), 0.05, 0.01);  // still on the ground
  // arming before the switch to hardware is refused here, nothing is sent
  const auto r = rig.hw->request("arm", "", rig.t);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.code, "not_on_hardware");
  rig.run_for(0.5);
  EXPECT_EQ(rig.elink->stats().commands_rx, 0u);
  // switched but not armed: still nothing
  EXPECT_TRUE(rig.hw->request("backend", "hardware", rig.t).ok);
  rig.run_for(2.0);
  EXPECT_EQ(rig.elink->stats().commands_rx, 0u);
  EXPECT_FALSE(rig.emu->armed());
  EXPECT_FALSE(rig.hw->backend().status(rig.t).armed);
}

TEST(HardwareE2e, HoverInOffboard) {
  test::HardwareRig rig;
  const Vec3 p0 = rig.emu->truth().p_W_m;
  const Vec3 p = take_off(rig);
  SCOPED_TRACE(rig.event_list());
  // order: switch, offboard requested and accepted, then (only then) arm, vehicle armed
  const int sw = rig.index_of(LinkEventKind::BackendSwitched);
  const int mode_sent = rig.index_of(LinkEventKind::CommandSent, mav::kCmdDoSetMode);
  const int mode_ok = rig.index_of(LinkEventKind::CommandAccepted, mav::kCmdDoSetMode);
  const int arm_sent = rig.index_of(LinkEventKind::CommandSent, mav::kCmdComponentArmDisarm);
  const int arm_ok = rig.index_of(LinkEventKind::CommandAccepted, mav::kCmdComponentArmDisarm);
  const int armed = rig.index_of(LinkEventKind::VehicleArmed);
  ASSERT_GE(sw, 0);
  EXPECT_LT(sw, mode_sent);
  EXPECT_LT(mode_sent, mode_ok);
  EXPECT_LT(mode_ok, arm_sent);
  EXPECT_LT(arm_sent, arm_ok);
  EXPECT_LT(arm_ok, armed);
  EXPECT_EQ(rig.emu->mode(), EmulatorMode::Offboard);
  EXPECT_TRUE(rig.hw->backend().status(rig.t).offboard);
  // hovering 1 m above the start (take-off 3 s + 4 s to settle): position error well
  // inside the tracker's tolerance, at rest
  EXPECT_NEAR(p.x(), p0.x(), 0.05);
  EXPECT_NEAR(p.y(), p0.y(), 0.05);
  EXPECT_NEAR(p.z(), p0.z() + 1.0, 0.05);
  EXPECT_LT(rig.emu->truth().v_W_mps.norm(), 0.05);
  // the ground side's estimate agrees with the truth (mocap + IMU fused)
  EXPECT_LT((rig.hw->measurement().p_W_m - p).norm(), 0.01);
  EXPECT_EQ(rig.hw->failsafe_state(), mavlink::FailsafeState::Nominal);
}

namespace {

struct PushOutcome {
  Vec3 displacement_W_m = Vec3::Zero();  // 4 s after the push started
  double max_F_int_N = 0.0;              // |Σ F̂_int| seen by the stack
  bool button_seen = false;              // sensor 3 active in the stack's measurement
};

AvatarAction push_s3(double start_s) {
  AvatarAction a;
  a.kind = AvatarActionKind::PushSensor;
  a.sensor = 3;  // on +Y, pushes along -Y (PAPER-NOTES §7)
  a.force_N = 2.0;
  a.duration_s = 1.5;
  a.start_s = start_s;
  a.follow = true;  // a person walking with the vehicle: the force stays while it yields
  return a;
}

AvatarDef hand_beside(const Vec3& hover) {
  AvatarDef a;
  a.home_W_m = hover + Vec3(0.0, 0.6, 0.0);
  a.body_W_m = Vec3(hover.x(), hover.y() + 1.0, 0.0);
  return a;
}

}  // namespace

TEST(HardwareE2e, PushOnTheRingMovesTheVehicleAsInSimulation) {
  // the hand waits beside the hover point (1 m above the landed start)
  VehicleEmulatorDef def = test::default_emulator_def();
  const Vec3 hover_guess(0.0, 0.0, 1.05);
  def.avatar = hand_beside(hover_guess);

  // ---- hardware path: emulator + MAVLink + ground-side stack
  test::HardwareRig rig(def);
  const Vec3 hover = take_off(rig);
  const double t_push = rig.t + 0.1;
  ASSERT_EQ(rig.emu->schedule_push(push_s3(t_push)), "");
  PushOutcome hw;
  while (rig.t < t_push + 4.0) {
    rig.tick();
    hw.max_F_int_N = std::max(hw.max_F_int_N, rig.hw->stack().telemetry().F_int_W.norm());
    hw.button_seen = hw.button_seen || rig.hw->measurement().ring[2].active;
  }
  hw.displacement_W_m = rig.emu->truth().p_W_m - hover;
  EXPECT_EQ(rig.find(LinkEventKind::ButtonMasked), nullptr) << "a real push must not be masked as stuck";

  // ---- pure simulation: the same vehicle, Stack control, same push from the same hover
  World world(def.world);
  VehicleDef vd = def.vehicle;
  vd.p_W_m = hover;
  vd.trajectory.kind = TrajectoryKind::Hover;
  vd.trajectory.position_W_m = hover;
  vd.sensors.mode = SensorMode::Truth;
  const VehicleId vid = world.add_vehicle(vd).value();
  const AvatarId aid = world.add_avatar(hand_beside(hover)).value();
  world.step_for(1.0);
  const double ts_push = world.time_s() + 0.1;
  AvatarAction a = push_s3(ts_push);
  a.vehicle = vid;
  ASSERT_EQ(world.act(aid, a), "");
  const Vec3 p_sim0 = world.vehicle(vid).p_W_m;
  PushOutcome sim;
  while (world.time_s() < ts_push + 4.0) {
    world.step();
    sim.max_F_int_N = std::max(sim.max_F_int_N, world.vehicle(vid).telemetry.F_int_W.norm());
  }
  sim.displacement_W_m = world.vehicle(vid).p_W_m - p_sim0;

  SCOPED_TRACE("hw displacement " + std::to_string(hw.displacement_W_m.x()) + " " +
               std::to_string(hw.displacement_W_m.y()) + " " + std::to_string(hw.displacement_W_m.z()) +
               ", sim " + std::to_string(sim.displacement_W_m.x()) + " " + std::to_string(sim.displacement_W_m.y()) +
               " " + std::to_string(sim.displacement_W_m.z()));
  RecordProperty("hw_displacement_y_m", std::to_string(hw.displacement_W_m.y()));
  RecordProperty("sim_displacement_y_m", std::to_string(sim.displacement_W_m.y()));
  // the press reached the ground side as BUTTON_CHANGE and was taken as interaction
  EXPECT_TRUE(hw.button_seen);
  EXPECT_GT(hw.max_F_int_N, 1.0);  // a 2 N push, F_sa = 0.5 N
  EXPECT_GT(sim.max_F_int_N, 1.0);
  // the vehicle yields along the push (-Y) in both; same direction, similar magnitude
  // (the inner loops differ: PX4-like attitude loop vs the tracker's torque)
  EXPECT_LT(sim.displacement_W_m.y(), -0.2);
  EXPECT_LT(hw.displacement_W_m.y(), -0.2);
  EXPECT_GT(hw.displacement_W_m.normalized().dot(sim.displacement_W_m.normalized()), 0.9);
  const double ratio = hw.displacement_W_m.norm() / sim.displacement_W_m.norm();
  EXPECT_GT(ratio, 0.5);
  EXPECT_LT(ratio, 2.0);
}

TEST(HardwareE2e, DeadRadioTriggersHoldThenLandWithinHalfASecond) {
  test::HardwareRig rig;
  take_off(rig);
  const auto n_before = rig.events.size();
  const double t_kill = rig.t;
  rig.elink->kill_mavlink();  // the vehicle flies on, the motion capture still streams
  rig.run_until([&] { return rig.emu->landed() && !rig.emu->armed(); }, 12.0);
  SCOPED_TRACE(rig.event_list());
  const double tol = 2 * rig.dt;
  // ground side: link lost within 0.5 s (the link timeout), hold at once, land 2 s later
  const auto* lost = rig.find(LinkEventKind::LinkLost, 0, t_kill);
  const auto* hold = rig.find(LinkEventKind::HoldEntered, 0, t_kill);
  const auto* land = rig.find(LinkEventKind::LandEntered, 0, t_kill);
  ASSERT_NE(lost, nullptr);
  ASSERT_NE(hold, nullptr);
  ASSERT_NE(land, nullptr);
  EXPECT_LE(lost->t_s - t_kill, 0.5 + tol);
  EXPECT_GE(lost->t_s - t_kill, 0.5 - 0.02);  // not before the timeout (telemetry at 100 Hz)
  EXPECT_NEAR(hold->t_s, lost->t_s, tol);
  EXPECT_NEAR(land->t_s - hold->t_s, mavlink::HardwareLinkConfig{}.failsafe.hold_to_land_s, tol);
  EXPECT_LT(rig.index_of(LinkEventKind::LinkLost, 0, t_kill), rig.index_of(LinkEventKind::HoldEntered, 0, t_kill));
  EXPECT_LT(rig.index_of(LinkEventKind::HoldEntered, 0, t_kill), rig.index_of(LinkEventKind::LandEntered, 0, t_kill));
  EXPECT_EQ(rig.find(LinkEventKind::PoseLost, 0, t_kill), nullptr) << "the mocap kept streaming";
  EXPECT_GT(rig.events.size(), n_before);
  // vehicle side: its own offboard-loss failsafe (COM_OF_LOSS_T = 1 s): hold, land, disarm
  const auto* e_hold = rig.find_emu("mode hold", t_kill);
  const auto* e_land = rig.find_emu("mode land", t_kill);
  ASSERT_NE(e_hold, nullptr);
  ASSERT_NE(e_land, nullptr);
  EXPECT_NEAR(e_hold->t_s - t_kill, 1.0, 0.01);
  EXPECT_NEAR(e_land->t_s - e_hold->t_s, 2.0, 0.01);
  EXPECT_TRUE(rig.emu->landed());
  EXPECT_FALSE(rig.emu->armed());
}

TEST(HardwareE2e, EmulatorGoneEntirelyLandsOnPoseLossThenReportsLinkLoss) {
  test::HardwareRig rig;
  take_off(rig);
  const double t_kill = rig.t;
  rig.elink.reset();  // MAVLink and motion capture both gone
  rig.run_for(1.0);
  SCOPED_TRACE(rig.event_list());
  const double pose_timeout = mavlink::MavlinkBackendConfig{}.estimator.pose_timeout_s;
  const auto* pose = rig.find(LinkEventKind::PoseLost, 0, t_kill);
  const auto* land = rig.find(LinkEventKind::LandEntered, 0, t_kill);
  const auto* lost = rig.find(LinkEventKind::LinkLost, 0, t_kill);
  ASSERT_NE(pose, nullptr);
  ASSERT_NE(land, nullptr);
  ASSERT_NE(lost, nullptr);
  EXPECT_LE(pose->t_s - t_kill, pose_timeout + 2 * rig.dt);
  EXPECT_NEAR(land->t_s, pose->t_s, 2 * rig.dt);
  EXPECT_LE(lost->t_s - t_kill, 0.5 + 2 * rig.dt);
  EXPECT_LT(rig.index_of(LinkEventKind::LandEntered, 0, t_kill), rig.index_of(LinkEventKind::LinkLost, 0, t_kill));
  // without a pose the stack cannot fly: the autopilot is told to land by itself
  EXPECT_NE(rig.find(LinkEventKind::CommandSent, mav::kCmdNavLand, t_kill), nullptr);
  // Land outranks Hold: the link loss does not bring the failsafe back to Hold
  EXPECT_EQ(rig.find(LinkEventKind::HoldEntered, 0, t_kill), nullptr);
  EXPECT_EQ(rig.hw->failsafe_state(), mavlink::FailsafeState::Land);
}

TEST(HardwareE2e, KillStopsTheMotors) {
  test::HardwareRig rig;
  take_off(rig);
  const auto r = rig.hw->request("kill", "", rig.t);
  EXPECT_TRUE(r.ok);
  rig.run_for(0.3);
  SCOPED_TRACE(rig.event_list());
  EXPECT_NE(rig.find(LinkEventKind::Killed), nullptr);
  EXPECT_NE(rig.find(LinkEventKind::CommandAccepted, mav::kCmdComponentArmDisarm, rig.t - 0.3), nullptr);
  EXPECT_FALSE(rig.emu->armed());
  EXPECT_NE(rig.find(LinkEventKind::VehicleDisarmed), nullptr);
  for (const double u : rig.emu->outputs()) EXPECT_EQ(u, 0.0);
  // after a kill, arming is refused until the vehicle is switched again
  EXPECT_EQ(rig.hw->request("arm", "", rig.t).code, "killed");
}

// `arm` waits for the offboard ACK; a switch back to sim meanwhile cancels it, and says so
// (an arm request is never dropped silently)
TEST(HardwareE2e, ArmCancelledBySwitchingBackBeforeTheOffboardAck) {
  test::HardwareRig rig;
  rig.run_for(1.5);
  ASSERT_TRUE(rig.hw->request("backend", "hardware", rig.t).ok);
  const double t_arm = rig.t;
  ASSERT_TRUE(rig.hw->request("arm", "", rig.t).ok);
  ASSERT_TRUE(rig.hw->request("backend", "sim", rig.t).ok);  // before any ACK can arrive
  rig.run_for(1.0);
  SCOPED_TRACE(rig.event_list());
  ASSERT_NE(rig.find(LinkEventKind::CommandAccepted, mav::kCmdDoSetMode, t_arm), nullptr);
  const auto* refused = rig.find(LinkEventKind::RequestRefused, 0, t_arm);
  ASSERT_NE(refused, nullptr);
  EXPECT_EQ(refused->detail, "arm: switched back to sim before offboard was accepted, arming not sent");
  EXPECT_EQ(rig.find(LinkEventKind::CommandSent, mav::kCmdComponentArmDisarm, t_arm), nullptr);
  EXPECT_EQ(rig.elink->stats().commands_rx, 1u);  // the mode switch only
  EXPECT_FALSE(rig.emu->armed());
}

// PX4 denies offboard without a setpoint stream over the last second; an `arm` right after
// the link comes up waits for offboard_warmup_s of stream, then switches and arms
TEST(HardwareE2e, ArmRightAfterLinkUpWaitsForTheSetpointStream) {
  test::HardwareRig rig;
  ASSERT_TRUE(rig.run_until([&] { return rig.hw->health(rig.t).healthy(); }, 3.0));
  const auto* up = rig.find(LinkEventKind::LinkUp);
  ASSERT_NE(up, nullptr);
  const double t_up = up->t_s;
  ASSERT_LT(rig.t - t_up, 0.9) << "healthy too late for this test";
  ASSERT_TRUE(rig.hw->request("backend", "hardware", rig.t).ok);
  const auto arm = rig.hw->request("arm", "", rig.t);
  ASSERT_TRUE(arm.ok);
  EXPECT_NE(arm.message.find("the setpoint stream warms up first"), std::string::npos) << arm.message;
  ASSERT_TRUE(rig.run_until([&] { return rig.emu->armed(); }, 3.0)) << rig.event_list();
  SCOPED_TRACE(rig.event_list());
  const auto* mode = rig.find(LinkEventKind::CommandSent, mav::kCmdDoSetMode);
  ASSERT_NE(mode, nullptr);
  EXPECT_GE(mode->t_s, t_up + mavlink::HardwareLinkConfig{}.offboard_warmup_s - 1e-9);
  EXPECT_LE(mode->t_s, t_up + mavlink::HardwareLinkConfig{}.offboard_warmup_s + 2.0 * rig.dt);
  EXPECT_EQ(rig.find(LinkEventKind::CommandRejected), nullptr);
  EXPECT_EQ(rig.find(LinkEventKind::RequestRefused), nullptr);
}

TEST(HardwareE2e, ArmWaitingForTheStreamIsCancelledBySwitchingBack) {
  test::HardwareRig rig;
  ASSERT_TRUE(rig.run_until([&] { return rig.hw->health(rig.t).healthy(); }, 3.0));
  ASSERT_TRUE(rig.hw->request("backend", "hardware", rig.t).ok);
  ASSERT_TRUE(rig.hw->request("arm", "", rig.t).ok);
  rig.run_for(0.1);
  ASSERT_TRUE(rig.hw->request("backend", "sim", rig.t).ok);
  rig.run_for(2.0);
  SCOPED_TRACE(rig.event_list());
  const auto* refused = rig.find(LinkEventKind::RequestRefused);
  ASSERT_NE(refused, nullptr);
  EXPECT_EQ(refused->detail, "arm: switched back to sim during the setpoint warm-up, arming not sent");
  EXPECT_EQ(rig.find(LinkEventKind::CommandSent), nullptr);  // neither mode switch nor arm
  EXPECT_EQ(rig.elink->stats().commands_rx, 0u);
  EXPECT_FALSE(rig.emu->armed());
}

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

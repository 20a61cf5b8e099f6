// MavlinkBackend against a scripted fake flight controller over a loopback UDP pair
// (127.0.0.1 only). Time is a virtual clock advanced by the test: rates are counted in
// the backend's own time base, not measured on the machine.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <vector>

#include "server/mavlink/mavlink_backend.hpp"
#include "server/mavlink/mavlink_messages.hpp"
#include "server/mavlink/ned_nwu.hpp"
#include "server/mavlink/udp_transport.hpp"
#include "vehicles/mixer.hpp"

using namespace phui;
using namespace phui::mavlink;

namespace {

// The far end: a UDP socket, a parser, and what it received.
struct FakeFc {
  std::unique_ptr<UdpTransport> udp;
  Parser parser;
  std::vector<std::pair<double, Frame>> frames;  // (virtual receive time, frame)
  uint8_t seq = 0;

  FakeFc() {
    UdpConfig c;
    c.bind = {"127.0.0.1", 0};
    auto u = UdpTransport::open(c);
    EXPECT_TRUE(u.ok()) << u.error();
    udp = std::move(u).value();
  }
  void receive(double t) {
    std::array<uint8_t, 2048> buf{};
    for (;;) {
      const long n = udp->read(buf);
      if (n <= 0) break;
      const auto on = [&](const Frame& f) {
        Frame copy = f;
        copy.raw = {};
        frames.emplace_back(t, copy);
      };
      parser.feed(std::span<const uint8_t>(buf.data(), static_cast<std::size_t>(n)), on);
      parser.finish(on);
    }
  }
  template <class M>
  void send(const M& msg, uint8_t compid = 1) {
    std::array<uint8_t, kMaxPacketLen> buf{};
    const auto r = encode(msg, FrameIds{seq++, 1, compid, 0}, buf);
    ASSERT_TRUE(r.ok());
    ASSERT_TRUE(udp->write(std::span<const uint8_t>(buf.data(), r.size)));
  }
  template <class M>
  std::vector<std::pair<double, M>> received() const {
    std::vector<std::pair<double, M>> out;
    for (const auto& [t, f] : frames)
      if (auto m = decode<M>(f)) out.emplace_back(t, *m);
    return out;
  }
  void heartbeat(bool armed, uint32_t custom_mode) {
    Heartbeat hb;
    hb.type = mav::kTypeQuadrotor;
    hb.autopilot = mav::kAutopilotPx4;
    hb.base_mode = static_cast<uint8_t>(mav::kModeFlagCustomModeEnabled | (armed ? mav::kModeFlagSafetyArmed : 0));
    hb.custom_mode = custom_mode;
    hb.system_status = mav::kStateStandby;
    send(hb);
  }
};

struct Bench {
  FakeFc fc;
  std::unique_ptr<MavlinkBackend> backend;
  VehicleParams vehicle = default_vehicle_params();
  double t = 0.0;
  std::vector<LinkEvent> events;

  explicit Bench(MavlinkBackendConfig cfg = {}) {
    UdpConfig c;
    c.bind = {"127.0.0.1", 0};
    c.peer = UdpEndpoint{"127.0.0.1", fc.udp->local_port()};
    auto u = UdpTransport::open(c);
    EXPECT_TRUE(u.ok()) << u.error();
    fc.udp->set_peer({"127.0.0.1", u.value()->local_port()});
    backend = std::make_unique<MavlinkBackend>(cfg, vehicle, std::move(u).value());
  }
  // one 500 Hz control tick: FC-side input first, then the backend
  void tick(const Command& cmd, double dt = 0.002) {
    t += dt;
    backend->poll(t);
    backend->measurement(t);
    backend->apply(cmd, t);
    backend->drain_events(events);
    fc.receive(t);
  }
  int count(LinkEventKind k, uint16_t command = 0) const {
    int n = 0;
    for (const auto& e : events) n += e.kind == k && (command == 0 || e.command == command);
    return n;
  }
};

Command hover_command(const VehicleParams& v) {
  Command c;
  c.motors_enabled = true;
  c.thrust_N = v.mass_kg * v.gravity_mps2;
  return c;
}

}  // namespace

TEST(MavlinkBackend, StreamsSetpointsOdometryAndHeartbeatAtTheirRates) {
  MavlinkBackendConfig cfg;  // setpoints 100 Hz, odometry 50 Hz, heartbeat 1 Hz
  Bench b(cfg);
  const Command c = hover_command(b.vehicle);
  // 3 s of 500 Hz control ticks with a 120 Hz mocap stream
  int k = 0;
  while (b.t < 3.0 - 1e-9) {
    if (k % 4 == 0 || k % 12 == 6) {  // 125 + 41.7 Hz: more poses than ODOMETRY may carry
      PoseSample s;
      s.t_s = b.t;
      s.p_W_m = Vec3(1.0, 2.0, 1.5);
      s.R_WB = Rz(0.3);
      b.backend->on_pose(s, b.t);
    }
    b.tick(c);
    ++k;
  }
  const auto sp = b.fc.received<SetAttitudeTarget>();
  const auto od = b.fc.received<Odometry>();
  const auto hb = b.fc.received<Heartbeat>();
  // counted on the backend's own clock (time_boot_ms / arrival in virtual time)
  const double T = 3.0;
  EXPECT_GE(sp.size() / T, 50.0);
  EXPECT_NEAR(sp.size() / T, cfg.setpoint_rate_Hz, 1.0);  // paced, not the 500 Hz of the loop
  EXPECT_GE(od.size() / T, 30.0);
  EXPECT_NEAR(od.size() / T, cfg.odometry_rate_Hz, 1.0);
  EXPECT_EQ(hb.size(), 3u);  // t = 0.002, 1.002, 2.002
  for (size_t i = 1; i < sp.size(); ++i) {
    const double gap_ms = double(sp[i].second.time_boot_ms) - double(sp[i - 1].second.time_boot_ms);
    EXPECT_LE(gap_ms, 1000.0 / 50.0) << "a setpoint gap above 20 ms at " << i;
  }
  // heartbeat: an onboard computer, not an autopilot; we never claim armed
  for (const auto& [tr, h] : hb) {
    EXPECT_EQ(h.type, mav::kTypeOnboardController);
    EXPECT_EQ(h.autopilot, mav::kAutopilotInvalid);
    EXPECT_EQ(h.base_mode & mav::kModeFlagSafetyArmed, 0);
  }
  // odometry frames and content (NWU (1, 2, 1.5) is NED (1, -2, -1.5))
  ASSERT_FALSE(od.empty());
  const Odometry& o = od.back().second;
  EXPECT_EQ(o.frame_id, 20);        // MAV_FRAME_LOCAL_FRD
  EXPECT_EQ(o.child_frame_id, 12);  // MAV_FRAME_BODY_FRD
  EXPECT_FLOAT_EQ(o.x, 1.0f);
  EXPECT_FLOAT_EQ(o.y, -2.0f);
  EXPECT_FLOAT_EQ(o.z, -1.5f);
  EXPECT_TRUE(std::isnan(o.vx));  // mocap measures pose only
  const auto R = R_WB_from_mavlink_q(o.q);
  ASSERT_TRUE(R.ok());
  EXPECT_NEAR(yaw_of(R.value()), 0.3, 1e-6);
  EXPECT_EQ(b.backend->status(b.t).setpoints_tx, sp.size());
}

TEST(MavlinkBackend, NeverSendsArmingOrModeCommandsWithoutAnExplicitCall) {
  Bench b;
  const Command c = hover_command(b.vehicle);
  for (int i = 0; i < 1500; ++i) {  // 3 s, with a flight controller that reports itself
    if (i % 50 == 0) b.fc.heartbeat(false, mav::px4_custom_mode(mav::kPx4MainModePosition));
    b.tick(c);
  }
  EXPECT_TRUE(b.fc.received<CommandLong>().empty());
  EXPECT_EQ(b.backend->commands_sent(), 0u);
  b.backend->arm(b.t);
  b.tick(c);
  const auto cmds = b.fc.received<CommandLong>();
  ASSERT_EQ(cmds.size(), 1u);
  EXPECT_EQ(cmds[0].second.command, mav::kCmdComponentArmDisarm);
  EXPECT_EQ(cmds[0].second.param1, 1.0f);
  EXPECT_EQ(cmds[0].second.param2, 0.0f);
  EXPECT_EQ(cmds[0].second.target_system, 1);
  EXPECT_EQ(cmds[0].second.target_component, 1);
}

TEST(MavlinkBackend, CommandsAreRetriedUntilAckedAndTimeOut) {
  MavlinkBackendConfig cfg;
  cfg.command_timeout_s = 0.3;
  cfg.command_retries = 3;
  Bench b(cfg);
  const Command c = hover_command(b.vehicle);
  // no ACK at all: 1 + 3 sends, confirmation 0, 1, 2, 3, then a timeout event
  b.backend->set_offboard(b.t);
  for (int i = 0; i < 1000; ++i) b.tick(c);
  const auto sent = b.fc.received<CommandLong>();
  ASSERT_EQ(sent.size(), 4u);
  for (size_t i = 0; i < sent.size(); ++i) {
    EXPECT_EQ(sent[i].second.command, mav::kCmdDoSetMode);
    EXPECT_EQ(sent[i].second.param1, 1.0f);  // MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    EXPECT_EQ(sent[i].second.param2, 6.0f);  // PX4 main mode OFFBOARD
    EXPECT_EQ(sent[i].second.confirmation, i);
    if (i > 0) {
      EXPECT_NEAR(sent[i].first - sent[i - 1].first, cfg.command_timeout_s, 0.003);
    }
  }
  EXPECT_EQ(b.count(LinkEventKind::CommandTimedOut, mav::kCmdDoSetMode), 1);
  EXPECT_FALSE(b.backend->command_pending(mav::kCmdDoSetMode));

  // DENIED: final, no resend, reported with the result
  b.fc.frames.clear();
  b.backend->arm(b.t);
  b.tick(c);
  CommandAck denied;
  denied.command = mav::kCmdComponentArmDisarm;
  denied.result = mav::kResultDenied;
  b.fc.send(denied);
  for (int i = 0; i < 500; ++i) b.tick(c);
  EXPECT_EQ(b.fc.received<CommandLong>().size(), 1u);
  ASSERT_EQ(b.count(LinkEventKind::CommandRejected, mav::kCmdComponentArmDisarm), 1);
  for (const auto& e : b.events) {
    if (e.kind == LinkEventKind::CommandRejected) {
      EXPECT_EQ(e.result, mav::kResultDenied);
    }
  }
  EXPECT_FALSE(b.backend->status(b.t).armed);

  // IN_PROGRESS holds off the retries; ACCEPTED then arms (before the next heartbeat)
  b.fc.frames.clear();
  b.backend->arm(b.t);
  b.tick(c);
  CommandAck progress = denied;
  progress.result = mav::kResultInProgress;
  b.fc.send(progress);
  for (int i = 0; i < 300; ++i) b.tick(c);  // 0.6 s > timeout: would have resent
  EXPECT_EQ(b.fc.received<CommandLong>().size(), 1u);
  CommandAck ok = denied;
  ok.result = mav::kResultAccepted;
  b.fc.send(ok);
  b.tick(c);
  EXPECT_EQ(b.count(LinkEventKind::CommandAccepted, mav::kCmdComponentArmDisarm), 1);
  EXPECT_TRUE(b.backend->status(b.t).armed);
  EXPECT_EQ(b.count(LinkEventKind::VehicleArmed), 1);
}

TEST(MavlinkBackend, KillIsAForceDisarmAndLandIsNavLand) {
  Bench b;
  const Command c = hover_command(b.vehicle);
  b.backend->kill(b.t);
  b.backend->land(b.t);
  b.tick(c);
  const auto cmds = b.fc.received<CommandLong>();
  ASSERT_EQ(cmds.size(), 2u);
  EXPECT_EQ(cmds[0].second.command, mav::kCmdComponentArmDisarm);
  EXPECT_EQ(cmds[0].second.param1, 0.0f);
  EXPECT_EQ(cmds[0].second.param2, 21196.0f);
  EXPECT_EQ(cmds[1].second.command, mav::kCmdNavLand);
}

TEST(MavlinkBackend, StreamedAttitudeIsTheDesiredAttitudeInNedFrd) {
  Bench b;
  Command c = hover_command(b.vehicle);
  // roll 0.1 (left side up: right wing down), pitch -0.2 about y_left (nose up), yaw 0.7
  // (nose toward west of north) in NWU/FLU
  c.R_WB_desired = R_from_rpy(0.1, -0.2, 0.7);
  b.tick(c);
  const auto sp = b.fc.received<SetAttitudeTarget>();
  ASSERT_EQ(sp.size(), 1u);
  const SetAttitudeTarget& s = sp[0].second;
  // in NED/FRD the same attitude is roll +0.1 (right wing down), pitch +0.2 (nose up),
  // yaw -0.7 (east-positive heading): Z-Y-X angles of the wire quaternion
  const Eigen::Quaterniond q(s.q[0], s.q[1], s.q[2], s.q[3]);
  const Mat3 R_ned = q.toRotationMatrix();
  EXPECT_NEAR(std::atan2(R_ned(2, 1), R_ned(2, 2)), 0.1, 1e-6);
  EXPECT_NEAR(-std::asin(R_ned(2, 0)), 0.2, 1e-6);
  EXPECT_NEAR(std::atan2(R_ned(1, 0), R_ned(0, 0)), -0.7, 1e-6);
  // and back through the one conversion: the tracker's attitude, to float precision
  const auto back = R_WB_from_mavlink_q(s.q);
  ASSERT_TRUE(back.ok());
  EXPECT_LT((back.value() - c.R_WB_desired).cwiseAbs().maxCoeff(), 1e-6);
  // thrust from the curve: ρ = m g with ρ_max = 4 k_f ω_max², k = 2 → sqrt(m g / ρ_max)
  const double rho_max = 4.0 * b.vehicle.k_f_N_per_radps2 * std::pow(b.vehicle.omega_max_radps, 2);
  EXPECT_NEAR(s.thrust, std::sqrt(b.vehicle.mass_kg * b.vehicle.gravity_mps2 / rho_max), 1e-6);
  EXPECT_EQ(s.type_mask, 0x07);  // body rates ignored: attitude + thrust
  // motors off: zero thrust, level attitude at the measured yaw
  c.motors_enabled = false;
  for (int i = 0; i < 10; ++i) b.tick(c);
  EXPECT_EQ(b.fc.received<SetAttitudeTarget>().back().second.thrust, 0.0f);
}

TEST(MavlinkBackend, DirectModeStreamsRotorOutputsAndTheWrench) {
  MavlinkBackendConfig cfg;
  cfg.setpoint_mode = SetpointMode::Direct;
  Bench b(cfg);
  Command c = hover_command(b.vehicle);
  c.rotor_speed_radps = {400.0, 500.0, 600.0, 700.0};
  c.torque_B_Nm = Vec3(0.1, 0.2, 0.3);
  b.tick(c);
  const auto out = b.fc.received<ActuatorOutputStatus>();
  ASSERT_EQ(out.size(), 1u);
  const auto& a = out[0].second;
  EXPECT_EQ(a.active, 8u);
  // PX4 quad-X output order: front-right, back-left, front-left, back-right = rotors 3, 1, 0, 2
  const ThrustCurve& curve = b.backend->thrust_curve();
  const int rotor_of_output[4] = {3, 1, 0, 2};
  for (int j = 0; j < 4; ++j)
    EXPECT_NEAR(curve.omega_from_output(a.actuator[j]), c.rotor_speed_radps[rotor_of_output[j]], 1e-3);
  EXPECT_FLOAT_EQ(a.actuator[4], static_cast<float>(c.thrust_N));
  EXPECT_FLOAT_EQ(a.actuator[5], 0.1f);   // τ_x: x agrees
  EXPECT_FLOAT_EQ(a.actuator[6], -0.2f);  // τ_y: FRD y = -FLU y
  EXPECT_FLOAT_EQ(a.actuator[7], -0.3f);
}

TEST(MavlinkBackend, ButtonChangeFillsTheRingReadings) {
  Bench b;
  const Command c = hover_command(b.vehicle);
  ButtonChange bc;
  bc.state = 0b00100101;  // sensors 1, 3 and 6
  b.fc.send(bc, 192);     // from the ring's companion computer
  b.tick(c);
  const Measurement& m = b.backend->measurement(b.t);
  ASSERT_EQ(m.n_sensors, 8);
  for (int i = 0; i < 8; ++i) {
    const bool expect = (i == 0 || i == 2 || i == 5);
    EXPECT_EQ(m.ring[i].active, expect) << "sensor " << i + 1;
    EXPECT_EQ(m.ring[i].level, expect ? 1 : 0);
  }
  // a companion that falls silent cannot leave buttons pressed
  for (int i = 0; i < 600; ++i) b.tick(c);  // 1.2 s > button_timeout_s
  for (int i = 0; i < 8; ++i) EXPECT_FALSE(b.backend->measurement(b.t).ring[i].active);
}

TEST(MavlinkBackend, ActuatorOutputsGiveTheAppliedWrench) {
  Bench b;
  const Command c = hover_command(b.vehicle);
  const VehicleParams& v = b.vehicle;
  const ThrustCurve& curve = b.backend->thrust_curve();
  const MixerModel mixer = make_mixer_model(v);
  // hover outputs on all four: ρ = m g, τ = 0
  const double w_h = std::sqrt(v.mass_kg * v.gravity_mps2 / (4.0 * v.k_f_N_per_radps2));
  ActuatorOutputStatus ao;
  ao.active = 4;
  for (int j = 0; j < 4; ++j) ao.actuator[j] = static_cast<float>(curve.output_from_omega(w_h));
  b.fc.send(ao);
  b.tick(c);
  const Measurement& m = b.backend->measurement(b.t);
  ASSERT_TRUE(m.applied.valid);
  EXPECT_NEAR(m.applied.thrust_N, v.mass_kg * v.gravity_mps2, 1e-4);  // float outputs
  EXPECT_LT(m.applied.torque_B_Nm.norm(), 1e-5);
  // more on output 1 (front-right = rotor 3 at (+x, -y)): lifting the right side is a
  // negative roll about x_B (FLU), lifting the nose a negative pitch about y_B (left)
  ao.actuator[0] = static_cast<float>(curve.output_from_omega(w_h + 50.0));
  b.fc.send(ao);
  b.tick(c);
  std::array<double, 4> u{};
  for (int j = 0; j < 4; ++j) u[j] = ao.actuator[j];
  const auto w = curve.rotor_speeds_from_outputs(u);
  EXPECT_NEAR(w[3], w_h + 50.0, 1e-3);  // output 1 drives rotor 3 (front-right)
  const Vec4 expect = wrench_from_rotor_speeds(mixer, w);
  const Measurement& m2 = b.backend->measurement(b.t);
  EXPECT_NEAR(m2.applied.thrust_N, expect[0], 1e-9);
  EXPECT_LT((m2.applied.torque_B_Nm - expect.tail<3>()).norm(), 1e-9);
  EXPECT_LT(m2.applied.torque_B_Nm.x(), 0.0);
  EXPECT_LT(m2.applied.torque_B_Nm.y(), 0.0);
  // SERVO_OUTPUT_RAW carries the same through PWM (1000..2000 µs)
  ServoOutputRaw so;
  for (int j = 0; j < 4; ++j) so.servo_raw[j] = static_cast<uint16_t>(std::lround(curve.pwm_from_output(ao.actuator[j])));
  b.fc.send(so);
  b.tick(c);
  EXPECT_NEAR(b.backend->measurement(b.t).applied.thrust_N, expect[0], 0.05);  // 1 µs quantisation
  // outputs that stop arriving are not a wrench any more
  for (int i = 0; i < 150; ++i) b.tick(c);
  EXPECT_FALSE(b.backend->measurement(b.t).applied.valid);
}

TEST(MavlinkBackend, HeartbeatGivesArmedStateModeAndLinkHealth) {
  Bench b;
  const Command c = hover_command(b.vehicle);
  b.fc.heartbeat(true, mav::px4_custom_mode(mav::kPx4MainModeOffboard));
  b.tick(c);
  LinkStatus s = b.backend->status(b.t);
  EXPECT_TRUE(s.connected);
  EXPECT_TRUE(s.armed);
  EXPECT_TRUE(s.offboard);
  EXPECT_EQ(s.custom_mode, 6u << 16);
  EXPECT_EQ(b.count(LinkEventKind::LinkUp), 1);
  EXPECT_EQ(b.count(LinkEventKind::VehicleArmed), 1);
  // silence: link lost once the link timeout has passed, not before
  const double t_last = b.t;
  while (b.t < t_last + 0.49) b.tick(c);
  EXPECT_EQ(b.count(LinkEventKind::LinkLost), 0);
  while (b.t < t_last + 0.51) b.tick(c);
  EXPECT_EQ(b.count(LinkEventKind::LinkLost), 1);
  EXPECT_FALSE(b.backend->status(b.t).connected);
  // frames from another system id are not the vehicle
  Heartbeat other;
  other.type = mav::kTypeQuadrotor;
  std::array<uint8_t, kMaxPacketLen> buf{};
  const auto r = encode(other, FrameIds{0, 42, 1, 0}, buf);
  ASSERT_TRUE(b.fc.udp->write(std::span<const uint8_t>(buf.data(), r.size)));
  b.tick(c);
  EXPECT_FALSE(b.backend->status(b.t).connected);
}

TEST(MavlinkBackend, AutopilotPoseSourceConvertsNedToNwu) {
  MavlinkBackendConfig cfg;
  cfg.pose_source = PoseSource::Autopilot;
  Bench b(cfg);
  const Command c = hover_command(b.vehicle);
  LocalPositionNed lp;
  lp.x = 1.0f, lp.y = 2.0f, lp.z = -3.0f;   // 1 m north, 2 m east, 3 m up
  lp.vx = 0.5f, lp.vy = 0.0f, lp.vz = 0.25f;  // descending at 0.25 m/s
  AttitudeQuaternion aq;
  const auto q = mavlink_q_from_R_WB(Rz(0.5));
  aq.q1 = q[0], aq.q2 = q[1], aq.q3 = q[2], aq.q4 = q[3];
  aq.yawspeed = 0.2f;  // turning clockwise seen from above (FRD +r)
  b.fc.send(lp);
  b.fc.send(aq);
  b.tick(c);
  const Measurement& m = b.backend->measurement(b.t);
  EXPECT_TRUE(m.pose_valid);
  EXPECT_LT((m.p_W_m - Vec3(1.0, -2.0, 3.0)).norm(), 1e-6);
  EXPECT_LT((m.v_W_mps - Vec3(0.5, 0.0, -0.25)).norm(), 1e-6);
  EXPECT_NEAR(yaw_of(m.R_WB), 0.5, 1e-6);
  EXPECT_NEAR(m.omega_B_radps.z(), -0.2, 1e-6);
  for (int i = 0; i < 150; ++i) b.tick(c);  // 0.3 s > pose_timeout_s
  EXPECT_FALSE(b.backend->measurement(b.t).pose_valid);
  EXPECT_TRUE(b.backend->measurement(b.t).p_W_m.allFinite());
}

TEST(MavlinkBackend, RejectsBadConfigWithTheKeyName) {
  MavlinkBackendConfig cfg;
  cfg.setpoint_rate_Hz = 20.0;
  EXPECT_NE(validate_mavlink_backend_config(cfg).find("setpoint_rate_Hz"), std::string::npos);
  cfg = {};
  cfg.odometry_rate_Hz = 10.0;
  EXPECT_NE(validate_mavlink_backend_config(cfg).find("odometry_rate_Hz"), std::string::npos);
  cfg = {};
  cfg.thrust_curve.output_to_rotor = {0, 0, 1, 2};
  EXPECT_NE(validate_mavlink_backend_config(cfg).find("output_to_rotor"), std::string::npos);
  EXPECT_THROW(MavlinkBackend(cfg, default_vehicle_params(), nullptr), std::invalid_argument);
}

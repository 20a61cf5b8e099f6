// EmulatorLink (see emulator_link.hpp).
#include "server/mavlink/emulator_link.hpp"

#include <cmath>

#include "server/mavlink/link_event.hpp"
#include "server/mavlink/mavlink_messages.hpp"
#include "server/mavlink/ned_nwu.hpp"

namespace phui::mavlink {

namespace {
bool due(double t, double& next, double rate_Hz) {
  if (!(rate_Hz > 0.0) || t + 1e-9 < next) return false;
  const double period = 1.0 / rate_Hz;
  next = (t - next > period) ? t + period : next + period;
  return true;
}
uint8_t mav_result(EmulatorResult r) {
  switch (r) {
    case EmulatorResult::Accepted: return mav::kResultAccepted;
    case EmulatorResult::Denied: return mav::kResultDenied;
    case EmulatorResult::TemporarilyRejected: return mav::kResultTemporarilyRejected;
    case EmulatorResult::Unsupported: return mav::kResultUnsupported;
  }
  return mav::kResultFailed;
}
}  // namespace

Result<std::unique_ptr<EmulatorLink>> EmulatorLink::open(const EmulatorLinkConfig& config, VehicleEmulator& emulator) {
  using R = Result<std::unique_ptr<EmulatorLink>>;
  std::unique_ptr<EmulatorLink> l(new EmulatorLink(config, emulator));
  UdpConfig uc;
  uc.bind = config.listen;
  uc.peer = config.send_to;
  uc.learn_peer = false;  // telemetry goes where we were told, whoever sends commands
  auto udp = UdpTransport::open(uc);
  if (!udp) return R::failure("emulator: " + udp.error());
  l->udp_ = std::move(udp).value();
  if (config.mocap_to) {
    auto m = MocapUdpSender::open(*config.mocap_to, config.mocap_body_id);
    if (!m) return R::failure("emulator: " + m.error());
    l->mocap_ = std::move(m).value();
  }
  const double t = emulator.time_s();
  l->next_hb_ = l->next_att_ = l->next_lpos_ = l->next_imu_ = l->next_act_ = l->next_servo_ = l->next_btn_ =
      l->next_mocap_ = t;
  return R(std::move(l));
}

void EmulatorLink::kill_mavlink() { udp_.reset(); }

template <class M>
void EmulatorLink::send(const M& msg, uint8_t compid) {
  if (!udp_) return;
  std::array<uint8_t, kMaxPacketLen> buf{};
  uint8_t& seq = compid == config_.companion_compid ? companion_seq_ : seq_;
  const EncodeResult r = encode(msg, FrameIds{seq++, config_.sysid, compid, 0}, buf);
  if (r.ok() && udp_->write(std::span<const uint8_t>(buf.data(), r.size))) ++stats_.frames_tx;
}

void EmulatorLink::receive() {
  if (!udp_) return;
  std::array<uint8_t, 2048> buf{};
  const auto on_frame = [&](const Frame& f) { handle(f); };
  for (int k = 0; k < 1024; ++k) {
    const long n = udp_->read(buf);
    if (n < 0) continue;
    if (n == 0) break;
    parser_.feed(std::span<const uint8_t>(buf.data(), static_cast<std::size_t>(n)), on_frame);
    parser_.finish(on_frame);
  }
}

void EmulatorLink::handle(const Frame& f) {
  ++stats_.frames_rx;
  const double t = emu_.time_s();
  if (auto sp = decode<SetAttitudeTarget>(f)) {
    if (sp->target_system != 0 && sp->target_system != config_.sysid) return;
    auto R = R_WB_from_mavlink_q(sp->q);
    if (!R) return;
    const bool ignore_att = (sp->type_mask & mav::kIgnoreAttitude) != 0;
    const bool ignore_thrust = (sp->type_mask & mav::kIgnoreThrust) != 0;
    if (ignore_att || ignore_thrust) return;  // rate-only setpoints: not emulated
    emu_.on_attitude_setpoint(R.value(), sp->thrust);
    ++stats_.setpoints_rx;
    if (stats_.first_setpoint_rx_s < 0) stats_.first_setpoint_rx_s = t;
    stats_.last_setpoint_rx_s = t;
    stats_.last_setpoint_R_WB = R.value();
    stats_.last_setpoint_thrust = sp->thrust;
  } else if (auto ao = decode<ActuatorOutputStatus>(f)) {
    if (ao->active < static_cast<uint32_t>(kNumRotors)) return;
    std::array<double, kNumRotors> u{};
    for (int j = 0; j < kNumRotors; ++j) u[j] = ao->actuator[j];
    emu_.on_rotor_setpoint(u);
    ++stats_.rotor_setpoints_rx;
    if (stats_.first_setpoint_rx_s < 0) stats_.first_setpoint_rx_s = t;
    stats_.last_setpoint_rx_s = t;
  } else if (auto od = decode<Odometry>(f)) {
    ++stats_.odometry_rx;
    if (stats_.first_odometry_rx_s < 0) stats_.first_odometry_rx_s = t;
    stats_.last_odometry_rx_s = t;
    stats_.last_odometry_p_W_m = nwu_from_ned(Vec3(od->x, od->y, od->z));
    if (auto R = R_WB_from_mavlink_q(od->q)) stats_.last_odometry_R_WB = R.value();
  } else if (auto hb = decode<Heartbeat>(f)) {
    ++stats_.heartbeats_rx;
    if (stats_.first_heartbeat_rx_s < 0) stats_.first_heartbeat_rx_s = t;
    stats_.last_heartbeat_rx_s = t;
  } else if (auto c = decode<CommandLong>(f)) {
    if (c->target_system != config_.sysid || (c->target_component != config_.compid && c->target_component != 0)) return;
    ++stats_.commands_rx;
    EmulatorResult r = EmulatorResult::Unsupported;
    if (c->command == mav::kCmdComponentArmDisarm) {
      const bool force = std::abs(c->param2 - mav::kForceDisarmMagic) < 0.5f;
      if (c->param1 > 0.5f) {
        ++stats_.arm_commands_rx;
        r = emu_.arm();
      } else {
        r = emu_.disarm(force);
      }
    } else if (c->command == mav::kCmdDoSetMode) {
      ++stats_.mode_commands_rx;
      const bool custom = (static_cast<int>(c->param1) & mav::kModeFlagCustomModeEnabled) != 0;
      if (custom && std::lround(c->param2) == static_cast<long>(mav::kPx4MainModeOffboard)) r = emu_.set_offboard();
      else r = EmulatorResult::Unsupported;
    } else if (c->command == mav::kCmdNavLand) {
      r = emu_.land();
    }
    CommandAck ack;
    ack.command = c->command;
    ack.result = mav_result(r);
    ack.target_system = f.header.sysid;
    ack.target_component = f.header.compid;
    send(ack, config_.compid);
  }
}

void EmulatorLink::send_due(double t) {
  const VehicleSnapshot& s = emu_.truth();
  const auto ms = static_cast<uint32_t>(t * 1000.0);
  if (due(t, next_hb_, config_.heartbeat_rate_Hz)) {
    Heartbeat hb;
    hb.type = mav::kTypeQuadrotor;
    hb.autopilot = mav::kAutopilotPx4;
    hb.base_mode = static_cast<uint8_t>(mav::kModeFlagCustomModeEnabled | (emu_.armed() ? mav::kModeFlagSafetyArmed : 0));
    hb.custom_mode = emu_.px4_custom_mode();
    hb.system_status = emu_.armed() ? mav::kStateActive : mav::kStateStandby;
    send(hb, config_.compid);
    ++stats_.heartbeats_tx;
  }
  if (due(t, next_att_, config_.attitude_rate_Hz)) {
    AttitudeQuaternion a;
    a.time_boot_ms = ms;
    const auto q = mavlink_q_from_R_WB(s.R_WB);
    a.q1 = q[0], a.q2 = q[1], a.q3 = q[2], a.q4 = q[3];
    const Vec3 w = frd_from_flu(s.omega_B_radps);
    a.rollspeed = static_cast<float>(w.x());
    a.pitchspeed = static_cast<float>(w.y());
    a.yawspeed = static_cast<float>(w.z());
    send(a, config_.compid);
  }
  if (due(t, next_lpos_, config_.local_position_rate_Hz)) {
    LocalPositionNed l;
    l.time_boot_ms = ms;
    const Vec3 p = ned_from_nwu(s.p_W_m), v = ned_from_nwu(s.v_W_mps);
    l.x = static_cast<float>(p.x()), l.y = static_cast<float>(p.y()), l.z = static_cast<float>(p.z());
    l.vx = static_cast<float>(v.x()), l.vy = static_cast<float>(v.y()), l.vz = static_cast<float>(v.z());
    send(l, config_.compid);
  }
  if (due(t, next_imu_, config_.imu_rate_Hz)) {
    HighresImu imu;
    imu.time_usec = static_cast<uint64_t>(std::llround(t * 1e6));
    const Vec3 f = frd_from_flu(emu_.specific_force_B_mps2()), w = frd_from_flu(s.omega_B_radps);
    imu.xacc = static_cast<float>(f.x()), imu.yacc = static_cast<float>(f.y()), imu.zacc = static_cast<float>(f.z());
    imu.xgyro = static_cast<float>(w.x()), imu.ygyro = static_cast<float>(w.y()), imu.zgyro = static_cast<float>(w.z());
    imu.fields_updated = 0x3F;  // acc + gyro
    send(imu, config_.compid);
  }
  if (due(t, next_act_, config_.actuator_rate_Hz)) {
    ActuatorOutputStatus ao;
    ao.time_usec = static_cast<uint64_t>(std::llround(t * 1e6));
    ao.active = kNumRotors;
    for (int j = 0; j < kNumRotors; ++j) ao.actuator[j] = static_cast<float>(emu_.outputs()[j]);
    send(ao, config_.compid);
  }
  if (due(t, next_servo_, config_.servo_rate_Hz)) {
    ServoOutputRaw so;
    so.time_usec = static_cast<uint32_t>(std::llround(t * 1e6));
    for (int j = 0; j < kNumRotors; ++j)
      so.servo_raw[j] = static_cast<uint16_t>(std::lround(emu_.thrust_curve().pwm_from_output(emu_.outputs()[j])));
    send(so, config_.compid);
  }
  const uint8_t b = emu_.button_state();
  const bool changed = !buttons_sent_ || b != last_buttons_sent_;
  if (due(t, next_btn_, config_.button_repeat_Hz) || changed) {
    ButtonChange bc;
    bc.time_boot_ms = ms;
    bc.last_change_ms = static_cast<uint32_t>(emu_.buttons_last_change_s() * 1000.0);
    bc.state = b;
    send(bc, config_.companion_compid);
    last_buttons_sent_ = b;
    buttons_sent_ = true;
  }
  if (mocap_ && due(t, next_mocap_, config_.mocap_rate_Hz)) {
    if (mocap_->send(t, s.p_W_m, s.R_WB)) ++stats_.mocap_tx;
  }
}

void EmulatorLink::step_to(double t_s) {
  receive();
  // advance in onboard-loop-sized steps so telemetry leaves at its own rates
  const double dt = 0.002;
  while (emu_.time_s() < t_s - 1e-12) {
    const double next = std::min(t_s, emu_.time_s() + dt);
    emu_.step_to(next);
    send_due(emu_.time_s());
    receive();
  }
}

}  // namespace phui::mavlink

// MavlinkBackend (see mavlink_backend.hpp).
#include "server/mavlink/mavlink_backend.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "server/mavlink/mavlink_messages.hpp"
#include "server/mavlink/ned_nwu.hpp"

namespace phui::mavlink {

namespace {

constexpr double kNever = -1e300;
constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();

std::string num(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", x);
  return b;
}

// next due time of a periodic stream: keeps the long-run rate exact without bursting
// after a gap (a late call sends once, then the schedule restarts from now)
bool due(double t_s, double& next_s, double period_s) {
  if (t_s + 1e-9 < next_s) return false;
  next_s = (t_s - next_s > period_s) ? t_s + period_s : next_s + period_s;
  return true;
}

}  // namespace

const char* to_string(SetpointMode m) { return m == SetpointMode::Attitude ? "attitude" : "direct"; }
const char* to_string(PoseSource s) { return s == PoseSource::Mocap ? "mocap" : "autopilot"; }

std::string validate_mavlink_backend_config(const MavlinkBackendConfig& c) {
  const auto bad = [](const char* key, const char* rule, double v) {
    return std::string("mavlink.") + key + ": must be " + rule + " (got " + num(v) + ")";
  };
  if (!(c.setpoint_rate_Hz >= 50.0) || !(c.setpoint_rate_Hz <= 1000.0))
    return bad("setpoint_rate_Hz", "in [50, 1000]", c.setpoint_rate_Hz);
  if (!(c.odometry_rate_Hz >= 30.0) || !(c.odometry_rate_Hz <= 500.0))
    return bad("odometry_rate_Hz", "in [30, 500]", c.odometry_rate_Hz);
  if (!(c.heartbeat_rate_Hz >= 1.0) || !(c.heartbeat_rate_Hz <= 10.0))
    return bad("heartbeat_rate_Hz", "in [1, 10]", c.heartbeat_rate_Hz);
  const std::pair<const char*, double> positive[] = {
      {"link_timeout_s", c.link_timeout_s},         {"heartbeat_timeout_s", c.heartbeat_timeout_s},
      {"pose_timeout_s", c.pose_timeout_s},         {"actuator_timeout_s", c.actuator_timeout_s},
      {"button_timeout_s", c.button_timeout_s},     {"command_timeout_s", c.command_timeout_s},
      {"command_in_progress_timeout_s", c.command_in_progress_timeout_s},
      {"odometry_position_sigma_m", c.odometry_position_sigma_m},
      {"odometry_attitude_sigma_rad", c.odometry_attitude_sigma_rad}};
  for (const auto& [key, v] : positive)
    if (!(v > 0.0) || !std::isfinite(v)) return bad(key, "> 0", v);
  if (c.command_retries < 0 || c.command_retries > 20) return bad("command_retries", "in [0, 20]", c.command_retries);
  if (c.sysid == 0) return "mavlink.sysid: must be 1..255 (0 is broadcast)";
  if (c.target_sysid == 0) return "mavlink.target_sysid: must be 1..255 (0 is broadcast)";
  if (std::string e = validate_thrust_curve(c.thrust_curve); !e.empty()) return "mavlink." + e;
  if (std::string e = validate_state_estimator_params(c.estimator); !e.empty()) return "mavlink.estimator." + e;
  return "";
}

MavlinkBackend::MavlinkBackend(const MavlinkBackendConfig& config, const VehicleParams& vehicle,
                               std::unique_ptr<Transport> link, std::unique_ptr<MocapUdpReceiver> mocap)
    : config_(config),
      vehicle_(vehicle),
      link_(std::move(link)),
      mocap_(std::move(mocap)),
      estimator_([&] {
        if (std::string e = validate_mavlink_backend_config(config); !e.empty()) throw std::invalid_argument(e);
        return config.estimator;
      }()) {
  if (!link_) throw std::invalid_argument("MavlinkBackend: no transport");
  curve_ = ThrustCurve(vehicle_, config_.thrust_curve);
  mixer_ = make_mixer_model(vehicle_);
  m_.n_sensors = static_cast<int>(std::min<std::size_t>(vehicle_.ring.sensors.size(), kMaxSensors));
  m_.pose_valid = false;
  pending_.reserve(8);
  events_.reserve(64);
}

MavlinkBackend::~MavlinkBackend() = default;

template <class M>
bool MavlinkBackend::send(const M& msg) {
  std::array<uint8_t, kMaxPacketLen> buf{};
  const EncodeResult r = encode(msg, FrameIds{seq_++, config_.sysid, config_.compid, 0}, buf);
  if (!r.ok()) return false;
  const bool ok = link_->write(std::span<const uint8_t>(buf.data(), r.size));
  if (ok) ++frames_tx_;
  return ok;
}

uint32_t MavlinkBackend::time_boot_ms(double t_s) const {
  const double since = t_start_s_ < 0.0 ? 0.0 : t_s - t_start_s_;
  return static_cast<uint32_t>(std::max(0.0, since) * 1000.0);
}

void MavlinkBackend::emit(double t_s, LinkEventKind kind, std::string detail, uint16_t command, uint8_t result) {
  LinkEvent e;
  e.t_s = t_s;
  e.kind = kind;
  e.detail = std::move(detail);
  e.command = command;
  e.result = result;
  events_.push_back(std::move(e));
}

void MavlinkBackend::drain_events(std::vector<LinkEvent>& out) {
  out.insert(out.end(), events_.begin(), events_.end());
  events_.clear();
}

double MavlinkBackend::local_from_vehicle(double t_vehicle_s, double t_arrival_s) {
  const double offset = t_arrival_s - t_vehicle_s;
  if (!have_offset_ || std::abs(offset - offset_s_) > 1.0) {  // first sample, or a reboot
    offset_s_ = offset;
    have_offset_ = true;
  } else if (offset < offset_s_) {
    offset_s_ = offset;
  }
  return t_vehicle_s + offset_s_;
}

bool MavlinkBackend::is_offboard_mode(uint32_t custom_mode) const {
  if (config_.autopilot == AutopilotFlavor::Px4) return mav::px4_main_mode(custom_mode) == mav::kPx4MainModeOffboard;
  return custom_mode == mav::kArduCopterGuided || custom_mode == mav::kArduCopterGuidedNoGps;
}

// ---- receive -------------------------------------------------------------------------

void MavlinkBackend::poll(double t_s) {
  if (t_start_s_ < 0.0) t_start_s_ = t_s;
  std::array<uint8_t, 2048> buf{};
  const auto on_frame = [&](const Frame& f) { handle(f, t_s); };
  for (int reads = 0; reads < 4096; ++reads) {  // bounded: never spin on a flooding peer
    const long n = link_->read(buf);
    if (n < 0) {
      ++rx_transport_errors_;
      continue;
    }
    if (n == 0) break;
    parser_.feed(std::span<const uint8_t>(buf.data(), static_cast<std::size_t>(n)), on_frame);
    if (link_->datagram()) parser_.finish(on_frame);
  }
  if (mocap_) mocap_->poll(t_s, [&](const PoseSample& s) { on_pose(s, t_s); });
  if (due(t_s, next_heartbeat_s_, 1.0 / config_.heartbeat_rate_Hz)) send_heartbeat(t_s);
  service_commands(t_s);
  update_link_events(t_s);
}

void MavlinkBackend::handle(const Frame& f, double t_s) {
  if (f.header.sysid != config_.target_sysid) return;  // another system on the link
  ++frames_rx_;
  last_rx_s_ = t_s;
  if (auto hb = decode<Heartbeat>(f)) {
    if (hb->type == mav::kTypeGcs || hb->type == mav::kTypeOnboardController) return;  // not the autopilot
    last_heartbeat_s_ = t_s;
    have_heartbeat_ = true;
    const bool armed = (hb->base_mode & mav::kModeFlagSafetyArmed) != 0;
    if (armed != armed_) emit(t_s, armed ? LinkEventKind::VehicleArmed : LinkEventKind::VehicleDisarmed);
    armed_ = armed;
    if (hb->custom_mode != custom_mode_)
      emit(t_s, LinkEventKind::ModeChanged, std::to_string(custom_mode_) + " -> " + std::to_string(hb->custom_mode));
    custom_mode_ = hb->custom_mode;
    offboard_ = is_offboard_mode(custom_mode_);
    system_status_ = hb->system_status;
  } else if (auto aq = decode<AttitudeQuaternion>(f)) {
    auto R = R_WB_from_mavlink_q({aq->q1, aq->q2, aq->q3, aq->q4});
    const Vec3 w = flu_from_frd(Vec3(aq->rollspeed, aq->pitchspeed, aq->yawspeed));
    if (R && w.allFinite()) {
      att_R_WB_ = R.value();
      att_omega_B_ = w;
      last_att_s_ = t_s;
      if (config_.pose_source == PoseSource::Autopilot && last_lpos_s_ > kNever) last_pose_s_ = t_s;
    }
  } else if (auto lp = decode<LocalPositionNed>(f)) {
    const Vec3 p = nwu_from_ned(Vec3(lp->x, lp->y, lp->z));
    const Vec3 v = nwu_from_ned(Vec3(lp->vx, lp->vy, lp->vz));
    if (p.allFinite() && v.allFinite()) {
      lpos_p_W_ = p;
      lpos_v_W_ = v;
      last_lpos_s_ = t_s;
      if (config_.pose_source == PoseSource::Autopilot && last_att_s_ > kNever) last_pose_s_ = t_s;
    }
  } else if (auto imu = decode<HighresImu>(f)) {
    ImuSample s;
    s.t_s = local_from_vehicle(static_cast<double>(imu->time_usec) * 1e-6, t_s);
    s.gyro_B_radps = flu_from_frd(Vec3(imu->xgyro, imu->ygyro, imu->zgyro));
    s.accel_B_mps2 = flu_from_frd(Vec3(imu->xacc, imu->yacc, imu->zacc));
    if (s.gyro_B_radps.allFinite() && s.accel_B_mps2.allFinite() && s.t_s > last_imu_t_) {
      last_imu_t_ = s.t_s;
      last_imu_s_ = t_s;
      if (config_.pose_source == PoseSource::Mocap) estimator_.on_imu(s);
    }
  } else if (auto ao = decode<ActuatorOutputStatus>(f)) {
    if (ao->active >= static_cast<uint32_t>(kNumRotors)) {
      std::array<double, kNumRotors> u{};
      bool ok = true;
      for (int j = 0; j < kNumRotors; ++j) {
        u[j] = ao->actuator[j];
        ok = ok && std::isfinite(u[j]);
      }
      if (ok) {
        rotor_speed_ = curve_.rotor_speeds_from_outputs(u);
        last_outputs_s_ = t_s;
      }
    }
  } else if (auto so = decode<ServoOutputRaw>(f)) {
    if (so->port == 0) {  // main outputs
      std::array<double, kNumRotors> u{};
      for (int j = 0; j < kNumRotors; ++j) u[j] = curve_.output_from_pwm(so->servo_raw[j]);
      rotor_speed_ = curve_.rotor_speeds_from_outputs(u);
      last_outputs_s_ = t_s;
    }
  } else if (auto bc = decode<ButtonChange>(f)) {
    buttons_ = bc->state;
    last_buttons_s_ = t_s;
  } else if (auto ack = decode<CommandAck>(f)) {
    auto it = std::find_if(pending_.begin(), pending_.end(), [&](const PendingCommand& p) { return p.command == ack->command; });
    if (it == pending_.end()) return;  // not ours, or already final
    if (ack->result == mav::kResultInProgress) {
      it->in_progress = true;
      it->last_send_s = t_s;  // the autopilot is working on it: restart the wait
      return;
    }
    emit(t_s, ack->result == mav::kResultAccepted ? LinkEventKind::CommandAccepted : LinkEventKind::CommandRejected,
         "", ack->command, ack->result);
    // an accepted arm/disarm is the vehicle's state now (HEARTBEAT confirms it within 1 s)
    if (ack->result == mav::kResultAccepted && ack->command == mav::kCmdComponentArmDisarm) {
      const bool armed = it->params[0] > 0.5f;
      if (armed != armed_) emit(t_s, armed ? LinkEventKind::VehicleArmed : LinkEventKind::VehicleDisarmed);
      armed_ = armed;
    }
    pending_.erase(it);
  }
}

void MavlinkBackend::on_pose(const PoseSample& s, double t_arrival_s) {
  if (!s.p_W_m.allFinite() || !s.R_WB.allFinite()) return;
  last_pose_s_ = t_arrival_s;
  if (config_.pose_source == PoseSource::Mocap) estimator_.on_pose(s);
  if (config_.forward_odometry && due(t_arrival_s, next_odometry_s_, 1.0 / config_.odometry_rate_Hz))
    send_odometry(s, t_arrival_s);
}

void MavlinkBackend::update_link_events(double t_s) {
  const bool connected = t_s - last_rx_s_ <= config_.link_timeout_s;
  if (connected != connected_) {
    emit(t_s, connected ? LinkEventKind::LinkUp : LinkEventKind::LinkLost);
    if (connected) link_up_s_ = t_s;
  }
  connected_ = connected;
  const bool hb = t_s - last_heartbeat_s_ <= config_.heartbeat_timeout_s;
  if (heartbeat_ok_ && !hb) emit(t_s, LinkEventKind::HeartbeatLost);
  heartbeat_ok_ = hb;
  const double pose_timeout =
      config_.pose_source == PoseSource::Mocap ? config_.estimator.pose_timeout_s : config_.pose_timeout_s;
  const bool pose = t_s - last_pose_s_ <= pose_timeout;
  if (pose != pose_ok_ && (pose || last_pose_s_ > kNever))
    emit(t_s, pose ? LinkEventKind::PoseRecovered : LinkEventKind::PoseLost);
  pose_ok_ = pose;
}

// ---- measurement ---------------------------------------------------------------------

const Measurement& MavlinkBackend::measurement(double t_s) {
  Measurement& m = m_;
  if (config_.pose_source == PoseSource::Mocap) {
    const StateEstimate e = estimator_.estimate(t_s);
    const Vec3 p_prev = m.p_W_m, v_prev = m.v_W_mps;
    write_state(e, m);
    if (!e.pose_valid) {  // keep the last trusted values (never NaN)
      m.p_W_m = p_prev;
      m.v_W_mps = v_prev;
    }
    if (!estimator_.initialized() && t_s - last_att_s_ <= config_.pose_timeout_s) m.R_WB = att_R_WB_;
    // without an IMU the estimator reports ω = 0: take the autopilot's rates
    if (t_s - last_imu_s_ > config_.estimator.imu_timeout_s && t_s - last_att_s_ <= config_.pose_timeout_s)
      m.omega_B_radps = att_omega_B_;
  } else {
    const bool fresh = t_s - last_lpos_s_ <= config_.pose_timeout_s && t_s - last_att_s_ <= config_.pose_timeout_s;
    m.p_W_m = lpos_p_W_;
    m.v_W_mps = lpos_v_W_;
    m.R_WB = att_R_WB_;
    m.omega_B_radps = att_omega_B_;
    m.pose_valid = fresh;
  }
  m.t_s = t_s;
  const bool buttons_fresh = t_s - last_buttons_s_ <= config_.button_timeout_s;
  for (int i = 0; i < kMaxSensors; ++i) {
    const bool active = buttons_fresh && i < m.n_sensors && i < 8 && ((buttons_ >> i) & 1u);
    m.ring[i].active = active;
    m.ring[i].level = active ? 1 : 0;
  }
  m.applied.valid = t_s - last_outputs_s_ <= config_.actuator_timeout_s;
  if (m.applied.valid) {
    const Vec4 w = wrench_from_rotor_speeds(mixer_, rotor_speed_);
    m.applied.thrust_N = w[0];
    m.applied.torque_B_Nm = w.tail<3>();
  } else {
    m.applied.thrust_N = 0.0;
    m.applied.torque_B_Nm.setZero();
  }
  return m;
}

LinkStatus MavlinkBackend::status(double t_s) const {
  LinkStatus s;
  s.link_age_s = t_s - last_rx_s_;
  s.connected = s.link_age_s <= config_.link_timeout_s;
  // up since the LinkUp edge; a link up but not yet polled has only just come up
  s.connected_for_s = s.connected && connected_ ? t_s - link_up_s_ : 0.0;
  s.heartbeat_age_s = t_s - last_heartbeat_s_;
  s.pose_age_s = t_s - last_pose_s_;
  s.imu_age_s = t_s - last_imu_s_;
  s.armed = armed_;
  s.offboard = offboard_;
  s.custom_mode = custom_mode_;
  s.system_status = system_status_;
  s.frames_rx = frames_rx_;
  s.frames_tx = frames_tx_;
  const ParserStats& p = parser_.stats();
  s.rx_errors = p.crc_errors + p.bad_length + p.unsupported_incompat_flags + p.bad_signature + rx_transport_errors_;
  s.setpoints_tx = setpoints_tx_;
  s.odometry_tx = odometry_tx_;
  s.applied_valid = t_s - last_outputs_s_ <= config_.actuator_timeout_s;
  return s;
}

// ---- send ----------------------------------------------------------------------------

void MavlinkBackend::send_heartbeat(double) {
  Heartbeat hb;
  hb.type = mav::kTypeOnboardController;
  hb.autopilot = mav::kAutopilotInvalid;
  hb.base_mode = 0;
  hb.custom_mode = 0;
  hb.system_status = mav::kStateActive;
  send(hb);
}

void MavlinkBackend::apply(const Command& cmd, double t_s) {
  if (t_start_s_ < 0.0) t_start_s_ = t_s;
  last_cmd_ = cmd;
  if (due(t_s, next_setpoint_s_, 1.0 / config_.setpoint_rate_Hz)) send_setpoint(cmd, t_s);
}

void MavlinkBackend::send_setpoint(const Command& cmd, double t_s) {
  const bool on = cmd.motors_enabled && std::isfinite(cmd.thrust_N) && cmd.R_WB_desired.allFinite();
  bool ok = false;
  if (config_.setpoint_mode == SetpointMode::Attitude) {
    SetAttitudeTarget sp;
    sp.time_boot_ms = time_boot_ms(t_s);
    sp.target_system = config_.target_sysid;
    sp.target_component = config_.target_compid;
    // attitude: the tracker's R_Bd^W; motors off: level at the measured yaw
    const Mat3 R = on ? cmd.R_WB_desired : Rz(yaw_of(m_.R_WB));
    sp.q = mavlink_q_from_R_WB(R);
    const Vec3 w_frd = frd_from_flu(on && cmd.omega_B_desired_radps.allFinite() ? cmd.omega_B_desired_radps : Vec3::Zero());
    sp.body_roll_rate = static_cast<float>(w_frd.x());
    sp.body_pitch_rate = static_cast<float>(w_frd.y());
    sp.body_yaw_rate = static_cast<float>(w_frd.z());
    sp.type_mask = mav::kIgnoreBodyRollRate | mav::kIgnoreBodyPitchRate | mav::kIgnoreBodyYawRate;
    sp.thrust = on ? static_cast<float>(curve_.thrust_norm_from_rho(cmd.thrust_N)) : 0.0f;
    ok = send(sp);
  } else {
    ActuatorOutputStatus d;
    d.time_usec = static_cast<uint64_t>(std::max(0.0, t_s - t_start_s_) * 1e6);
    d.active = 8;
    if (on) {
      const auto u = curve_.outputs_from_rotor_speeds(cmd.rotor_speed_radps);
      for (int j = 0; j < kNumRotors; ++j) d.actuator[j] = static_cast<float>(u[j]);
      const Vec3 tau_frd = frd_from_flu(cmd.torque_B_Nm.allFinite() ? cmd.torque_B_Nm : Vec3::Zero());
      d.actuator[4] = static_cast<float>(cmd.thrust_N);
      for (int k = 0; k < 3; ++k) d.actuator[5 + k] = static_cast<float>(tau_frd[k]);
    }
    ok = send(d);
  }
  if (ok) ++setpoints_tx_;
}

void MavlinkBackend::send_odometry(const PoseSample& s, double) {
  Odometry o;
  // capture time on the vehicle's clock when the offset is known (else 0: "use arrival")
  o.time_usec = have_offset_ ? static_cast<uint64_t>(std::max(0.0, s.t_s - offset_s_) * 1e6) : 0u;
  const Vec3 p = ned_from_nwu(s.p_W_m);
  o.x = static_cast<float>(p.x());
  o.y = static_cast<float>(p.y());
  o.z = static_cast<float>(p.z());
  o.q = mavlink_q_from_R_WB(s.R_WB);
  o.vx = o.vy = o.vz = kNaNf;  // mocap measures pose only
  o.rollspeed = o.pitchspeed = o.yawspeed = kNaNf;
  o.pose_covariance.fill(0.0f);
  // upper triangle row-major of the 6×6: diagonal indices 0, 6, 11, 15, 18, 20
  const int diag[6] = {0, 6, 11, 15, 18, 20};
  const double sp = config_.odometry_position_sigma_m, sa = config_.odometry_attitude_sigma_rad;
  for (int i = 0; i < 6; ++i) o.pose_covariance[diag[i]] = static_cast<float>(i < 3 ? sp * sp : sa * sa);
  o.velocity_covariance.fill(0.0f);
  o.velocity_covariance[0] = kNaNf;  // unknown
  o.frame_id = mav::kFrameLocalFrd;
  o.child_frame_id = mav::kFrameBodyFrd;
  o.estimator_type = mav::kEstimatorMocap;
  o.quality = 100;
  if (send(o)) ++odometry_tx_;
}

// ---- commands ------------------------------------------------------------------------

void MavlinkBackend::request_command(uint16_t command, const std::array<float, 7>& params, double t_s) {
  // one in flight per MAV_CMD: a new request replaces an older one of the same command
  pending_.erase(std::remove_if(pending_.begin(), pending_.end(), [&](const PendingCommand& p) { return p.command == command; }),
                 pending_.end());
  PendingCommand pc;
  pc.command = command;
  pc.params = params;
  pending_.push_back(pc);
  send_command(pending_.back(), t_s);
  emit(t_s, LinkEventKind::CommandSent, "", command);
}

void MavlinkBackend::send_command(PendingCommand& pc, double t_s) {
  CommandLong c;
  c.command = pc.command;
  c.param1 = pc.params[0];
  c.param2 = pc.params[1];
  c.param3 = pc.params[2];
  c.param4 = pc.params[3];
  c.param5 = pc.params[4];
  c.param6 = pc.params[5];
  c.param7 = pc.params[6];
  c.target_system = config_.target_sysid;
  c.target_component = config_.target_compid;
  c.confirmation = static_cast<uint8_t>(std::min(pc.attempts, 255));  // 0 first, then 1, 2, ...
  send(c);
  ++pc.attempts;
  ++commands_sent_;
  pc.last_send_s = t_s;
}

void MavlinkBackend::service_commands(double t_s) {
  for (auto it = pending_.begin(); it != pending_.end();) {
    // IN_PROGRESS: the autopilot is working on it; wait longer, without resending
    const double wait = it->in_progress ? config_.command_in_progress_timeout_s : config_.command_timeout_s;
    if (t_s - it->last_send_s < wait) {
      ++it;
      continue;
    }
    if (!it->in_progress && it->attempts <= config_.command_retries) {
      send_command(*it, t_s);
      ++it;
      continue;
    }
    emit(t_s, LinkEventKind::CommandTimedOut, std::to_string(it->attempts) + " attempts", it->command);
    it = pending_.erase(it);
  }
}

bool MavlinkBackend::command_pending(uint16_t command) const {
  return std::any_of(pending_.begin(), pending_.end(), [&](const PendingCommand& p) { return p.command == command; });
}

void MavlinkBackend::arm(double t_s) { request_command(mav::kCmdComponentArmDisarm, {1, 0, 0, 0, 0, 0, 0}, t_s); }
void MavlinkBackend::disarm(double t_s) { request_command(mav::kCmdComponentArmDisarm, {0, 0, 0, 0, 0, 0, 0}, t_s); }
void MavlinkBackend::kill(double t_s) {
  request_command(mav::kCmdComponentArmDisarm, {0, mav::kForceDisarmMagic, 0, 0, 0, 0, 0}, t_s);
}
void MavlinkBackend::set_offboard(double t_s) {
  const float mode = config_.autopilot == AutopilotFlavor::Px4 ? static_cast<float>(mav::kPx4MainModeOffboard)
                                                               : static_cast<float>(mav::kArduCopterGuidedNoGps);
  request_command(mav::kCmdDoSetMode, {static_cast<float>(mav::kModeFlagCustomModeEnabled), mode, 0, 0, 0, 0, 0}, t_s);
}
void MavlinkBackend::land(double t_s) {
  // NaN: "use the current" for yaw and position (MAV_CMD_NAV_LAND params 4..7)
  request_command(mav::kCmdNavLand, {0, 0, 0, kNaNf, kNaNf, kNaNf, kNaNf}, t_s);
}

}  // namespace phui::mavlink

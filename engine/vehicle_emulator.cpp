// VehicleEmulator (see vehicle_emulator.hpp).
#include "engine/vehicle_emulator.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace phui {

const char* to_string(EmulatorMode m) {
  switch (m) {
    case EmulatorMode::Standby: return "standby";
    case EmulatorMode::Offboard: return "offboard";
    case EmulatorMode::Hold: return "hold";
    case EmulatorMode::Land: return "land";
  }
  return "unknown";
}

const char* to_string(EmulatorResult r) {
  switch (r) {
    case EmulatorResult::Accepted: return "accepted";
    case EmulatorResult::Denied: return "denied";
    case EmulatorResult::TemporarilyRejected: return "temporarily_rejected";
    case EmulatorResult::Unsupported: return "unsupported";
  }
  return "unknown";
}

VehicleEmulator::VehicleEmulator(const VehicleEmulatorDef& def) : def_(def) {
  if (std::string e = validate_thrust_curve(def.thrust_curve); !e.empty()) throw std::invalid_argument("emulator: " + e);
  world_ = std::make_unique<World>(def.world);
  VehicleDef vd = def.vehicle;
  vd.control = VehicleControl::Manual;
  vd.sensors.mode = SensorMode::Truth;
  if (def.start_landed) {
    // resting on the lowest part of the collision geometry (the central box)
    vd.p_W_m.z() = vd.plant_def.body_half_extents_m.z() + 0.002;
    vd.v_W_mps.setZero();
    vd.omega_B_radps.setZero();
    vd.R_WB = Rz(yaw_of(vd.R_WB));
    vd.plant_def.start_rotors_at_hover = false;
  }
  auto vid = world_->add_vehicle(vd);
  if (!vid) throw std::invalid_argument("emulator: " + vid.error());
  vid_ = vid.value();
  auto aid = world_->add_avatar(def.avatar);
  if (!aid) throw std::invalid_argument("emulator: " + aid.error());
  aid_ = aid.value();
  plant_ = vd.nominal;
  mixer_ = make_mixer_model(plant_);
  curve_ = ThrustCurve(plant_, def.thrust_curve);
  const double ratio = 1.0 / (def.onboard_rate_Hz * world_->dt_s());
  steps_per_tick_ = static_cast<int>(std::lround(ratio));
  if (steps_per_tick_ < 1 || std::abs(ratio - steps_per_tick_) > 1e-6)
    throw std::invalid_argument("emulator: onboard_rate_Hz must divide the physics rate");
  ground_z_m_ = vd.plant_def.body_half_extents_m.z();
  hold_p_ = vd.p_W_m;
  if (def.start_landed) {
    armed_ = false;
    command_rotors({}, false);
  } else {
    armed_ = true;  // as a pilot left it: armed, holding position
  }
  events_.reserve(32);
}

VehicleEmulator::~VehicleEmulator() = default;

void VehicleEmulator::emit(const std::string& what) { events_.push_back({time_s(), what}); }

void VehicleEmulator::drain_events(std::vector<EmulatorEvent>& out) {
  out.insert(out.end(), events_.begin(), events_.end());
  events_.clear();
}

uint32_t VehicleEmulator::px4_custom_mode() const {
  // PX4: main mode in bits 16..23, sub mode in 24..31
  switch (mode_) {
    case EmulatorMode::Offboard: return 6u << 16;
    case EmulatorMode::Hold: return (4u << 16) | (3u << 24);   // AUTO.LOITER
    case EmulatorMode::Land: return (4u << 16) | (6u << 24);   // AUTO.LAND
    case EmulatorMode::Standby: return 3u << 16;               // POSCTL
  }
  return 0;
}

double VehicleEmulator::setpoint_age_s() const { return time_s() - last_sp_s_; }

bool VehicleEmulator::setpoint_stream_ok() const {
  const double t = time_s();
  int n = 0;
  for (int k = 0; k < sp_count_; ++k) {
    const double ts = sp_times_[(sp_head_ - 1 - k + 64) % 64];
    if (t - ts > def_.offboard.rate_window_s) break;
    ++n;
  }
  // more than min_rate over the window, and still flowing
  return n > def_.offboard.min_setpoint_rate_Hz * def_.offboard.rate_window_s &&
         setpoint_age_s() <= 1.0 / def_.offboard.min_setpoint_rate_Hz;
}

bool VehicleEmulator::landed() const {
  const VehicleSnapshot& s = truth();
  return s.p_W_m.z() < ground_z_m_ + 0.05 && s.v_W_mps.norm() < 0.2;
}

Vec3 VehicleEmulator::specific_force_B_mps2() const {
  const VehicleSnapshot& s = truth();
  return s.R_WB.transpose() * (s.a_W_mps2 - world_->def().gravity_W_mps2);
}

// ---- inputs --------------------------------------------------------------------------

void VehicleEmulator::on_attitude_setpoint(const Mat3& R_WB_sp, double thrust_norm) {
  if (!all_finite(R_WB_sp) || !std::isfinite(thrust_norm)) return;  // a bad setpoint is no setpoint
  R_sp_ = R_WB_sp;
  thrust_sp_ = std::clamp(thrust_norm, 0.0, 1.0);
  direct_ = false;
  last_sp_s_ = time_s();
  sp_times_[sp_head_] = last_sp_s_;
  sp_head_ = (sp_head_ + 1) % 64;
  sp_count_ = std::min(sp_count_ + 1, 64);
}

void VehicleEmulator::on_rotor_setpoint(const std::array<double, kNumRotors>& outputs) {
  for (const double u : outputs)
    if (!std::isfinite(u)) return;
  rotor_sp_ = outputs;
  direct_ = true;
  last_sp_s_ = time_s();
  sp_times_[sp_head_] = last_sp_s_;
  sp_head_ = (sp_head_ + 1) % 64;
  sp_count_ = std::min(sp_count_ + 1, 64);
}

EmulatorResult VehicleEmulator::arm() {
  if (armed_) return EmulatorResult::Accepted;
  if (!setpoint_stream_ok()) {
    emit("arm denied: no setpoint stream");
    return EmulatorResult::Denied;
  }
  armed_ = true;
  rate_integral_.setZero();
  hold_p_ = truth().p_W_m;
  emit("armed");
  return EmulatorResult::Accepted;
}

EmulatorResult VehicleEmulator::disarm(bool force) {
  if (!armed_) return EmulatorResult::Accepted;
  if (!force && !landed()) {
    emit("disarm denied: in flight");
    return EmulatorResult::Denied;
  }
  armed_ = false;
  set_mode(EmulatorMode::Standby, force ? "force disarm" : "disarm");
  command_rotors({}, false);
  emit(force ? "disarmed (forced)" : "disarmed");
  return EmulatorResult::Accepted;
}

EmulatorResult VehicleEmulator::set_offboard() {
  if (!setpoint_stream_ok()) {
    emit("offboard denied: no setpoint stream");
    return EmulatorResult::Denied;
  }
  in_failsafe_ = false;
  set_mode(EmulatorMode::Offboard, "commanded");
  return EmulatorResult::Accepted;
}

EmulatorResult VehicleEmulator::land() {
  if (!armed_) return EmulatorResult::Denied;
  hold_p_ = truth().p_W_m;
  set_mode(EmulatorMode::Land, "commanded");
  return EmulatorResult::Accepted;
}

std::string VehicleEmulator::schedule_push(AvatarAction action) {
  action.vehicle = vid_;
  return world_->act(aid_, action);
}

void VehicleEmulator::set_mode(EmulatorMode m, const std::string& why) {
  if (m == mode_) return;
  mode_ = m;
  emit(std::string("mode ") + to_string(m) + " (" + why + ")");
}

// ---- stepping ------------------------------------------------------------------------

void VehicleEmulator::step_to(double t_s) {
  while (world_->time_s() < t_s - 1e-12) {
    world_->step();
    if (world_->step_count() % steps_per_tick_ == 0) onboard_tick();
  }
}

void VehicleEmulator::command_rotors(const std::array<double, kNumRotors>& omega, bool enabled) {
  world_->set_manual_rotor_speeds(vid_, omega, enabled);
  outputs_ = enabled ? curve_.outputs_from_rotor_speeds(omega) : std::array<double, kNumRotors>{};
}

void VehicleEmulator::attitude_control(const Mat3& R_sp, double rho_N, double dt) {
  const VehicleSnapshot& s = truth();
  const OnboardAttitudeParams& a = def_.attitude;
  // attitude P on the quaternion error (body frame)
  const Eigen::Quaterniond q(s.R_WB), q_sp(R_sp);
  Eigen::Quaterniond q_e = q.conjugate() * q_sp;
  if (q_e.w() < 0.0) q_e.coeffs() *= -1.0;
  Vec3 w_sp = a.K_att.cwiseProduct(2.0 * q_e.vec());
  w_sp = w_sp.cwiseMax(-a.max_rate_radps).cwiseMin(a.max_rate_radps);
  // rate PI + gyroscopic compensation
  const Vec3 w = s.omega_B_radps;
  const Vec3 err = w_sp - w;
  if (landed() && rho_N < 0.5 * plant_.mass_kg * plant_.gravity_mps2) {
    rate_integral_.setZero();  // PX4 resets the rate integrator while landed
  } else {
    rate_integral_ = (rate_integral_ + err * dt)
                         .cwiseMax(-a.max_rate_integral_radps)
                         .cwiseMin(a.max_rate_integral_radps);
  }
  const Vec3 I = plant_.inertia_diag_kgm2;
  const Vec3 alpha = a.K_rate.cwiseProduct(err) + a.K_rate_i.cwiseProduct(rate_integral_);
  const Vec3 tau = I.cwiseProduct(alpha) + w.cross(I.cwiseProduct(w));
  const MixerOutput mo = mix(mixer_, rho_N, tau);
  command_rotors(mo.rotor_speed_radps, true);
}

void VehicleEmulator::position_hold(const Vec3& p_sp, const Vec3& v_sp, double dt) {
  const VehicleSnapshot& s = truth();
  const EmulatorOffboardParams& o = def_.offboard;
  const Vec3 a = o.hold_Kp * (p_sp - s.p_W_m) + o.hold_Kd * (v_sp - s.v_W_mps);
  Vec3 f = plant_.mass_kg * (a + plant_.gravity_mps2 * Vec3::UnitZ());
  f.z() = std::max(f.z(), 0.1 * plant_.mass_kg * plant_.gravity_mps2);
  const double h = f.head<2>().norm(), h_max = f.z() * std::tan(o.hold_max_tilt_rad);
  if (h > h_max) f.head<2>() *= h_max / h;
  const Vec3 z_d = f.normalized();
  const double yaw = yaw_of(s.R_WB);
  const Vec3 x_c(std::cos(yaw), std::sin(yaw), 0.0);
  const Vec3 y_d = z_d.cross(x_c).normalized();
  Mat3 R_d;
  R_d << y_d.cross(z_d), y_d, z_d;
  attitude_control(R_d, f.dot(s.R_WB.col(2)), dt);
}

void VehicleEmulator::onboard_tick() {
  const double t = time_s();
  const double dt = steps_per_tick_ * world_->dt_s();
  const VehicleSnapshot& s = truth();

  // the ring (companion computer): button bitmask, bit i = sensor i + 1
  uint8_t b = 0;
  for (int i = 0; i < std::min(s.n_sensors, 8); ++i)
    if (s.ring_reading[i].active) b = static_cast<uint8_t>(b | (1u << i));
  if (b != buttons_) {
    buttons_ = b;
    buttons_changed_s_ = t;
  }

  // offboard loss → own failsafe: hold, then land, then disarm on the ground
  if (armed_ && mode_ == EmulatorMode::Offboard && setpoint_age_s() > def_.offboard.loss_timeout_s) {
    hold_p_ = s.p_W_m;
    failsafe_since_s_ = t;
    in_failsafe_ = true;
    set_mode(EmulatorMode::Hold, "setpoint stream lost (COM_OF_LOSS_T)");
  }
  if (armed_ && mode_ == EmulatorMode::Hold && in_failsafe_ && t - failsafe_since_s_ >= def_.offboard.failsafe_hold_s) {
    hold_p_ = s.p_W_m;
    set_mode(EmulatorMode::Land, "failsafe");
  }
  if (armed_ && mode_ == EmulatorMode::Land && landed()) {
    armed_ = false;
    set_mode(EmulatorMode::Standby, "landed");
    emit("disarmed (landed)");
  }

  if (!armed_) {
    command_rotors({}, false);
    return;
  }
  switch (mode_) {
    case EmulatorMode::Offboard:
      if (direct_) {
        const auto w = curve_.rotor_speeds_from_outputs(rotor_sp_);
        world_->set_manual_rotor_speeds(vid_, w, true);
        outputs_ = rotor_sp_;
      } else {
        attitude_control(R_sp_, curve_.rho_from_thrust_norm(thrust_sp_), dt);
      }
      break;
    case EmulatorMode::Hold:
      position_hold(hold_p_, Vec3::Zero(), dt);
      break;
    case EmulatorMode::Land: {
      const double v = def_.offboard.land_speed_mps;
      hold_p_.z() = std::max(hold_p_.z() - v * dt, ground_z_m_ - 0.2);
      position_hold(hold_p_, Vec3(0.0, 0.0, -v), dt);
      break;
    }
    case EmulatorMode::Standby:
      if (landed()) {
        std::array<double, kNumRotors> idle;
        idle.fill(plant_.omega_min_radps);
        command_rotors(idle, true);
      } else {
        position_hold(hold_p_, Vec3::Zero(), dt);
      }
      break;
  }
}

}  // namespace phui

#include "server/telemetry_json.hpp"

#include <algorithm>

#include "server/json_writer.hpp"
#include "vehicles/split_result.hpp"

namespace phui::server {

namespace {

void quat_wxyz(JsonWriter& w, const Mat3& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // one of the two signs, deterministically
  w.begin_array().value(q.w()).value(q.x()).value(q.y()).value(q.z()).end_array();
}

void rpy(JsonWriter& w, const Mat3& R) {
  // R = Rz(ψ) Ry(θ) Rx(φ)  (paper eq. 2)
  const double pitch = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  const double roll = std::atan2(R(2, 1), R(2, 2));
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  w.begin_array().value(roll).value(pitch).value(yaw).end_array();
}

int sensor_count(const Measurement& m) { return std::clamp(m.n_sensors, 0, kMaxSensors); }

const char* const kFlagNames[] = {"bad_measurement",    "split_fallback",  "reference_limited",
                                  "mixer_saturated",    "tilt_limited",    "integrator_clamped",
                                  "disarmed",           "pose_invalid"};

void link_json(JsonWriter& w, const LinkFrame& l) {
  w.key("link").begin_object();
  w.field("t_s", l.t_s).field("connected", l.connected).field("healthy", l.healthy).field("reason", l.reason);
  w.field("link_age_s", l.link_age_s).field("heartbeat_age_s", l.heartbeat_age_s).field("pose_age_s", l.pose_age_s);
  w.field("armed", l.armed).field("offboard", l.offboard).field("custom_mode", l.custom_mode);
  w.field("failsafe", l.failsafe).field("button_mask", l.button_mask);
  w.field("frames_rx", static_cast<unsigned long long>(l.frames_rx));
  w.field("rx_errors", static_cast<unsigned long long>(l.rx_errors));
  w.field("setpoints_tx", static_cast<unsigned long long>(l.setpoints_tx));
  w.end_object();
}

}  // namespace

std::string flag_names_json(uint32_t flags) {
  std::string out;
  JsonWriter w(out);
  w.begin_array();
  for (int b = 0; b < 8; ++b)
    if (flags & (1u << b)) w.value(kFlagNames[b]);
  w.end_array();
  return out;
}

std::string encode_native_telemetry(const std::string& channel, uint64_t seq, double t_s, const std::string& payload) {
  std::string out;
  out.reserve(payload.size() + 96);
  JsonWriter w(out);
  w.begin_object().field("op", "telemetry").field("channel", channel);
  w.field("seq", static_cast<unsigned long long>(seq)).field("t_s", t_s);
  w.key("data").raw(payload);
  w.end_object();
  return out;
}

std::string encode_world_frame(const Snapshot& s) {
  std::string out;
  out.reserve(256 + 256 * s.vehicles.size() + 160 * s.avatars.size());
  JsonWriter w(out);
  w.begin_object();
  w.field("t_s", s.t_s).field("seq", static_cast<unsigned long long>(s.seq));
  w.field("epoch", static_cast<unsigned long long>(s.epoch));
  w.field("paused", s.world.paused).field("speed", s.world.speed);
  w.field("realtime_factor", s.world.realtime_factor).field("behind", s.world.behind);
  w.field("steps", static_cast<unsigned long long>(s.world.steps));
  w.field("recording", s.world.recording);
  w.key("vehicles").begin_array();
  for (const auto& v : s.vehicles) {
    w.begin_object();
    w.field("name", v.name).field("armed", v.armed);
    w.field("p_W_m", v.truth.p_W_m);
    w.key("q_WB_wxyz");
    quat_wxyz(w, v.truth.R_WB);
    w.field("v_W_mps", v.truth.v_W_mps);
    w.key("buttons").begin_array();
    for (int i = 0; i < sensor_count(v.measurement); ++i) w.value(v.measurement.ring[i].active);
    w.end_array();
    w.field("in_contact", v.truth.in_contact);
    w.field("p_a_W_m", v.telemetry.p_a_W);
    w.field("backend", v.backend);
    if (v.link) link_json(w, *v.link);
    w.end_object();
  }
  w.end_array();
  w.key("avatars").begin_array();
  for (const auto& a : s.avatars) {
    w.begin_object();
    w.field("name", a.name).field("hand_p_W_m", a.hand_p_W_m).field("body_p_W_m", a.body_p_W_m);
    w.field("action", a.action).field("phase", a.phase).field("target", a.target);
    w.field("in_contact", a.in_contact);
    w.end_object();
  }
  w.end_array();
  w.end_object();
  return out;
}

std::string encode_vehicle_frame(const VehicleFrame& v, double t_s) {
  const int n = sensor_count(v.measurement);
  const auto& m = v.measurement;
  const auto& tl = v.telemetry;
  const auto& tr = v.truth;
  std::string out;
  out.reserve(4096);
  JsonWriter w(out);
  w.begin_object();
  w.field("name", v.name).field("t_s", t_s).field("armed", v.armed).field("backend", v.backend);
  if (v.link) link_json(w, *v.link);

  // what the stack saw
  w.key("measured").begin_object();
  w.field("t_s", m.t_s).field("p_W_m", m.p_W_m).field("v_W_mps", m.v_W_mps);
  w.key("q_WB_wxyz");
  quat_wxyz(w, m.R_WB);
  w.key("rpy_rad");
  rpy(w, m.R_WB);
  w.field("omega_B_radps", m.omega_B_radps).field("pose_valid", m.pose_valid);
  w.key("buttons").begin_array();
  for (int i = 0; i < n; ++i) w.value(m.ring[i].active);
  w.end_array();
  w.key("levels").begin_array();
  for (int i = 0; i < n; ++i) w.value(static_cast<int>(m.ring[i].level));
  w.end_array();
  w.end_object();

  // ground truth (engine only)
  w.key("truth").begin_object();
  w.field("p_W_m", tr.p_W_m).field("v_W_mps", tr.v_W_mps);
  w.key("q_WB_wxyz");
  quat_wxyz(w, tr.R_WB);
  w.key("rpy_rad");
  rpy(w, tr.R_WB);
  w.field("omega_B_radps", tr.omega_B_radps);
  w.field("F_int_W_N", tr.F_int_W_N).field("tau_int_B_Nm", tr.tau_int_B_Nm);
  w.field("F_dis_W_N", tr.F_dis_W_N).field("tau_dis_B_Nm", tr.tau_dis_B_Nm);
  w.key("sensor_force_N").begin_array();
  for (int i = 0; i < n; ++i) w.value(tr.sensor_force_N[i]);
  w.end_array();
  w.field("in_contact", tr.in_contact);
  w.end_object();

  // the stack, stage by stage
  w.key("stack").begin_object();
  w.field("t_s", tl.t_s).field("flags", tl.flags);
  w.key("flag_names").raw(flag_names_json(tl.flags));
  // 1. residual observer: Λ̂_ext = (F̂_ext in H, τ̂_ext in B)
  w.field("F_ext_H_N", Vec3(tl.residual.head<3>())).field("tau_ext_B_Nm", Vec3(tl.residual.tail<3>()));
  // 2. split
  const auto& sp = tl.split;
  w.key("split").begin_object();
  w.field("status", to_string(sp.status));
  const int na = std::clamp(sp.n_active, 0, kMaxSensors);
  w.key("active").begin_array();
  for (int i = 0; i < na; ++i) w.value(sp.sensor[i]);
  w.end_array();
  w.key("F_int_B_N").begin_array();
  for (int i = 0; i < na; ++i) w.value(sp.F_int_B[i]);
  w.end_array();
  w.key("tau_int_z_B_Nm").begin_array();
  for (int i = 0; i < na; ++i) w.value(sp.tau_int_z_B[i]);
  w.end_array();
  w.field("F_int_H_N", sp.F_int_H).field("tau_int_B_Nm", sp.tau_int_B);
  w.field("F_dis_B_N", sp.F_dis_B).field("tau_dis_B_Nm", sp.tau_dis_B);
  w.field("objective", sp.objective).field("iterations", sp.iterations);
  w.field("solve_time_us", tl.split_solve_time_us);
  w.end_object();
  w.field("F_int_W_N", tl.F_int_W).field("F_dis_W_N", tl.F_dis_W);
  // 3. admittance
  w.field("F_a_W_N", tl.F_a_W);
  w.field("p_d_W_m", tl.p_d_W).field("v_d_W_mps", tl.v_d_W).field("a_d_W_mps2", tl.a_d_W);
  w.field("p_a_W_m", tl.p_a_W).field("v_a_W_mps", tl.v_a_W).field("a_a_W_mps2", tl.a_a_W);
  // 4-5. tracker
  w.field("e_p_W_m", tl.e_p_W).field("e_v_W_mps", tl.e_v_W);
  w.field("e_R", tl.e_R).field("e_omega_radps", tl.e_omega);
  w.field("f_d_W_N", tl.f_d_W);
  w.key("q_WB_desired_wxyz");
  quat_wxyz(w, tl.R_WB_desired);
  w.field("thrust_cmd_N", tl.thrust_cmd_N).field("torque_cmd_B_Nm", tl.torque_cmd_B_Nm);
  // 6. mixer
  w.key("rotor_speed_radps").begin_array();
  for (double r : tl.rotor_speed_radps) w.value(r);
  w.end_array();
  w.field("thrust_mixed_N", tl.thrust_mixed_N).field("torque_mixed_B_Nm", tl.torque_mixed_B_Nm);
  w.end_object();

  w.end_object();
  return out;
}

}  // namespace phui::server

// The signal table: one entry per CSV column / expectation signal.
#include "engine/telemetry_signals.hpp"

#include <algorithm>
#include <cmath>

namespace phui {
namespace {

using S = VehicleSnapshot;

constexpr double kRadToDeg = 180.0 / kPi;

// Z-Y-X Euler angles of R_B^W (paper eq. 2): roll φ, pitch θ, yaw ψ
double roll_of(const Mat3& R) { return std::atan2(R(2, 1), R(2, 2)); }
double pitch_of(const Mat3& R) { return -std::asin(std::clamp(R(2, 0), -1.0, 1.0)); }

// the stack's F̂_dis in H: R_z(ψ)ᵀ R_B^W F̂_dis^B, with the attitude the stack measured
Vec3 F_dis_H(const S& s) { return R_WH_of(s.measurement.R_WB).transpose() * s.telemetry.F_dis_W; }
Vec3 F_ext_H(const S& s) { return s.telemetry.residual.head<3>(); }
Vec3 tau_ext_B(const S& s) { return s.telemetry.residual.tail<3>(); }
Vec3 err_p_a(const S& s) { return s.p_W_m - s.telemetry.p_a_W; }
Vec3 err_p_d(const S& s) { return s.p_W_m - s.telemetry.p_d_W; }

// A 3-vector quantity: a getter of the whole vector, expanded into .x/.y/.z(/.norm).
using VecGetter = Vec3 (*)(const S&);

class Table {
 public:
  explicit Table(std::vector<TelemetrySignal>& out) : out_(out) {}

  void scalar(std::string name, const char* unit, double (*get)(const S&, int), int arg = 0,
              bool wall_clock = false) {
    out_.push_back(TelemetrySignal{std::move(name), unit, wall_clock, get, nullptr, arg});
  }
  // .x, .y, .z (and .norm) of a vector quantity
  void vec(const std::string& name, const char* unit, VecGetter get, bool with_norm = false) {
    static constexpr const char* kComponent[] = {".x", ".y", ".z", ".norm"};
    for (int k = 0; k < (with_norm ? 4 : 3); ++k)
      out_.push_back(TelemetrySignal{name + kComponent[k], unit, false, nullptr, get, k});
  }

 private:
  std::vector<TelemetrySignal>& out_;
};

std::vector<TelemetrySignal> build(int n_sensors) {
  std::vector<TelemetrySignal> out;
  out.reserve(200);
  Table t(out);

  t.scalar("t_s", "s", [](const S& s, int) { return s.t_s; });

  // true state
  t.vec("p_W", "m", [](const S& s) { return s.p_W_m; });
  t.vec("v_W", "m/s", [](const S& s) { return s.v_W_mps; });
  t.scalar("roll_deg", "deg", [](const S& s, int) { return roll_of(s.R_WB) * kRadToDeg; });
  t.scalar("pitch_deg", "deg", [](const S& s, int) { return pitch_of(s.R_WB) * kRadToDeg; });
  t.scalar("yaw_deg", "deg", [](const S& s, int) { return yaw_of(s.R_WB) * kRadToDeg; });
  t.vec("omega_B", "rad/s", [](const S& s) { return s.omega_B_radps; });

  // what the stack measured
  t.vec("meas.p_W", "m", [](const S& s) { return s.measurement.p_W_m; });
  t.vec("meas.v_W", "m/s", [](const S& s) { return s.measurement.v_W_mps; });
  t.scalar("meas.roll_deg", "deg", [](const S& s, int) { return roll_of(s.measurement.R_WB) * kRadToDeg; });
  t.scalar("meas.pitch_deg", "deg", [](const S& s, int) { return pitch_of(s.measurement.R_WB) * kRadToDeg; });
  t.scalar("meas.yaw_deg", "deg", [](const S& s, int) { return yaw_of(s.measurement.R_WB) * kRadToDeg; });
  t.vec("meas.omega_B", "rad/s", [](const S& s) { return s.measurement.omega_B_radps; });
  t.scalar("meas.pose_valid", "", [](const S& s, int) { return s.measurement.pose_valid ? 1.0 : 0.0; });

  // ring: the reading the stack saw (push button: 0/1, force sensor: level), true force
  for (int i = 0; i < n_sensors; ++i)
    t.scalar("button.s" + std::to_string(i + 1), "",
             [](const S& s, int k) {
               const SensorReading& r = s.measurement.ring[k];
               return r.level > 0 ? static_cast<double>(r.level) : (r.active ? 1.0 : 0.0);
             },
             i);
  for (int i = 0; i < n_sensors; ++i)
    t.scalar("ring_force.s" + std::to_string(i + 1), "N", [](const S& s, int k) { return s.ring_force_N[k]; },
             i);

  // 1. residual observer (§5.1): Λ̂_ext
  t.vec("F_ext_H", "N", F_ext_H, true);
  t.vec("tau_ext_B", "N*m", tau_ext_B);

  // 2. split (§5.2)
  t.scalar("split.status", "", [](const S& s, int) { return static_cast<double>(s.telemetry.split.status); });
  t.scalar("split.n_active", "", [](const S& s, int) { return static_cast<double>(s.telemetry.split.n_active); });
  t.scalar("split.iterations", "", [](const S& s, int) { return static_cast<double>(s.telemetry.split.iterations); });
  t.scalar("split.objective", "", [](const S& s, int) { return s.telemetry.split.objective; });
  t.vec("F_int_H", "N", [](const S& s) { return s.telemetry.split.F_int_H; }, true);
  t.vec("tau_int_B", "N*m", [](const S& s) { return s.telemetry.split.tau_int_B; });
  for (int i = 0; i < n_sensors; ++i)  // f_i of each sensor (0 when inactive)
    t.scalar("f_int.s" + std::to_string(i + 1), "N",
             [](const S& s, int k) {
               const SplitResult& sp = s.telemetry.split;
               for (int j = 0; j < sp.n_active && j < kMaxSensors; ++j)
                 if (sp.sensor[j] == k) return sp.F_int_B[j].norm();
               return 0.0;
             },
             i);
  t.vec("F_dis_H", "N", F_dis_H, true);
  t.vec("tau_dis_B", "N*m", [](const S& s) { return s.telemetry.split.tau_dis_B; });

  // ground truth (World)
  t.vec("F_ext_true_H", "N", [](const S& s) { return s.ext_true.F_H_N; }, true);
  t.vec("tau_ext_true_B", "N*m", [](const S& s) { return s.ext_true.tau_B_Nm; });
  t.vec("F_int_true_H", "N", [](const S& s) { return s.int_true.F_H_N; }, true);
  t.vec("tau_int_true_B", "N*m", [](const S& s) { return s.int_true.tau_B_Nm; });
  t.vec("F_dis_true_H", "N", [](const S& s) { return s.dis_true.F_H_N; }, true);
  t.vec("tau_dis_true_B", "N*m", [](const S& s) { return s.dis_true.tau_B_Nm; });

  // estimate − truth
  t.vec("err_F_ext_H", "N", [](const S& s) { return Vec3(F_ext_H(s) - s.ext_true.F_H_N); }, true);
  t.vec("err_tau_ext_B", "N*m", [](const S& s) { return Vec3(tau_ext_B(s) - s.ext_true.tau_B_Nm); }, true);
  t.vec("err_F_int_H", "N", [](const S& s) { return Vec3(s.telemetry.split.F_int_H - s.int_true.F_H_N); }, true);
  t.vec("err_F_dis_H", "N", [](const S& s) { return Vec3(F_dis_H(s) - s.dis_true.F_H_N); }, true);

  // 3. admittance (§6.1)
  t.vec("F_a_W", "N", [](const S& s) { return s.telemetry.F_a_W; });
  t.vec("p_a_W", "m", [](const S& s) { return s.telemetry.p_a_W; });
  t.vec("v_a_W", "m/s", [](const S& s) { return s.telemetry.v_a_W; });
  t.vec("a_a_W", "m/s^2", [](const S& s) { return s.telemetry.a_a_W; });
  t.vec("p_d_W", "m", [](const S& s) { return s.telemetry.p_d_W; });
  t.vec("v_d_W", "m/s", [](const S& s) { return s.telemetry.v_d_W; });

  // 4. tracking errors: true position against the reference and the desired trajectory
  t.vec("err_p_a", "m", err_p_a, true);
  t.vec("err_p_d", "m", err_p_d, true);
  t.vec("e_R", "", [](const S& s) { return s.telemetry.e_R; });

  // 5. commands and rotors
  t.scalar("thrust_cmd_N", "N", [](const S& s, int) { return s.telemetry.thrust_cmd_N; });
  t.vec("torque_cmd_B", "N*m", [](const S& s) { return s.telemetry.torque_cmd_B_Nm; });
  for (int i = 0; i < kNumRotors; ++i)
    t.scalar("rotor_cmd." + std::to_string(i + 1), "rad/s",
             [](const S& s, int k) { return s.command.rotor_speed_radps[k]; }, i);
  for (int i = 0; i < kNumRotors; ++i)
    t.scalar("rotor." + std::to_string(i + 1), "rad/s", [](const S& s, int k) { return s.rotor_speed_radps[k]; },
             i);
  t.scalar("thrust_applied_N", "N", [](const S& s, int) { return s.thrust_applied_N; });

  // flags and contacts
  t.scalar("flags", "", [](const S& s, int) { return static_cast<double>(s.telemetry.flags); });
  t.scalar("contacts", "", [](const S& s, int) { return static_cast<double>(s.n_contacts); });
  t.scalar("avatar_contact", "", [](const S& s, int) {
    for (int i = 0; i < s.n_contacts && i < kMaxContactsPerVehicle; ++i)
      if (s.contacts[i].partner.kind == ContactPartnerKind::Avatar) return 1.0;
    return 0.0;
  });

  // wall clock (last: not deterministic)
  t.scalar("split.solve_time_us", "us", [](const S& s, int) { return s.telemetry.split_solve_time_us; }, 0, true);
  return out;
}

}  // namespace

std::vector<TelemetrySignal> telemetry_signals(int n_sensors) {
  return build(std::clamp(n_sensors, 0, kMaxSensors));
}

const TelemetrySignal* find_telemetry_signal(const std::vector<TelemetrySignal>& signals, const std::string& name) {
  for (const TelemetrySignal& s : signals)
    if (s.name == name) return &s;
  return nullptr;
}

std::vector<std::string> telemetry_signal_names(int n_sensors) {
  std::vector<std::string> names;
  for (const TelemetrySignal& s : telemetry_signals(n_sensors)) names.push_back(s.name);
  return names;
}

}  // namespace phui

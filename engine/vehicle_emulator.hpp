#pragma once
// VehicleEmulator: the vehicle end of the hardware link, simulated — a World with one
// vehicle in VehicleControl::Manual and a PX4-like flight controller on board.
// (setpoints, commands, t) => (plant state, rotor outputs, ring buttons, mode, armed)
//
// What it plays (MAVLink is the link's business: server/mavlink/emulator_link.hpp):
//   onboard attitude controller (PX4 mc_att_control + mc_rate_control, in physical units):
//     ω_sp = K_att ∘ 2 sign(q_e,w) q_e,xyz,  q_e = q⁻¹ ⊗ q_sp        (attitude P)
//     τ = I (K_rate ∘ (ω_sp − ω) + K_rate_i ∘ ∫(ω_sp − ω)) + ω × I ω   (rate PI)
//     ρ = ThrustCurve::rho_from_thrust_norm(thrust)   (same curve as the link's)
//     (ρ, τ) → mix() → ω_i → World::set_manual_rotor_speeds (through the motor lag)
//   direct mode: rotor outputs u_j → ThrustCurve → ω_i, applied as they come
//   offboard rules (PX4): set_offboard() and arm() are DENIED unless setpoints streamed
//     at > min_setpoint_rate_Hz over the last rate_window_s; the emulator never arms by
//     itself; in Offboard, setpoints older than loss_timeout_s (COM_OF_LOSS_T) → its own
//     failsafe: Hold (position hold where the stream stopped) for failsafe_hold_s, then
//     Land (descend at land_speed_mps), then disarm on the ground. A returning stream
//     does not re-enter Offboard (the operator must ask again), as in PX4.
//   disarm: accepted on the ground; in flight only forced (the 21196 magic → force=true)
//   land(): Land mode from any armed mode.
//   the ring: the simulated ring's button states (bitmask, bit i = sensor i+1) and the
//     time of their last change; pushes by a scripted avatar (schedule_push()).
// Standby (not Offboard): disarmed → motors stopped; armed → idle (ω_min) on the ground,
// position hold in the air.
// Time is the World's sim time; step_to(t) advances physics and the onboard loop.
// Deterministic (no wall clock). Not thread-safe.
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "engine/world.hpp"
#include "vehicles/mixer.hpp"
#include "vehicles/thrust_curve.hpp"

namespace phui {

struct OnboardAttitudeParams {
  Vec3 K_att = Vec3(6.5, 6.5, 2.8);      // 1/s (PX4 MC_ROLL_P, MC_PITCH_P, MC_YAW_P defaults)
  Vec3 K_rate = Vec3(20.0, 20.0, 10.0);  // 1/s: rate-loop bandwidth (≈ 20 rad/s, below the
                                         // 33 rad/s motor lag pole: ~60° phase margin)
  Vec3 K_rate_i = Vec3(5.0, 5.0, 2.0);   // 1/s²
  double max_rate_radps = 3.5;           // ~200°/s (MC_ROLLRATE_MAX)
  double max_rate_integral_radps = 0.5;  // anti-windup of ∫(ω_sp − ω)
};

struct EmulatorOffboardParams {
  double min_setpoint_rate_Hz = 2.0;  // PX4: "more than 2 Hz"
  double rate_window_s = 1.0;
  double loss_timeout_s = 1.0;        // COM_OF_LOSS_T
  double failsafe_hold_s = 2.0;       // hold, then land
  double land_speed_mps = 0.5;
  double hold_Kp = 2.0;               // position hold: a = Kp e_p + Kd e_v (1/s², 1/s)
  double hold_Kd = 3.0;
  double hold_max_tilt_rad = 0.4;
};

struct VehicleEmulatorDef {
  WorldDef world;
  VehicleDef vehicle;          // control and sensors are forced to Manual / Truth
  bool start_landed = true;    // on the ground at rest, disarmed, motors stopped; false:
                               // airborne at vehicle.p_W_m, armed, holding position (as
                               // after a pilot's take-off in position mode)
  ThrustCurveParams thrust_curve;
  OnboardAttitudeParams attitude;
  EmulatorOffboardParams offboard;
  double onboard_rate_Hz = 500.0;  // attitude/rate loop (an integer number of physics steps)
  AvatarDef avatar;                // the hand that pushes the ring (schedule_push)
};

enum class EmulatorMode : uint8_t { Standby, Offboard, Hold, Land };
const char* to_string(EmulatorMode m);

enum class EmulatorResult : uint8_t { Accepted, Denied, TemporarilyRejected, Unsupported };
const char* to_string(EmulatorResult r);

struct EmulatorEvent {
  double t_s = 0.0;
  std::string what;  // "armed", "disarmed", "mode offboard", "failsafe hold", ...
};

class VehicleEmulator {
 public:
  // Throws std::invalid_argument when the def is invalid (the World's message).
  explicit VehicleEmulator(const VehicleEmulatorDef& def);
  ~VehicleEmulator();

  // ---- what the flight controller receives (frames already converted to W/B) ----
  void on_attitude_setpoint(const Mat3& R_WB_sp, double thrust_norm);
  void on_rotor_setpoint(const std::array<double, kNumRotors>& outputs);  // autopilot order
  EmulatorResult arm();
  EmulatorResult disarm(bool force);
  EmulatorResult set_offboard();
  EmulatorResult land();

  // Advances the world (and the onboard loop) until time_s() >= t_s.
  void step_to(double t_s);

  // A ring push by the emulator's avatar (vehicle id is filled in); start_s in sim time.
  std::string schedule_push(AvatarAction action);

  // ---- what the flight controller / companion report ----
  double time_s() const { return world_->time_s(); }
  bool armed() const { return armed_; }
  EmulatorMode mode() const { return mode_; }
  uint32_t px4_custom_mode() const;              // main mode << 16 (| sub mode << 24)
  bool setpoint_stream_ok() const;               // > min rate over the window
  double setpoint_age_s() const;
  const VehicleSnapshot& truth() const { return world_->vehicle(vid_); }
  // normalised motor outputs in autopilot order (what ACTUATOR_OUTPUT_STATUS reports)
  const std::array<double, kNumRotors>& outputs() const { return outputs_; }
  uint8_t button_state() const { return buttons_; }
  double buttons_last_change_s() const { return buttons_changed_s_; }
  Vec3 specific_force_B_mps2() const;            // accelerometer (truth), FLU
  bool landed() const;
  const ThrustCurve& thrust_curve() const { return curve_; }
  World& world() { return *world_; }
  VehicleId vehicle_id() const { return vid_; }
  AvatarId avatar_id() const { return aid_; }
  void drain_events(std::vector<EmulatorEvent>& out);

 private:
  void onboard_tick();
  void set_mode(EmulatorMode m, const std::string& why);
  void attitude_control(const Mat3& R_sp, double rho_N, double dt);
  void position_hold(const Vec3& p_sp, const Vec3& v_sp, double dt);
  void command_rotors(const std::array<double, kNumRotors>& omega, bool enabled);
  void emit(const std::string& what);

  VehicleEmulatorDef def_;
  std::unique_ptr<World> world_;
  VehicleId vid_;
  AvatarId aid_;
  VehicleParams plant_;  // what the flight controller is tuned for (the nominal vehicle)
  MixerModel mixer_;
  ThrustCurve curve_;
  int steps_per_tick_ = 2;
  double ground_z_m_ = 0.0;

  bool armed_ = false;
  EmulatorMode mode_ = EmulatorMode::Standby;
  bool direct_ = false;  // last setpoint was a rotor setpoint
  Mat3 R_sp_ = Mat3::Identity();
  double thrust_sp_ = 0.0;
  std::array<double, kNumRotors> rotor_sp_{};
  std::array<double, 64> sp_times_{};  // ring of recent setpoint arrival times
  int sp_head_ = 0, sp_count_ = 0;
  double last_sp_s_ = -1e300;
  Vec3 rate_integral_ = Vec3::Zero();
  Vec3 hold_p_ = Vec3::Zero();
  double failsafe_since_s_ = 0.0;
  bool in_failsafe_ = false;
  std::array<double, kNumRotors> outputs_{};
  uint8_t buttons_ = 0;
  double buttons_changed_s_ = 0.0;
  std::vector<EmulatorEvent> events_;
};

}  // namespace phui

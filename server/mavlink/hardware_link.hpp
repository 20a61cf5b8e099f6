#pragma once
// HardwareLink: one vehicle's Stack flying a MavlinkBackend, with the link failsafe and
// the operator requests of the server ops `backend`, `arm`, `disarm`, `land`, `kill`.
// (t) => poll → measurement → failsafe → Stack::step → setpoints ;  (op) => OpResult
//
// The Stack is the same class the World runs for simulated vehicles, with the same
// VehicleParams (nominal), so a vehicle switched to hardware runs the paper's stack
// unchanged. Two hardware-specific settings (HardwareLinkConfig):
//   - observer_uses_measured_wrench: in Attitude mode the autopilot's own rate loop
//     produces the torque, so the observer must subtract the wrench the rotors really
//     gave (Measurement::applied, from the actuator outputs) — the commanded τ was never
//     applied. Sets ObserverParams::use_measured_wrench (a parameter, not a code change).
//   - the stack is armed exactly while the vehicle reports armed (HEARTBEAT), the vehicle
//     is on hardware and not killed; on arming the trajectory becomes a take-off to
//     takeoff_altitude_m above the arming position (or a hover there when airborne).
// Operator requests (request()) never block: COMMAND_LONGs go out, their ACKs arrive as
// events. `arm` switches to offboard first and sends the arm command only once the mode
// switch is accepted (PX4 rule: setpoints already stream — this link streams them from
// the first tick, zero thrust while disarmed; an `arm` within offboard_warmup_s of the
// link coming up waits for the rest of it). An arm that can no longer go ahead (switch
// back to sim, failsafe, disarm, kill) is cancelled with a request_refused event.
// Not thread-safe: the world/control thread owns it (the server forwards requests there).
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "server/mavlink/link_event.hpp"
#include "server/mavlink/link_failsafe.hpp"
#include "server/mavlink/mavlink_backend.hpp"
#include "vehicles/stack.hpp"
#include "vehicles/trajectory_spec.hpp"

namespace phui::mavlink {

struct HardwareLinkConfig {
  LinkFailsafeParams failsafe;
  bool observer_uses_measured_wrench = true;
  double takeoff_altitude_m = 1.0;    // above the arming position
  double takeoff_duration_s = 3.0;
  double airborne_height_m = 0.3;     // above this at arming: hover instead of take-off
  double land_speed_mps = 0.3;
  // `arm` requests offboard only once setpoints have streamed this long since the link
  // came up: PX4 (and the emulator) deny offboard without a stream of > 2 Hz over the
  // last second, and until the vehicle's first frame the setpoints have nowhere to go
  double offboard_warmup_s = 1.0;
};

enum class HardwareOp : uint8_t { SwitchToHardware, SwitchToSim, Arm, Disarm, Land, Kill };
const char* to_string(HardwareOp op);

// The answer to an operator request: accepted (the commands are on their way) or refused
// with a code the server maps to its protocol errors.
struct OpResult {
  bool ok = true;
  std::string code;     // "" | "bad_request" | "link_unhealthy" | "not_on_hardware" | "killed" | "armed"
  std::string message;
  static OpResult accepted(std::string msg = {}) { return {true, "", std::move(msg)}; }
  static OpResult refused(std::string code, std::string msg) { return {false, std::move(code), std::move(msg)}; }
};

// (server op name, argument) => HardwareOp: "backend" + "hardware"|"sim", "arm", "disarm",
// "land", "kill". nullopt for anything else.
std::optional<HardwareOp> parse_hardware_op(std::string_view op, std::string_view arg = {});

class HardwareLink {
 public:
  // Throws std::invalid_argument on invalid params.
  HardwareLink(const HardwareLinkConfig& config, const VehicleParams& nominal, std::unique_ptr<MavlinkBackend> backend);

  // One control tick at time t (call at the vehicle's control rate).
  void tick(double t_s);

  // Operator requests (thread: the owner's). `request(op, arg)` is the server's entry.
  OpResult request(HardwareOp op, double t_s);
  OpResult request(std::string_view op, std::string_view arg, double t_s);

  bool on_hardware() const { return on_hardware_; }
  LinkHealth health(double t_s) const;
  FailsafeState failsafe_state() const { return failsafe_.state(); }
  void set_trajectory(const TrajectorySpec& spec, double t_s);

  MavlinkBackend& backend() { return *backend_; }
  const MavlinkBackend& backend() const { return *backend_; }
  const Stack& stack() const { return stack_; }
  const Measurement& measurement() const { return m_; }  // as the stack saw it (masked)
  const Command& command() const { return stack_.command(); }
  const LinkFailsafe& failsafe() const { return failsafe_; }

  // Every event (backend, failsafe, requests) since the last drain, in emission order.
  void drain_events(std::vector<LinkEvent>& out);

 private:
  void emit(double t_s, LinkEventKind k, std::string detail = {});
  void on_failsafe_transition(FailsafeState from, FailsafeState to, double t_s);
  void collect_backend_events(double t_s);

  HardwareLinkConfig config_;
  VehicleParams nominal_;
  std::unique_ptr<MavlinkBackend> backend_;
  Stack stack_;
  LinkFailsafe failsafe_;
  Measurement m_;
  bool on_hardware_ = false;
  bool stack_armed_ = false;
  bool arm_after_offboard_ = false;  // offboard requested for an arm: arm on its ACK
  bool arm_waiting_for_stream_ = false;  // arm requested within the warm-up: offboard later
  bool have_tick_ = false;
  double last_tick_s_ = 0.0;
  std::vector<LinkEvent> events_;
  std::vector<LinkEvent> scratch_;

  double stream_warmup_left_s(const LinkStatus& status) const;  // of offboard_warmup_s since link-up
  void continue_deferred_arm(const LinkStatus& status, double t_s);
};

}  // namespace phui::mavlink

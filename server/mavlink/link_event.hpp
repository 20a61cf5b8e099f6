#pragma once
// LinkEvent: what the hardware link, its failsafe and the operator requests report
// (every switch, arm, failsafe and command outcome is one). Plain data; the server turns
// them into protocol events clients see.
#include <cstdint>
#include <string>

namespace phui::mavlink {

enum class LinkEventKind : uint8_t {
  LinkUp,            // first valid frames from the vehicle (or back after a loss)
  LinkLost,          // nothing from the vehicle for link_timeout_s
  HeartbeatLost,     // frames still arrive, but no HEARTBEAT for heartbeat_timeout_s
  PoseLost,          // the pose stream (mocap or autopilot) stopped
  PoseRecovered,
  VehicleArmed,      // the vehicle reports armed (HEARTBEAT base_mode)
  VehicleDisarmed,
  ModeChanged,       // custom_mode changed (detail: old -> new)
  CommandSent,       // COMMAND_LONG sent on an operator request (command = MAV_CMD)
  CommandAccepted,   // COMMAND_ACK MAV_RESULT_ACCEPTED
  CommandRejected,   // COMMAND_ACK with another final result (result = MAV_RESULT)
  CommandTimedOut,   // no final ACK after all retries
  BackendSwitched,   // detail: "sim -> hardware" / "hardware -> sim"
  RequestRefused,    // an operator request was refused (detail: why)
  HoldEntered,       // failsafe: link silent → hold position (reference frozen)
  LandEntered,       // failsafe or operator: landing
  Resumed,           // hold left on an operator request with a healthy link
  Killed,            // motors stopped (force disarm sent, zero thrust streamed)
  ButtonMasked,      // sensor stuck active with nothing in the residual to explain it
  ButtonUnmasked,    // the masked sensor released
  GeofenceViolation, // the vehicle itself (not the reference) left the geofence
  TiltExceeded,      // tilt above the sane-state limit
  StateInvalid       // non-finite or non-rotation state from the link
};

const char* to_string(LinkEventKind k);

struct LinkEvent {
  double t_s = 0.0;
  LinkEventKind kind = LinkEventKind::LinkUp;
  uint16_t command = 0;  // MAV_CMD for Command* events
  uint8_t result = 0;    // MAV_RESULT for CommandAccepted/Rejected
  int sensor = 0;        // 1-based, Button* events
  std::string detail;
};

// MAVLink enum values used on this link (common.xml / PX4).
namespace mav {
inline constexpr uint8_t kTypeQuadrotor = 2;
inline constexpr uint8_t kTypeOnboardController = 18;
inline constexpr uint8_t kTypeGcs = 6;
inline constexpr uint8_t kAutopilotArdupilot = 3;
inline constexpr uint8_t kAutopilotInvalid = 8;
inline constexpr uint8_t kAutopilotPx4 = 12;
inline constexpr uint8_t kModeFlagCustomModeEnabled = 1;
inline constexpr uint8_t kModeFlagSafetyArmed = 128;
inline constexpr uint8_t kStateStandby = 3;
inline constexpr uint8_t kStateActive = 4;
inline constexpr uint8_t kStateCritical = 5;
inline constexpr uint8_t kCompAutopilot = 1;
inline constexpr uint8_t kCompOnboardComputer = 191;
inline constexpr uint16_t kCmdNavLand = 21;
inline constexpr uint16_t kCmdDoSetMode = 176;
inline constexpr uint16_t kCmdComponentArmDisarm = 400;
inline constexpr float kForceDisarmMagic = 21196.0f;
inline constexpr uint8_t kResultAccepted = 0;
inline constexpr uint8_t kResultTemporarilyRejected = 1;
inline constexpr uint8_t kResultDenied = 2;
inline constexpr uint8_t kResultUnsupported = 3;
inline constexpr uint8_t kResultFailed = 4;
inline constexpr uint8_t kResultInProgress = 5;
inline constexpr uint8_t kFrameLocalFrd = 20;
inline constexpr uint8_t kFrameBodyFrd = 12;
inline constexpr uint8_t kEstimatorMocap = 6;
// ATTITUDE_TARGET_TYPEMASK bits
inline constexpr uint8_t kIgnoreBodyRollRate = 1, kIgnoreBodyPitchRate = 2, kIgnoreBodyYawRate = 4;
inline constexpr uint8_t kIgnoreThrust = 64, kIgnoreAttitude = 128;
// PX4 custom_mode: main mode in bits 16..23
inline constexpr uint32_t kPx4MainModeOffboard = 6;
inline constexpr uint32_t kPx4MainModePosition = 3;
inline constexpr uint32_t kPx4MainModeAuto = 4;
inline constexpr uint32_t kPx4SubModeAutoLand = 6;      // bits 24..31 in AUTO
inline constexpr uint32_t kPx4SubModeAutoLoiter = 3;
inline constexpr uint32_t px4_custom_mode(uint32_t main, uint32_t sub = 0) { return (main << 16) | (sub << 24); }
inline constexpr uint32_t px4_main_mode(uint32_t custom_mode) { return (custom_mode >> 16) & 0xFFu; }
// ArduCopter modes (custom_mode)
inline constexpr uint32_t kArduCopterGuided = 4;
inline constexpr uint32_t kArduCopterGuidedNoGps = 20;
}  // namespace mav

}  // namespace phui::mavlink

// LinkEvent names (see link_event.hpp).
#include "server/mavlink/link_event.hpp"

namespace phui::mavlink {

const char* to_string(LinkEventKind k) {
  switch (k) {
    case LinkEventKind::LinkUp: return "link_up";
    case LinkEventKind::LinkLost: return "link_lost";
    case LinkEventKind::HeartbeatLost: return "heartbeat_lost";
    case LinkEventKind::PoseLost: return "pose_lost";
    case LinkEventKind::PoseRecovered: return "pose_recovered";
    case LinkEventKind::VehicleArmed: return "vehicle_armed";
    case LinkEventKind::VehicleDisarmed: return "vehicle_disarmed";
    case LinkEventKind::ModeChanged: return "mode_changed";
    case LinkEventKind::CommandSent: return "command_sent";
    case LinkEventKind::CommandAccepted: return "command_accepted";
    case LinkEventKind::CommandRejected: return "command_rejected";
    case LinkEventKind::CommandTimedOut: return "command_timed_out";
    case LinkEventKind::BackendSwitched: return "backend_switched";
    case LinkEventKind::RequestRefused: return "request_refused";
    case LinkEventKind::HoldEntered: return "hold_entered";
    case LinkEventKind::LandEntered: return "land_entered";
    case LinkEventKind::Resumed: return "resumed";
    case LinkEventKind::Killed: return "killed";
    case LinkEventKind::ButtonMasked: return "button_masked";
    case LinkEventKind::ButtonUnmasked: return "button_unmasked";
    case LinkEventKind::GeofenceViolation: return "geofence_violation";
    case LinkEventKind::TiltExceeded: return "tilt_exceeded";
    case LinkEventKind::StateInvalid: return "state_invalid";
  }
  return "unknown";
}

}  // namespace phui::mavlink

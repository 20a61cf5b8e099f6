#pragma once
// Control commands: the typed, fully validated form of the protocol's control operations
// (push, impact, avatar, set_params, trajectory, disturbance, world, record, and the
// hardware ops backend, arm, disarm, land, kill). Built by
// parse_command() on a network thread, queued, and applied by the world thread at the
// next step boundary. Plain values: names, not ids or pointers (the world resolves them
// when it applies the command, and reports an error event if the object is gone).
#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/world_def.hpp"
#include "vehicles/linalg.hpp"
#include "vehicles/trajectory_spec.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui::server {

// An avatar action (ops `push`, `impact`, `avatar` with a scripted action).
struct AvatarActCommand {
  std::string avatar;   // "" = the server's operator hand for `vehicle` (created on demand)
  AvatarActionKind kind = AvatarActionKind::PushSensor;
  std::string vehicle;  // target ("" only for Release/Retreat, or PushPoint without one)
  int sensor = 1;       // PushSensor: 1-based button number (paper s_i)
  double angle_rad = 0.0;              // PushAngle, Impact, Pull: ring angle in B
  Vec3 point_W_m = Vec3::Zero();       // PushPoint
  std::optional<Vec3> direction_W;     // PushPoint (unset: toward the vehicle's CoM)
  double force_N = 2.0;
  double duration_s = 1.0;
  double speed_mps = 1.0;              // Impact
  bool follow = true;  // keep pressing the same ring point while the vehicle yields
};

struct AvatarSpawnCommand {
  std::string avatar;
  Vec3 home_W_m = Vec3(1.0, 0.0, 1.0);
  std::optional<Vec3> body_W_m;  // unset: below and behind the hand
};

struct AvatarRemoveCommand {
  std::string avatar;
};

// Live tuning: `patch` (validated JSON in the vehicle-params format, restricted to the
// tunable sections) is merged onto the vehicle's parameters when applied; `params` is the
// merged result validated against the description the request was checked against.
struct SetParamsCommand {
  std::string vehicle;
  nlohmann::json patch;
  VehicleParams params;
};

struct TrajectoryCommand {
  std::string vehicle;
  TrajectorySpec spec;
};

enum class DisturbanceKind { Wind, Force, Weight, Clear };

struct DisturbanceCommand {
  DisturbanceKind kind = DisturbanceKind::Force;
  std::string vehicle;  // "" = every vehicle (wind, clear)
  // Wind: mean velocity in W and turbulence intensity (std. dev., m/s)
  Vec3 wind_mean_W_mps = Vec3::Zero();
  double turbulence_mps = 0.0;
  // Force: constant force at the CoM (in W, or in H when in_H) and torque in B, from now on
  Vec3 force_N = Vec3::Zero();
  Vec3 torque_B_Nm = Vec3::Zero();
  bool in_H = false;
  // Weight: a hanging mass at a point of the body
  double mass_kg = 0.0;
  Vec3 position_B_m = Vec3::Zero();
};

enum class WorldAction { Pause, Resume, Step, Speed, Reset, Load, SpawnVehicle, RemoveVehicle };

struct WorldCommand {
  WorldAction action = WorldAction::Pause;
  long long steps = 1;         // Step
  double speed = 1.0;          // Speed: real-time factor
  std::string scenario;        // Load: a scenario file (resolved by the service)
  std::string vehicle;         // SpawnVehicle / RemoveVehicle
  Vec3 position_W_m = Vec3(0.0, 0.0, 1.0);  // SpawnVehicle
  VehicleParams params;        // SpawnVehicle: nominal parameters (defaults + overrides)
};

struct RecordCommand {
  bool start = true;
  std::string name;  // run directory name under the server's runs directory ("" = auto)
};

// The hardware ops (docs/hardware.md "Switching and safety"): `backend {to}`, `arm`,
// `disarm`, `land`, `kill` on a vehicle that has a hardware link (phui serve --hardware).
// The world thread forwards them to the vehicle's HardwareLink::request.
enum class HardwareAction { ToHardware, ToSim, Arm, Disarm, Land, Kill };

// "backend hardware", "backend sim", "arm", ... (as HardwareLink names its requests)
inline const char* to_string(HardwareAction a) {
  switch (a) {
    case HardwareAction::ToHardware: return "backend hardware";
    case HardwareAction::ToSim: return "backend sim";
    case HardwareAction::Arm: return "arm";
    case HardwareAction::Disarm: return "disarm";
    case HardwareAction::Land: return "land";
    case HardwareAction::Kill: return "kill";
  }
  return "unknown";
}

struct HardwareCommand {
  std::string vehicle;
  HardwareAction action = HardwareAction::Kill;
};

using ControlCommand =
    std::variant<AvatarActCommand, AvatarSpawnCommand, AvatarRemoveCommand, SetParamsCommand,
                 TrajectoryCommand, DisturbanceCommand, WorldCommand, RecordCommand, HardwareCommand>;

// A command with its origin, so that a failure when it is applied can be reported to the
// client that sent it (an event addressed to `session`, carrying the request id).
struct CommandEnvelope {
  ControlCommand command;
  std::string op;            // the protocol op it came from
  uint64_t session = 0;      // 0: not from a client (scenario, tests)
  nlohmann::json request_id; // the client's `id` (null if none)
};

}  // namespace phui::server

#pragma once
// Control-request parser: (op, request JSON, world description) => ControlCommand.
// Checks types, required/unknown fields, ranges and finiteness, and that named vehicles,
// sensors and avatars exist in the description; throws ProtocolError naming the field
// ("push.sensor: ..."). Pure function of its inputs: runs on network threads.
// Ranges are documented in docs/protocol.md and mirrored in server/schema/*.json.
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "server/commands.hpp"
#include "server/world_description.hpp"

namespace phui::server {

// True for the ops that need the control token (push, impact, avatar, set_params,
// trajectory, disturbance, world, record, backend, arm, disarm, land, kill).
bool is_control_op(std::string_view op);

// The ops answered by the server itself (observation, no token needed).
bool is_observation_op(std::string_view op);

// (op, request, description) => command; throws ProtocolError. `op` must be a control op.
ControlCommand parse_command(std::string_view op, const nlohmann::json& request,
                             const WorldDescription& world);

// The tunable sections of VehicleParams for live set_params (observer, splitter,
// admittance, tracker).
bool is_tunable_section(std::string_view key);

// Merges `patch` (vehicle-params JSON restricted to tunable sections) onto `base` and
// validates the result; `path` names the patch in errors ("set_params.params").
// Throws ProtocolError.
VehicleParams apply_params_patch(const nlohmann::json& patch, const VehicleParams& base,
                                 const std::string& path);

// Allowed ranges (shared with the docs and schemas).
namespace limits {
inline constexpr double kMaxPushForce_N = 20.0;
inline constexpr double kMaxPushDuration_s = 60.0;
inline constexpr double kMaxImpactSpeed_mps = 5.0;
inline constexpr double kMaxAngle_rad = 100.0;       // |angle|; wrapped by the world
inline constexpr double kMaxCoordinate_m = 1000.0;   // |x| of any world point
inline constexpr double kMaxTrajectoryDuration_s = 3600.0;
inline constexpr double kMaxCircleDiameter_m = 100.0;
inline constexpr double kMaxTrajectorySpeed_mps = 5.0;
inline constexpr int kMaxWaypoints = 256;
inline constexpr double kMaxWind_mps = 30.0;
inline constexpr double kMaxTurbulence_mps = 10.0;
inline constexpr double kMaxDisturbanceForce_N = 50.0;
inline constexpr double kMaxDisturbanceTorque_Nm = 10.0;
inline constexpr double kMaxWeight_kg = 2.0;
inline constexpr double kMaxWeightOffset_m = 1.0;
inline constexpr long long kMaxSteps = 100000;
inline constexpr double kMinSpeed = 0.01;            // real-time factor
inline constexpr double kMaxSpeed = 100.0;
inline constexpr int kMaxVehicles = 256;
inline constexpr int kMaxAvatars = 64;
}  // namespace limits

}  // namespace phui::server

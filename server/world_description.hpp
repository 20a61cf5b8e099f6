#pragma once
// WorldDescription: what the served world consists of (vehicles with their parameters and
// ring geometry, avatars, scenario, rates). Immutable once published: a change (vehicle
// spawned, parameters tuned, scenario loaded) publishes a new description with a higher
// version. Requests are validated against it on the network threads.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "vehicles/vehicle_params.hpp"

namespace phui::server {

// A hardware link attached to a vehicle (phui serve --hardware NAME=...).
struct HardwareDescription {
  std::string link;         // the transport ("udp 127.0.0.1:14550 (peer learned)", "serial /dev/ttyACM0 921600")
  std::string pose_source;  // "mocap" (+ " udp 127.0.0.1:14560") | "autopilot"
  std::string setpoints;    // "attitude" | "direct"
  std::string autopilot;    // "px4" | "ardupilot"
};

struct VehicleDescription {
  std::string name;
  VehicleParams params;  // the stack's current (nominal) parameters
  std::string backend = "sim";                // what flies it now: "sim" | "hardware"
  std::optional<HardwareDescription> hardware;  // unset: no hardware link (hardware ops unavailable)
  bool on_hardware() const { return backend == "hardware"; }
};

struct AvatarDescription {
  std::string name;
};

// What the service can do beyond the basics (false: the op answers not_available).
struct ServiceFeatures {
  bool load_scenario = false;
  bool record = false;
  bool spawn_vehicle = true;
  bool avatars = true;
  bool disturbances = true;
  bool wind = false;  // live wind changes (disturbance kind "wind")
};

struct WorldDescription {
  uint64_t version = 0;   // increases with every change
  std::string scenario;   // scenario name or file ("" for a world built in code)
  double physics_rate_Hz = 1000.0;
  double telemetry_rate_Hz = 250.0;  // snapshot publication rate: max subscription rate
  ServiceFeatures features;
  std::vector<VehicleDescription> vehicles;
  std::vector<AvatarDescription> avatars;

  const VehicleDescription* find_vehicle(const std::string& name) const;
  const AvatarDescription* find_avatar(const std::string& name) const;
  // The first vehicle flying on hardware, or nullptr.
  const VehicleDescription* first_on_hardware() const;
};

// The description as sent in `hello` and `world_changed` (vehicles with ring geometry,
// avatars, scenario, rates; not the full parameter set — see get_params).
nlohmann::json to_json(const WorldDescription& d);

// Ring geometry of one vehicle for clients: radius, sensors (position, normal, kind).
nlohmann::json ring_to_json(const RingParams& ring);

}  // namespace phui::server

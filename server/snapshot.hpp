#pragma once
// Snapshot: one immutable picture of the world at a step boundary, published by the world
// thread (std::shared_ptr<const Snapshot>) and read by any number of network threads.
// The JSON of each channel is encoded lazily, at most once per snapshot, by whichever
// thread asks first (std::call_once), and then shared by every client.
#include <array>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "vehicles/linalg.hpp"
#include "vehicles/measurement.hpp"
#include "vehicles/stack_telemetry.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui::server {

// Ground truth of one vehicle (engine only: for display and scoring, never for the stack).
struct VehicleTruth {
  Vec3 p_W_m = Vec3::Zero();
  Vec3 v_W_mps = Vec3::Zero();
  Mat3 R_WB = Mat3::Identity();
  Vec3 omega_B_radps = Vec3::Zero();
  Vec3 F_int_W_N = Vec3::Zero();     // true interaction force (avatar contacts on the ring)
  Vec3 tau_int_B_Nm = Vec3::Zero();
  Vec3 F_dis_W_N = Vec3::Zero();     // true disturbance force (wind, weights, mismatch, ...)
  Vec3 tau_dis_B_Nm = Vec3::Zero();
  std::array<double, kMaxSensors> sensor_force_N{};  // true force pressing each sensor
  bool in_contact = false;
};

// The health of a vehicle's hardware link (phui serve --hardware) when the snapshot was
// taken; times and ages on the link's clock.
struct LinkFrame {
  double t_s = 0.0;               // link clock
  bool connected = false;         // frames from the vehicle within the link timeout
  bool healthy = false;           // the switch precondition (LinkHealth::healthy)
  std::string reason;             // first failing check ("" when healthy)
  double link_age_s = 1e9;        // since the last frame
  double heartbeat_age_s = 1e9;   // since the last HEARTBEAT
  double pose_age_s = 1e9;        // since the last pose sample
  bool armed = false;             // as the vehicle reports it
  bool offboard = false;          // in the mode that follows our setpoints
  uint32_t custom_mode = 0;
  std::string failsafe = "nominal";  // nominal | hold | land | killed
  uint32_t button_mask = 0;       // bit i: sensor i+1 masked as stuck
  uint64_t frames_rx = 0, rx_errors = 0, setpoints_tx = 0;
};

struct VehicleFrame {
  std::string name;
  bool armed = true;
  Measurement measurement;   // what the stack saw (including the ring readings)
  StackTelemetry telemetry;  // every intermediate quantity of the stack
  VehicleTruth truth;        // on hardware: the measured state, forces zero (no ground truth)
  std::string backend = "sim";    // "sim" | "hardware": where measurement/telemetry come from
  std::optional<LinkFrame> link;  // set when the vehicle has a hardware link
};

struct AvatarFrame {
  std::string name;
  Vec3 hand_p_W_m = Vec3::Zero();
  Vec3 body_p_W_m = Vec3::Zero();
  std::string action;    // the current (or last) action: "idle", "push_sensor", ...
  std::string phase;     // "idle", "reach", "press", ...
  std::string target;    // vehicle acted on ("" if none)
  bool in_contact = false;
};

struct WorldStatus {
  bool paused = false;
  double speed = 1.0;          // requested real-time factor
  double realtime_factor = 0;  // measured (wall-clock, informative only)
  bool behind = false;         // the world could not keep the requested pace
  uint64_t steps = 0;          // physics steps since the last reset
  bool recording = false;
};

class Snapshot {
 public:
  Snapshot() = default;
  Snapshot(const Snapshot&) = delete;
  Snapshot& operator=(const Snapshot&) = delete;

  uint64_t seq = 0;                  // increases with every published snapshot
  uint64_t epoch = 0;                // increases on reset / scenario load (time restarts)
  uint64_t description_version = 0;  // WorldDescription::version this snapshot belongs to
  double t_s = 0.0;                  // sim time
  int64_t published_ns = 0;          // steady_clock at publication (latency measurement only)
  WorldStatus world;
  std::vector<VehicleFrame> vehicles;
  std::vector<AvatarFrame> avatars;

  // Index of the vehicle called `name`, or -1.
  int find_vehicle(const std::string& name) const;

  // Call once, after filling the data and before publishing: sizes the encoding cache.
  void seal();

  // JSON payloads of the channels (the `data` of a telemetry message, the Foxglove
  // message payload). Thread-safe; encoded on first use. Requires seal().
  const std::string& world_json() const;
  const std::string& vehicle_json(std::size_t i) const;
  // The complete native `telemetry` message of channel "world" / "vehicle/<name>" (the
  // same for every native client, so built once).
  const std::string& world_message() const;
  const std::string& vehicle_message(std::size_t i) const;

 private:
  struct Lazy {
    std::once_flag once, once_message;
    std::string text, message;
  };
  std::unique_ptr<Lazy[]> cache_;  // [0] world, [1 + i] vehicle i
};

}  // namespace phui::server

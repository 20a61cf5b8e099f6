#pragma once
// Telemetry encoders: (snapshot data) => the JSON payloads of the `world` and
// `vehicle/<name>` channels (schemas: server/schema/world_frame.json,
// server/schema/vehicle_frame.json). Quaternions are [w, x, y, z] of R_B^W.
#include <string>

#include "server/snapshot.hpp"

namespace phui::server {

// Poses of everything (true state, for display) and the world status.
std::string encode_world_frame(const Snapshot& s);

// One vehicle: measurement (what the stack saw), the StackTelemetry and ground truth.
std::string encode_vehicle_frame(const VehicleFrame& v, double t_s);

// The native protocol's telemetry message: {"op":"telemetry","channel":...,"seq":...,
// "t_s":...,"data":<payload>} (server/schema/telemetry.json).
std::string encode_native_telemetry(const std::string& channel, uint64_t seq, double t_s, const std::string& payload);

// Names of the set bits of StackTelemetry::flags ("bad_measurement", ...).
std::string flag_names_json(uint32_t flags);

}  // namespace phui::server

// libFuzzer target: the protocol's control-request parser (server/command_parser.hpp):
// one request frame (JSON text) => json::parse => parse_command(op, request, world).
//   (bytes) => (no crash, sanitizer report, leak or escaped non-ProtocolError exception;
//               every accepted command keeps the documented ranges)
// The world description has two vehicles (default params and force-ring-4bit, so sensor
// counts differ), one avatar and every feature on. Frames nested deeper than the
// transport's limit (32, native_protocol.cpp) are skipped: the transport refuses them
// before parsing (fuzz_protocol_session fuzzes that path).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/command_parser.hpp"
#include "server/protocol_error.hpp"
#include "tests/fuzz/fuzz_support.hpp"
#include "vehicles/vehicle_params_json.hpp"

namespace srv = phui::server;
namespace L = phui::server::limits;
using nlohmann::json;
using phui::fuzz::check;

namespace {

const srv::WorldDescription& world() {
  static const srv::WorldDescription w = [] {
    srv::WorldDescription d;
    d.version = 1;
    d.scenario = "fuzz";
    d.features = {.load_scenario = true, .record = true, .spawn_vehicle = true, .avatars = true,
                  .disturbances = true};
    phui::VehicleParams a = phui::default_vehicle_params();
    a.name = "uav";
    d.vehicles.push_back({"uav", a});
    auto b = phui::load_vehicle_params(std::string(PHUI_SOURCE_DIR) + "/configs/vehicles/force-ring-4bit.json");
    if (!b) phui::fuzz::fail("cannot load the fuzz world's second vehicle", b.error());
    phui::VehicleParams pb = b.value();
    pb.name = "ring4";
    d.vehicles.push_back({"ring4", pb});
    d.avatars.push_back({"hand"});
    return d;
  }();
  return w;
}

int depth(const json& j) {
  int deepest = 0;
  std::vector<std::pair<const json*, int>> todo{{&j, 1}};
  while (!todo.empty()) {
    auto [x, d] = todo.back();
    todo.pop_back();
    deepest = std::max(deepest, d);
    if (x->is_structured() && d <= 64)
      for (const auto& c : *x) todo.push_back({&c, d + 1});
  }
  return deepest;
}

bool finite(const phui::Vec3& v) { return v.allFinite(); }
bool within(const phui::Vec3& v, double max_abs) { return finite(v) && v.cwiseAbs().maxCoeff() <= max_abs; }
bool in_left_open(double x, double lo, double hi) { return std::isfinite(x) && x > lo && x <= hi; }
bool in_closed(double x, double lo, double hi) { return std::isfinite(x) && x >= lo && x <= hi; }

void check_params(const phui::VehicleParams& p, const char* what) {
  const std::string why = phui::validate_vehicle_params(p);
  check(why.empty(), what, why);
  check(phui::fuzz::all_finite(phui::vehicle_params_to_json(p)), what, "non-finite parameter");
}

const srv::VehicleDescription* vehicle(const std::string& name) { return world().find_vehicle(name); }

// The promises of an accepted command (ranges from command_parser.hpp's limits).
void check_command(const srv::ControlCommand& cmd) {
  std::visit(
      [](const auto& c) {
        using T = std::decay_t<decltype(c)>;
        if constexpr (std::is_same_v<T, srv::AvatarActCommand>) {
          check(c.avatar.empty() || world().find_avatar(c.avatar), "act: unknown avatar accepted", c.avatar);
          check(c.vehicle.empty() || vehicle(c.vehicle), "act: unknown vehicle accepted", c.vehicle);
          check(in_left_open(c.force_N, 0.0, L::kMaxPushForce_N), "act: force_N out of range");
          check(in_left_open(c.duration_s, 0.0, L::kMaxPushDuration_s), "act: duration_s out of range");
          check(in_left_open(c.speed_mps, 0.0, L::kMaxImpactSpeed_mps), "act: speed_mps out of range");
          check(in_closed(c.angle_rad, -L::kMaxAngle_rad, L::kMaxAngle_rad), "act: angle_rad out of range");
          check(within(c.point_W_m, L::kMaxCoordinate_m), "act: point_W_m out of range");
          if (c.direction_W) check(std::abs(c.direction_W->norm() - 1.0) < 1e-9, "act: direction_W not unit");
          if (c.kind == phui::AvatarActionKind::PushSensor) {
            const auto* v = vehicle(c.vehicle);
            check(v != nullptr, "push: sensor push without a vehicle");
            check(c.sensor >= 1 && c.sensor <= static_cast<int>(v->params.ring.sensors.size()),
                  "push: sensor number out of range", std::to_string(c.sensor));
          }
        } else if constexpr (std::is_same_v<T, srv::AvatarSpawnCommand>) {
          check(!c.avatar.empty() && !world().find_avatar(c.avatar), "spawn: bad avatar name accepted", c.avatar);
          check(within(c.home_W_m, L::kMaxCoordinate_m), "spawn: home_W_m out of range");
          if (c.body_W_m) check(within(*c.body_W_m, L::kMaxCoordinate_m), "spawn: body_W_m out of range");
        } else if constexpr (std::is_same_v<T, srv::AvatarRemoveCommand>) {
          check(world().find_avatar(c.avatar) != nullptr, "remove: unknown avatar accepted", c.avatar);
        } else if constexpr (std::is_same_v<T, srv::SetParamsCommand>) {
          check(vehicle(c.vehicle) != nullptr, "set_params: unknown vehicle accepted", c.vehicle);
          check(c.patch.is_object() && !c.patch.empty(), "set_params: patch is not a non-empty object");
          check_params(c.params, "set_params: invalid params accepted");
        } else if constexpr (std::is_same_v<T, srv::TrajectoryCommand>) {
          check(vehicle(c.vehicle) != nullptr, "trajectory: unknown vehicle accepted", c.vehicle);
          const phui::TrajectorySpec& s = c.spec;
          check(within(s.position_W_m, L::kMaxCoordinate_m) && s.position_W_m.z() >= 0.0,
                "trajectory: position out of range");
          check(in_closed(s.yaw_rad, -L::kMaxAngle_rad, L::kMaxAngle_rad), "trajectory: yaw out of range");
          check(in_left_open(s.duration_s, 0.0, L::kMaxTrajectoryDuration_s), "trajectory: duration out of range");
          check(in_left_open(s.diameter_m, 0.0, L::kMaxCircleDiameter_m), "trajectory: diameter out of range");
          check(in_left_open(s.speed_mps, 0.0, L::kMaxTrajectorySpeed_mps), "trajectory: speed out of range");
          check(s.waypoints_W_m.size() <= static_cast<std::size_t>(L::kMaxWaypoints), "trajectory: too many waypoints");
          if (s.kind == phui::TrajectoryKind::Waypoints) check(!s.waypoints_W_m.empty(), "trajectory: no waypoints");
          for (const auto& p : s.waypoints_W_m)
            check(within(p, L::kMaxCoordinate_m) && p.z() >= 0.0, "trajectory: waypoint out of range");
        } else if constexpr (std::is_same_v<T, srv::DisturbanceCommand>) {
          check(c.vehicle.empty() || vehicle(c.vehicle), "disturbance: unknown vehicle accepted", c.vehicle);
          check(within(c.wind_mean_W_mps, L::kMaxWind_mps), "disturbance: wind out of range");
          check(in_closed(c.turbulence_mps, 0.0, L::kMaxTurbulence_mps), "disturbance: turbulence out of range");
          check(within(c.force_N, L::kMaxDisturbanceForce_N), "disturbance: force out of range");
          check(within(c.torque_B_Nm, L::kMaxDisturbanceTorque_Nm), "disturbance: torque out of range");
          check(in_closed(c.mass_kg, 0.0, L::kMaxWeight_kg), "disturbance: mass out of range");
          check(within(c.position_B_m, L::kMaxWeightOffset_m), "disturbance: weight offset out of range");
        } else if constexpr (std::is_same_v<T, srv::WorldCommand>) {
          check(c.steps >= 1 && c.steps <= L::kMaxSteps, "world: steps out of range");
          check(in_closed(c.speed, L::kMinSpeed, L::kMaxSpeed), "world: speed out of range");
          check(within(c.position_W_m, L::kMaxCoordinate_m) && c.position_W_m.z() >= 0.0,
                "world: spawn position out of range");
          if (c.action == srv::WorldAction::SpawnVehicle) {
            check(!c.vehicle.empty() && !vehicle(c.vehicle), "world: bad vehicle name accepted", c.vehicle);
            check_params(c.params, "world.spawn_vehicle: invalid params accepted");
          }
          if (c.action == srv::WorldAction::RemoveVehicle)
            check(vehicle(c.vehicle) != nullptr, "world: unknown vehicle removal accepted", c.vehicle);
        } else if constexpr (std::is_same_v<T, srv::RecordCommand>) {
          check(c.start || c.name.empty(), "record: stop with a name accepted");
        }
      },
      cmd);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  const json req = json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
  if (req.is_discarded() || !req.is_object() || depth(req) > 32) return 0;
  const auto op = req.find("op");
  if (op == req.end() || !op->is_string()) return 0;
  const std::string name = op->get<std::string>();
  if (!srv::is_control_op(name)) return 0;
  try {
    check_command(srv::parse_command(name, req, world()));
  } catch (const srv::ProtocolError& e) {
    phui::fuzz::check_error_message(e.what(), "parse_command",
                                    std::string_view(reinterpret_cast<const char*>(data), size));
  }
  return 0;
}

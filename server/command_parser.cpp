#include "server/command_parser.hpp"

#include <array>

#include "server/json_fields.hpp"
#include "vehicles/vehicle_params_json.hpp"

namespace phui::server {

namespace {

using json = nlohmann::json;
namespace L = limits;

constexpr std::array<std::string_view, 13> kControlOps = {
    "push", "impact", "avatar", "set_params", "trajectory", "disturbance", "world", "record",
    "backend", "arm", "disarm", "land", "kill"};
constexpr std::array<std::string_view, 7> kObservationOps = {
    "hello", "auth", "subscribe", "unsubscribe", "get_params", "ping", "describe"};
constexpr std::array<std::string_view, 4> kTunableSections = {"observer", "splitter", "admittance",
                                                              "tracker"};

const VehicleDescription& require_vehicle(const JsonFields& f, std::string_view key,
                                          const WorldDescription& world) {
  const std::string name = f.name(key);
  const VehicleDescription* v = world.find_vehicle(name);
  if (!v) {
    std::string list;
    for (const auto& x : world.vehicles) list += (list.empty() ? "" : ", ") + x.name;
    f.fail(ErrorCode::UnknownVehicle, key,
           "no vehicle \"" + name + "\" (vehicles: " + (list.empty() ? "none" : list) + ")");
  }
  return *v;
}

const AvatarDescription& require_avatar(const JsonFields& f, std::string_view key,
                                        const WorldDescription& world) {
  const std::string name = f.name(key);
  const AvatarDescription* a = world.find_avatar(name);
  if (!a) {
    std::string list;
    for (const auto& x : world.avatars) list += (list.empty() ? "" : ", ") + x.name;
    f.fail(ErrorCode::UnknownAvatar, key,
           "no avatar \"" + name + "\" (avatars: " + (list.empty() ? "none" : list) + ")");
  }
  return *a;
}

// Ops that act on the simulated plant (pushes, disturbances, live tuning) are not
// available for a vehicle that flies on hardware: its twin is out of the physics.
void require_simulated(const JsonFields& f, std::string_view key, const VehicleDescription& v,
                       const std::string& what) {
  if (v.on_hardware())
    f.fail(ErrorCode::NotAvailable, key,
           "vehicle \"" + v.name + "\" flies on hardware (backend hardware): " + what +
               " (switch it back with {\"op\": \"backend\", \"to\": \"sim\"})");
}

void require_feature(bool available, const std::string& what) {
  if (!available) throw ProtocolError(ErrorCode::NotAvailable, what + ": not available in this server");
}

// The push target and strength shared by `push` and `avatar` action "push".
void parse_push_fields(const JsonFields& f, const WorldDescription& world, AvatarActCommand& c) {
  const VehicleDescription& v = require_vehicle(f, "vehicle", world);
  require_simulated(f, "vehicle", v, "push its real ring");
  c.vehicle = v.name;
  const std::string_view target = f.exactly_one_of({"sensor", "angle_rad", "point_W_m"});
  if (target == "sensor") {
    const auto& raw = f.raw("sensor");
    const long long n = static_cast<long long>(v.params.ring.sensors.size());
    if (!raw.is_number_integer())
      f.fail(ErrorCode::InvalidField, "sensor",
             "expected an integer sensor number in [1, " + std::to_string(n) + "], got " +
                 describe_json_value(raw));
    const long long s = raw.is_number_unsigned() ? static_cast<long long>(std::min<unsigned long long>(
                                                       raw.get<unsigned long long>(), 1ull << 40))
                                                 : raw.get<long long>();
    if (s < 1 || s > n)
      f.fail(ErrorCode::UnknownSensor, "sensor",
             "vehicle \"" + v.name + "\" has sensors 1.." + std::to_string(n) + " (paper s_i), got " +
                 std::to_string(s));
    c.kind = AvatarActionKind::PushSensor;
    c.sensor = static_cast<int>(s);
    if (f.has("direction_W"))
      f.fail(ErrorCode::InvalidField, "direction_W", "only allowed with point_W_m");
  } else if (target == "angle_rad") {
    c.kind = AvatarActionKind::PushAngle;
    c.angle_rad = f.number("angle_rad", Range::closed(-L::kMaxAngle_rad, L::kMaxAngle_rad));
    if (f.has("direction_W"))
      f.fail(ErrorCode::InvalidField, "direction_W", "only allowed with point_W_m");
  } else {
    c.kind = AvatarActionKind::PushPoint;
    c.point_W_m = f.vec3("point_W_m", L::kMaxCoordinate_m);
    if (auto d = f.opt_vec3("direction_W", 1e3)) {
      if (!(d->norm() > 1e-9)) f.fail(ErrorCode::InvalidField, "direction_W", "expected a non-zero vector");
      c.direction_W = d->normalized();
    }
  }
  c.force_N = f.number("force_N", Range::left_open(0.0, L::kMaxPushForce_N));
  c.duration_s = f.number("duration_s", Range::left_open(0.0, L::kMaxPushDuration_s));
  c.follow = f.opt_boolean("follow").value_or(true);  // keep pressing while the vehicle yields
}

AvatarActCommand parse_push(const JsonFields& f, const WorldDescription& world) {
  require_feature(world.features.avatars, "push");
  f.reject_unknown({"vehicle", "sensor", "angle_rad", "point_W_m", "direction_W", "force_N",
                    "duration_s", "follow", "avatar"});
  AvatarActCommand c;
  if (f.has("avatar")) c.avatar = require_avatar(f, "avatar", world).name;
  parse_push_fields(f, world, c);
  return c;
}

AvatarActCommand parse_impact(const JsonFields& f, const WorldDescription& world) {
  require_feature(world.features.avatars, "impact");
  f.reject_unknown({"vehicle", "angle_rad", "speed_mps", "avatar"});
  AvatarActCommand c;
  c.kind = AvatarActionKind::Impact;
  if (f.has("avatar")) c.avatar = require_avatar(f, "avatar", world).name;
  c.vehicle = require_vehicle(f, "vehicle", world).name;
  require_simulated(f, "vehicle", *world.find_vehicle(c.vehicle), "no simulated impacts");
  c.angle_rad = f.number("angle_rad", Range::closed(-L::kMaxAngle_rad, L::kMaxAngle_rad));
  c.speed_mps = f.number("speed_mps", Range::left_open(0.0, L::kMaxImpactSpeed_mps));
  return c;
}

ControlCommand parse_avatar(const JsonFields& f, const WorldDescription& world) {
  require_feature(world.features.avatars, "avatar");
  const std::string action =
      f.choice("action", {"push", "impact", "pull", "release", "retreat", "spawn", "remove"});
  if (action == "spawn") {
    f.reject_unknown({"avatar", "action", "home_W_m", "body_W_m"});
    AvatarSpawnCommand c;
    c.avatar = f.name("avatar");
    if (c.avatar.rfind("op-", 0) == 0)
      f.fail(ErrorCode::InvalidField, "avatar", "names starting with \"op-\" are reserved for the operator's hands");
    if (world.find_avatar(c.avatar))
      f.fail(ErrorCode::AlreadyExists, "avatar", "an avatar \"" + c.avatar + "\" already exists");
    if (static_cast<int>(world.avatars.size()) >= L::kMaxAvatars)
      throw ProtocolError(ErrorCode::InvalidField,
                          "avatar: at most " + std::to_string(L::kMaxAvatars) + " avatars");
    if (auto h = f.opt_vec3("home_W_m", L::kMaxCoordinate_m)) c.home_W_m = *h;
    c.body_W_m = f.opt_vec3("body_W_m", L::kMaxCoordinate_m);
    return c;
  }
  const std::string avatar = require_avatar(f, "avatar", world).name;
  if (action == "remove") {
    f.reject_unknown({"avatar", "action"});
    return AvatarRemoveCommand{avatar};
  }
  AvatarActCommand c;
  c.avatar = avatar;
  if (action == "push") {
    f.reject_unknown({"avatar", "action", "vehicle", "sensor", "angle_rad", "point_W_m",
                      "direction_W", "force_N", "duration_s", "follow"});
    parse_push_fields(f, world, c);
  } else if (action == "impact") {
    f.reject_unknown({"avatar", "action", "vehicle", "angle_rad", "speed_mps"});
    c.kind = AvatarActionKind::Impact;
    c.vehicle = require_vehicle(f, "vehicle", world).name;
    require_simulated(f, "vehicle", *world.find_vehicle(c.vehicle), "no simulated impacts");
    c.angle_rad = f.number("angle_rad", Range::closed(-L::kMaxAngle_rad, L::kMaxAngle_rad));
    c.speed_mps = f.number("speed_mps", Range::left_open(0.0, L::kMaxImpactSpeed_mps));
  } else if (action == "pull") {
    f.reject_unknown({"avatar", "action", "vehicle", "angle_rad", "force_N", "duration_s"});
    c.kind = AvatarActionKind::Pull;
    c.vehicle = require_vehicle(f, "vehicle", world).name;
    require_simulated(f, "vehicle", *world.find_vehicle(c.vehicle), "no simulated pulls");
    c.angle_rad = f.number("angle_rad", Range::closed(-L::kMaxAngle_rad, L::kMaxAngle_rad));
    c.force_N = f.number("force_N", Range::left_open(0.0, L::kMaxPushForce_N));
    c.duration_s = f.number("duration_s", Range::left_open(0.0, L::kMaxPushDuration_s));
  } else {
    f.reject_unknown({"avatar", "action"});
    c.kind = action == "release" ? AvatarActionKind::Release : AvatarActionKind::Retreat;
  }
  return c;
}

SetParamsCommand parse_set_params(const JsonFields& f, const WorldDescription& world) {
  f.reject_unknown({"vehicle", "params"});
  SetParamsCommand c;
  const VehicleDescription& v = require_vehicle(f, "vehicle", world);
  require_simulated(f, "vehicle", v, "its stack is tuned before the switch");
  c.vehicle = v.name;
  c.patch = f.raw("params");
  c.params = apply_params_patch(c.patch, v.params, f.path_of("params"));
  return c;
}

TrajectoryCommand parse_trajectory(const JsonFields& f, const WorldDescription& world) {
  TrajectoryCommand c;
  c.vehicle = require_vehicle(f, "vehicle", world).name;
  const std::string kind = f.choice("kind", {"hover", "takeoff", "land", "circle", "waypoints"});
  TrajectorySpec& s = c.spec;
  auto position = [&](std::string_view key) {
    Vec3 p = f.vec3(key, L::kMaxCoordinate_m);
    if (p.z() < 0.0) f.fail(ErrorCode::InvalidField, key, "expected z >= 0 (above the ground)");
    return p;
  };
  const Range duration = Range::left_open(0.0, L::kMaxTrajectoryDuration_s);
  const Range speed = Range::left_open(0.0, L::kMaxTrajectorySpeed_mps);
  const Range yaw = Range::closed(-L::kMaxAngle_rad, L::kMaxAngle_rad);
  if (kind == "hover") {
    f.reject_unknown({"vehicle", "kind", "position_W_m", "yaw_rad"});
    s.kind = TrajectoryKind::Hover;
    s.position_W_m = position("position_W_m");
  } else if (kind == "takeoff") {
    f.reject_unknown({"vehicle", "kind", "position_W_m", "yaw_rad", "duration_s"});
    s.kind = TrajectoryKind::Takeoff;
    s.position_W_m = position("position_W_m");
    if (auto d = f.opt_number("duration_s", duration)) s.duration_s = *d;
  } else if (kind == "land") {
    f.reject_unknown({"vehicle", "kind", "yaw_rad", "duration_s", "speed_mps"});
    s.kind = TrajectoryKind::Land;
    if (auto d = f.opt_number("duration_s", duration)) s.duration_s = *d;
    if (auto v = f.opt_number("speed_mps", speed)) s.speed_mps = *v;
  } else if (kind == "circle") {
    f.reject_unknown({"vehicle", "kind", "position_W_m", "yaw_rad", "diameter_m", "speed_mps", "clockwise"});
    s.kind = TrajectoryKind::Circle;
    s.position_W_m = position("position_W_m");
    if (auto d = f.opt_number("diameter_m", Range::left_open(0.0, L::kMaxCircleDiameter_m)))
      s.diameter_m = *d;
    if (auto v = f.opt_number("speed_mps", speed)) s.speed_mps = *v;
    s.clockwise = f.opt_boolean("clockwise").value_or(false);
  } else {
    f.reject_unknown({"vehicle", "kind", "waypoints_W_m", "yaw_rad", "speed_mps"});
    s.kind = TrajectoryKind::Waypoints;
    const json& wps = f.raw("waypoints_W_m");
    if (!wps.is_array() || wps.empty() || wps.size() > static_cast<std::size_t>(L::kMaxWaypoints))
      f.fail(ErrorCode::InvalidField, "waypoints_W_m",
             "expected an array of 1 to " + std::to_string(L::kMaxWaypoints) + " points, got " +
                 describe_json_value(wps));
    for (std::size_t i = 0; i < wps.size(); ++i) {
      const json one = json::object({{"p", wps[i]}});
      JsonFields item(one, f.path_of("waypoints_W_m") + "[" + std::to_string(i) + "]");
      Vec3 p;
      try {
        p = item.vec3("p", L::kMaxCoordinate_m);
      } catch (const ProtocolError& e) {  // re-word without the helper key
        std::string m = e.what();
        const std::string helper = item.path() + ".p";
        if (m.rfind(helper, 0) == 0) m = item.path() + m.substr(helper.size());
        throw ProtocolError(e.code(), m);
      }
      if (p.z() < 0.0)
        throw ProtocolError(ErrorCode::InvalidField, item.path() + ": expected z >= 0 (above the ground)");
      s.waypoints_W_m.push_back(p);
    }
    if (auto v = f.opt_number("speed_mps", speed)) s.speed_mps = *v;
  }
  if (auto y = f.opt_number("yaw_rad", yaw)) s.yaw_rad = *y;
  return c;
}

DisturbanceCommand parse_disturbance(const JsonFields& f, const WorldDescription& world) {
  require_feature(world.features.disturbances, "disturbance");
  DisturbanceCommand c;
  const std::string kind = f.choice("kind", {"wind", "force", "weight", "clear"});
  if (kind == "wind") {
    f.reject_unknown({"kind", "vehicle", "mean_W_mps", "turbulence_mps"});
    require_feature(world.features.wind, "disturbance.wind");
    c.kind = DisturbanceKind::Wind;
    if (f.has("vehicle")) c.vehicle = require_vehicle(f, "vehicle", world).name;
    c.wind_mean_W_mps = f.vec3("mean_W_mps", L::kMaxWind_mps);
    c.turbulence_mps = f.opt_number("turbulence_mps", Range::closed(0.0, L::kMaxTurbulence_mps)).value_or(0.0);
  } else if (kind == "force") {
    f.reject_unknown({"kind", "vehicle", "force_N", "torque_B_Nm", "frame"});
    c.kind = DisturbanceKind::Force;
    c.vehicle = require_vehicle(f, "vehicle", world).name;
    require_simulated(f, "vehicle", *world.find_vehicle(c.vehicle), "no simulated disturbances");
    c.force_N = f.vec3("force_N", L::kMaxDisturbanceForce_N);
    if (auto t = f.opt_vec3("torque_B_Nm", L::kMaxDisturbanceTorque_Nm)) c.torque_B_Nm = *t;
    c.in_H = f.has("frame") && f.choice("frame", {"W", "H"}) == "H";
  } else if (kind == "weight") {
    f.reject_unknown({"kind", "vehicle", "mass_kg", "position_B_m"});
    c.kind = DisturbanceKind::Weight;
    c.vehicle = require_vehicle(f, "vehicle", world).name;
    require_simulated(f, "vehicle", *world.find_vehicle(c.vehicle), "no simulated disturbances");
    c.mass_kg = f.number("mass_kg", Range::left_open(0.0, L::kMaxWeight_kg));
    c.position_B_m = f.vec3("position_B_m", L::kMaxWeightOffset_m);
  } else {
    f.reject_unknown({"kind", "vehicle"});
    c.kind = DisturbanceKind::Clear;
    if (f.has("vehicle")) {
      c.vehicle = require_vehicle(f, "vehicle", world).name;
      require_simulated(f, "vehicle", *world.find_vehicle(c.vehicle), "no simulated disturbances");
    }
  }
  return c;
}

// A vehicle on hardware flies in real time: the world may not be paused, stepped, slowed
// or rebuilt under it (its telemetry is sampled into the world's sim-time snapshots).
void require_no_hardware(const JsonFields& f, const WorldDescription& world, const std::string& action) {
  if (const VehicleDescription* v = world.first_on_hardware())
    f.fail(ErrorCode::NotAvailable, "action",
           "\"" + action + "\" is not available while vehicle \"" + v->name +
               "\" flies on hardware (a real vehicle cannot be paused; switch it back to sim first)");
}

WorldCommand parse_world(const JsonFields& f, const WorldDescription& world) {
  WorldCommand c;
  const std::string action = f.choice(
      "action", {"pause", "resume", "step", "speed", "reset", "load", "spawn_vehicle", "remove_vehicle"});
  if (action == "pause" || action == "step" || action == "reset" || action == "load") require_no_hardware(f, world, action);
  if (action == "pause" || action == "resume" || action == "reset") {
    f.reject_unknown({"action"});
    c.action = action == "pause" ? WorldAction::Pause : action == "resume" ? WorldAction::Resume : WorldAction::Reset;
  } else if (action == "step") {
    f.reject_unknown({"action", "steps"});
    c.action = WorldAction::Step;
    c.steps = f.opt_integer("steps", 1, L::kMaxSteps).value_or(1);
  } else if (action == "speed") {
    f.reject_unknown({"action", "speed"});
    c.action = WorldAction::Speed;
    c.speed = f.number("speed", Range::closed(L::kMinSpeed, L::kMaxSpeed));
    if (c.speed != 1.0) require_no_hardware(f, world, "speed");
  } else if (action == "load") {
    f.reject_unknown({"action", "scenario"});
    require_feature(world.features.load_scenario, "world.load");
    c.action = WorldAction::Load;
    c.scenario = f.string("scenario", 4096);
  } else if (action == "spawn_vehicle") {
    f.reject_unknown({"action", "vehicle", "position_W_m", "params"});
    require_feature(world.features.spawn_vehicle, "world.spawn_vehicle");
    c.action = WorldAction::SpawnVehicle;
    c.vehicle = f.name("vehicle");
    if (world.find_vehicle(c.vehicle))
      f.fail(ErrorCode::AlreadyExists, "vehicle", "a vehicle \"" + c.vehicle + "\" already exists");
    if (static_cast<int>(world.vehicles.size()) >= L::kMaxVehicles)
      throw ProtocolError(ErrorCode::InvalidField,
                          "world.vehicle: at most " + std::to_string(L::kMaxVehicles) + " vehicles");
    if (auto p = f.opt_vec3("position_W_m", L::kMaxCoordinate_m)) {
      if (p->z() < 0.0) f.fail(ErrorCode::InvalidField, "position_W_m", "expected z >= 0 (above the ground)");
      c.position_W_m = *p;
    }
    c.params = default_vehicle_params();
    if (f.has("params")) {
      auto r = vehicle_params_from_json(f.raw("params"), f.path_of("params"));
      if (!r) throw ProtocolError(r.error().find("unknown key") != std::string::npos ? ErrorCode::UnknownField
                                                                                    : ErrorCode::InvalidField,
                                  r.error());
      c.params = r.value();
    }
    c.params.name = c.vehicle;
  } else {
    f.reject_unknown({"action", "vehicle"});
    require_feature(world.features.spawn_vehicle, "world.remove_vehicle");
    c.action = WorldAction::RemoveVehicle;
    const VehicleDescription& v = require_vehicle(f, "vehicle", world);
    if (v.hardware)
      f.fail(ErrorCode::NotAvailable, "vehicle",
             "vehicle \"" + v.name + "\" has a hardware link (" + v.hardware->link + "): it cannot be removed");
    c.vehicle = v.name;
  }
  return c;
}

RecordCommand parse_record(const JsonFields& f, const WorldDescription& world) {
  f.reject_unknown({"action", "name"});
  require_feature(world.features.record, "record");
  RecordCommand c;
  c.start = f.choice("action", {"start", "stop"}) == "start";
  if (f.has("name")) {
    if (!c.start) f.fail(ErrorCode::InvalidField, "name", "only allowed with action \"start\"");
    c.name = f.name("name");
  }
  return c;
}

// backend {vehicle, to}, arm/disarm/land/kill {vehicle}: the vehicle must have a hardware
// link. What the description already tells (arm/land a vehicle that is on sim) is refused
// here with the code HardwareLink would give; the rest is decided on the world thread.
HardwareCommand parse_hardware(std::string_view op, const JsonFields& f, const WorldDescription& world) {
  if (op == "backend") f.reject_unknown({"vehicle", "to"});
  else f.reject_unknown({"vehicle"});
  HardwareCommand c;
  const VehicleDescription& v = require_vehicle(f, "vehicle", world);
  c.vehicle = v.name;
  if (!v.hardware)
    f.fail(ErrorCode::NotAvailable, "vehicle",
           "vehicle \"" + v.name + "\" has no hardware link (attach one: phui serve --hardware " + v.name +
               "=udp:PORT)");
  if (op == "backend") {
    c.action = f.choice("to", {"hardware", "sim"}) == "hardware" ? HardwareAction::ToHardware : HardwareAction::ToSim;
  } else if (op == "arm" || op == "land") {
    c.action = op == "arm" ? HardwareAction::Arm : HardwareAction::Land;
    if (!v.on_hardware())
      throw ProtocolError(ErrorCode::Failed, std::string(op) + ": refused (not_on_hardware): vehicle \"" + v.name +
                                                 "\" is on sim: switch it first ({\"op\": \"backend\", \"to\": \"hardware\"})");
  } else {
    c.action = op == "disarm" ? HardwareAction::Disarm : HardwareAction::Kill;
  }
  return c;
}

// "set_params.params: admittance.sigma_Npm: expected ..." => "set_params.params.admittance.sigma_Npm: expected ..."
std::string join_source_and_key(const std::string& msg, const std::string& source) {
  const std::string head = source + ": ";
  if (msg.rfind(head, 0) != 0) return msg;
  const std::size_t next = msg.find(": ", head.size());
  if (next == std::string::npos) return msg;
  const std::string key = msg.substr(head.size(), next - head.size());
  if (key.empty() || key.find(' ') != std::string::npos) return msg;
  return source + "." + key + msg.substr(next);
}

}  // namespace

bool is_control_op(std::string_view op) {
  for (auto o : kControlOps)
    if (o == op) return true;
  return false;
}

bool is_observation_op(std::string_view op) {
  for (auto o : kObservationOps)
    if (o == op) return true;
  return false;
}

bool is_tunable_section(std::string_view key) {
  for (auto s : kTunableSections)
    if (s == key) return true;
  return false;
}

VehicleParams apply_params_patch(const nlohmann::json& patch, const VehicleParams& base,
                                 const std::string& path) {
  if (!patch.is_object())
    throw ProtocolError(ErrorCode::InvalidField, path + ": expected an object, got " + describe_json_value(patch));
  if (patch.empty())
    throw ProtocolError(ErrorCode::InvalidField, path + ": expected at least one parameter");
  for (auto it = patch.begin(); it != patch.end(); ++it) {
    if (!is_tunable_section(it.key()))
      throw ProtocolError(ErrorCode::InvalidField,
                          path + "." + it.key() +
                              ": not tunable live (tunable sections: observer, splitter, admittance, tracker)");
  }
  auto r = vehicle_params_from_json(patch, path, base);
  if (!r) {
    const bool unknown = r.error().find("unknown key") != std::string::npos;
    throw ProtocolError(unknown ? ErrorCode::UnknownField : ErrorCode::InvalidField,
                        join_source_and_key(r.error(), path));
  }
  const std::string why = validate_vehicle_params(r.value());
  if (!why.empty()) throw ProtocolError(ErrorCode::InvalidField, path + ": " + why);
  return r.value();
}

ControlCommand parse_command(std::string_view op, const nlohmann::json& request,
                             const WorldDescription& world) {
  const JsonFields f(request, std::string(op), /*top_level=*/true);
  if (op == "push") return parse_push(f, world);
  if (op == "impact") return parse_impact(f, world);
  if (op == "avatar") return parse_avatar(f, world);
  if (op == "set_params") return parse_set_params(f, world);
  if (op == "trajectory") return parse_trajectory(f, world);
  if (op == "disturbance") return parse_disturbance(f, world);
  if (op == "world") return parse_world(f, world);
  if (op == "record") return parse_record(f, world);
  if (op == "backend" || op == "arm" || op == "disarm" || op == "land" || op == "kill")
    return parse_hardware(op, f, world);
  throw ProtocolError(ErrorCode::UnknownOp, "unknown op \"" + std::string(op) + "\"");
}

}  // namespace phui::server

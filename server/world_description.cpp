#include "server/world_description.hpp"

namespace phui::server {

namespace {
nlohmann::json vec(const Vec3& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }
}  // namespace

const VehicleDescription* WorldDescription::find_vehicle(const std::string& name) const {
  for (const auto& v : vehicles)
    if (v.name == name) return &v;
  return nullptr;
}

const AvatarDescription* WorldDescription::find_avatar(const std::string& name) const {
  for (const auto& a : avatars)
    if (a.name == name) return &a;
  return nullptr;
}

const VehicleDescription* WorldDescription::first_on_hardware() const {
  for (const auto& v : vehicles)
    if (v.on_hardware()) return &v;
  return nullptr;
}

nlohmann::json ring_to_json(const RingParams& ring) {
  nlohmann::json sensors = nlohmann::json::array();
  for (std::size_t i = 0; i < ring.sensors.size(); ++i) {
    const SensorParams& s = ring.sensors[i];
    sensors.push_back({{"number", i + 1},
                       {"position_B_m", vec(s.position_B_m)},
                       {"normal_B", vec(s.normal_B)},
                       {"kind", s.kind == SensorKind::PushButton ? "push_button" : "force_sensor"},
                       {"activation_N", s.activation_N},
                       {"bits", s.bits}});
  }
  return {{"radius_m", ring.radius_m}, {"tube_radius_m", ring.tube_radius_m}, {"sensors", sensors}};
}

nlohmann::json to_json(const WorldDescription& d) {
  nlohmann::json vehicles = nlohmann::json::array();
  for (const auto& v : d.vehicles) {
    nlohmann::json rotors = nlohmann::json::array();
    for (const auto& r : v.params.rotors) rotors.push_back({{"position_B_m", vec(r.position_B_m)}, {"spin", r.spin}});
    nlohmann::json one = {{"name", v.name},
                          {"mass_kg", v.params.mass_kg},
                          {"arm_length_m", v.params.arm_length_m},
                          {"control_rate_Hz", v.params.control_rate_Hz},
                          {"rotors", rotors},
                          {"ring", ring_to_json(v.params.ring)},
                          {"backend", v.backend}};
    if (v.hardware)
      one["hardware"] = {{"link", v.hardware->link},
                         {"pose_source", v.hardware->pose_source},
                         {"setpoints", v.hardware->setpoints},
                         {"autopilot", v.hardware->autopilot}};
    vehicles.push_back(std::move(one));
  }
  nlohmann::json avatars = nlohmann::json::array();
  for (const auto& a : d.avatars) avatars.push_back({{"name", a.name}});
  return {{"version", d.version},
          {"scenario", d.scenario},
          {"physics_rate_Hz", d.physics_rate_Hz},
          {"telemetry_rate_Hz", d.telemetry_rate_Hz},
          {"features",
           {{"load_scenario", d.features.load_scenario},
            {"record", d.features.record},
            {"spawn_vehicle", d.features.spawn_vehicle},
            {"avatars", d.features.avatars},
            {"disturbances", d.features.disturbances},
            {"wind", d.features.wind}}},
          {"vehicles", vehicles},
          {"avatars", avatars}};
}

}  // namespace phui::server

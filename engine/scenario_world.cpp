#include "engine/scenario_world.hpp"

#include <optional>

namespace phui {

Result<VehicleId> add_scenario_vehicle(World& world, const ScenarioVehicle& v, std::size_t index) {
  const std::string where = "vehicles[" + std::to_string(index) + "]";
  Result<VehicleId> id = world.add_vehicle(v.def);
  if (!id) return Result<VehicleId>::failure(where + ": " + id.error());
  for (const HilButtonWindow& w : v.hil_buttons) {
    std::string e = world.add_button_override(id.value(), w.mask, w.from_s, w.to_s, w.level);
    if (!e.empty()) return Result<VehicleId>::failure(where + ".hil_buttons: " + e);
  }
  return id;
}

std::string add_scenario_avatars(World& world, const std::vector<ScenarioAvatar>& avatars) {
  for (std::size_t i = 0; i < avatars.size(); ++i) {
    const ScenarioAvatar& a = avatars[i];
    const std::string where = "avatars[" + std::to_string(i) + "]";
    Result<AvatarId> id = world.add_avatar(a.def);
    if (!id) return where + ": " + id.error();
    for (std::size_t k = 0; k < a.script.size(); ++k) {
      AvatarAction action = a.script[k].action;
      if (!a.script[k].vehicle.empty()) {
        const std::optional<VehicleId> vid = world.vehicle_by_name(a.script[k].vehicle);
        if (!vid) return where + ".script[" + std::to_string(k) + "].vehicle: unknown vehicle \"" + a.script[k].vehicle + "\"";
        action.vehicle = *vid;
      }
      if (std::string e = world.act(id.value(), action); !e.empty()) return where + ".script[" + std::to_string(k) + "]: " + e;
    }
  }
  return "";
}

}  // namespace phui

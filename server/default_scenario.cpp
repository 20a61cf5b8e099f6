#include "server/default_scenario.hpp"

namespace phui::server {

Scenario default_serve_scenario() {
  Scenario s;
  s.name = "serve-default";
  s.description = "phui serve default: two hovering vehicles and one avatar";
  s.source = "(built-in default scenario)";
  s.duration_s = 1e9;  // served worlds run until stopped
  s.telemetry_rate_Hz = 100.0;
  const char* names[] = {"uav1", "uav2"};
  for (int i = 0; i < 2; ++i) {
    ScenarioVehicle v;
    v.def.name = names[i];
    v.def.nominal = default_vehicle_params();
    v.def.nominal.name = names[i];
    v.def.p_W_m = Vec3(0.0, 2.0 * i, 1.0);
    v.def.trajectory.kind = TrajectoryKind::Hover;
    v.def.trajectory.position_W_m = v.def.p_W_m;
    s.vehicles.push_back(std::move(v));
  }
  ScenarioAvatar a;
  a.def.name = "human";
  a.def.home_W_m = Vec3(1.0, 0.0, 1.0);  // hand 1 m in front of uav1
  a.def.body_W_m = Vec3(1.5, 0.0, 0.0);
  s.avatars.push_back(std::move(a));
  return s;
}

}  // namespace phui::server

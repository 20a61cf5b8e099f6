// SimBackend (see sim_backend.hpp).
#include "engine/sim_backend.hpp"

#include <stdexcept>

namespace phui {

SimBackend::SimBackend(World& world, VehicleId id) : world_(world), id_(id) {
  const VehicleSnapshot* s = world_.find_vehicle(id);
  if (!s) throw std::invalid_argument("SimBackend: unknown vehicle id " + std::to_string(id.index));
  if (s->control != VehicleControl::Manual)
    throw std::invalid_argument("SimBackend: vehicle '" + s->name + "' must be VehicleControl::Manual");
}

std::string SimBackend::name() const {
  const VehicleSnapshot* s = world_.find_vehicle(id_);
  return s ? s->name : std::string("(removed)");
}

const Measurement& SimBackend::measurement(double) {
  if (const VehicleSnapshot* s = world_.find_vehicle(id_)) m_ = s->measurement;
  else m_.pose_valid = false;
  return m_;
}

void SimBackend::apply(const Command& cmd, double) {
  error_ = world_.set_manual_rotor_speeds(id_, cmd.rotor_speed_radps, cmd.motors_enabled);
  armed_ = cmd.motors_enabled;
  ++commands_;
}

LinkStatus SimBackend::status(double) const {
  LinkStatus s;
  const bool alive = world_.has_vehicle(id_);
  s.connected = alive;
  s.link_age_s = s.heartbeat_age_s = s.pose_age_s = s.imu_age_s = alive ? 0.0 : 1e9;
  s.connected_for_s = alive ? 1e9 : 0.0;  // always up
  s.armed = armed_;
  s.offboard = true;
  s.frames_tx = commands_;
  s.setpoints_tx = commands_;
  s.applied_valid = alive;
  return s;
}

}  // namespace phui

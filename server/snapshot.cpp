#include "server/snapshot.hpp"

#include <cassert>

#include "server/telemetry_json.hpp"

namespace phui::server {

int Snapshot::find_vehicle(const std::string& name) const {
  for (std::size_t i = 0; i < vehicles.size(); ++i)
    if (vehicles[i].name == name) return static_cast<int>(i);
  return -1;
}

void Snapshot::seal() { cache_ = std::make_unique<Lazy[]>(1 + vehicles.size()); }

const std::string& Snapshot::world_json() const {
  assert(cache_ && "Snapshot::seal() not called");
  Lazy& l = cache_[0];
  std::call_once(l.once, [&] { l.text = encode_world_frame(*this); });
  return l.text;
}

const std::string& Snapshot::world_message() const {
  Lazy& l = cache_[0];
  std::call_once(l.once_message, [&] { l.message = encode_native_telemetry("world", seq, t_s, world_json()); });
  return l.message;
}

const std::string& Snapshot::vehicle_message(std::size_t i) const {
  Lazy& l = cache_[1 + i];
  std::call_once(l.once_message,
                 [&] { l.message = encode_native_telemetry("vehicle/" + vehicles[i].name, seq, t_s, vehicle_json(i)); });
  return l.message;
}

const std::string& Snapshot::vehicle_json(std::size_t i) const {
  assert(cache_ && i < vehicles.size());
  Lazy& l = cache_[1 + i];
  std::call_once(l.once, [&] { l.text = encode_vehicle_frame(vehicles[i], t_s); });
  return l.text;
}

}  // namespace phui::server

#pragma once
// VehicleModel: what the stack and the plant only read of a vehicle — its parameters and
// the mixer model derived from them. Immutable once made, so vehicles with equal params
// share one (World::vehicle_model_for: a stack's nominal params, a plant's true ones): a
// swarm's thousand stacks and plants then read one copy, which stays in cache, instead of a
// kilobyte each that every control tick and physics step fetches from memory.
#include <memory>

#include "vehicles/mixer.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui {

struct VehicleModel {
  VehicleParams params;
  MixerModel mixer;  // make_mixer_model(params)

  explicit VehicleModel(const VehicleParams& p) : params(p), mixer(make_mixer_model(p)) {}
};

}  // namespace phui

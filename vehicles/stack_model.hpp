#pragma once
// StackModel: what a stack only reads — its vehicle's nominal parameters and the mixer
// model derived from them. Immutable once made, so stacks of identical vehicles can share
// one (World::stack_model_for): a swarm's thousand stacks then read one copy, which stays
// in cache, instead of a kilobyte each that every control tick fetches from memory.
#include <memory>

#include "vehicles/mixer.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui {

struct StackModel {
  VehicleParams params;
  MixerModel mixer;  // make_mixer_model(params)

  explicit StackModel(const VehicleParams& p) : params(p), mixer(make_mixer_model(p)) {}
};

}  // namespace phui

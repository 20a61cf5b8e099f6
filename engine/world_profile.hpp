#pragma once
// WorldProfile: where the time of World::step goes, stage by stage (profiling only).
// (sampled steps of a World with World::set_profiling(K)) => wall-clock sums per stage
//
// Sampling: with K > 0 every K-th step (step_count % K == 0) is timed with steady_clock
// at every stage boundary; the others run untimed, so the overhead is ~(clock reads per
// step)/K. Estimates of the whole run scale the sampled sums by steps / sampled_steps;
// choose K odd (the default of the stress runner is 17) so that the samples do not
// alias with a control rate of physics rate / 2.
// Serial stages are the calling thread's wall time. Per-vehicle stages run on the World's
// thread pool and are summed over vehicles and workers (CPU time of the work, the wall
// time of the whole parallel section is `Vehicles`).
// Never part of any deterministic output: nothing here is hashed, recorded or expected.
#include <array>
#include <cstdint>

#include "vehicles/stack.hpp"

namespace phui {

enum class WorldStage : int {
  // serial (calling thread, wall time)
  PreUpdate,  // queued commands, avatar actions and arm/grip forces, motors, rotor forces,
              // disturbances, drag (the per-vehicle part, when it ran ahead at the end of
              // the vehicle's post-update (WorldDef::pre_update_ahead), is in Vehicles)
  Physics,    // btDiscreteDynamicsWorld::stepSimulation (one step)
  Contacts,   // manifolds → contact forces, per-vehicle ring-force buffers, partners
  Vehicles,   // the parallel per-vehicle section (wall time of the whole fan-out)
  Events,     // button/contact events, avatars' post-step and snapshots
  // per vehicle (summed over vehicles and workers)
  Truth,      // true state, ground-truth wrenches
  Ring,       // ring model on the step's ring contacts → ring sensor → readings
  Sensors,    // IMU and motion capture samples
  Estimator,  // state estimator updates and the estimate for the stack
  Stack,      // Stack::step (the stack stages below) and the telemetry copy
  Observer,   // World::set_vehicle_observer's callback (e.g. a stress run's telemetry rows)
  kCount
};

inline constexpr int kWorldStageCount = static_cast<int>(WorldStage::kCount);

inline const char* to_string(WorldStage s) {
  switch (s) {
    case WorldStage::PreUpdate: return "pre_update";
    case WorldStage::Physics: return "physics";
    case WorldStage::Contacts: return "contacts";
    case WorldStage::Vehicles: return "vehicles";
    case WorldStage::Events: return "events";
    case WorldStage::Truth: return "truth";
    case WorldStage::Ring: return "ring";
    case WorldStage::Sensors: return "sensors";
    case WorldStage::Estimator: return "estimator";
    case WorldStage::Stack: return "stack";
    case WorldStage::Observer: return "observer";
    case WorldStage::kCount: break;
  }
  return "unknown";
}

inline const char* stack_stage_name(int stage) {
  static constexpr const char* kNames[StackStageTimes::kCount] = {"observer", "split", "trajectory",
                                                                  "admittance", "tracker", "mixer"};
  return stage >= 0 && stage < StackStageTimes::kCount ? kNames[stage] : "unknown";
}

struct WorldProfile {
  int64_t steps = 0;          // steps taken while profiling was on
  int64_t sampled_steps = 0;  // of which timed
  std::array<int64_t, kWorldStageCount> ns{};  // sums over the sampled steps
  StackStageTimes stack;      // stack stages over the sampled steps (ticks = stack steps)

  int64_t& operator[](WorldStage s) { return ns[static_cast<int>(s)]; }
  int64_t operator[](WorldStage s) const { return ns[static_cast<int>(s)]; }
  // Estimated seconds of a stage over all `steps` (sampled sum scaled up).
  double estimate_s(WorldStage s) const { return scale() * 1e-9 * static_cast<double>((*this)[s]); }
  double estimate_stack_s(int stage) const { return scale() * 1e-9 * static_cast<double>(stack.ns[stage]); }
  double scale() const {
    return sampled_steps > 0 ? static_cast<double>(steps) / static_cast<double>(sampled_steps) : 0.0;
  }
};

}  // namespace phui

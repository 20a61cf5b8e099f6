#pragma once
// SimBackend: a World vehicle as a Backend (vehicles/backend.hpp).
// (World vehicle in VehicleControl::Manual) => Measurement ;  Command => rotor speeds
//
// An adapter over the World's public per-vehicle API: measurement() is the vehicle's
// snapshot Measurement (written by the World on each control tick: state estimate, ring
// readings, applied rotor wrench), apply() forwards the mixer's rotor speeds with
// World::set_manual_rotor_speeds (queued, applied at the next step boundary — the same
// one-step command latency as the World's own Stack control). So
//     world.step_for(dt); m = sim.measurement(t); c = stack.step(m, dt); sim.apply(c, t);
// flies exactly as VehicleControl::Stack does (tests/engine/test_sim_backend.cpp).
// Time source: the World's sim time (time_s()). poll() does nothing: the caller steps
// the World. The World must outlive the backend; the vehicle must be Manual.
// Not thread-safe (the World's thread).
#include <string>

#include "engine/world.hpp"
#include "vehicles/backend.hpp"

namespace phui {

class SimBackend final : public Backend {
 public:
  // Throws std::invalid_argument when the id is unknown or the vehicle is Stack-controlled.
  SimBackend(World& world, VehicleId id);

  BackendKind kind() const override { return BackendKind::Sim; }
  std::string name() const override;
  void poll(double) override {}
  const Measurement& measurement(double t_s) override;
  void apply(const Command& cmd, double t_s) override;
  LinkStatus status(double t_s) const override;

  double time_s() const { return world_.time_s(); }
  VehicleId id() const { return id_; }
  const std::string& last_error() const { return error_; }  // "" unless apply() failed

 private:
  World& world_;
  VehicleId id_;
  Measurement m_;
  bool armed_ = false;
  uint64_t commands_ = 0;
  std::string error_;
};

}  // namespace phui

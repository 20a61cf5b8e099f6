#pragma once
// BareBulletWorld: the reference cost of the physics alone — the same vehicle bodies as
// the World (VehiclePlant: compound shape of body, arms and ring capsules; plant mass and
// inertia), the same ground, solver settings and step, the same rotor forces (motor lag +
// rotor wrench at hover speed every step), but no ring model, contacts processing, truth,
// sensors, estimator or stack. What "per-vehicle cost vs bare Bullet" compares against.
// (vehicle defs, world def) => btDiscreteDynamicsWorld stepped n steps → wall time
// Not thread-safe; allocation-free in step() after the first step.
#include <memory>
#include <vector>

#include "engine/world_def.hpp"

namespace phui {

class BareBulletWorld {
 public:
  // Bodies for every def (their pose, plant params and plant options); throws
  // std::invalid_argument on a def the World would reject (validated by the caller).
  BareBulletWorld(const WorldDef& world, const std::vector<VehicleDef>& vehicles);
  ~BareBulletWorld();
  BareBulletWorld(const BareBulletWorld&) = delete;
  BareBulletWorld& operator=(const BareBulletWorld&) = delete;

  // (rotor commands at hover) => one stepSimulation(dt, 0)
  void step();
  int vehicle_count() const;
  // mean height of the bodies (a sanity check that they hover, not fall)
  double mean_height_m() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace phui

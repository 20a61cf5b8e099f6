// World::vehicle_memory: the map of a vehicle's objects that tools/pages_per_step.py
// --by-object attributes memory traffic with. Asserted: every object a vehicle of each
// kind owns is listed once, the blocks do not overlap, the snapshot block is the snapshot
// the World hands out, and an unknown or removed vehicle has none.
#include <gtest/gtest.h>

#include <set>
#include <string>
#include <vector>

#include "engine/world.hpp"

namespace phui {
namespace {

std::set<std::string> names_of(const std::vector<MemoryRegion>& regions) {
  std::set<std::string> out;
  for (const MemoryRegion& r : regions) out.insert(r.name);
  return out;
}

VehicleDef vehicle(const std::string& name, double x, SensorMode mode) {
  VehicleDef d;
  d.name = name;
  d.p_W_m = Vec3(x, 0.0, 1.0);
  d.trajectory.position_W_m = d.p_W_m;
  d.sensors.mode = mode;
  return d;
}

TEST(WorldMemory, ListsEachObjectOfAVehicleOnceWithoutOverlap) {
  WorldDef wd;
  wd.wind.mean_W_mps = Vec3(1.0, 0.0, 0.0);  // vehicles in wind own a Wind
  World w(wd);
  const VehicleId sim = w.add_vehicle(vehicle("sim", 0.0, SensorMode::Simulated)).value();
  const VehicleId truth = w.add_vehicle(vehicle("truth", 3.0, SensorMode::Truth)).value();
  w.step_for(0.01);

  const std::set<std::string> common = {"slot.header", "snapshot", "definition", "plant", "body",
                                        "broadphase_proxy", "stack.state", "ring_model",
                                        "ring_sensor", "estimator", "wind"};
  std::set<std::string> with_sensors = common;
  with_sensors.insert({"mocap", "imu"});
  EXPECT_EQ(names_of(w.vehicle_memory(sim)), with_sensors);
  EXPECT_EQ(names_of(w.vehicle_memory(truth)), common);  // no simulated mocap or IMU

  std::vector<MemoryRegion> all;
  for (const VehicleId id : {sim, truth}) {
    const std::vector<MemoryRegion> regions = w.vehicle_memory(id);
    EXPECT_EQ(regions.size(), names_of(regions).size()) << "a name twice";
    for (const MemoryRegion& r : regions) {
      EXPECT_GT(r.bytes, 0u) << r.name;
      EXPECT_NE(r.address, 0u) << r.name;
      if (r.name == "snapshot") {
        EXPECT_EQ(r.address, reinterpret_cast<uintptr_t>(&w.vehicle(id)));
        EXPECT_EQ(r.bytes, sizeof(VehicleSnapshot));
      }
    }
    for (size_t i = 1; i < regions.size(); ++i) EXPECT_LE(regions[i - 1].address, regions[i].address) << "not by address";
    all.insert(all.end(), regions.begin(), regions.end());
  }
  // no two blocks (of one vehicle or of two) overlap
  for (size_t i = 0; i < all.size(); ++i) {
    for (size_t j = i + 1; j < all.size(); ++j) {
      const bool apart = all[i].address + all[i].bytes <= all[j].address || all[j].address + all[j].bytes <= all[i].address;
      EXPECT_TRUE(apart) << all[i].name << " and " << all[j].name;
    }
  }
}

TEST(WorldMemory, UnknownOrRemovedVehicleHasNone) {
  World w(WorldDef{});
  const VehicleId id = w.add_vehicle(vehicle("v", 0.0, SensorMode::Simulated)).value();
  EXPECT_FALSE(w.vehicle_memory(id).empty());
  ASSERT_TRUE(w.remove_vehicle(id));
  EXPECT_TRUE(w.vehicle_memory(id).empty());
  EXPECT_TRUE(w.vehicle_memory(VehicleId{42, 1}).empty());
}

}  // namespace
}  // namespace phui

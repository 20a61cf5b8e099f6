#pragma once
// VehicleShape: the compound collision shape of one vehicle geometry, built once and
// shared by every body with that geometry.
//   (VehicleParams geometry, PlantDef geometry) => compound shape in B: central box,
//   4 arms (thin boxes from the centre to each rotor), ring of capsules at
//   ring.radius_m in z_B = 0
//   VehicleShapeCache: (geometry) => the shape already built for equal geometry, or a
//   new one
//
// Why shared: a compound of 37 children (5 boxes, 32 capsules, its child array and its
// dynamic AABB tree) is ~17 KiB; per vehicle it was a quarter of a vehicle's memory and
// spread every narrowphase query over its own copy. Bullet collision shapes are
// immutable during simulation and may be shared by any number of bodies (the shape holds
// no per-body state; transforms, AABBs and contact caches live in the bodies, proxies and
// collision algorithms), so a shared shape gives the same contacts bit for bit.
// Geometry key: every number the shape is built from (body half extents, arm half width,
// ring segments, rotor positions, ring radius and tube radius), compared exactly.
// Immutable after construction (never modify the Bullet shape through a body); the cache
// is not thread-safe (used by add_vehicle on the World's owning thread).
#include <array>
#include <memory>
#include <vector>

#include "engine/world_def.hpp"
#include "vehicles/linalg.hpp"
#include "vehicles/vehicle_params.hpp"

class btCompoundShape;
class btCollisionShape;

namespace phui {

// The numbers a vehicle's collision shape is built from.
struct VehicleShapeKey {
  Vec3 body_half_extents_m = Vec3::Zero();
  double arm_half_width_m = 0.0;
  int ring_segments = 0;
  std::array<Vec3, kNumRotors> rotor_position_B_m{};
  double ring_radius_m = 0.0;
  double ring_tube_radius_m = 0.0;

  static VehicleShapeKey of(const VehicleParams& params, const PlantDef& def);
  bool operator==(const VehicleShapeKey& o) const;
};

class VehicleShape {
 public:
  explicit VehicleShape(const VehicleShapeKey& key);
  ~VehicleShape();
  VehicleShape(const VehicleShape&) = delete;
  VehicleShape& operator=(const VehicleShape&) = delete;

  const VehicleShapeKey& key() const { return key_; }
  // Bullet wants a non-const shape for a body; the shape is never modified after this
  // constructor.
  btCompoundShape* compound() const { return compound_.get(); }
  // compound child indices: [0] body, [1..4] arms, [ring_first, ring_first + n) ring
  int ring_first_child() const { return ring_first_; }
  int ring_child_count() const { return ring_count_; }

 private:
  VehicleShapeKey key_;
  std::vector<std::unique_ptr<btCollisionShape>> children_;
  std::unique_ptr<btCompoundShape> compound_;
  int ring_first_ = 0;
  int ring_count_ = 0;
};

class VehicleShapeCache {
 public:
  // The shape for this geometry: the one already built for an equal key, else a new one
  // (kept for the cache's lifetime; bodies hold their own reference).
  std::shared_ptr<VehicleShape> get(const VehicleParams& params, const PlantDef& def);
  int size() const { return static_cast<int>(shapes_.size()); }

 private:
  std::vector<std::shared_ptr<VehicleShape>> shapes_;
};

}  // namespace phui

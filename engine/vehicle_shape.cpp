#include "engine/vehicle_shape.hpp"

#include <algorithm>
#include <cmath>

#include "engine/bullet_convert.hpp"

namespace phui {

namespace {
// thin boxes need a margin below their half extents (Bullet's default 0.04 m would round
// a 12 mm arm into a fat blob)
constexpr double kBoxMargin_m = 0.002;
}  // namespace

VehicleShapeKey VehicleShapeKey::of(const VehicleParams& params, const PlantDef& def) {
  VehicleShapeKey k;
  k.body_half_extents_m = def.body_half_extents_m;
  k.arm_half_width_m = def.arm_half_width_m;
  k.ring_segments = def.ring_segments;
  for (int i = 0; i < kNumRotors; ++i) k.rotor_position_B_m[i] = params.rotors[i].position_B_m;
  k.ring_radius_m = params.ring.radius_m;
  k.ring_tube_radius_m = params.ring.tube_radius_m;
  return k;
}

bool VehicleShapeKey::operator==(const VehicleShapeKey& o) const {
  // exact comparison: equal keys build bit-identical shapes
  if (body_half_extents_m != o.body_half_extents_m || arm_half_width_m != o.arm_half_width_m ||
      ring_segments != o.ring_segments || ring_radius_m != o.ring_radius_m ||
      ring_tube_radius_m != o.ring_tube_radius_m) {
    return false;
  }
  for (int i = 0; i < kNumRotors; ++i) {
    if (rotor_position_B_m[i] != o.rotor_position_B_m[i]) return false;
  }
  return true;
}

VehicleShape::VehicleShape(const VehicleShapeKey& key) : key_(key) {
  // (geometry) => compound shape in B: body box, arms, ring segments
  compound_ = std::make_unique<btCompoundShape>(/*enableDynamicAabbTree=*/true, 5 + key.ring_segments);
  auto add_child = [this](std::unique_ptr<btCollisionShape> shape, const btTransform& T) {
    compound_->addChildShape(T, shape.get());
    children_.push_back(std::move(shape));
  };

  {
    auto box = std::make_unique<btBoxShape>(to_bt(key.body_half_extents_m));
    box->setMargin(kBoxMargin_m);
    btTransform T;
    T.setIdentity();
    add_child(std::move(box), T);
  }
  for (int i = 0; i < kNumRotors; ++i) {
    const Vec3 p = key.rotor_position_B_m[i];
    const double len = std::hypot(p.x(), p.y());
    auto arm = std::make_unique<btBoxShape>(
        btVector3(std::max(0.5 * len, key.arm_half_width_m), key.arm_half_width_m, key.arm_half_width_m));
    arm->setMargin(std::min(kBoxMargin_m, 0.5 * key.arm_half_width_m));
    btTransform T;
    T.setIdentity();
    T.setOrigin(to_bt(Vec3(0.5 * p.x(), 0.5 * p.y(), p.z())));
    T.setBasis(to_bt_matrix(Rz(std::atan2(p.y(), p.x()))));
    add_child(std::move(arm), T);
  }
  // ring: N capsules whose axes are the chords tangent to the circle of radius L at the
  // segment centres (angles 2πk/N, so the paper's buttons at multiples of 45° sit at
  // segment centres for N divisible by 8); the tube's centreline deviates from the circle
  // by at most L (1/cos(π/N) − 1) (0.5 % for N = 32) at the seams
  ring_first_ = compound_->getNumChildShapes();
  const int n = key.ring_segments;
  const double L = key.ring_radius_m;
  const double half_len = L * std::tan(kPi / n);
  for (int k = 0; k < n; ++k) {
    const double a = 2.0 * kPi * k / n;
    auto cap = std::make_unique<btCapsuleShapeX>(key.ring_tube_radius_m, 2.0 * half_len);
    btTransform T;
    T.setIdentity();
    T.setOrigin(btVector3(L * std::cos(a), L * std::sin(a), 0.0));
    T.setBasis(to_bt_matrix(Rz(a + 0.5 * kPi)));  // local x along the tangent
    add_child(std::move(cap), T);
  }
  ring_count_ = n;
}

VehicleShape::~VehicleShape() = default;

std::shared_ptr<VehicleShape> VehicleShapeCache::get(const VehicleParams& params, const PlantDef& def) {
  // (geometry) => the shared shape of equal geometry, or a new one
  const VehicleShapeKey key = VehicleShapeKey::of(params, def);
  for (const auto& s : shapes_) {
    if (s->key() == key) return s;
  }
  shapes_.push_back(std::make_shared<VehicleShape>(key));
  return shapes_.back();
}

}  // namespace phui

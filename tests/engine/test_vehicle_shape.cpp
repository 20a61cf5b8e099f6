// VehicleShape / VehicleShapeCache: one compound collision shape per vehicle geometry,
// shared by every plant of that geometry, with the geometry the plant always had.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include <btBulletDynamicsCommon.h>

#include "engine/vehicle_plant.hpp"
#include "engine/vehicle_shape.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui {
namespace {

std::unique_ptr<VehiclePlant> make_plant(const VehicleParams& p, const PlantDef& d,
                                         std::shared_ptr<VehicleShape> shape) {
  return std::make_unique<VehiclePlant>(p, d, Vec3(1.0, 2.0, 3.0), Rz(0.3), Vec3::Zero(), Vec3::Zero(),
                                        kGravity_mps2, 0.001, std::move(shape));
}

TEST(VehicleShape, CacheSharesEqualGeometryOnlyAndIgnoresMass) {
  VehicleShapeCache cache;
  const VehicleParams p = default_vehicle_params();
  const PlantDef d;
  const auto a = cache.get(p, d);
  VehicleParams heavier = p;
  heavier.mass_kg *= 1.5;  // mass and inertia are the body's, not the shape's
  heavier.inertia_diag_kgm2 *= 2.0;
  EXPECT_EQ(cache.get(heavier, d).get(), a.get());
  EXPECT_EQ(cache.size(), 1);

  VehicleParams wider = p;
  wider.ring.radius_m += 0.01;
  EXPECT_NE(cache.get(wider, d).get(), a.get());
  PlantDef finer = d;
  finer.ring_segments = 48;
  const auto f = cache.get(p, finer);
  EXPECT_NE(f.get(), a.get());
  EXPECT_EQ(f->compound()->getNumChildShapes(), 5 + 48);
  EXPECT_EQ(cache.size(), 3);
}

TEST(VehicleShape, RingSegmentsSitOnTheRingCircleInTheButtonPlane) {
  const VehicleParams p = default_vehicle_params();
  const PlantDef d;
  const VehicleShape shape(VehicleShapeKey::of(p, d));
  const btCompoundShape& c = *shape.compound();
  ASSERT_EQ(c.getNumChildShapes(), 5 + d.ring_segments);
  ASSERT_EQ(shape.ring_first_child(), 5);
  ASSERT_EQ(shape.ring_child_count(), d.ring_segments);
  for (int k = 0; k < shape.ring_child_count(); ++k) {
    const int child = shape.ring_first_child() + k;
    const btVector3 o = c.getChildTransform(child).getOrigin();
    EXPECT_NEAR(std::hypot(o.x(), o.y()), p.ring.radius_m, 1e-12) << "segment " << k;
    EXPECT_NEAR(o.z(), 0.0, 1e-12);
    const auto* cap = dynamic_cast<const btCapsuleShapeX*>(c.getChildShape(child));
    ASSERT_NE(cap, nullptr);
    EXPECT_DOUBLE_EQ(cap->getRadius(), p.ring.tube_radius_m);
  }
}

TEST(VehicleShape, PlantWithSharedShapeHasTheSameBoundsAsWithItsOwn) {
  VehicleShapeCache cache;
  const VehicleParams p = default_vehicle_params();
  const PlantDef d;
  const auto own = make_plant(p, d, nullptr);
  const auto shared1 = make_plant(p, d, cache.get(p, d));
  const auto shared2 = make_plant(p, d, cache.get(p, d));
  EXPECT_EQ(&shared1->shape(), &shared2->shape());
  EXPECT_NE(&own->shape(), &shared1->shape());
  btVector3 lo0, hi0, lo1, hi1;
  own->body()->getAabb(lo0, hi0);
  shared1->body()->getAabb(lo1, hi1);
  for (int i = 0; i < 3; ++i) {  // bit-identical geometry, so bit-identical bounds
    EXPECT_EQ(lo0[i], lo1[i]);
    EXPECT_EQ(hi0[i], hi1[i]);
  }
  EXPECT_EQ(own->ring_first_child(), shared1->ring_first_child());
  EXPECT_EQ(own->ring_child_count(), shared1->ring_child_count());
}

TEST(VehicleShape, PlantRejectsAShapeBuiltForAnotherGeometry) {
  VehicleShapeCache cache;
  const VehicleParams p = default_vehicle_params();
  VehicleParams smaller = p;
  smaller.ring.radius_m *= 0.5;
  EXPECT_THROW(make_plant(p, PlantDef{}, cache.get(smaller, PlantDef{})), std::invalid_argument);
}

}  // namespace
}  // namespace phui

// Ring contact model (PAPER-NOTES §7, docs/ring-model.md): statics of the floating ring.
// Exact model: every expected value is the closed-form statics solution, 1e-12 relative.
#include <gtest/gtest.h>

#include <cmath>

#include "engine/ring_contact_model.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui {
namespace {

constexpr double kTol = 1e-12;

Vec3 inplane_sum(const RingParams& ring, const RingLoad& load) {
  Vec3 s = Vec3::Zero();
  for (size_t i = 0; i < ring.sensors.size(); ++i) {
    Vec3 n = ring.sensors[i].normal_B;
    n.z() = 0.0;
    s += load.f_N[i] * n.normalized();
  }
  return s;
}

// unit inward direction toward the CoM from ring angle a (in B)
Vec3 inward(double a) { return -Vec3(std::cos(a), std::sin(a), 0.0); }

TEST(RingContactModel, PushAtButtonPressesOnlyThatButton) {
  const RingParams ring = paper_ring();
  const RingContactModel model(ring);
  for (int i = 0; i < 8; ++i) {
    const Vec3 F = 2.0 * ring.sensors[i].normal_B;  // along N_i, toward the CoM
    const RingLoad load = model.solve(F);
    for (int j = 0; j < 8; ++j) {
      EXPECT_NEAR(load.f_N[j], i == j ? 2.0 : 0.0, kTol) << "push at s" << i + 1 << ", button s" << j + 1;
    }
    EXPECT_NEAR(load.unsupported_B_N.norm(), 0.0, kTol);
  }
}

TEST(RingContactModel, PushBetweenButtonsFollowsTheSineRule) {
  const RingParams ring = paper_ring();
  const RingContactModel model(ring);
  // push toward the CoM at ring angle 90° + φ (between s3 at 90° and s4 at 135°)
  for (const double phi_deg : {5.0, 11.25, 22.5, 33.75, 40.0}) {
    const double phi = phi_deg * kPi / 180.0;
    const double F = 3.0;
    const RingLoad load = model.solve(F * inward(kPi / 2 + phi));
    // f_a N_a + f_b N_b = F u, the angle between N_3 and N_4 is 45°:
    //   f_3 = F sin(45° − φ) / sin 45°,  f_4 = F sin φ / sin 45°
    const double s45 = std::sin(kPi / 4);
    EXPECT_NEAR(load.f_N[2], F * std::sin(kPi / 4 - phi) / s45, kTol * F) << phi_deg;
    EXPECT_NEAR(load.f_N[3], F * std::sin(phi) / s45, kTol * F) << phi_deg;
    for (int j : {0, 1, 4, 5, 6, 7}) EXPECT_EQ(load.f_N[j], 0.0) << "s" << j + 1;
    EXPECT_NEAR((inplane_sum(ring, load) - F * inward(kPi / 2 + phi)).norm(), 0.0, kTol * F);
  }
}

TEST(RingContactModel, PullOutwardPressesTheFarSide) {
  const RingParams ring = paper_ring();
  const RingContactModel model(ring);
  // pulling s3 outward (+y) is a force along N_7: only s7 carries it
  const RingLoad load = model.solve(Vec3(0.0, 2.0, 0.0));
  for (int j = 0; j < 8; ++j) EXPECT_NEAR(load.f_N[j], j == 6 ? 2.0 : 0.0, kTol) << "s" << j + 1;
  // pulling between s3 and s4 outward presses s7 and s8
  const RingLoad l2 = model.solve(-2.0 * inward(kPi / 2 + kPi / 8));
  EXPECT_NEAR(l2.f_N[6], l2.f_N[7], kTol);
  EXPECT_GT(l2.f_N[6], 1.0);
}

TEST(RingContactModel, VerticalAndTangentialComponents) {
  const RingParams ring = paper_ring();
  const RingContactModel model(ring);
  // vertical force: carried by the mounts, no button
  const RingLoad v = model.solve(Vec3(0.0, 0.0, -3.0));
  for (int j = 0; j < 8; ++j) EXPECT_EQ(v.f_N[j], 0.0);
  EXPECT_NEAR(v.to_mounts_B_N.z(), -3.0, kTol);
  // a tangential force at s3 (+x) is an in-plane force along N_5 = +x
  const RingLoad t = model.solve(Vec3(1.5, 0.0, 0.7));
  for (int j = 0; j < 8; ++j) EXPECT_NEAR(t.f_N[j], j == 4 ? 1.5 : 0.0, kTol);
  EXPECT_NEAR(t.to_mounts_B_N.z(), 0.7, kTol);
}

TEST(RingContactModel, ContactsSuperpose) {
  const RingParams ring = paper_ring();
  const RingContactModel model(ring);
  // two hands at s4 and s6 (paper §9.1): each presses its own button
  RingLoad load;
  model.add_contact(1.0 * ring.sensors[3].normal_B, load);
  model.add_contact(2.0 * ring.sensors[5].normal_B, load);
  for (int j = 0; j < 8; ++j) EXPECT_NEAR(load.f_N[j], j == 3 ? 1.0 : (j == 5 ? 2.0 : 0.0), kTol);
}

TEST(RingContactModel, GapsFallBackToNonnegativeLeastSquares) {
  // two buttons only, at ±x: a force along y cannot be balanced
  RingParams ring;
  for (const double a : {0.0, kPi}) {
    SensorParams s;
    s.position_B_m = 0.3 * Vec3(std::cos(a), std::sin(a), 0.0);
    s.normal_B = -Vec3(std::cos(a), std::sin(a), 0.0);
    ring.sensors.push_back(s);
  }
  const RingContactModel model(ring);
  const RingLoad y = model.solve(Vec3(0.0, 1.0, 0.0));
  EXPECT_NEAR(y.f_N[0] + y.f_N[1], 0.0, kTol);
  EXPECT_NEAR((y.unsupported_B_N - Vec3(0.0, 1.0, 0.0)).norm(), 0.0, kTol);
  // at 45° the x part goes to the button whose normal is +x (s2 at angle π)
  const RingLoad d = model.solve(Vec3(1.0, 1.0, 0.0));
  EXPECT_NEAR(d.f_N[1], 1.0, kTol);
  EXPECT_NEAR(d.f_N[0], 0.0, kTol);
  EXPECT_NEAR((d.unsupported_B_N - Vec3(0.0, 1.0, 0.0)).norm(), 0.0, kTol);
}

TEST(RingContactModel, NonFiniteForcesAreIgnored) {
  const RingContactModel model(paper_ring());
  const RingLoad load = model.solve(Vec3(std::nan(""), 1.0, 0.0));
  for (int j = 0; j < 8; ++j) EXPECT_EQ(load.f_N[j], 0.0);
  EXPECT_TRUE(load.unsupported_B_N.allFinite());
}

}  // namespace
}  // namespace phui

// NED <-> NWU, FRD <-> FLU (server/mavlink/ned_nwu.hpp): the physical meaning of each
// conversion, checked on directions one can point at (north, west, up, the nose).
#include <gtest/gtest.h>

#include <cmath>

#include "engine/rng.hpp"
#include "server/mavlink/ned_nwu.hpp"

namespace mav = phui::mavlink;
using phui::kPi;
using phui::Mat3;
using phui::Vec3;

namespace {

constexpr double kExact = 1e-12;  // only sign flips and one rotation product: rounding only
constexpr double kFloat = 2e-7;   // through MAVLink's float32 quaternion (2^-23 ≈ 1.2e-7)

Mat3 random_rotation(phui::Rng& rng) {
  Eigen::Quaterniond q(rng.normal(), rng.normal(), rng.normal(), rng.normal());
  return q.normalized().toRotationMatrix();
}

}  // namespace

TEST(NedNwu, WorldVectorsFlipEastAndDown) {
  // 1 m north, 2 m west, 3 m up is 1 m north, -2 m east, -3 m down
  EXPECT_EQ(mav::ned_from_nwu(Vec3(1, 2, 3)), Vec3(1, -2, -3));
  EXPECT_EQ(mav::nwu_from_ned(Vec3(1, -2, -3)), Vec3(1, 2, 3));
  // climbing at 0.5 m/s is vz = -0.5 in NED
  EXPECT_EQ(mav::ned_from_nwu(Vec3(0, 0, 0.5)).z(), -0.5);
}

TEST(NedNwu, BodyVectorsFlipRightAndDown) {
  // an accelerometer at rest reads +g along FLU up; PX4 (FRD) reads z = -g
  EXPECT_EQ(mav::frd_from_flu(Vec3(0, 0, phui::kGravity_mps2)).z(), -phui::kGravity_mps2);
  // yawing left (counter-clockwise seen from above, +r in FLU) is -r in FRD
  EXPECT_EQ(mav::frd_from_flu(Vec3(0, 0, 1.0)), Vec3(0, 0, -1.0));
  // rolling right wing down: +p in both (x axes agree)
  EXPECT_EQ(mav::frd_from_flu(Vec3(0.3, 0, 0)), Vec3(0.3, 0, 0));
  EXPECT_EQ(mav::flu_from_frd(Vec3(4, 5, 6)), Vec3(4, -5, -6));
}

TEST(NedNwu, YawNinetyDegreesTowardWestIsMinusNinetyInNed) {
  // NWU yaw +90°: the nose (body x) points west
  const Mat3 R_nwu = phui::R_from_rpy(0, 0, kPi / 2);
  EXPECT_NEAR((R_nwu * Vec3::UnitX() - Vec3(0, 1, 0)).norm(), 0.0, kExact) << "nose to west (+y in NWU)";
  const Mat3 R_ned = mav::R_NED_FRD_from_R_NWU_FLU(R_nwu);
  // in NED west is -east: nose = (0, -1, 0), yaw atan2(R10, R00) = -90°
  EXPECT_NEAR((R_ned * Vec3::UnitX() - Vec3(0, -1, 0)).norm(), 0.0, kExact);
  EXPECT_NEAR(std::atan2(R_ned(1, 0), R_ned(0, 0)), -kPi / 2, kExact);
  // and the MAVLink quaternion of it is a -90° turn about NED down
  const auto q = mav::mavlink_q_from_R_WB(R_nwu);
  EXPECT_NEAR(q[0], std::cos(kPi / 4), kFloat);
  EXPECT_NEAR(q[1], 0.0, kFloat);
  EXPECT_NEAR(q[2], 0.0, kFloat);
  EXPECT_NEAR(q[3], -std::sin(kPi / 4), kFloat);
}

TEST(NedNwu, EulerAnglesKeepRollAndNegatePitchAndYaw) {
  phui::Rng rng(11);
  for (int i = 0; i < 200; ++i) {
    const double roll = rng.uniform(-1.5, 1.5), pitch = rng.uniform(-1.5, 1.5), yaw = rng.uniform(-3.1, 3.1);
    const Mat3 R_ned = mav::R_NED_FRD_from_R_NWU_FLU(phui::R_from_rpy(roll, pitch, yaw));
    EXPECT_NEAR((R_ned - phui::R_from_rpy(roll, -pitch, -yaw)).norm(), 0.0, kExact);
  }
}

TEST(NedNwu, AttitudeConversionAgreesWithVectorConversion) {
  // the defining property: rotating a body vector then converting the world vector equals
  // converting both and rotating, R_NED_FRD (T b) = T (R_NWU_FLU b)
  phui::Rng rng(12);
  for (int i = 0; i < 200; ++i) {
    const Mat3 R = random_rotation(rng);
    const Vec3 b(rng.normal(), rng.normal(), rng.normal());
    const Mat3 R_ned = mav::R_NED_FRD_from_R_NWU_FLU(R);
    EXPECT_NEAR((R_ned * mav::frd_from_flu(b) - mav::ned_from_nwu(R * b)).norm(), 0.0, kExact * b.norm());
    EXPECT_NEAR((R_ned.transpose() * R_ned - Mat3::Identity()).norm(), 0.0, kExact) << "orthonormal";
    EXPECT_NEAR(R_ned.determinant(), 1.0, kExact) << "a rotation, not a reflection";
    EXPECT_NEAR((mav::R_NWU_FLU_from_R_NED_FRD(R_ned) - R).norm(), 0.0, kExact) << "round trip";
  }
}

TEST(NedNwu, QuaternionConversionMatchesMatrixConversion) {
  phui::Rng rng(13);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Quaterniond q(random_rotation(rng));
    const Eigen::Quaterniond q_ned = mav::q_NED_FRD_from_q_NWU_FLU(q);
    EXPECT_NEAR((q_ned.toRotationMatrix() - mav::R_NED_FRD_from_R_NWU_FLU(q.toRotationMatrix())).norm(), 0.0, kExact);
    EXPECT_NEAR(mav::q_NWU_FLU_from_q_NED_FRD(q_ned).angularDistance(q), 0.0, 1e-9);
  }
}

TEST(NedNwu, MavlinkQuaternionRoundTripWithinFloatPrecision) {
  phui::Rng rng(14);
  // hover: identity both ways
  const auto q0 = mav::mavlink_q_from_R_WB(Mat3::Identity());
  EXPECT_EQ(q0, (std::array<float, 4>{1.0f, 0.0f, 0.0f, 0.0f}));
  for (int i = 0; i < 500; ++i) {
    const Mat3 R = random_rotation(rng);
    const auto q = mav::mavlink_q_from_R_WB(R);
    EXPECT_GE(q[0], 0.0f) << "canonical sign";
    const auto back = mav::R_WB_from_mavlink_q(q);
    ASSERT_TRUE(back.ok()) << back.error();
    // float32 components: each entry of R off by a few ulp of 1
    EXPECT_NEAR((back.value() - R).cwiseAbs().maxCoeff(), 0.0, 4 * kFloat);
  }
}

TEST(NedNwu, BadMavlinkQuaternionIsAnErrorNotNaN) {
  const float nan = std::nanf("");
  auto r = mav::R_WB_from_mavlink_q({nan, 0, 0, 0});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("not finite"), std::string::npos) << r.error();
  r = mav::R_WB_from_mavlink_q({0, 0, 0, 0});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("norm"), std::string::npos) << r.error();
  // a slightly unnormalised quaternion (float rounding, a sloppy sender) is accepted
  r = mav::R_WB_from_mavlink_q({1.01f, 0, 0, 0});
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR((r.value() - Mat3::Identity()).norm(), 0.0, kExact);
}

TEST(NedNwu, CovarianceFlipsCrossTermsOfFlippedAxes) {
  // C_NED = S C_NWU S with S = diag(1, -1, -1, 1, -1, -1), on the 21-float upper triangle
  phui::Rng rng(15);
  std::array<float, 21> c{};
  for (auto& v : c) v = static_cast<float>(rng.uniform(-1, 1));
  const auto n = mav::cov_upper_ned_from_nwu(c);
  Eigen::Matrix<double, 6, 6> C, Cn;
  int k = 0;
  for (int i = 0; i < 6; ++i)
    for (int j = i; j < 6; ++j, ++k) {
      C(i, j) = C(j, i) = c[k];
      Cn(i, j) = Cn(j, i) = n[k];
    }
  Eigen::Matrix<double, 6, 1> s;
  s << 1, -1, -1, 1, -1, -1;
  EXPECT_NEAR((Cn - s.asDiagonal() * C * s.asDiagonal()).norm(), 0.0, 0.0);
  // variances never change sign; x-y covariance does (north-west vs north-east)
  for (int i = 0; i < 6; ++i) EXPECT_EQ(Cn(i, i), C(i, i));
  EXPECT_EQ(Cn(0, 1), -C(0, 1));
  EXPECT_EQ(Cn(1, 2), C(1, 2)) << "y and z both flip: their covariance does not";
  EXPECT_EQ(mav::cov_upper_nwu_from_ned(n), c);
}

// linalg.hpp: the frame helpers against their definitions (paper eq. 2, §2).
#include "vehicles/linalg.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace phui {
namespace {

TEST(Linalg, HorizontalFrameIsTheYawRotationOfTheBodyFrame) {
  // R_WH_of (no trigonometry) against its definition Rz(yaw_of(R)), for rotations of any
  // attitude; both are rotations, so they agree to a few rounding errors of 1
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double worst = 0.0;
  for (int k = 0; k < 10000; ++k) {
    const double roll = kPi * u(rng);
    const double pitch = 0.5 * kPi * u(rng);
    const double yaw = kPi * u(rng);
    const Mat3 R = R_from_rpy(roll, pitch, yaw);
    const Mat3 H = R_WH_of(R);
    worst = std::max(worst, (H - Rz(yaw_of(R))).cwiseAbs().maxCoeff());
    // R_HB = R_WHᵀ R_WB has no yaw left: its x axis lies in the x-z plane of H
    EXPECT_NEAR(R_HB_of(R)(1, 0), 0.0, 1e-14);
  }
  EXPECT_LT(worst, 8.0 * std::numeric_limits<double>::epsilon());
}

TEST(Linalg, HorizontalFrameOfAVerticalBodyXAxisIsW) {
  // pitch ±90°: the body x axis is vertical, yaw is undefined; atan2(0, 0) = 0 gives H = W
  const Mat3 R = R_from_rpy(0.0, 0.5 * kPi, 0.0);
  Mat3 Rv = R;
  Rv(0, 0) = 0.0;
  Rv(1, 0) = 0.0;
  EXPECT_EQ(R_WH_of(Rv), Mat3::Identity());
  EXPECT_EQ(Rz(yaw_of(Rv)), Mat3::Identity());
}

TEST(Linalg, HorizontalFrameOfANonFiniteAttitudeIsNonFinite) {
  // a NaN must not turn into a valid frame (the stack's NaN checks rely on it)
  Mat3 R = Mat3::Identity();
  R(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(R_WH_of(R).allFinite());
  R(0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(R_WH_of(R).allFinite());
}

TEST(Linalg, AllFiniteIsFalseExactlyWhenAnEntryIsInfiniteOrNaN) {
  // the same answer as Eigen's allFinite() for every entry of a 3×3, a 3-vector and a
  // 6-vector set to each non-finite value, and for extreme finite values (the largest
  // double, whose products with 0 must not overflow; the smallest subnormal; −0)
  const double kBad[] = {std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
                         std::numeric_limits<double>::quiet_NaN(), -std::numeric_limits<double>::quiet_NaN()};
  const double kGood[] = {0.0, -0.0, 1.0, -std::numeric_limits<double>::max(), std::numeric_limits<double>::max(),
                          std::numeric_limits<double>::denorm_min(), std::numeric_limits<double>::lowest()};
  auto check = [&](auto m) {
    for (const double g : kGood) {
      m.setConstant(g);
      EXPECT_TRUE(all_finite(m)) << g;
      for (int i = 0; i < m.size(); ++i) {
        for (const double b : kBad) {
          auto bad = m;
          bad(i) = b;
          EXPECT_FALSE(all_finite(bad)) << "entry " << i << " = " << b << " among " << g;
          EXPECT_EQ(all_finite(bad), bad.allFinite());
        }
      }
    }
    // non-finite in every entry at once, and +inf beside −inf (whose sum alone would be NaN)
    m.setConstant(std::numeric_limits<double>::infinity());
    EXPECT_FALSE(all_finite(m));
    m.setConstant(1.0);
    m(0) = std::numeric_limits<double>::infinity();
    m(m.size() - 1) = -std::numeric_limits<double>::infinity();
    EXPECT_FALSE(all_finite(m));
  };
  check(Mat3());
  check(Vec3());
  check(Vec6());
}

TEST(Linalg, IsRotationAcceptsRotationsWithinTheToleranceOnly) {
  EXPECT_TRUE(is_rotation(Mat3::Identity()));
  EXPECT_TRUE(is_rotation(R_from_rpy(0.3, -1.2, 2.9)));
  // rounding-sized errors pass, errors above the tolerance do not
  Mat3 R = R_from_rpy(0.3, -1.2, 2.9);
  R(0, 1) += 1e-8;
  EXPECT_TRUE(is_rotation(R));
  R(0, 1) += 1e-5;
  EXPECT_FALSE(is_rotation(R));
  EXPECT_TRUE(is_rotation(R, 1e-4));  // with a looser tolerance
  EXPECT_FALSE(is_rotation(1.01 * Mat3::Identity()));
  // a reflection is orthogonal but not a rotation
  EXPECT_FALSE(is_rotation(Eigen::Vector3d(1.0, 1.0, -1.0).asDiagonal().toDenseMatrix()));
  Mat3 N = Mat3::Identity();
  N(2, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(is_rotation(N));
}

TEST(Linalg, OrthonormalityErrorIsTheLargestEntryOfRtRMinusI) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 1000; ++k) {
    Mat3 R = R_from_rpy(kPi * u(rng), 0.5 * kPi * u(rng), kPi * u(rng));
    R += 1e-4 * Mat3::NullaryExpr([&] { return u(rng); });  // not quite orthonormal
    const double dense = (R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff();
    EXPECT_NEAR(orthonormality_error(R), dense, 1e-15);
  }
  EXPECT_EQ(orthonormality_error(Mat3::Identity()), 0.0);
}

TEST(Linalg, LogOfARotationIsItsRotationVectorAtEveryAngle) {
  // so3_log against Eigen's AngleAxis from tiny angles (its series branch) to near π,
  // and back through the exponential map (AngleAxis of θ)
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (const double angle : {0.0, 1e-12, 1e-8, 1e-5, 1.9e-3, 2.1e-3, 0.1, 1.0, 2.5, 3.1}) {
    for (int k = 0; k < 200; ++k) {
      const Vec3 axis = Vec3(u(rng), u(rng), u(rng)).normalized();
      const Mat3 M = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
      const Vec3 theta = so3_log(M);
      const Eigen::AngleAxisd ref(M);
      EXPECT_LT((theta - ref.angle() * ref.axis()).norm(), 1e-14 + 1e-13 * angle) << angle;
      EXPECT_NEAR(theta.norm(), angle, 1e-14 + 1e-13 * angle);
      const Mat3 back = theta.norm() > 0.0 ? Mat3(Eigen::AngleAxisd(theta.norm(), theta.normalized()))
                                            : Mat3::Identity();
      EXPECT_LT((back - M).cwiseAbs().maxCoeff(), 1e-14);
    }
  }
  EXPECT_EQ(so3_log(Mat3::Identity()), Vec3::Zero());
  Mat3 N = Mat3::Identity();
  N(1, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(so3_log(N).allFinite());
}

}  // namespace
}  // namespace phui

#pragma once
// Small linear-algebra vocabulary shared by every stage: Eigen types, the hat/vee maps
// (paper eq. 11) and the frame rotations of paper §2 (W = North-West-Up, H = yaw-only
// frame sharing B's origin, B = body at the CoM).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace phui {

using Vec3 = Eigen::Vector3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat3 = Eigen::Matrix3d;
using Mat6 = Eigen::Matrix<double, 6, 6>;

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kGravity_mps2 = 9.81;

// [v]^ : R^3 -> so(3), so that skew(a) * b == a.cross(b)   (paper eq. 11)
inline Mat3 skew(const Vec3& v) {
  Mat3 S;
  S << 0.0, -v.z(), v.y(),
       v.z(), 0.0, -v.x(),
       -v.y(), v.x(), 0.0;
  return S;
}

// [S]v : so(3) -> R^3, inverse of skew() (antisymmetric part of S)
inline Vec3 vee(const Mat3& S) {
  return Vec3(0.5 * (S(2, 1) - S(1, 2)), 0.5 * (S(0, 2) - S(2, 0)), 0.5 * (S(1, 0) - S(0, 1)));
}

inline Mat3 Rx(double a) { return Eigen::AngleAxisd(a, Vec3::UnitX()).toRotationMatrix(); }
inline Mat3 Ry(double a) { return Eigen::AngleAxisd(a, Vec3::UnitY()).toRotationMatrix(); }
inline Mat3 Rz(double a) { return Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix(); }

// R_B^W = R_z(yaw) R_y(pitch) R_x(roll)   (paper eq. 2)
inline Mat3 R_from_rpy(double roll_rad, double pitch_rad, double yaw_rad) {
  return Rz(yaw_rad) * Ry(pitch_rad) * Rx(roll_rad);
}

// yaw ψ of R_B^W in the Z-Y-X convention of eq. 2
inline double yaw_of(const Mat3& R_WB) { return std::atan2(R_WB(1, 0), R_WB(0, 0)); }

// R_H^W = R_z(ψ): the horizontal frame shares W's z axis, turned by yaw only (paper §2).
// cos ψ and sin ψ are x/h and y/h of the body x axis' horizontal part (x, y) = (R_00, R_10),
// h = √(x² + y²): the same matrix as Rz(yaw_of(R_WB)) to rounding, without atan2, sin and
// cos (it runs several times per vehicle and step). h = 0 (x axis vertical) gives ψ = 0,
// as atan2(0, 0) does; a NaN in R_WB gives a NaN matrix.
inline Mat3 R_WH_of(const Mat3& R_WB) {
  const double x = R_WB(0, 0), y = R_WB(1, 0);
  const double h = std::sqrt(x * x + y * y);
  const double c = h > 0.0 ? x / h : (h == 0.0 ? 1.0 : h);
  const double s = h > 0.0 ? y / h : (h == 0.0 ? 0.0 : h);
  Mat3 R;
  R << c, -s, 0.0,  //
      s, c, 0.0,    //
      0.0, 0.0, 1.0;
  return R;
}

// R_B^H = R_z(ψ)^T R_B^W = R_y(θ) R_x(φ)
inline Mat3 R_HB_of(const Mat3& R_WB) { return R_WH_of(R_WB).transpose() * R_WB; }

// Every entry finite (no ±∞, no NaN), with no branch per entry (Eigen's allFinite() tests
// and branches on each): x·0 is ±0 for a finite x and NaN for ±∞ and NaN, so the products
// sum to zero exactly when every entry is finite. About a third of allFinite()'s
// instructions for a 3×3 (the stack and sensors check every input: ~2 % of a vehicle-step).
template <class Derived>
inline bool all_finite(const Eigen::MatrixBase<Derived>& m) {
  return (m.derived().array() * 0.0).sum() == 0.0;
}

// max |RᵀR − I| over the entries, from the six distinct column dot products (RᵀR is
// symmetric); meaningful for a finite R only (check allFinite first)
inline double orthonormality_error(const Mat3& R) {
  const auto c0 = R.col(0), c1 = R.col(1), c2 = R.col(2);
  return std::max({std::abs(c0.squaredNorm() - 1.0), std::abs(c1.squaredNorm() - 1.0),
                   std::abs(c2.squaredNorm() - 1.0), std::abs(c0.dot(c1)), std::abs(c0.dot(c2)),
                   std::abs(c1.dot(c2))});
}

// R is a finite rotation matrix: ‖RᵀR − I‖_max ≤ tol and |det R − 1| ≤ tol (the second
// rejects reflections, det = −1)
inline bool is_rotation(const Mat3& R, double tol = 1e-6) {
  if (!all_finite(R)) return false;
  return orthonormality_error(R) <= tol && std::abs(R.determinant() - 1.0) <= tol;
}

// Log: SO(3) → so(3), the rotation vector θ (angle in [0, π]) of a rotation M, through its
// quaternion q = (w, v): θ = 2 atan2(|v|, |w|) along sign(w) v / |v|, i.e.
// θ = (2 / w) v · atan(x)/x with x = |v| / |w|. Near the identity (x < 1e-3: a filter's
// innovation, a desired attitude's change in one tick) the series of atan(x)/x, whose first
// omitted term x⁶/7 is below 2e-19, replaces atan2, a square root and two divisions;
// otherwise Eigen's AngleAxis, which the series equals to rounding.
inline Vec3 so3_log(const Mat3& M) {
  const Eigen::Quaterniond q(M);
  const double v2 = q.vec().squaredNorm(), w2 = q.w() * q.w();
  if (v2 < 1e-6 * w2) {
    const double x2 = v2 / w2;
    return (2.0 / q.w()) * (1.0 - x2 / 3.0 * (1.0 - 0.6 * x2)) * q.vec();
  }
  const Eigen::AngleAxisd aa(q);
  return aa.angle() * aa.axis();
}

}  // namespace phui

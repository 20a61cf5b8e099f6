#pragma once
// Conversions between the project's Eigen vocabulary (vehicles/linalg.hpp) and Bullet's
// double-precision types. Engine-internal: only files that talk to Bullet include it.
#include <btBulletDynamicsCommon.h>

#include "vehicles/linalg.hpp"

namespace phui {

static_assert(sizeof(btScalar) == sizeof(double), "phui needs Bullet's double-precision build");

inline btVector3 to_bt(const Vec3& v) { return btVector3(v.x(), v.y(), v.z()); }
inline Vec3 to_eigen(const btVector3& v) { return Vec3(v.x(), v.y(), v.z()); }

inline btMatrix3x3 to_bt_matrix(const Mat3& R) {
  return btMatrix3x3(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1),
                     R(2, 2));
}
inline Mat3 to_eigen(const btMatrix3x3& m) {
  Mat3 R;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R(r, c) = m[r][c];
  }
  return R;
}

inline btTransform to_bt(const Mat3& R, const Vec3& p) { return btTransform(to_bt_matrix(R), to_bt(p)); }

}  // namespace phui

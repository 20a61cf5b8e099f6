#pragma once
// bullet_body_math: Bullet 3.24's per-body math that its library runs out of line, as inline
// functions for the pooled passes (pooled_dynamics_world.cpp, pooled_constraint_solver.cpp).
//   (a body's transform, velocities, inertia) => the doubles Bullet's functions return, to the bit
// Which: btTransformUtil::integrateTransform (a body's predicted and integrated transform,
// twice per body and step) and btRigidBody::computeGyroscopicImpulseImplicit_Body (the
// solver's implicit gyroscopic term, once), with the helpers they call: btMatrix3x3's
// getRotation, setRotation and solve33, quatRotate, btQuaternion::safeNormalize; and
// btCompoundShape::getAabb (a vehicle's AABB, twice per body and step: current and
// predicted transform).
// Why: in Debian's libBulletDynamics-float64 these are calls (and the helpers are calls from
// them) that spill and reload their operands, ~390 and ~540 instructions per body; compiled
// here they inline into the passes (the two big ones forced: GCC would otherwise keep
// integrate_transform, used by two passes, out of line). btCompoundShape::getAabb is a
// virtual call into libBulletCollision-float64 (~132 instructions).
// Bit-identical: each function transcribes Bullet 3.24's source as Debian builds it (double
// precision, x86-64 without SSE_IN_API: the scalar branches of LinearMath; no FMA, so no
// contraction) — the same operations on the same operands in the same order, including the
// branches on SIMD_EPSILON, ANGULAR_MOTION_THRESHOLD and the trace; sin, cos and sqrt are
// libm's (btSin, btCos, btSqrt for double; sin and cos stay two calls: their arguments are
// different products, and glibc's sincos is not guaranteed to give sin's and cos's bits).
// Bullet's own SIMD_FORCE_INLINE primitives (btVector3 and btMatrix3x3 arithmetic, the
// quaternion product, btDot, btCross) are used as they are: they compile to the same
// operations in the library and here. Checked by the tests PooledBullet.* (every transform,
// velocity and broadphase AABB equal to Bullet's step after every step; compound bodies among
// them).
#include <btBulletDynamicsCommon.h>

namespace phui {

// btMatrix3x3::getRotation (scalar branch): the quaternion of a rotation matrix
inline btQuaternion matrix_rotation(const btMatrix3x3& m) {
  const btScalar trace = m[0].x() + m[1].y() + m[2].z();
  btScalar temp[4];
  if (trace > btScalar(0.0)) {
    btScalar s = btSqrt(trace + btScalar(1.0));
    temp[3] = (s * btScalar(0.5));
    s = btScalar(0.5) / s;
    temp[0] = ((m[2].y() - m[1].z()) * s);
    temp[1] = ((m[0].z() - m[2].x()) * s);
    temp[2] = ((m[1].x() - m[0].y()) * s);
  } else {
    const int i = m[0].x() < m[1].y() ? (m[1].y() < m[2].z() ? 2 : 1) : (m[0].x() < m[2].z() ? 2 : 0);
    const int j = (i + 1) % 3;
    const int k = (i + 2) % 3;
    btScalar s = btSqrt(m[i][i] - m[j][j] - m[k][k] + btScalar(1.0));
    temp[i] = s * btScalar(0.5);
    s = btScalar(0.5) / s;
    temp[3] = (m[k][j] - m[j][k]) * s;
    temp[j] = (m[j][i] + m[i][j]) * s;
    temp[k] = (m[k][i] + m[i][k]) * s;
  }
  return btQuaternion(temp[0], temp[1], temp[2], temp[3]);
}

// btMatrix3x3::setRotation (scalar branch): m ← the rotation matrix of q (scaled by 2/|q|²)
inline void set_matrix_rotation(btMatrix3x3& m, const btQuaternion& q) {
  const btScalar d = q.length2();
  const btScalar s = btScalar(2.0) / d;
  const btScalar xs = q.x() * s, ys = q.y() * s, zs = q.z() * s;
  const btScalar wx = q.w() * xs, wy = q.w() * ys, wz = q.w() * zs;
  const btScalar xx = q.x() * xs, xy = q.x() * ys, xz = q.x() * zs;
  const btScalar yy = q.y() * ys, yz = q.y() * zs, zz = q.z() * zs;
  m.setValue(btScalar(1.0) - (yy + zz), xy - wz, xz + wy,
             xy + wz, btScalar(1.0) - (xx + zz), yz - wx,
             xz - wy, yz + wx, btScalar(1.0) - (xx + yy));
}

// btQuaternion::safeNormalize (normalize: q ← q · (1 / |q|)) when |q|² > SIMD_EPSILON
inline void safe_normalize(btQuaternion& q) {
  const btScalar l2 = q.length2();
  if (l2 > SIMD_EPSILON) q *= btScalar(1.0) / btSqrt(q.length2());
}

// quatRotate (scalar branch): v rotated by rotation, as (rotation · v) · rotation⁻¹
inline btVector3 quat_rotate(const btQuaternion& rotation, const btVector3& v) {
  const btQuaternion q = rotation * v;
  const btQuaternion r = rotation.inverse();
  // btQuaternion::operator*= (scalar branch); its w is not part of the result
  return btVector3(q.w() * r.x() + q.x() * r.w() + q.y() * r.z() - q.z() * r.y(),
                   q.w() * r.y() + q.y() * r.w() + q.z() * r.x() - q.x() * r.z(),
                   q.w() * r.z() + q.z() * r.w() + q.x() * r.y() - q.y() * r.x());
}

// btMatrix3x3::solve33: x with m x = b by Cramer's rule (det not inverted when |det| ≤ SIMD_EPSILON)
inline btVector3 solve33(const btMatrix3x3& m, const btVector3& b) {
  const btVector3 col1 = m.getColumn(0);
  const btVector3 col2 = m.getColumn(1);
  const btVector3 col3 = m.getColumn(2);
  btScalar det = btDot(col1, btCross(col2, col3));
  if (btFabs(det) > SIMD_EPSILON) det = 1.0f / det;
  return btVector3(det * btDot(b, btCross(col2, col3)),
                   det * btDot(col1, btCross(b, col3)),
                   det * btDot(col1, btCross(col2, b)));
}

// btTransformUtil::integrateTransform (exponential map): predicted ← cur advanced by the
// velocities over timeStep
[[gnu::always_inline]] inline void integrate_transform(const btTransform& curTrans, const btVector3& linvel, const btVector3& angvel,
                                btScalar timeStep, btTransform& predictedTransform) {
  predictedTransform.setOrigin(curTrans.getOrigin() + linvel * timeStep);
  btVector3 axis;
  const btScalar fAngle2 = angvel.length2();
  btScalar fAngle = 0;
  if (fAngle2 > SIMD_EPSILON) fAngle = btSqrt(fAngle2);
  // limit the angular motion
  if (fAngle * timeStep > ANGULAR_MOTION_THRESHOLD) fAngle = ANGULAR_MOTION_THRESHOLD / timeStep;
  if (fAngle < btScalar(0.001)) {
    // Taylor expansion of sinc
    axis = angvel * (btScalar(0.5) * timeStep -
                     (timeStep * timeStep * timeStep) * (btScalar(0.020833333333)) * fAngle * fAngle);
  } else {
    axis = angvel * (btSin(btScalar(0.5) * fAngle * timeStep) / fAngle);
  }
  const btQuaternion dorn(axis.x(), axis.y(), axis.z(), btCos(fAngle * timeStep * btScalar(0.5)));
  const btQuaternion orn0 = matrix_rotation(curTrans.getBasis());
  btQuaternion predictedOrn = dorn * orn0;
  safe_normalize(predictedOrn);
  if (predictedOrn.length2() > SIMD_EPSILON) {
    set_matrix_rotation(predictedTransform.getBasis(), predictedOrn);
  } else {
    predictedTransform.setBasis(curTrans.getBasis());
  }
}

// btRigidBody::getLocalInertia: the body-frame inertia diagonal (1 / the inverse, 0 for 0)
inline btVector3 local_inertia(const btRigidBody& body) {
  const btVector3 inertia = body.getInvInertiaDiagLocal();
  return btVector3(inertia.x() != btScalar(0.0) ? btScalar(1.0) / inertia.x() : btScalar(0.0),
                   inertia.y() != btScalar(0.0) ? btScalar(1.0) / inertia.y() : btScalar(0.0),
                   inertia.z() != btScalar(0.0) ? btScalar(1.0) / inertia.z() : btScalar(0.0));
}

// btRigidBody::computeGyroscopicImpulseImplicit_Body: the change of ω from one Newton step
// of the implicit body-frame Euler equation over step
[[gnu::always_inline]] inline btVector3 gyroscopic_impulse_implicit_body(const btRigidBody& body, btScalar step) {
  const btVector3 idl = local_inertia(body);
  const btVector3 omega1 = body.getAngularVelocity();
  const btQuaternion q = matrix_rotation(body.getWorldTransform().getBasis());
  // to body coordinates
  btVector3 omegab = quat_rotate(q.inverse(), omega1);
  btMatrix3x3 Ib;
  Ib.setValue(idl.x(), 0, 0,
              0, idl.y(), 0,
              0, 0, idl.z());
  const btVector3 ibo = Ib * omegab;
  // residual
  const btVector3 f = step * omegab.cross(ibo);
  btMatrix3x3 skew0;
  omegab.getSkewSymmetricMatrix(&skew0[0], &skew0[1], &skew0[2]);
  const btVector3 om = Ib * omegab;
  btMatrix3x3 skew1;
  om.getSkewSymmetricMatrix(&skew1[0], &skew1[1], &skew1[2]);
  // Jacobian
  const btMatrix3x3 J = Ib + (skew0 * Ib - skew1) * step;
  const btVector3 omega_div = solve33(J, f);
  // one Newton-Raphson update, back to world coordinates
  omegab = omegab - omega_div;
  const btVector3 omega2 = quat_rotate(q, omegab);
  return omega2 - omega1;
}

// btCompoundShape's local AABB (the children's, without the margin): protected members with
// no accessor, read through pointers to members formed in a derived class (never instantiated)
struct CompoundShapeLocalAabb : btCompoundShape {
  static const btVector3& min_of(const btCompoundShape& s) { return s.*(&CompoundShapeLocalAabb::m_localAabbMin); }
  static const btVector3& max_of(const btCompoundShape& s) { return s.*(&CompoundShapeLocalAabb::m_localAabbMax); }
};

// btCompoundShape::getAabb, in two parts: the local box (its first half: the children's local
// AABB as half extents grown by the margin, and centre; a function of the shape alone, so the
// AABB pass computes it once for an object's two transforms), then its world AABB under trans
// (getAabb(trans) is compound_aabb(compound_local_box(shape), trans)).
// Only for a shape whose dynamic type is exactly btCompoundShape (a derived class may override
// getAabb or getMargin): its getMargin is btCompoundShape's, called here without dispatch.
struct CompoundLocalBox {
  btVector3 half_extents;  // margin included
  btVector3 center;
};

inline CompoundLocalBox compound_local_box(const btCompoundShape& shape) {
  const btVector3& localAabbMin = CompoundShapeLocalAabb::min_of(shape);
  const btVector3& localAabbMax = CompoundShapeLocalAabb::max_of(shape);
  btVector3 localHalfExtents = btScalar(0.5) * (localAabbMax - localAabbMin);
  btVector3 localCenter = btScalar(0.5) * (localAabbMax + localAabbMin);
  // avoid an illegal AABB when there are no children
  if (!shape.getNumChildShapes()) {
    localHalfExtents.setValue(0, 0, 0);
    localCenter.setValue(0, 0, 0);
  }
  const btScalar margin = shape.btCompoundShape::getMargin();
  localHalfExtents += btVector3(margin, margin, margin);
  return {localHalfExtents, localCenter};
}

inline void compound_aabb(const CompoundLocalBox& box, const btTransform& trans, btVector3& aabbMin,
                          btVector3& aabbMax) {
  const btMatrix3x3 abs_b = trans.getBasis().absolute();
  const btVector3 center = trans(box.center);
  const btVector3 extent = box.half_extents.dot3(abs_b[0], abs_b[1], abs_b[2]);
  aabbMin = center - extent;
  aabbMax = center + extent;
}

}  // namespace phui

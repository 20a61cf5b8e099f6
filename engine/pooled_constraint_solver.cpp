#include "engine/pooled_constraint_solver.hpp"

#include "engine/bullet_body_math.hpp"

namespace phui {

void PooledConstraintSolver::convert_bodies(void* self, int begin, int end, int worker) {
  // (bodies) => solver body i from body i, its companion id i, the gyroscopic impulse
  // (btSequentialImpulseConstraintSolver::convertBodies and getOrInitSolverBody, 3.24)
  auto& s = *static_cast<PooledConstraintSolver*>(self);
  const btContactSolverInfo& info = *s.info_;
  bool serial = false;
  for (int i = begin; i < end; ++i) {
    btCollisionObject* obj = s.bodies_[i];
    btRigidBody* body = btRigidBody::upcast(obj);
    if (!body || !(body->getInvMass() || body->isKinematicObject())) {
      serial = true;  // would share the fixed solver body: numbering differs from i
      continue;
    }
    btSolverBody& sb = s.m_tmpSolverBodyPool[i];
    s.initSolverBody(&sb, obj, info.m_timeStep);
    obj->setCompanionId(i);
    if (!body->getInvMass()) continue;
    if (body->getFlags() & BT_ENABLE_GYROSCOPIC_FORCE_EXPLICIT) {
      const btVector3 gyro = body->computeGyroscopicForceExplicit(info.m_maxGyroscopicForce);
      sb.m_externalTorqueImpulse -= gyro * body->getInvInertiaTensorWorld() * info.m_timeStep;
    }
    if (body->getFlags() & BT_ENABLE_GYROSCOPIC_FORCE_IMPLICIT_WORLD) {
      sb.m_externalTorqueImpulse += body->computeGyroscopicImpulseImplicit_World(info.m_timeStep);
    }
    if (body->getFlags() & BT_ENABLE_GYROSCOPIC_FORCE_IMPLICIT_BODY) {
      // btRigidBody::computeGyroscopicImpulseImplicit_Body, inlined (bullet_body_math.hpp)
      sb.m_externalTorqueImpulse += gyroscopic_impulse_implicit_body(*body, info.m_timeStep);
    }
  }
  if (serial) s.serial_needed_[static_cast<size_t>(worker)] = 1;  // a worker may run several chunks
}

void PooledConstraintSolver::write_back_bodies(void* self, int begin, int end, int /*worker*/) {
  // (solver bodies) => velocities (and split-impulse transforms) of their rigid bodies
  auto& s = *static_cast<PooledConstraintSolver*>(self);
  s.writeBackBodies(begin, end, *s.info_);
}

void PooledConstraintSolver::convertBodies(btCollisionObject** bodies, int numBodies,
                                           const btContactSolverInfo& info) {
  // the pass also on one thread (ThreadPool::run calls it inline): it is cheaper than
  // Bullet's loop, whose gyroscopic term is a library call
  if (!pool_) return btSequentialImpulseConstraintSolver::convertBodies(bodies, numBodies, info);
  bodies_ = bodies;
  info_ = &info;
  m_tmpSolverBodyPool.reserve(numBodies + 1);
  m_tmpSolverBodyPool.resizeNoInitialize(numBodies);
  serial_needed_.fill(0);
  pool_->run(numBodies, &convert_bodies, this, false);
  for (int w = 0; w < pool_->size(); ++w) {
    if (serial_needed_[static_cast<size_t>(w)]) {
      // Bullet's own numbering (it resets the companion ids and the pool first)
      btSequentialImpulseConstraintSolver::convertBodies(bodies, numBodies, info);
      return;
    }
  }
}

btScalar PooledConstraintSolver::solveGroupCacheFriendlyFinish(btCollisionObject** bodies, int numBodies,
                                                               const btContactSolverInfo& info) {
  // btSequentialImpulseConstraintSolver::solveGroupCacheFriendlyFinish (3.24) with the
  // bodies written back on the pool
  if (!parallel(m_tmpSolverBodyPool.size())) return btSequentialImpulseConstraintSolver::solveGroupCacheFriendlyFinish(bodies, numBodies, info);
  if (info.m_solverMode & SOLVER_USE_WARMSTARTING) writeBackContacts(0, m_tmpSolverContactConstraintPool.size(), info);
  writeBackJoints(0, m_tmpSolverNonContactConstraintPool.size(), info);
  info_ = &info;
  pool_->run(m_tmpSolverBodyPool.size(), &write_back_bodies, this, false);
  m_tmpSolverContactConstraintPool.resizeNoInitialize(0);
  m_tmpSolverNonContactConstraintPool.resizeNoInitialize(0);
  m_tmpSolverContactFrictionConstraintPool.resizeNoInitialize(0);
  m_tmpSolverContactRollingFrictionConstraintPool.resizeNoInitialize(0);
  m_tmpSolverBodyPool.resizeNoInitialize(0);
  return 0;
}

}  // namespace phui

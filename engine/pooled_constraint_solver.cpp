#include "engine/pooled_constraint_solver.hpp"

#include <algorithm>

#include "engine/bullet_body_math.hpp"

namespace phui {

namespace {

// (a body with nonzero inverse mass, its torque impulse) => the impulse with the gyroscopic
// terms its flags ask for (btSequentialImpulseConstraintSolver::convertBodies, 3.24)
[[gnu::always_inline]] inline void add_gyroscopic_impulse(btRigidBody& body, const btContactSolverInfo& info,
                                                          btVector3& torque_impulse) {
  if (body.getFlags() & BT_ENABLE_GYROSCOPIC_FORCE_EXPLICIT) {
    const btVector3 gyro = body.computeGyroscopicForceExplicit(info.m_maxGyroscopicForce);
    torque_impulse -= gyro * body.getInvInertiaTensorWorld() * info.m_timeStep;
  }
  if (body.getFlags() & BT_ENABLE_GYROSCOPIC_FORCE_IMPLICIT_WORLD) {
    torque_impulse += body.computeGyroscopicImpulseImplicit_World(info.m_timeStep);
  }
  if (body.getFlags() & BT_ENABLE_GYROSCOPIC_FORCE_IMPLICIT_BODY) {
    // btRigidBody::computeGyroscopicImpulseImplicit_Body, inlined (bullet_body_math.hpp)
    torque_impulse += gyroscopic_impulse_implicit_body(body, info.m_timeStep);
  }
}

// getOrInitSolverBody (3.24) gives a rigid body a solver body of its own when it is dynamic
// or kinematic; anything else maps to the shared fixed solver body
inline bool has_own_solver_body(const btRigidBody* body) {
  return body && (body->getInvMass() || body->isKinematicObject());
}

// a body that may skip the solver when nothing references it: one with a solver body of its
// own that is not kinematic
inline btRigidBody* free_candidate(btCollisionObject* obj) {
  btRigidBody* body = btRigidBody::upcast(obj);
  return has_own_solver_body(body) && !body->isKinematicObject() ? body : nullptr;
}

}  // namespace

void PooledConstraintSolver::convert_bodies(void* self, int begin, int end, int worker) {
  // (bodies) => solver body i from body i, its companion id i, the gyroscopic impulse
  // (btSequentialImpulseConstraintSolver::convertBodies and getOrInitSolverBody, 3.24)
  auto& s = *static_cast<PooledConstraintSolver*>(self);
  const btContactSolverInfo& info = *s.info_;
  bool serial = false;
  for (int i = begin; i < end; ++i) {
    btCollisionObject* obj = s.bodies_[i];
    btRigidBody* body = btRigidBody::upcast(obj);
    if (!has_own_solver_body(body)) {
      serial = true;  // would share the fixed solver body: numbering differs from i
      continue;
    }
    btSolverBody& sb = s.m_tmpSolverBodyPool[i];
    s.initSolverBody(&sb, obj, info.m_timeStep);
    obj->setCompanionId(i);
    if (!body->getInvMass()) continue;
    add_gyroscopic_impulse(*body, info, sb.m_externalTorqueImpulse);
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

void PooledConstraintSolver::free_bodies(void* self, int begin, int end, int /*worker*/) {
  // (bodies) => each free body's velocities as Bullet's solver writes them back for a solver
  // body that no row touched; the other bodies, in order, at constrained_[begin, ...)
  auto& s = *static_cast<PooledConstraintSolver*>(self);
  const btContactSolverInfo& info = *s.info_;
  const btScalar dt = info.m_timeStep;
  const uint32_t epoch = s.epoch_;
  const uint32_t* referenced = s.referenced_.data();
  const auto n_referenced = static_cast<int>(s.referenced_.size());
  const btVector3 zero(0, 0, 0);  // a free body's delta velocities
  int n = 0;
  for (int i = begin; i < end; ++i) {
    btCollisionObject* obj = s.bodies_[i];
    const int index = obj->getWorldArrayIndex();  // < 0: not in the world, cannot be marked
    btRigidBody* body = free_candidate(obj);
    if (!body || index < 0 || (index < n_referenced && referenced[index] == epoch)) {
      s.constrained_[static_cast<size_t>(begin + n++)] = obj;
      continue;
    }
    // initSolverBody: the external impulses; convertBodies: the gyroscopic terms
    const btVector3 force_impulse = body->getTotalForce() * body->getInvMass() * dt;
    btVector3 torque_impulse = body->getTotalTorque() * body->getInvInertiaTensorWorld() * dt;
    add_gyroscopic_impulse(*body, info, torque_impulse);
    // writebackVelocity(AndTransform): v += delta v (zero, added: −0.0 + 0.0 = +0.0); no
    // push or turn velocity, so the transform is the body's own
    btVector3 v = body->getLinearVelocity();
    btVector3 w = body->getAngularVelocity();
    v += zero;
    w += zero;
    // writeBackBodies
    body->setLinearVelocity(v + force_impulse);
    body->setAngularVelocity(w + torque_impulse);
    if (info.m_splitImpulse) body->setWorldTransform(body->getWorldTransform());
    body->setCompanionId(-1);
  }
  s.chunk_count_[static_cast<size_t>(begin)] = n;
  s.chunk_end_[static_cast<size_t>(begin)] = end;
}

void PooledConstraintSolver::reserve(int n_objects) {
  const auto n = static_cast<size_t>(std::max(n_objects, 0));
  if (referenced_.size() < n) referenced_.resize(n, 0);
  if (constrained_.size() < n) {
    constrained_.resize(n);
    chunk_count_.resize(n);
    chunk_end_.resize(n);
  }
}

void PooledConstraintSolver::mark_referenced(const btCollisionObject& obj) {
  const int index = obj.getWorldArrayIndex();
  if (index < 0) return;  // not in the world (btTypedConstraint's fixed body): not a batch body
  const auto i = static_cast<size_t>(index);
  if (i >= referenced_.size()) referenced_.resize(i + 1, 0);  // grows with the world only
  referenced_[i] = epoch_;
}

void PooledConstraintSolver::solved_nothing(int numBodies, const btContactSolverInfo& info) {
  // solveGroupCacheFriendlySetup (3.24) with no bodies for its pool, no rows
  m_fixedBodyId = -1;
  if (info.m_solverMode != m_cachedSolverMode) {
    setupSolverFunctions(!!(info.m_solverMode & SOLVER_SIMD));
    m_cachedSolverMode = info.m_solverMode;
  }
  m_maxOverrideNumSolverIterations = 0;
  m_tmpConstraintSizesPool.resizeNoInitialize(0);
  m_tmpSolverNonContactConstraintPool.resizeNoInitialize(0);
  m_orderNonContactConstraintPool.resizeNoInitialize(0);
  m_orderTmpConstraintPool.resizeNoInitialize(0);
  m_orderFrictionConstraintPool.resizeNoInitialize(0);
  // solveGroupCacheFriendlyIterations: every iteration's residual is 0; it stops after the
  // first when 0 <= the threshold, else after the last
  const int max_iterations = info.m_numIterations;  // m_maxOverrideNumSolverIterations is 0
  if (max_iterations > 0) {
    m_leastSquaresResidual = 0;
    m_analyticsData.m_numSolverCalls++;
    m_analyticsData.m_numIterationsUsed = btScalar(0) <= info.m_leastSquaresResidualThreshold ? 1 : max_iterations;
    // bodies[0]'s companion id during the iterations: its solver body, the first (a free body)
    m_analyticsData.m_islandId = numBodies > 0 ? 0 : -2;
    m_analyticsData.m_numBodies = numBodies;
    m_analyticsData.m_numContactManifolds = 0;
    m_analyticsData.m_remainingLeastSquaresResidual = 0;
  }
  // solveGroupCacheFriendlyFinish: nothing to write back, the pools emptied
  m_tmpSolverContactConstraintPool.resizeNoInitialize(0);
  m_tmpSolverContactFrictionConstraintPool.resizeNoInitialize(0);
  m_tmpSolverContactRollingFrictionConstraintPool.resizeNoInitialize(0);
  m_tmpSolverBodyPool.resizeNoInitialize(0);
}

btScalar PooledConstraintSolver::solveGroup(btCollisionObject** bodies, int numBodies, btPersistentManifold** manifolds,
                                            int numManifolds, btTypedConstraint** constraints, int numConstraints,
                                            const btContactSolverInfo& info, btIDebugDraw* debugDrawer,
                                            btDispatcher* dispatcher) {
  if (!pool_ || numBodies <= 0) {
    return btSequentialImpulseConstraintSolver::solveGroup(bodies, numBodies, manifolds, numManifolds, constraints,
                                                           numConstraints, info, debugDrawer, dispatcher);
  }
  // the objects the rows will be built for (convertContacts, convertJoints and the
  // iterations' solveConstraintObsolete call getOrInitSolverBody on these and no others)
  if (++epoch_ == 0) {  // wrapped: forget every old mark
    std::fill(referenced_.begin(), referenced_.end(), 0u);
    epoch_ = 1;
  }
  for (int i = 0; i < numManifolds; ++i) {
    mark_referenced(*manifolds[i]->getBody0());
    mark_referenced(*manifolds[i]->getBody1());
  }
  for (int i = 0; i < numConstraints; ++i) {
    mark_referenced(constraints[i]->getRigidBodyA());
    mark_referenced(constraints[i]->getRigidBodyB());
  }
  reserve(numBodies);  // nothing to do once the World reserved for its objects
  bodies_ = bodies;
  info_ = &info;
  pool_->run(numBodies, &free_bodies, this, false);
  // the chunks' lists, in batch order
  int n_constrained = 0;
  for (int i = 0; i < numBodies; i = chunk_end_[static_cast<size_t>(i)]) {
    const int count = chunk_count_[static_cast<size_t>(i)];
    for (int j = 0; j < count; ++j) constrained_[static_cast<size_t>(n_constrained++)] = constrained_[static_cast<size_t>(i + j)];
  }
  if (n_constrained == 0 && numManifolds == 0 && numConstraints == 0) {
    solved_nothing(numBodies, info);
    return 0;
  }
  const int solver_calls = m_analyticsData.m_numSolverCalls;
  btSequentialImpulseConstraintSolver::solveGroup(n_constrained ? constrained_.data() : nullptr, n_constrained,
                                                  manifolds, numManifolds, constraints, numConstraints, info,
                                                  debugDrawer, dispatcher);
  if (m_analyticsData.m_numSolverCalls != solver_calls) {
    // as for the whole batch: bodies[0] had solver body 0 unless it maps to the fixed one
    // (its companion id then stays −1)
    m_analyticsData.m_islandId = has_own_solver_body(btRigidBody::upcast(bodies[0])) ? 0 : -1;
    m_analyticsData.m_numBodies = numBodies;
  }
  return 0;
}

}  // namespace phui

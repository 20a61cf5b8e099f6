#include "engine/pooled_dynamics_world.hpp"

#include <new>
#include <typeinfo>

#include <BulletCollision/BroadphaseCollision/btDbvtBroadphase.h>
#include <BulletCollision/NarrowPhaseCollision/btPersistentManifold.h>

#include "engine/bullet_body_math.hpp"
#include "engine/pooled_island_manager.hpp"

namespace phui {

PooledDynamicsWorld::PooledDynamicsWorld(btDispatcher* dispatcher, btBroadphaseInterface* broadphase,
                                         btConstraintSolver* solver, btCollisionConfiguration* config,
                                         ThreadPool* pool)
    : btDiscreteDynamicsWorld(dispatcher, broadphase, solver, config),
      pool_(pool),
      dbvt_(dynamic_cast<btDbvtBroadphase*>(broadphase)) {
  if (!pool_) return;
  // the island manager's per-object passes on the pool too; the base destructor frees it
  // as it frees its own (virtual destructor, btAlignedFree)
  m_islandManager->~btSimulationIslandManager();
  btAlignedFree(m_islandManager);
  m_islandManager = new (btAlignedAlloc(sizeof(PooledIslandManager), 16)) PooledIslandManager(pool_);
}

bool PooledDynamicsWorld::pooled() const { return pool_ != nullptr; }

bool PooledDynamicsWorld::ccd_this_step() const {
  for (int w = 0; w < pool_->size(); ++w)
    if (ccd_seen_[static_cast<size_t>(w)]) return true;
  return m_predictiveManifolds.size() > 0;
}

btScalar PooledDynamicsWorld::DampingFactor::of(btScalar b, btScalar t) {
  if (!(b == base && t == dt)) {  // a NaN never matches: computed every time, as Bullet does
    factor = btPow(b, t);
    base = b;
    dt = t;
  }
  return factor;
}

void PooledDynamicsWorld::damp(btRigidBody& body, WorkerDamping& factors) const {
  // v ← v (1 − d_lin)^dt, ω ← ω (1 − d_ang)^dt: applyDamping's products, in its order
  const btScalar k_lin = factors.linear.of(btScalar(1) - body.getLinearDamping(), dt_);
  const btScalar k_ang = factors.angular.of(btScalar(1) - body.getAngularDamping(), dt_);
  body.setLinearVelocity(body.getLinearVelocity() * k_lin);
  body.setAngularVelocity(body.getAngularVelocity() * k_ang);
}

// ---- per-body stages (Bullet's loop bodies, btDiscreteDynamicsWorld.cpp 3.24) -----------

void PooledDynamicsWorld::kinematic_objects(void* self, int begin, int end, int /*worker*/) {
  // (objects) => kinematic bodies' velocities from their last motion
  auto& w = *static_cast<PooledDynamicsWorld*>(self);
  for (int i = begin; i < end; ++i) {
    btRigidBody* body = btRigidBody::upcast(w.m_collisionObjects[i]);
    if (body && body->getActivationState() != ISLAND_SLEEPING && body->isKinematicObject()) {
      body->saveKinematicState(w.dt_);
    }
  }
}

void PooledDynamicsWorld::gravity_bodies(void* self, int begin, int end, int /*worker*/) {
  // (bodies) => gravity added to the active ones' forces
  auto& w = *static_cast<PooledDynamicsWorld*>(self);
  for (int i = begin; i < end; ++i) {
    btRigidBody* body = w.m_nonStaticRigidBodies[i];
    if (body->isActive()) body->applyGravity();
  }
}

void PooledDynamicsWorld::predict_bodies(void* self, int begin, int end, int worker) {
  // (bodies) => gravity added (when applyGravity was deferred to here), damping applied,
  // interpolation transform predicted, hit fraction reset (createPredictiveContacts of a
  // body without CCD); CCD bodies are noted and left to createPredictiveContacts
  auto& w = *static_cast<PooledDynamicsWorld*>(self);
  const bool gravity = w.gravity_pending_;
  bool ccd = false;
  for (int i = begin; i < end; ++i) {
    btRigidBody* body = w.m_nonStaticRigidBodies[i];
    if (gravity && body->isActive()) body->applyGravity();
    if (!body->isStaticOrKinematicObject()) {
      if (w.plain_damping_) {
        w.damp(*body, w.damping_[static_cast<size_t>(worker)]);
      } else {
        body->applyDamping(w.dt_);
      }
      // btRigidBody::predictIntegratedTransform, inlined (bullet_body_math.hpp)
      integrate_transform(body->getWorldTransform(), body->getLinearVelocity(), body->getAngularVelocity(), w.dt_,
                          body->getInterpolationWorldTransform());
    }
    if (body->getCcdSquareMotionThreshold() != btScalar(0)) {
      ccd = true;
    } else {
      // all that createPredictiveContactsInternal does for a body without CCD: its
      // predicted transform (a third integration per step) feeds only the CCD sweep
      body->setHitFraction(btScalar(1));
    }
  }
  if (ccd) w.ccd_seen_[static_cast<size_t>(worker)] = 1;  // a worker may run several chunks
}

void PooledDynamicsWorld::integrate_bodies(void* self, int begin, int end, int worker) {
  // (bodies, none with CCD) => transforms advanced by their velocities; with the fused
  // tail also deactivation, motion state and cleared forces (in Bullet's order per body)
  auto& w = *static_cast<PooledDynamicsWorld*>(self);
  if (!w.tail_fused_) {
    for (int i = begin; i < end; ++i) w.integrate_body(i);
    return;
  }
  for (int i = begin; i < end; ++i) {
    w.integrate_body(i);
    deactivate_bodies(self, i, i + 1, worker);
    motion_state_bodies(self, i, i + 1, worker);
    clear_force_bodies(self, i, i + 1, worker);
  }
}

void PooledDynamicsWorld::integrate_body(int i) {
  // integrateTransformsInternal's loop body (btDiscreteDynamicsWorld.cpp 3.24) for body i:
  // hit fraction reset, and an active dynamic body moved to its integrated transform. Its
  // CCD clamping needs a nonzero CCD threshold: such a body gets Bullet's own code.
  btRigidBody* body = m_nonStaticRigidBodies[i];
  if (body->getCcdSquareMotionThreshold() != btScalar(0)) {
    integrateTransformsInternal(&m_nonStaticRigidBodies[i], 1, dt_);
    return;
  }
  body->setHitFraction(1.f);
  if (body->isActive() && (!body->isStaticOrKinematicObject())) {
    btTransform predicted;
    // btRigidBody::predictIntegratedTransform, inlined (bullet_body_math.hpp)
    integrate_transform(body->getWorldTransform(), body->getLinearVelocity(), body->getAngularVelocity(), dt_,
                        predicted);
    body->setCenterOfMassTransform(predicted);  // all that proceedToTransform does
  }
}

void PooledDynamicsWorld::deactivate_bodies(void* self, int begin, int end, int /*worker*/) {
  // (bodies) => deactivation timers and activation states (Bullet's updateActivationState)
  auto& w = *static_cast<PooledDynamicsWorld*>(self);
  for (int i = begin; i < end; ++i) {
    btRigidBody* body = w.m_nonStaticRigidBodies[i];
    if (!body) continue;
    body->updateDeactivation(w.dt_);
    if (body->wantsSleeping()) {
      if (body->isStaticOrKinematicObject()) {
        body->setActivationState(ISLAND_SLEEPING);
      } else {
        if (body->getActivationState() == ACTIVE_TAG) body->setActivationState(WANTS_DEACTIVATION);
        if (body->getActivationState() == ISLAND_SLEEPING) {
          body->setAngularVelocity(btVector3(0, 0, 0));
          body->setLinearVelocity(btVector3(0, 0, 0));
        }
      }
    } else if (body->getActivationState() != DISABLE_DEACTIVATION) {
      body->setActivationState(ACTIVE_TAG);
    }
  }
}

void PooledDynamicsWorld::motion_state_bodies(void* self, int begin, int end, int /*worker*/) {
  // (bodies) => their motion states told the interpolated transform
  auto& w = *static_cast<PooledDynamicsWorld*>(self);
  for (int i = begin; i < end; ++i) {
    btRigidBody* body = w.m_nonStaticRigidBodies[i];
    if (w.m_synchronizeAllMotionStates || body->isActive()) w.synchronizeSingleMotionState(body);
  }
}

void PooledDynamicsWorld::clear_force_bodies(void* self, int begin, int end, int /*worker*/) {
  // (bodies) => force and torque accumulators zeroed
  auto& w = *static_cast<PooledDynamicsWorld*>(self);
  for (int i = begin; i < end; ++i) w.m_nonStaticRigidBodies[i]->clearForces();
}

void PooledDynamicsWorld::aabb_objects(void* self, int begin, int end, int /*worker*/) {
  // (objects) => their AABBs as btCollisionWorld::updateSingleAabb computes them
  auto& w = *static_cast<PooledDynamicsWorld*>(self);
  const btVector3 margin(gContactBreakingThreshold, gContactBreakingThreshold, gContactBreakingThreshold);
  const bool continuous = w.getDispatchInfo().m_useContinuous;
  for (int i = begin; i < end; ++i) {
    btCollisionObject* obj = w.m_collisionObjects[i];
    ObjectAabb& a = w.aabbs_[i];
    a.update = w.m_forceUpdateAllAabbs || obj->isActive();
    if (!a.update) continue;
    const btCollisionShape* shape = obj->getCollisionShape();
    // btCompoundShape::getAabb inlined (bullet_body_math.hpp) when the shape is exactly a
    // btCompoundShape (the vehicles'; its shape type first: typeid's comparison may compare
    // names for other types), its local box computed once for both transforms; else the
    // virtual call
    const bool compound =
        shape->getShapeType() == COMPOUND_SHAPE_PROXYTYPE && typeid(*shape) == typeid(btCompoundShape);
    CompoundLocalBox box;
    if (compound) box = compound_local_box(*static_cast<const btCompoundShape*>(shape));
    auto shape_aabb = [shape, compound, &box](const btTransform& t, btVector3& min, btVector3& max) {
      if (compound) {
        compound_aabb(box, t, min, max);
      } else {
        shape->getAabb(t, min, max);
      }
    };
    shape_aabb(obj->getWorldTransform(), a.min, a.max);
    a.min -= margin;
    a.max += margin;
    if (continuous && obj->getInternalType() == btCollisionObject::CO_RIGID_BODY && !obj->isStaticOrKinematicObject()) {
      btVector3 min2, max2;
      shape_aabb(obj->getInterpolationWorldTransform(), min2, max2);
      min2 -= margin;
      max2 += margin;
      a.min.setMin(min2);
      a.max.setMax(max2);
    }
    a.sane = obj->isStaticObject() || (a.max - a.min).length2() < btScalar(1e12);
    a.proxy = obj->getBroadphaseHandle();
  }
}

// ---- the overridden stages ---------------------------------------------------------------

int PooledDynamicsWorld::stepSimulation(btScalar timeStep, int maxSubSteps, btScalar fixedTimeStep) {
  single_substep_ = maxSubSteps == 0;  // a variable step: at most one internal step
  const int n = btDiscreteDynamicsWorld::stepSimulation(timeStep, maxSubSteps, fixedTimeStep);
  single_substep_ = false;
  gravity_pending_ = false;
  tail_fused_ = false;
  return n;
}

void PooledDynamicsWorld::saveKinematicState(btScalar timeStep) {
  if (!pooled()) return btDiscreteDynamicsWorld::saveKinematicState(timeStep);
  dt_ = timeStep;
  pool_->run(m_collisionObjects.size(), &kinematic_objects, this, false);
}

void PooledDynamicsWorld::applyGravity() {
  if (!pooled()) return btDiscreteDynamicsWorld::applyGravity();
  // nothing reads the forces before predictUnconstraintMotion unless a pre-tick callback
  // does: then gravity is added here, else in the same pass as the prediction
  if (!m_internalPreTickCallback) {
    gravity_pending_ = true;
    return;
  }
  pool_->run(n_bodies(), &gravity_bodies, this, false);
}

void PooledDynamicsWorld::predictUnconstraintMotion(btScalar timeStep) {
  if (!pooled()) return btDiscreteDynamicsWorld::predictUnconstraintMotion(timeStep);
  dt_ = timeStep;
  ccd_seen_.fill(0);
  pool_->run(n_bodies(), &predict_bodies, this, false);
  gravity_pending_ = false;
}

void PooledDynamicsWorld::createPredictiveContacts(btScalar timeStep) {
  if (!pooled()) return btDiscreteDynamicsWorld::createPredictiveContacts(timeStep);
  // hit fractions were reset by predict_bodies; with a CCD body Bullet's own serial loop
  // runs (its convex sweeps add predictive manifolds; for the other bodies it repeats the
  // reset, which has no further effect)
  if (ccd_this_step()) return btDiscreteDynamicsWorld::createPredictiveContacts(timeStep);
  releasePredictiveContacts();
}

void PooledDynamicsWorld::integrateTransforms(btScalar timeStep) {
  if (!pooled() || ccd_this_step()) return btDiscreteDynamicsWorld::integrateTransforms(timeStep);
  // the tail (deactivation, motion states, clearing forces) joins the integration pass
  // when nothing runs between them: no actions, no tick callback, and the last substep
  tail_fused_ = single_substep_ && m_actions.size() == 0 && !m_internalTickCallback;
  dt_ = timeStep;
  pool_->run(n_bodies(), &integrate_bodies, this, false);
}

void PooledDynamicsWorld::updateActivationState(btScalar timeStep) {
  if (tail_fused_) return;  // done in integrate_bodies
  if (!pooled()) return btDiscreteDynamicsWorld::updateActivationState(timeStep);
  dt_ = timeStep;
  pool_->run(n_bodies(), &deactivate_bodies, this, false);
}

void PooledDynamicsWorld::synchronizeMotionStates() {
  if (tail_fused_) return;  // done in integrate_bodies
  if (!pooled()) return btDiscreteDynamicsWorld::synchronizeMotionStates();
  pool_->run(n_bodies(), &motion_state_bodies, this, false);
}

void PooledDynamicsWorld::clearForces() {
  if (tail_fused_) {  // done in integrate_bodies
    tail_fused_ = false;
    return;
  }
  if (!pooled()) return btDiscreteDynamicsWorld::clearForces();
  pool_->run(n_bodies(), &clear_force_bodies, this, false);
}

void PooledDynamicsWorld::updateAabbs() {
  // AABBs in parallel; the broadphase (a shared tree) updated serially, in object order
  if (!pooled()) return btDiscreteDynamicsWorld::updateAabbs();
  const int n = m_collisionObjects.size();
  aabbs_.resize(n);
  pool_->run(n, &aabb_objects, this, false);
  btBroadphaseInterface* bp = m_broadphasePairCache;
  // Cache hints for a btDbvtBroadphase (never change a result): setAabb reads and writes the
  // proxy, its tree leaf and its two neighbours in the broadphase's stage list — four
  // scattered lines per object, a cache miss each when the bodies' memory was last touched
  // by another core (the pool's passes). The proxy is requested 8 objects ahead, the rest
  // 4 ahead, once the proxy's pointers are in the cache.
  constexpr int kProxyAhead = 8, kLinksAhead = 4;
  for (int i = 0; i < n; ++i) {
    if (dbvt_) {
      if (i + kProxyAhead < n && aabbs_[i + kProxyAhead].update) {
        __builtin_prefetch(aabbs_[i + kProxyAhead].proxy, 1, 3);
      }
      if (i + kLinksAhead < n && aabbs_[i + kLinksAhead].update && aabbs_[i + kLinksAhead].proxy) {
        const auto* p = static_cast<const btDbvtProxy*>(aabbs_[i + kLinksAhead].proxy);
        __builtin_prefetch(p->leaf, 1, 3);
        __builtin_prefetch(p->links[0], 1, 3);
        __builtin_prefetch(p->links[1], 1, 3);
      }
    }
    const ObjectAabb& a = aabbs_[i];
    if (!a.update) continue;
    if (a.sane) {
      bp->setAabb(a.proxy, a.min, a.max, m_dispatcher1);
    } else {
      m_collisionObjects[i]->setActivationState(DISABLE_SIMULATION);  // Bullet: "overflow in AABB"
    }
  }
}

}  // namespace phui

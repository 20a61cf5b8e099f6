#pragma once
// PooledDynamicsWorld: Bullet's btDiscreteDynamicsWorld with its per-body loops run on the
// World's ThreadPool.
//   (bodies, forces) => one Bullet step, as btDiscreteDynamicsWorld computes it
// Which loops: saving kinematic state, gravity, damping and the predicted transforms,
// hit fractions (createPredictiveContacts without CCD: Bullet also integrates each body a
// third time there, for a predicted transform that only its CCD sweep reads; the pass
// skips that), AABBs (computed in parallel, handed to the broadphase in object order),
// integration of the transforms, deactivation, motion states and clearing the forces.
// Each touches one body and nothing shared, so the result is bit-identical to Bullet's
// serial loops for any number of threads; with one thread, or fewer bodies than the pool's
// threshold, the same passes run on the calling thread (ThreadPool::run). Loops that
// follow each other with nothing in between run as one pass per body, in Bullet's order
// (gravity + prediction + hit fraction; integration + deactivation + motion state +
// clearing in a single-substep stepSimulation without actions or tick callbacks): one
// dispatch and one trip through the bodies' memory instead of several.
// The transforms are predicted and integrated with Bullet's integrateTransform compiled
// inline (bullet_body_math.hpp) instead of its library call, and the AABB of a shape that is
// exactly a btCompoundShape (the vehicles') with btCompoundShape::getAabb compiled inline
// instead of the virtual call; same bits.
// The island manager's per-object passes run on the pool as well (pooled_island_manager.hpp).
// Serial as in Bullet: the broadphase update, the narrowphase, the union-find over the
// pairs, building and processing the islands, and the constraint solver.
// Why: Debian's Bullet is built without BT_THREADSAFE, so btDiscreteDynamicsWorldMt and
// its task scheduler are not available. The passes do not share items between workers
// (ThreadPool::run's share = false): each worker gets the same range of items in every
// dispatch, the same as for the World's per-vehicle work (body i of the non-static bodies
// is vehicle i when the vehicles were added first), so a vehicle's body stays in the cache
// of the core that computes the vehicle's sensors and stack; with Bullet's serial loops every body moved between the two
// cores twice per step.
// Requires: no body uses CCD (ccd motion threshold 0, the World's bodies) — the parallel
// integration would otherwise run convex sweeps and add predictive manifolds concurrently;
// with a CCD body or predictive manifolds the loops run serially (Bullet's own code).
// Thread-safety: as btDiscreteDynamicsWorld (one thread steps it); the pool must not be in
// use by anyone else during stepSimulation.
#include <btBulletDynamicsCommon.h>

#include <array>
#include <cstdint>

#include "engine/thread_pool.hpp"

namespace phui {

class PooledDynamicsWorld : public btDiscreteDynamicsWorld {
 public:
  PooledDynamicsWorld(btDispatcher* dispatcher, btBroadphaseInterface* broadphase, btConstraintSolver* solver,
                      btCollisionConfiguration* config, ThreadPool* pool);

  int stepSimulation(btScalar timeStep, int maxSubSteps = 1, btScalar fixedTimeStep = btScalar(1.) / btScalar(60.)) override;

  // The caller promises that no body it adds uses btRigidBody's optional "additional
  // damping" (btRigidBodyConstructionInfo::m_additionalDamping, which a body cannot report).
  // Then applyDamping's factors (1 − d)^dt are computed once per worker and distinct (d, dt)
  // instead of with two pow calls per body and step; the result is the same to the bit.
  void set_plain_damping(bool plain) { plain_damping_ = plain; }

 protected:
  void saveKinematicState(btScalar timeStep) override;
  void applyGravity() override;
  void predictUnconstraintMotion(btScalar timeStep) override;
  void createPredictiveContacts(btScalar timeStep) override;
  void integrateTransforms(btScalar timeStep) override;
  void updateActivationState(btScalar timeStep) override;
  void synchronizeMotionStates() override;
  void clearForces() override;
  void updateAabbs() override;

 private:
  // (ctx = this, bodies [begin, end)) => the stage on them; the pool's task signature
  static void predict_bodies(void* self, int begin, int end, int worker);
  static void integrate_bodies(void* self, int begin, int end, int worker);
  static void deactivate_bodies(void* self, int begin, int end, int worker);
  static void gravity_bodies(void* self, int begin, int end, int worker);
  static void clear_force_bodies(void* self, int begin, int end, int worker);
  static void motion_state_bodies(void* self, int begin, int end, int worker);
  static void kinematic_objects(void* self, int begin, int end, int worker);
  static void aabb_objects(void* self, int begin, int end, int worker);

  // (body i of m_nonStaticRigidBodies) => integrateTransformsInternal of that body alone
  void integrate_body(int i);

  bool pooled() const;         // the passes below replace Bullet's loops (any pool size)
  bool ccd_this_step() const;  // a body with CCD seen by predict_bodies, or predictive manifolds
  int n_bodies() const { return m_nonStaticRigidBodies.size(); }

  struct ObjectAabb {
    btVector3 min, max;
    bool update = false;  // active (or all AABBs forced): hand it to the broadphase
    bool sane = true;     // static, or extent² < 1e12 (Bullet's check)
    btBroadphaseProxy* proxy = nullptr;
  };

  // (1 − d)^dt, kept for the last (1 − d, dt) it was computed for
  struct DampingFactor {
    btScalar base = -1, dt = -1, factor = 1;
    btScalar of(btScalar b, btScalar t);
  };
  // One per worker. Not aligned to a cache line on purpose: Bullet's class-specific new
  // allocates its worlds 16-byte aligned, and an entry is written only when (d, dt) changes
  // (the first step), so neighbouring workers do not contend for its line.
  struct WorkerDamping {
    DampingFactor linear, angular;
  };
  // (body, its worker's factors) => btRigidBody::applyDamping (3.24) without additional damping
  void damp(btRigidBody& body, WorkerDamping& factors) const;

  ThreadPool* pool_;
  btDbvtBroadphase* dbvt_;  // the broadphase when it is Bullet's dynamic AABB tree (cache hints)
  btScalar dt_ = 0;  // the timestep of the stage being run
  btAlignedObjectArray<ObjectAabb> aabbs_;  // per collision object, kept between steps
  std::array<uint8_t, ThreadPool::kMaxThreads> ccd_seen_{};  // per worker, this step
  std::array<WorkerDamping, ThreadPool::kMaxThreads> damping_{};
  bool plain_damping_ = false;  // set_plain_damping
  // pass fusion (one pass over the bodies instead of several where nothing runs between):
  bool single_substep_ = false;   // inside stepSimulation(dt, 0): at most one internal step
  bool gravity_pending_ = false;  // applyGravity deferred to predict_bodies
  bool tail_fused_ = false;       // deactivation, motion states, clearing done in integrate_bodies
};

}  // namespace phui

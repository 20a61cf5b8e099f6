// Bullet's step with its per-body loops on the pool (engine/pooled_dynamics_world.hpp,
// engine/pooled_constraint_solver.hpp) is Bullet's step, bit for bit.
//  - A pile of boxes and spheres dropped on the ground (contacts, friction, stacking), a
//    kinematic paddle sweeping through it, bodies with damping and the implicit gyroscopic
//    term, deactivation enabled so that resting bodies fall asleep, and compound bodies (two
//    offset boxes, one turned; the pooled AABB pass computes btCompoundShape's AABB inline)
//    dropped onto the pile, plus a static compound without children: stepped by Bullet's own
//    btDiscreteDynamicsWorld and btSequentialImpulseConstraintSolver, and by the pooled pair
//    with 1 (its passes on the calling thread), 2 and 3 threads. Every transform, velocity,
//    activation state, island tag and broadphase AABB is equal to the last bit after every step.
//  - The same with a CCD body (the pooled integration then runs Bullet's serial code), and
//    with Bullet's fixed-step loop of several substeps per call.
//  - The scene must really contain contacts (compound bodies' among them) and a body that
//    fell asleep, or those paths would not be compared.
#include <gtest/gtest.h>

#include <cstring>
#include <memory>
#include <vector>

#include <btBulletDynamicsCommon.h>

#include "engine/pooled_constraint_solver.hpp"
#include "engine/pooled_dynamics_world.hpp"
#include "engine/thread_pool.hpp"

namespace phui {
namespace {

struct Scene {
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  std::unique_ptr<ThreadPool> pool;
  std::unique_ptr<btSequentialImpulseConstraintSolver> solver;
  std::unique_ptr<btDiscreteDynamicsWorld> world;
  btBoxShape ground_shape{btVector3(20, 20, 0.5)};
  btBoxShape box_shape{btVector3(0.2, 0.15, 0.1)};
  btSphereShape sphere_shape{0.12};
  btBoxShape paddle_shape{btVector3(0.05, 1.0, 0.3)};
  btBoxShape bar_shape{btVector3(0.12, 0.05, 0.04)};
  btBoxShape cube_shape{btVector3(0.06, 0.06, 0.06)};
  btCompoundShape dumbbell_shape;  // children added in the constructor
  btCompoundShape empty_shape;     // no children: btCompoundShape::getAabb's special case
  std::vector<std::unique_ptr<btRigidBody>> bodies;
  btRigidBody* paddle = nullptr;
  int steps = 0;

  // threads == 0: Bullet's own world and solver; else the pooled ones on that many threads,
  // with the damping factors memoised when plain_damping (no body here has additional damping)
  Scene(int threads, bool ccd, bool plain_damping = false) {
    if (threads == 0) {
      solver = std::make_unique<btSequentialImpulseConstraintSolver>();
      world = std::make_unique<btDiscreteDynamicsWorld>(&dispatcher, &broadphase, solver.get(), &config);
    } else {
      pool = std::make_unique<ThreadPool>(threads);
      solver = std::make_unique<PooledConstraintSolver>(pool.get());
      auto pooled = std::make_unique<PooledDynamicsWorld>(&dispatcher, &broadphase, solver.get(), &config, pool.get());
      pooled->set_plain_damping(plain_damping);
      world = std::move(pooled);
    }
    world->setGravity(btVector3(0, 0, -9.81));
    world->getDispatchInfo().m_deterministicOverlappingPairs = true;
    {
      btTransform T;
      T.setIdentity();
      T.setOrigin(btVector3(-0.1, 0.02, 0));
      dumbbell_shape.addChildShape(T, &bar_shape);
      T.setRotation(btQuaternion(btVector3(0.3, 0.2, 1).normalized(), 0.7));
      T.setOrigin(btVector3(0.13, -0.03, 0.05));
      dumbbell_shape.addChildShape(T, &cube_shape);
      dumbbell_shape.setMargin(0.003);  // added to the local AABB's half extents
      empty_shape.setMargin(0.01);
    }
    add(0.0, &ground_shape, btVector3(0, 0, -0.5));
    for (int i = 0; i < 40; ++i) {  // a loose pile: 5 x 4 columns, two layers
      const btVector3 p(0.45 * (i % 5) - 0.9, 0.4 * ((i / 5) % 4) - 0.6, 0.3 + 0.35 * (i / 20) + 0.01 * i);
      btRigidBody* b = add(i % 3 == 0 ? 0.3 : 0.5, i % 3 == 0 ? static_cast<btCollisionShape*>(&sphere_shape)
                                                               : static_cast<btCollisionShape*>(&box_shape),
                           p);
      b->setAngularVelocity(btVector3(0.3 * (i % 4), -0.2 * (i % 3), 0.5));
      if (i % 4 == 1) b->setDamping(0.2, 0.3);
      if (i % 5 == 2) b->setFlags(b->getFlags() | BT_ENABLE_GYROSCOPIC_FORCE_IMPLICIT_WORLD);
      if (ccd && i % 7 == 3) {
        b->setCcdMotionThreshold(1e-7);
        b->setCcdSweptSphereRadius(0.05);
      }
    }
    for (int i = 0; i < 8; ++i) {  // compound bodies dropped onto the pile, turned
      btRigidBody* b = add(0.4, &dumbbell_shape, btVector3(0.5 * (i % 4) - 0.75, 0.5 * (i / 4) - 0.25, 1.2 + 0.05 * i));
      btTransform T = b->getWorldTransform();
      T.setRotation(btQuaternion(btVector3(0.1 * i, 1, 0.5).normalized(), 0.4 * i));
      b->setWorldTransform(T);
      b->setAngularVelocity(btVector3(0.4, -0.3 * (i % 3), 0.2 * i));
      if (i % 3 == 1) b->setDamping(0.1, 0.2);
    }
    add(0.0, &empty_shape, btVector3(4.0, 4.0, 1.0));  // static, away from the pile
    paddle = add(0.0, &paddle_shape, btVector3(-3.0, 0, 0.3));
    paddle->setCollisionFlags(paddle->getCollisionFlags() | btCollisionObject::CF_KINEMATIC_OBJECT);
    paddle->setActivationState(DISABLE_DEACTIVATION);
  }
  ~Scene() {
    for (auto& b : bodies) world->removeRigidBody(b.get());
  }

  btRigidBody* add(double mass, btCollisionShape* shape, const btVector3& p) {
    btVector3 inertia(0, 0, 0);
    if (mass > 0) shape->calculateLocalInertia(mass, inertia);
    btRigidBody::btRigidBodyConstructionInfo ci(mass, nullptr, shape, inertia);
    ci.m_startWorldTransform.setIdentity();
    ci.m_startWorldTransform.setOrigin(p);
    ci.m_friction = 0.6;
    bodies.push_back(std::make_unique<btRigidBody>(ci));
    world->addRigidBody(bodies.back().get());
    return bodies.back().get();
  }

  // substeps > 0: stepSimulation(substeps ms, substeps, 1 ms), Bullet's fixed-step loop
  // (forces kept over the substeps, cleared once); else one variable step of 1 ms
  void step(int substeps = 0) {
    // the paddle sweeps through the pile from t = 0.3 s to 0.7 s, then stops
    const double t = 0.001 * steps;
    btTransform T = paddle->getWorldTransform();
    const double x = t < 0.3 ? -3.0 : t < 0.7 ? -3.0 + 10.0 * (t - 0.3) : 1.0;
    T.setOrigin(btVector3(x, 0, 0.3));
    paddle->setWorldTransform(T);  // a kinematic body: Bullet derives its velocity
    if (substeps > 0) {
      world->stepSimulation(0.001 * substeps, substeps, 0.001);
      steps += substeps;
    } else {
      world->stepSimulation(0.001, 0);
      ++steps;
    }
  }
};

// every body's transform, velocities, activation state, island tag and broadphase AABB
// (the AABB pass's result: updateSingleAabb's bounds, grown by the contact threshold and
// over the predicted transform), as raw bytes
std::vector<unsigned char> state_of(const Scene& s) {
  std::vector<unsigned char> out;
  auto put = [&](const void* p, size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    out.insert(out.end(), c, c + n);
  };
  for (const auto& b : s.bodies) {
    const btTransform& T = b->getWorldTransform();
    put(&T.getOrigin(), sizeof(btVector3));
    for (int r = 0; r < 3; ++r) put(&T.getBasis()[r], sizeof(btVector3));
    put(&b->getLinearVelocity(), sizeof(btVector3));
    put(&b->getAngularVelocity(), sizeof(btVector3));
    const int a = b->getActivationState();
    put(&a, sizeof a);
    const int island = b->getIslandTag();  // pooled_island_manager.hpp
    put(&island, sizeof island);
    const btBroadphaseProxy* proxy = b->getBroadphaseHandle();
    put(&proxy->m_aabbMin, sizeof(btVector3));
    put(&proxy->m_aabbMax, sizeof(btVector3));
  }
  return out;
}

void expect_same_as_bullet(bool ccd) {
  // 1 thread (the pooled passes on the calling thread) and 2 threads over the whole run
  // (3 s: the pile settles and sleeps), both with memoised damping factors (a quarter of
  // the bodies are damped); 3 threads (more workers than this machine's cores: uneven
  // partitions, slow) with Bullet's applyDamping, over the landing and the start of the sweep
  Scene ref(0, ccd);
  Scene one(1, ccd, true), two(2, ccd, true), three(3, ccd);
  int max_manifolds = 0, sleeping = 0, compound_contacts = 0;
  for (int k = 0; k < 3000; ++k) {
    ref.step();
    const std::vector<unsigned char> want = state_of(ref);
    one.step();
    ASSERT_EQ(state_of(one), want) << "1 thread, step " << k;
    two.step();
    ASSERT_EQ(state_of(two), want) << "2 threads, step " << k;
    if (k < 400) {
      three.step();
      ASSERT_EQ(state_of(three), want) << "3 threads, step " << k;
    }
    max_manifolds = std::max(max_manifolds, ref.dispatcher.getNumManifolds());
    for (int m = 0; m < ref.dispatcher.getNumManifolds(); ++m) {
      const btPersistentManifold* pm = ref.dispatcher.getManifoldByIndexInternal(m);
      if (pm->getNumContacts() > 0 && (pm->getBody0()->getCollisionShape() == &ref.dumbbell_shape ||
                                       pm->getBody1()->getCollisionShape() == &ref.dumbbell_shape)) {
        ++compound_contacts;
      }
    }
  }
  for (const auto& b : ref.bodies) sleeping += b->getActivationState() == ISLAND_SLEEPING ? 1 : 0;
  EXPECT_GT(max_manifolds, 20);  // the pile touched the ground and itself
  EXPECT_GT(sleeping, 0);        // and came to rest (deactivation compared too)
  EXPECT_GT(compound_contacts, 0);  // the compound bodies landed on it
}

TEST(PooledBullet, StepIsBulletsStepBitForBit) { expect_same_as_bullet(false); }

TEST(PooledBullet, StepIsBulletsStepBitForBitWithACcdBody) { expect_same_as_bullet(true); }

TEST(PooledBullet, FixedStepWithSubstepsIsBulletsBitForBit) {
  // 4 internal steps per call: gravity is applied once for all four and the forces are
  // cleared after the last, so the per-body passes must not be merged across substeps
  Scene ref(0, false), one(1, false), two(2, false);
  for (int k = 0; k < 400; ++k) {
    ref.step(4);
    one.step(4);
    two.step(4);
    ASSERT_EQ(state_of(one), state_of(ref)) << "1 thread, call " << k;
    ASSERT_EQ(state_of(two), state_of(ref)) << "2 threads, call " << k;
  }
  EXPECT_GT(ref.dispatcher.getNumManifolds(), 20);
}

}  // namespace
}  // namespace phui

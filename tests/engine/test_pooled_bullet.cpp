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
//  - Free bodies (the pooled solver writes their velocities without solver bodies) in the
//    same island batches as the pile: dynamic bodies far from everything, with a force and a
//    torque applied every step and spinning (the gyroscopic terms: Bullet's default implicit
//    body-frame one, the explicit and implicit world-frame ones), a compound among them, and
//    a body without rotational inertia whose velocities have −0.0 components every step
//    (with zero force on that axis; with a torque whose impulse is −0.0: Bullet's zero delta
//    velocity turns −0.0 + −0.0 into +0.0). Bodies held by constraints only (a
//    point-to-point pair, a hinge to the world) are not free. A second world has nothing
//    but free bodies (no manifold, no constraint: the pooled solver does not call Bullet's),
//    also with the split impulse off.
//  - Also compared: the bodies' update revisions (every setter Bullet calls counts) and
//    companion ids, and the solver's analytics of its last batch.
//  - The scene must really contain contacts (compound bodies' among them) and a body that
//    fell asleep, and the free bodies must stay free and awake, or those paths would not be
//    compared.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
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
  std::vector<std::unique_ptr<btTypedConstraint>> constraints;
  std::vector<btRigidBody*> free_bodies;  // touch nothing: the pooled solver's free path
  btRigidBody* still = nullptr;           // free, no rotational inertia, −0.0 velocities
  btRigidBody* paddle = nullptr;
  bool plain_damping = false;  // the pooled world's memoised damping (set_plain_damping)
  int steps = 0;

  enum class Kind { kPile, kFreeOnly };

  // threads == 0: Bullet's own world and solver; else the pooled ones on that many threads,
  // with the damping factors memoised when plain_damping (no body here has additional damping).
  // kPile: the pile, the paddle, free and constrained bodies; kFreeOnly: free bodies only.
  Scene(int threads, bool ccd, bool plain = false, Kind kind = Kind::kPile, bool split_impulse = true)
      : plain_damping(plain) {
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
    world->getSolverInfo().m_splitImpulse = split_impulse;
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
    if (kind == Kind::kFreeOnly) {
      add_free_bodies(0);
      add_free_bodies(1);
      return;
    }
    add(0.0, &ground_shape, btVector3(0, 0, -0.5));
    add_free_bodies(0);  // before and after the pile: in the same island batches as its bodies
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
    add_free_bodies(1);
    add_constrained_bodies();
  }
  ~Scene() {
    for (auto& c : constraints) world->removeConstraint(c.get());
    for (auto& b : bodies) world->removeRigidBody(b.get());
  }

  // bodies that touch nothing, 3 m above the ground and away from the pile, the paddle and
  // each other; forces (applied every step, push_free) hold them up
  void add_free_bodies(int row) {
    const double y = row == 0 ? -6.0 : 6.0;
    for (int j = 0; j < 4; ++j) {
      btRigidBody* b = add(0.5, j == 3 ? static_cast<btCollisionShape*>(&dumbbell_shape)
                                       : static_cast<btCollisionShape*>(&box_shape),
                           btVector3(6.0 + 2.5 * j, y, 3.0));
      b->setAngularVelocity(btVector3(2.0 - 0.5 * j, -1.5 + row, 0.7 + 0.4 * j));  // above the sleeping threshold
      if (j == 1) b->setFlags(BT_ENABLE_GYROSCOPIC_FORCE_EXPLICIT | BT_ENABLE_GYROSCOPIC_FORCE_IMPLICIT_WORLD);
      if (j == 2) b->setDamping(0.1, 0.05);
      free_bodies.push_back(b);
    }
    if (row == 0) {
      // no rotational inertia (its inverse inertia is zero) and no gyroscopic term: the
      // torque impulse of a negative torque is (−0.0, −0.0, −0.0), and so is ω (set again
      // every step, push_free)
      btRigidBody::btRigidBodyConstructionInfo ci(0.5, nullptr, &box_shape, btVector3(0, 0, 0));
      ci.m_startWorldTransform.setIdentity();
      ci.m_startWorldTransform.setOrigin(btVector3(16.0, -6.0, 3.0));
      bodies.push_back(std::make_unique<btRigidBody>(ci));
      still = bodies.back().get();
      world->addRigidBody(still);
      still->setFlags(0);
      still->setActivationState(DISABLE_DEACTIVATION);
      free_bodies.push_back(still);
    }
  }

  // bodies held by constraints and touching nothing: not free
  void add_constrained_bodies() {
    btRigidBody* a = add(0.5, &box_shape, btVector3(6.0, 0.0, 3.0));
    btRigidBody* b = add(0.5, &box_shape, btVector3(6.6, 0.0, 3.0));
    btRigidBody* c = add(0.5, &box_shape, btVector3(10.0, 0.0, 3.0));
    for (btRigidBody* r : {a, b, c}) r->setActivationState(DISABLE_DEACTIVATION);
    a->setAngularVelocity(btVector3(0.5, 1.0, -0.3));
    constraints.push_back(std::make_unique<btPoint2PointConstraint>(*a, *b, btVector3(0.3, 0, 0), btVector3(-0.3, 0, 0)));
    constraints.push_back(std::make_unique<btHingeConstraint>(*c, btVector3(0, 0, 0.5), btVector3(1, 0, 0)));  // to the world
    for (auto& k : constraints) world->addConstraint(k.get());
    c->setAngularVelocity(btVector3(2.0, 0, 0));
  }

  // forces and torques on the free bodies (cleared by every step), −0.0 velocities on `still`
  void push_free() {
    const double t = 0.001 * steps;
    for (size_t j = 0; j < free_bodies.size(); ++j) {
      btRigidBody* b = free_bodies[j];
      const double k = 0.3 * static_cast<double>(j);
      if (b == still) {
        b->setLinearVelocity(btVector3(-0.0, 0.2, 0.0));
        b->setAngularVelocity(btVector3(-0.0, -0.0, -0.0));
        b->applyCentralForce(btVector3(0.0, 0.1, 0.5 * 9.81));  // none along x
        b->applyTorque(btVector3(-0.2, -0.3, -0.1));
        continue;
      }
      b->applyCentralForce(btVector3(0.2 * std::sin(3 * t + k), 0.1 * std::cos(2 * t + k), 0.5 * 9.81 + 0.3 * std::sin(t)));
      b->applyTorque(btVector3(0.01 * std::cos(t + k), -0.02, 0.015 * std::sin(5 * t)));
    }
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
    if (paddle) {
      btTransform T = paddle->getWorldTransform();
      const double x = t < 0.3 ? -3.0 : t < 0.7 ? -3.0 + 10.0 * (t - 0.3) : 1.0;
      T.setOrigin(btVector3(x, 0, 0.3));
      paddle->setWorldTransform(T);  // a kinematic body: Bullet derives its velocity
    }
    push_free();
    if (substeps > 0) {
      world->stepSimulation(0.001 * substeps, substeps, 0.001);
      steps += substeps;
    } else {
      world->stepSimulation(0.001, 0);
      ++steps;
    }
  }
};

// every body's transform, velocities, activation state, island tag, update revision
// (revisions: else 0), companion id and broadphase AABB (the AABB pass's result:
// updateSingleAabb's bounds, grown by the contact threshold and over the predicted
// transform), as raw bytes, then the solver's analytics
std::vector<unsigned char> state_of(const Scene& s, bool revisions) {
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
    const int revision = revisions ? b->getUpdateRevisionInternal() : 0;
    put(&revision, sizeof revision);
    const int companion = b->getCompanionId();
    put(&companion, sizeof companion);
    const btBroadphaseProxy* proxy = b->getBroadphaseHandle();
    put(&proxy->m_aabbMin, sizeof(btVector3));
    put(&proxy->m_aabbMax, sizeof(btVector3));
  }
  const btSolverAnalyticsData& a = s.solver->m_analyticsData;  // of the last batch
  for (int v : {a.m_islandId, a.m_numBodies, a.m_numContactManifolds, a.m_numSolverCalls, a.m_numIterationsUsed}) {
    put(&v, sizeof v);
  }
  put(&a.m_remainingLeastSquaresResidual, sizeof a.m_remainingLeastSquaresResidual);
  return out;
}

// where two state_of results first differ: "body i, field" (or the analytics), for the message
std::string first_difference(const std::vector<unsigned char>& a, const std::vector<unsigned char>& b) {
  static constexpr struct {
    const char* name;
    size_t size;
  } kFields[] = {{"origin", sizeof(btVector3)},      {"basis", 3 * sizeof(btVector3)},
                 {"linear velocity", sizeof(btVector3)}, {"angular velocity", sizeof(btVector3)},
                 {"activation state", sizeof(int)},  {"island tag", sizeof(int)},
                 {"update revision", sizeof(int)},   {"companion id", sizeof(int)},
                 {"AABB min", sizeof(btVector3)},    {"AABB max", sizeof(btVector3)}};
  size_t per_body = 0;
  for (const auto& f : kFields) per_body += f.size;
  const size_t n = std::min(a.size(), b.size());
  size_t i = 0;
  while (i < n && a[i] == b[i]) ++i;
  if (i == n && a.size() == b.size()) return "none";
  const size_t bodies = (n / per_body);
  if (i >= bodies * per_body) return "the solver's analytics";
  size_t at = i % per_body;
  for (const auto& f : kFields) {
    if (at < f.size) return "body " + std::to_string(i / per_body) + ", " + f.name;
    at -= f.size;
  }
  return "?";
}

// x's state equal to ref's, to the bit. Without the update revisions when x memoises the
// damping factors: its damping writes the velocities through btRigidBody's setters, which
// count two revisions that Bullet's applyDamping (direct member writes) does not.
::testing::AssertionResult same_state(const Scene& ref, const Scene& x) {
  const bool revisions = !x.plain_damping;
  const std::vector<unsigned char> want = state_of(ref, revisions), got = state_of(x, revisions);
  if (got == want) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "differs first at " << first_difference(got, want);
}

// whether a manifold with contacts involves one of the scene's free bodies
bool free_body_touched(const Scene& s) {
  for (int m = 0; m < s.dispatcher.getNumManifolds(); ++m) {
    const btPersistentManifold* pm = s.dispatcher.getManifoldByIndexInternal(m);
    if (pm->getNumContacts() == 0) continue;
    for (const btRigidBody* b : s.free_bodies) {
      if (pm->getBody0() == b || pm->getBody1() == b) return true;
    }
  }
  return false;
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
    one.step();
    ASSERT_TRUE(same_state(ref, one)) << "1 thread, step " << k;
    two.step();
    ASSERT_TRUE(same_state(ref, two)) << "2 threads, step " << k;
    if (k < 400) {
      three.step();
      ASSERT_TRUE(same_state(ref, three)) << "3 threads, step " << k;
    }
    ASSERT_FALSE(free_body_touched(ref)) << "step " << k;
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
  for (const btRigidBody* b : ref.free_bodies) EXPECT_TRUE(b->isActive());  // in the batches to the end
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
    ASSERT_TRUE(same_state(ref, one)) << "1 thread, call " << k;
    ASSERT_TRUE(same_state(ref, two)) << "2 threads, call " << k;
  }
  EXPECT_GT(ref.dispatcher.getNumManifolds(), 20);
}

TEST(PooledBullet, WorldOfFreeBodiesIsBulletsBitForBit) {
  // nothing touches anything and nothing is constrained: no batch has a solver body in the
  // pooled solver (Bullet's solveGroup not called); with and without the split impulse
  for (const bool split : {true, false}) {
    Scene ref(0, false, false, Scene::Kind::kFreeOnly, split);
    Scene one(1, false, true, Scene::Kind::kFreeOnly, split), two(2, false, false, Scene::Kind::kFreeOnly, split);
    for (int k = 0; k < 1500; ++k) {
      ref.step();
      one.step();
      two.step();
      ASSERT_TRUE(same_state(ref, one)) << "1 thread, split impulse " << split << ", step " << k;
      ASSERT_TRUE(same_state(ref, two)) << "2 threads, split impulse " << split << ", step " << k;
    }
    EXPECT_EQ(ref.dispatcher.getNumManifolds(), 0);
    EXPECT_GT(ref.solver->m_analyticsData.m_numSolverCalls, 0);
    for (const btRigidBody* b : ref.free_bodies) EXPECT_TRUE(b->isActive());
  }
}

TEST(PooledBullet, NoSplitImpulseIsBulletsBitForBit) {
  // Bullet's writebackVelocity (no transform written back) for the free and the other bodies
  Scene ref(0, false, false, Scene::Kind::kPile, false), one(1, false, true, Scene::Kind::kPile, false),
      two(2, false, false, Scene::Kind::kPile, false);
  for (int k = 0; k < 600; ++k) {
    ref.step();
    one.step();
    two.step();
    ASSERT_TRUE(same_state(ref, one)) << "1 thread, step " << k;
    ASSERT_TRUE(same_state(ref, two)) << "2 threads, step " << k;
  }
  EXPECT_GT(ref.dispatcher.getNumManifolds(), 20);
}

}  // namespace
}  // namespace phui

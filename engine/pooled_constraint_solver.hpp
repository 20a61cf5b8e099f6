#pragma once
// PooledConstraintSolver: Bullet's btSequentialImpulseConstraintSolver with its per-body
// loops (solver bodies from the rigid bodies, and the velocities written back) run on the
// World's ThreadPool. The contact and joint rows are built and solved serially, as Bullet
// does.
//   (bodies, manifolds, constraints of an island batch) => velocities, as Bullet computes them
// Each solver body is made from and written back to one rigid body, so the result is
// bit-identical to the serial solver for any number of threads: body i of the bodies given
// to Bullet's solveGroup (the batch's non-free ones, see below) gets solver body i, as
// getOrInitSolverBody numbers them. A batch with a body that would map to the shared fixed
// solver body (neither dynamic nor kinematic) is converted serially.
// The conversion pass runs on one thread too (the pool calls it inline): its gyroscopic
// term is Bullet's computed inline (bullet_body_math.hpp) instead of a library call.
// Free bodies: a body of the batch that no manifold and no constraint of the batch
// references, a btRigidBody with nonzero inverse mass and not kinematic, does not get a
// solver body at all (a btSolverBody is ~490 bytes written and read back per body and step:
// at 1000 vehicles most of the step's memory traffic). solveGroup marks the objects the
// manifolds and constraints reference, then one pass on the pool writes each free body's
// velocities directly — the doubles Bullet's initSolverBody, convertBodies' gyroscopic
// terms and writeBackBodies produce for a solver body that no row touches: v + 0 (its zero
// delta velocity: −0.0 becomes +0.0) + F/m·dt, ω + 0 + T·I⁻¹·dt + the gyroscopic impulse,
// the body's own transform set again (split impulse: no push, no turn; it counts an update
// revision, as setLinearVelocity and setAngularVelocity do), companion id −1 — and collects
// the others (referenced, or not such a body), in batch order, for Bullet's solveGroup
// with all the batch's manifolds and constraints. Their solver bodies are numbered
// differently from Bullet's (the free ones are left out), which changes no result: rows are
// built and solved in manifold and constraint order and address their bodies only by index.
// A batch with nothing left (no such body, manifold or constraint) does not call Bullet's
// solveGroup; the solver's state after it (fixed body id, solver functions for the solver
// mode, iteration override, residual, analytics) is set as that call would have left it,
// and the analytics' body count and island id are Bullet's for the whole batch in any case.
// Why: see pooled_dynamics_world.hpp — in a world of free-flying vehicles the solver's
// per-body passes are most of what the solver does, and they keep each vehicle's body on
// the core that owns the vehicle.
// Thread-safety: as btSequentialImpulseConstraintSolver; the pool must be idle otherwise.
#include <array>
#include <cstdint>
#include <vector>

#include <btBulletDynamicsCommon.h>

#include "engine/thread_pool.hpp"

namespace phui {

class PooledConstraintSolver : public btSequentialImpulseConstraintSolver {
 public:
  explicit PooledConstraintSolver(ThreadPool* pool) : pool_(pool) {}

  // Room for a world of n collision objects, so that solveGroup allocates nothing while the
  // world does not grow (the World calls it when it adds an object).
  void reserve(int n_objects);

  // (batch) => the free bodies' velocities written on the pool; the rest by Bullet's solveGroup
  btScalar solveGroup(btCollisionObject** bodies, int numBodies, btPersistentManifold** manifolds, int numManifolds,
                      btTypedConstraint** constraints, int numConstraints, const btContactSolverInfo& info,
                      btIDebugDraw* debugDrawer, btDispatcher* dispatcher) override;

 protected:
  void convertBodies(btCollisionObject** bodies, int numBodies, const btContactSolverInfo& info) override;
  btScalar solveGroupCacheFriendlyFinish(btCollisionObject** bodies, int numBodies,
                                         const btContactSolverInfo& info) override;

 private:
  // (ctx = this, bodies [begin, end)) => the pass on them; the pool's task signature
  static void convert_bodies(void* self, int begin, int end, int worker);
  static void write_back_bodies(void* self, int begin, int end, int worker);
  static void free_bodies(void* self, int begin, int end, int worker);

  // obj referenced by a manifold or constraint of the batch being solved
  void mark_referenced(const btCollisionObject& obj);
  // the solver's state after Bullet's solveGroup of a batch without manifolds, constraints
  // and bodies other than free ones (its setup, iterations and finish with nothing to do)
  void solved_nothing(int numBodies, const btContactSolverInfo& info);

  bool parallel(int n) const { return pool_ && pool_->parallel_for(n); }  // n bodies on the workers

  ThreadPool* pool_;
  btCollisionObject** bodies_ = nullptr;         // of the batch being converted
  const btContactSolverInfo* info_ = nullptr;    // of the batch being converted or written
  std::array<uint8_t, ThreadPool::kMaxThreads> serial_needed_{};  // per worker
  // free bodies (solveGroup): per world array index, epoch_ when the batch references it
  std::vector<uint32_t> referenced_;
  uint32_t epoch_ = 0;
  // the non-free bodies, per chunk of the free pass: chunk [b, e) puts its n in order at
  // constrained_[b, b + n) and sets chunk_count_[b] = n, chunk_end_[b] = e; then compacted
  std::vector<btCollisionObject*> constrained_;
  std::vector<int> chunk_count_, chunk_end_;
};

}  // namespace phui

#pragma once
// PooledConstraintSolver: Bullet's btSequentialImpulseConstraintSolver with its per-body
// loops (solver bodies from the rigid bodies, and the velocities written back) run on the
// World's ThreadPool. The contact and joint rows are built and solved serially, as Bullet
// does.
//   (bodies, manifolds, constraints of an island batch) => velocities, as Bullet computes them
// Each solver body is made from and written back to one rigid body, so the result is
// bit-identical to the serial solver for any number of threads: body i of the batch gets
// solver body i, as getOrInitSolverBody numbers them. A batch with a body that would map to
// the shared fixed solver body (neither dynamic nor kinematic) is converted serially.
// The conversion pass runs on one thread too (the pool calls it inline): its gyroscopic
// term is Bullet's computed inline (bullet_body_math.hpp) instead of a library call.
// Why: see pooled_dynamics_world.hpp — in a world of free-flying vehicles the solver's
// per-body passes are most of what the solver does, and they keep each vehicle's body on
// the core that owns the vehicle.
// Thread-safety: as btSequentialImpulseConstraintSolver; the pool must be idle otherwise.
#include <array>
#include <cstdint>

#include <btBulletDynamicsCommon.h>

#include "engine/thread_pool.hpp"

namespace phui {

class PooledConstraintSolver : public btSequentialImpulseConstraintSolver {
 public:
  explicit PooledConstraintSolver(ThreadPool* pool) : pool_(pool) {}

 protected:
  void convertBodies(btCollisionObject** bodies, int numBodies, const btContactSolverInfo& info) override;
  btScalar solveGroupCacheFriendlyFinish(btCollisionObject** bodies, int numBodies,
                                         const btContactSolverInfo& info) override;

 private:
  // (ctx = this, bodies [begin, end)) => the pass on them; the pool's task signature
  static void convert_bodies(void* self, int begin, int end, int worker);
  static void write_back_bodies(void* self, int begin, int end, int worker);

  bool parallel(int n) const { return pool_ && pool_->parallel_for(n); }  // n bodies on the workers

  ThreadPool* pool_;
  btCollisionObject** bodies_ = nullptr;         // of the batch being converted
  const btContactSolverInfo* info_ = nullptr;    // of the batch being converted or written
  std::array<uint8_t, ThreadPool::kMaxThreads> serial_needed_{};  // per worker
};

}  // namespace phui

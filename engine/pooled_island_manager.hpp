#pragma once
// PooledIslandManager: Bullet's btSimulationIslandManager with its two per-object passes
// (the start and the end of btDiscreteDynamicsWorld::calculateSimulationIslands) run on the
// World's ThreadPool.
//   (collision objects, overlapping pairs) => island tags, companion ids, hit fractions and
//   the union-find, as btSimulationIslandManager computes them (Bullet 3.24, with
//   STATIC_SIMULATION_ISLAND_OPTIMIZATION as its btUnionFind.h defines)
// updateActivationState: each non-static object's tag is its index among the non-static
// objects (a prefix sum of per-object flags), companion id −1, hit fraction 1; then the
// union-find over the overlapping pairs, serially, as Bullet does.
// storeIslandActivationState: each non-static object's tag is its island's root, found by
// a read-only walk up the union-find (Bullet's find() also compresses the paths; the roots
// are the same, and buildIslands' sortIslands sets every element to its root before anything
// reads them), its element's m_sz its object index; static objects −1 / −2.
// Why: these passes write a line of every body. Serially they ran on the calling thread, and
// the other core then had to fetch back the lines of its own vehicles' bodies; on the pool
// every body's line stays with the core that steps the vehicle (same ranges as the pooled
// world's passes).
// Thread-safety: one thread calls it (from stepSimulation); the pool must be free then.
#include <BulletCollision/CollisionDispatch/btSimulationIslandManager.h>
#include <btBulletDynamicsCommon.h>

#include "engine/thread_pool.hpp"

namespace phui {

class PooledIslandManager : public btSimulationIslandManager {
 public:
  explicit PooledIslandManager(ThreadPool* pool) : pool_(pool) {}

  void updateActivationState(btCollisionWorld* world, btDispatcher* dispatcher) override;
  void storeIslandActivationState(btCollisionWorld* world) override;

 private:
  // (ctx = this, objects [begin, end)) => the pass on them; the pool's task signature
  static void flag_objects(void* self, int begin, int end, int worker);
  static void tag_objects(void* self, int begin, int end, int worker);
  static void store_objects(void* self, int begin, int end, int worker);

  ThreadPool* pool_;
  btCollisionObject* const* objects_ = nullptr;  // the world's objects during a pass
  btAlignedObjectArray<int> index_;  // per object: index among the non-static ones, or −1
};

}  // namespace phui

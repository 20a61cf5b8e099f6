#include "engine/pooled_island_manager.hpp"

namespace phui {

void PooledIslandManager::flag_objects(void* self, int begin, int end, int /*worker*/) {
  // (objects) => 1 for a non-static one, else 0; companion id −1, hit fraction 1
  auto& m = *static_cast<PooledIslandManager*>(self);
  for (int i = begin; i < end; ++i) {
    btCollisionObject* obj = m.objects_[i];
    m.index_[i] = obj->isStaticOrKinematicObject() ? 0 : 1;
    obj->setCompanionId(-1);
    obj->setHitFraction(btScalar(1.));
  }
}

void PooledIslandManager::tag_objects(void* self, int begin, int end, int /*worker*/) {
  // (objects, their indices among the non-static ones) => island tag = that index
  auto& m = *static_cast<PooledIslandManager*>(self);
  for (int i = begin; i < end; ++i) {
    if (m.index_[i] >= 0) m.objects_[i]->setIslandTag(m.index_[i]);
  }
}

void PooledIslandManager::store_objects(void* self, int begin, int end, int /*worker*/) {
  // (objects, the union-find) => island tag = root of its element (read-only walk), the
  // element's m_sz = object index; static objects −1 / −2
  auto& m = *static_cast<PooledIslandManager*>(self);
  btUnionFind& uf = m.getUnionFind();
  for (int i = begin; i < end; ++i) {
    btCollisionObject* obj = m.objects_[i];
    const int index = m.index_[i];
    if (index >= 0) {
      int root = index;
      while (uf.getElement(root).m_id != root) root = uf.getElement(root).m_id;
      obj->setIslandTag(root);
      uf.getElement(index).m_sz = i;
      obj->setCompanionId(-1);
    } else {
      obj->setIslandTag(-1);
      obj->setCompanionId(-2);
    }
  }
}

void PooledIslandManager::updateActivationState(btCollisionWorld* world, btDispatcher* dispatcher) {
  btCollisionObjectArray& objects = world->getCollisionObjectArray();
  const int n = objects.size();
  objects_ = n > 0 ? &objects[0] : nullptr;
  index_.resizeNoInitialize(n);
  pool_->run(n, &flag_objects, this, false);
  int count = 0;  // Bullet's running index over the non-static objects
  for (int i = 0; i < n; ++i) {
    const int dynamic = index_[i];
    index_[i] = dynamic ? count : -1;
    count += dynamic;
  }
  pool_->run(n, &tag_objects, this, false);
  initUnionFind(count);
  findUnions(dispatcher, world);
}

void PooledIslandManager::storeIslandActivationState(btCollisionWorld* world) {
  // index_ is still this step's: nothing adds, removes or re-flags objects between the two
  // calls (btDiscreteDynamicsWorld::calculateSimulationIslands only unites elements)
  btCollisionObjectArray& objects = world->getCollisionObjectArray();
  objects_ = objects.size() > 0 ? &objects[0] : nullptr;
  pool_->run(objects.size(), &store_objects, this, false);
}

}  // namespace phui

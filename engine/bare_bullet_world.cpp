#include "engine/bare_bullet_world.hpp"

#include <limits>
#include <stdexcept>

#include <btBulletDynamicsCommon.h>

#include "engine/bullet_convert.hpp"
#include "engine/bullet_heap.hpp"
#include "engine/vehicle_plant.hpp"
#include "engine/vehicle_shape.hpp"

namespace phui {

struct BareBulletWorld::Impl {
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world{&dispatcher, &broadphase, &solver, &config};
  std::unique_ptr<btBoxShape> ground_shape;
  std::unique_ptr<btRigidBody> ground;
  VehicleShapeCache shapes;  // shared like the World's (same bodies, same shapes)
  std::vector<std::unique_ptr<VehiclePlant>> plants;
  double dt = 0.001;
  bool has_ground = true;

  ~Impl() {
    for (auto& p : plants) world.removeRigidBody(p->body());
    if (ground) world.removeRigidBody(ground.get());
  }
};

BareBulletWorld::BareBulletWorld(const WorldDef& def, const std::vector<VehicleDef>& vehicles)
    : impl_((bullet_heap::install(), std::make_unique<Impl>())) {  // the World's Bullet allocator
  Impl& m = *impl_;
  m.dt = def.physics_dt_s;
  m.has_ground = def.ground;
  btDiscreteDynamicsWorld& w = m.world;
  // the World's settings (engine/world.cpp)
  w.setGravity(to_bt(def.gravity_W_mps2));
  btContactSolverInfo& info = w.getSolverInfo();
  info.m_numIterations = def.solver_iterations;
  info.m_solverMode = SOLVER_USE_WARMSTARTING | SOLVER_SIMD | SOLVER_USE_2_FRICTION_DIRECTIONS;
  w.getDispatchInfo().m_deterministicOverlappingPairs = true;
  w.setForceUpdateAllAabbs(false);
  if (def.ground) {
    const double E = def.ground_half_extent_m;
    m.ground_shape = std::make_unique<btBoxShape>(btVector3(E, E, 0.5));
    btRigidBody::btRigidBodyConstructionInfo gi(0.0, nullptr, m.ground_shape.get());
    gi.m_friction = def.ground_friction;
    btTransform T;
    T.setIdentity();
    T.setOrigin(btVector3(0.0, 0.0, -0.5));
    gi.m_startWorldTransform = T;
    m.ground = std::make_unique<btRigidBody>(gi);
    w.addRigidBody(m.ground.get(), 1 << 8, 1 << 6);
  }
  const double g = def.gravity_W_mps2.norm();
  m.plants.reserve(vehicles.size());
  std::shared_ptr<const VehicleModel> model;  // shared by consecutive plants of equal params, as in the World
  for (const VehicleDef& v : vehicles) {
    const VehicleParams& P = v.plant ? *v.plant : v.nominal;
    if (!model || !(model->params == P)) model = std::make_shared<const VehicleModel>(P);
    auto plant = std::make_unique<VehiclePlant>(model, v.plant_def, v.p_W_m, v.R_WB, v.v_W_mps, v.omega_B_radps,
                                                std::max(g, 1e-9), def.physics_dt_s, m.shapes.get(P, v.plant_def));
    w.addRigidBody(plant->body(), 1 << 6, (1 << 6) | (1 << 8));
    m.plants.push_back(std::move(plant));
  }
}

BareBulletWorld::~BareBulletWorld() = default;

void BareBulletWorld::step() {
  // (hover rotor commands) => motor lag → rotor wrench → forces → one Bullet step
  Impl& m = *impl_;
  const double ground_z = m.has_ground ? 0.0 : std::numeric_limits<double>::quiet_NaN();
  for (auto& p : m.plants) {
    std::array<double, kNumRotors> hover;
    hover.fill(p->hover_speed_radps());
    p->step_motors(hover, true);
    const Mat3 R = p->R_WB();
    const RotorWrench rw = p->rotor_wrench(p->p_W_m(), R, p->v_W_mps(), p->omega_W_radps(), Vec3::Zero(), ground_z);
    btRigidBody* body = p->body();
    body->applyCentralForce(to_bt(Vec3(R.col(2) * rw.thrust_N + rw.extra_force_W_N)));
    body->applyTorque(to_bt(Vec3(R * (rw.torque_B_Nm + rw.extra_torque_B_Nm))));
  }
  m.world.stepSimulation(m.dt, 0);
}

int BareBulletWorld::vehicle_count() const { return static_cast<int>(impl_->plants.size()); }

double BareBulletWorld::mean_height_m() const {
  double z = 0.0;
  for (const auto& p : impl_->plants) z += p->p_W_m().z();
  return impl_->plants.empty() ? 0.0 : z / static_cast<double>(impl_->plants.size());
}

}  // namespace phui

#include "engine/vehicle_plant.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "engine/bullet_convert.hpp"
#include "vehicles/prefetch.hpp"

namespace phui {

VehiclePlant::VehiclePlant(const VehicleParams& params, const PlantDef& def, const Vec3& p_W_m,
                           const Mat3& R_WB, const Vec3& v_W_mps, const Vec3& omega_B_radps,
                           double gravity_mps2, double physics_dt_s,
                           std::shared_ptr<VehicleShape> shape)
    : VehiclePlant(std::make_shared<const VehicleModel>(params), def, p_W_m, R_WB, v_W_mps, omega_B_radps,
                   gravity_mps2, physics_dt_s, std::move(shape)) {}

VehiclePlant::VehiclePlant(std::shared_ptr<const VehicleModel> model, const PlantDef& def, const Vec3& p_W_m,
                           const Mat3& R_WB, const Vec3& v_W_mps, const Vec3& omega_B_radps,
                           double gravity_mps2, double physics_dt_s,
                           std::shared_ptr<VehicleShape> shape)
    : model_(std::move(model)), def_(def) {
  if (!model_) throw std::invalid_argument("VehiclePlant: null VehicleModel");
  const VehicleParams& params = model_->params;
  // (params, def) => compound shape in B (shared when given)
  const VehicleShapeKey key = VehicleShapeKey::of(params, def);
  if (shape && !(shape->key() == key)) {
    throw std::invalid_argument("VehiclePlant: the shared shape was built for another geometry");
  }
  shape_ = shape ? std::move(shape) : std::make_shared<VehicleShape>(key);
  ring_first_ = shape_->ring_first_child();
  ring_count_ = shape_->ring_child_count();

  // rigid body: plant mass, explicit diagonal inertia (B = principal frame at the CoM)
  const btVector3 inertia = to_bt(params.inertia_diag_kgm2);
  btRigidBody::btRigidBodyConstructionInfo info(params.mass_kg, nullptr, shape_->compound(), inertia);
  info.m_friction = def.friction;
  info.m_restitution = def.restitution;
  info.m_linearDamping = 0.0;
  info.m_angularDamping = 0.0;
  info.m_additionalDamping = false;  // the World relies on it (PooledDynamicsWorld::set_plain_damping)
  info.m_startWorldTransform = to_bt(R_WB, p_W_m);
  body_ = std::make_unique<btRigidBody>(info);
  body_->setActivationState(DISABLE_DEACTIVATION);
  body_->setLinearVelocity(to_bt(v_W_mps));
  body_->setAngularVelocity(to_bt(R_WB * omega_B_radps));
  // Bullet 2.83+ default: implicit gyroscopic term −ω × Iω (keep it: it is the plant's)
  body_->setFlags(body_->getFlags() | BT_ENABLE_GYROSCOPIC_FORCE_IMPLICIT_BODY);

  motor_alpha_ = params.motor_tau_s > 0.0 ? std::exp(-physics_dt_s / params.motor_tau_s) : 0.0;
  omega_hover_ = std::sqrt(params.mass_kg * gravity_mps2 / (kNumRotors * params.k_f_N_per_radps2));
  omega_.fill(def.start_rotors_at_hover ? omega_hover_ : 0.0);
  model_ptr_ = model_.get();
  rotor_drag_ = def_.rotor_drag;
  ground_effect_ = def_.ground_effect;
}

VehiclePlant::~VehiclePlant() { body_.reset(); }  // before shape_, which it points to

void VehiclePlant::step_motors(const std::array<double, kNumRotors>& omega_cmd_radps, bool enabled) {
  // (ω_cmd, enabled) => ω_{k+1} = ω_c + (ω_k − ω_c) e^{−dt/τ}
  for (int i = 0; i < kNumRotors; ++i) {
    double c = 0.0;
    if (enabled) {
      c = std::isfinite(omega_cmd_radps[i]) ? omega_cmd_radps[i] : model_ptr_->params.omega_min_radps;
      c = std::clamp(c, model_ptr_->params.omega_min_radps, model_ptr_->params.omega_max_radps);
    }
    const double w = c + (omega_[i] - c) * motor_alpha_;
    omega_[i] = std::clamp(w, 0.0, model_ptr_->params.omega_max_radps);
  }
}

RotorWrench VehiclePlant::rotor_wrench(const Vec3& p_W_m, const Mat3& R_WB, const Vec3& v_W_mps,
                                       const Vec3& omega_W_radps, const Vec3& wind_W_mps,
                                       double ground_z_m) const {
  // (ω, pose, velocity, wind, ground) => ρ, τ (applied) + extras (drag, ground effect)
  RotorWrench w;
  Vec3 extra_F_B = Vec3::Zero();
  Vec3 extra_tau_B = Vec3::Zero();
  const bool ground_effect = ground_effect_ && std::isfinite(ground_z_m);
  // rotor drag in B: the hub's air velocity is Rᵀ(v − wind) + ω_B × r_i, and its part in
  // the rotor plane (⊥ z_B) is its x, y components
  Vec3 v_air_B = Vec3::Zero(), omega_B = Vec3::Zero();
  if (rotor_drag_) {
    v_air_B.noalias() = R_WB.transpose() * (v_W_mps - wind_W_mps);
    omega_B.noalias() = R_WB.transpose() * omega_W_radps;
  }
  for (int i = 0; i < kNumRotors; ++i) {
    const RotorParams& r = model_ptr_->params.rotors[i];
    const double u = omega_[i] * omega_[i];
    const double T = model_ptr_->params.k_f_N_per_radps2 * u;
    w.thrust_N += T;
    w.torque_B_Nm += r.position_B_m.cross(Vec3(0.0, 0.0, T));
    w.torque_B_Nm.z() += -r.spin * model_ptr_->params.k_m_Nm_per_radps2 * u;

    Vec3 F_extra_B = Vec3::Zero();
    if (ground_effect) {
      // Cheeseman–Bennett gain 1 / (1 − (r_p / 4z)²), capped; its excess over 1 is
      // r_p² / (16 z² − r_p²) (one division) while 4z > r_p, else the cap
      const double z = p_W_m.z() + R_WB.row(2).dot(r.position_B_m) - ground_z_m;  // hub height
      const double rp = def_.prop_radius_m, four_z = 4.0 * z;
      const double max_excess = def_.ground_effect_max_gain - 1.0;
      const double excess = four_z > rp ? std::min(rp * rp / (four_z * four_z - rp * rp), max_excess) : max_excess;
      F_extra_B.z() += excess * T;
    }
    if (rotor_drag_) {
      const Vec3 v_hub_B = v_air_B + omega_B.cross(r.position_B_m);
      const double c = -def_.rotor_drag_Ns_per_m_radps * omega_[i];
      F_extra_B.x() += c * v_hub_B.x();
      F_extra_B.y() += c * v_hub_B.y();
    }
    extra_F_B += F_extra_B;
    extra_tau_B += r.position_B_m.cross(F_extra_B);
  }
  w.extra_force_W_N = R_WB * extra_F_B;
  w.extra_torque_B_Nm = extra_tau_B;
  return w;
}

void VehiclePlant::prefetch_plant() const {
  prefetch(this);  // the first line: all a step reads here (the params are shared: in cache)
}

void VehiclePlant::prefetch_body_state(const btRigidBody& body) {
  prefetch(&body.getWorldTransform(), sizeof(btTransform));
  prefetch(&body.getLinearVelocity(), sizeof(btVector3));
  prefetch(&body.getAngularVelocity(), sizeof(btVector3));
}

Vec3 VehiclePlant::p_W_m() const { return to_eigen(body_->getWorldTransform().getOrigin()); }
Mat3 VehiclePlant::R_WB() const { return to_eigen(body_->getWorldTransform().getBasis()); }
Vec3 VehiclePlant::v_W_mps() const { return to_eigen(body_->getLinearVelocity()); }
Vec3 VehiclePlant::omega_W_radps() const { return to_eigen(body_->getAngularVelocity()); }

}  // namespace phui

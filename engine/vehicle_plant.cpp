#include "engine/vehicle_plant.hpp"

#include <algorithm>
#include <cmath>

#include "engine/bullet_convert.hpp"

namespace phui {

namespace {
// thin boxes need a margin below their half extents (Bullet's default 0.04 m would round
// a 12 mm arm into a fat blob)
constexpr double kBoxMargin_m = 0.002;
}  // namespace

VehiclePlant::VehiclePlant(const VehicleParams& params, const PlantDef& def, const Vec3& p_W_m,
                           const Mat3& R_WB, const Vec3& v_W_mps, const Vec3& omega_B_radps,
                           double gravity_mps2, double physics_dt_s)
    : params_(params), def_(def) {
  // (params, def) => compound shape in B: body box, arms, ring segments
  compound_ = std::make_unique<btCompoundShape>(/*enableDynamicAabbTree=*/true,
                                                5 + def.ring_segments);
  auto add_child = [this](std::unique_ptr<btCollisionShape> shape, const btTransform& T) {
    compound_->addChildShape(T, shape.get());
    children_.push_back(std::move(shape));
  };

  {
    auto box = std::make_unique<btBoxShape>(to_bt(def.body_half_extents_m));
    box->setMargin(kBoxMargin_m);
    btTransform T;
    T.setIdentity();
    add_child(std::move(box), T);
  }
  for (int i = 0; i < kNumRotors; ++i) {
    const Vec3 p = params.rotors[i].position_B_m;
    const double len = std::hypot(p.x(), p.y());
    auto arm = std::make_unique<btBoxShape>(
        btVector3(std::max(0.5 * len, def.arm_half_width_m), def.arm_half_width_m, def.arm_half_width_m));
    arm->setMargin(std::min(kBoxMargin_m, 0.5 * def.arm_half_width_m));
    btTransform T;
    T.setIdentity();
    T.setOrigin(to_bt(Vec3(0.5 * p.x(), 0.5 * p.y(), p.z())));
    T.setBasis(to_bt_matrix(Rz(std::atan2(p.y(), p.x()))));
    add_child(std::move(arm), T);
  }
  // ring: N capsules whose axes are the chords tangent to the circle of radius L at the
  // segment centres (angles 2πk/N, so the paper's buttons at multiples of 45° sit at
  // segment centres for N divisible by 8); the tube's centreline deviates from the circle
  // by at most L (1/cos(π/N) − 1) (0.5 % for N = 32) at the seams
  ring_first_ = compound_->getNumChildShapes();
  const int n = def.ring_segments;
  const double L = params.ring.radius_m;
  const double half_len = L * std::tan(kPi / n);
  for (int k = 0; k < n; ++k) {
    const double a = 2.0 * kPi * k / n;
    auto cap = std::make_unique<btCapsuleShapeX>(params.ring.tube_radius_m, 2.0 * half_len);
    btTransform T;
    T.setIdentity();
    T.setOrigin(btVector3(L * std::cos(a), L * std::sin(a), 0.0));
    T.setBasis(to_bt_matrix(Rz(a + 0.5 * kPi)));  // local x along the tangent
    add_child(std::move(cap), T);
  }
  ring_count_ = n;

  // rigid body: plant mass, explicit diagonal inertia (B = principal frame at the CoM)
  const btVector3 inertia = to_bt(params.inertia_diag_kgm2);
  btRigidBody::btRigidBodyConstructionInfo info(params.mass_kg, nullptr, compound_.get(), inertia);
  info.m_friction = def.friction;
  info.m_restitution = def.restitution;
  info.m_linearDamping = 0.0;
  info.m_angularDamping = 0.0;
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
}

VehiclePlant::~VehiclePlant() = default;

void VehiclePlant::step_motors(const std::array<double, kNumRotors>& omega_cmd_radps, bool enabled) {
  // (ω_cmd, enabled) => ω_{k+1} = ω_c + (ω_k − ω_c) e^{−dt/τ}
  for (int i = 0; i < kNumRotors; ++i) {
    double c = 0.0;
    if (enabled) {
      c = std::isfinite(omega_cmd_radps[i]) ? omega_cmd_radps[i] : params_.omega_min_radps;
      c = std::clamp(c, params_.omega_min_radps, params_.omega_max_radps);
    }
    const double w = c + (omega_[i] - c) * motor_alpha_;
    omega_[i] = std::clamp(w, 0.0, params_.omega_max_radps);
  }
}

RotorWrench VehiclePlant::rotor_wrench(const Vec3& p_W_m, const Mat3& R_WB, const Vec3& v_W_mps,
                                       const Vec3& omega_W_radps, const Vec3& wind_W_mps,
                                       double ground_z_m) const {
  // (ω, pose, velocity, wind, ground) => ρ, τ (applied) + extras (drag, ground effect)
  RotorWrench w;
  const Vec3 z_W = R_WB.col(2);
  Vec3 extra_F_B = Vec3::Zero();
  Vec3 extra_tau_B = Vec3::Zero();
  for (int i = 0; i < kNumRotors; ++i) {
    const RotorParams& r = params_.rotors[i];
    const double u = omega_[i] * omega_[i];
    const double T = params_.k_f_N_per_radps2 * u;
    w.thrust_N += T;
    w.torque_B_Nm += r.position_B_m.cross(Vec3(0.0, 0.0, T));
    w.torque_B_Nm.z() += -r.spin * params_.k_m_Nm_per_radps2 * u;

    const Vec3 hub_W = p_W_m + R_WB * r.position_B_m;
    Vec3 F_extra_B = Vec3::Zero();
    if (def_.ground_effect && std::isfinite(ground_z_m)) {
      const double z = hub_W.z() - ground_z_m;
      const double q = z > 0.0 ? def_.prop_radius_m / (4.0 * z) : 1.0;
      double gain = q < 1.0 ? 1.0 / (1.0 - q * q) : def_.ground_effect_max_gain;
      gain = std::min(gain, def_.ground_effect_max_gain);
      F_extra_B.z() += (gain - 1.0) * T;
    }
    if (def_.rotor_drag) {
      const Vec3 v_rel_W = v_W_mps + omega_W_radps.cross(hub_W - p_W_m) - wind_W_mps;
      const Vec3 v_plane_W = v_rel_W - z_W * z_W.dot(v_rel_W);
      F_extra_B += R_WB.transpose() * (-def_.rotor_drag_Ns_per_m_radps * omega_[i] * v_plane_W);
    }
    extra_F_B += F_extra_B;
    extra_tau_B += r.position_B_m.cross(F_extra_B);
  }
  w.extra_force_W_N = R_WB * extra_F_B;
  w.extra_torque_B_Nm = extra_tau_B;
  return w;
}

Vec3 VehiclePlant::p_W_m() const { return to_eigen(body_->getWorldTransform().getOrigin()); }
Mat3 VehiclePlant::R_WB() const { return to_eigen(body_->getWorldTransform().getBasis()); }
Vec3 VehiclePlant::v_W_mps() const { return to_eigen(body_->getLinearVelocity()); }
Vec3 VehiclePlant::omega_W_radps() const { return to_eigen(body_->getAngularVelocity()); }

}  // namespace phui

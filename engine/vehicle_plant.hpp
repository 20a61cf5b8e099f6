#pragma once
// VehiclePlant: the true rigid body of one quadrotor in Bullet, and its rotors.
//   geometry:  (VehicleParams, PlantDef) => compound shape in B (central box, 4 arms,
//              ring of capsules at ring.radius_m in z_B = 0: engine/vehicle_shape.hpp,
//              shared between plants of equal geometry), mass/inertia of the PLANT
//   motors:    (ω_cmd, enabled, dt) => ω, exact first-order lag ω̇ = (ω_cmd − ω)/τ_m
//   rotors:    (ω, state, wind, ground) => applied wrench (ρ = Σ k_f ω_i², τ) and the
//              aerodynamic extras (rotor drag, ground-effect thrust surplus)
//
// B is the CoM frame: the compound's children are placed in B, the body's inertia is set
// explicitly (diagonal, principal axes = B axes) and never computed from the shapes, so
// Bullet's body frame IS B (world transform = (R_WB, p_W)).
// Conventions as in vehicles/mixer.hpp: rotor i at p_i with spin s_i (+1 counter-
// clockwise seen from above) gives thrust k_f ω_i² along z_B at p_i and a drag torque
// −s_i k_m ω_i² about z_B.
// The applied wrench is what the stack may be told (Measurement::applied); rotor drag and
// the ground-effect surplus are real forces too, but the vehicle does not know them: they
// count as disturbance in the ground truth.
// Not thread-safe. The plant owns its Bullet objects; the World adds/removes the body.
#include <array>
#include <memory>
#include <vector>

#include "engine/vehicle_shape.hpp"
#include "engine/world_def.hpp"
#include "vehicles/linalg.hpp"
#include "vehicles/vehicle_model.hpp"
#include "vehicles/vehicle_params.hpp"

class btRigidBody;

namespace phui {

// Wrench produced by the rotors in one physics step.
struct RotorWrench {
  double thrust_N = 0.0;               // ρ = Σ k_f ω_i² (along z_B)
  Vec3 torque_B_Nm = Vec3::Zero();     // τ = Σ p_i × k_f ω_i² e3 − s_i k_m ω_i² e3
  Vec3 extra_force_W_N = Vec3::Zero(); // rotor drag + ground-effect surplus (W)
  Vec3 extra_torque_B_Nm = Vec3::Zero();  // their moment about the CoM (B)
};

class alignas(64) VehiclePlant {
 public:
  // `params` are the PLANT's (true) parameters; validated by the caller. `shape`: the
  // collision shape of this geometry (VehicleShapeCache::get(params, def)); null: the
  // plant builds its own.
  VehiclePlant(const VehicleParams& params, const PlantDef& def, const Vec3& p_W_m,
               const Mat3& R_WB, const Vec3& v_W_mps, const Vec3& omega_B_radps,
               double gravity_mps2, double physics_dt_s,
               std::shared_ptr<VehicleShape> shape = nullptr);
  // The same with a model (its params the plant's) that other plants may share
  // (vehicles/vehicle_model.hpp). Throws std::invalid_argument for a null model.
  VehiclePlant(std::shared_ptr<const VehicleModel> model, const PlantDef& def, const Vec3& p_W_m,
               const Mat3& R_WB, const Vec3& v_W_mps, const Vec3& omega_B_radps,
               double gravity_mps2, double physics_dt_s,
               std::shared_ptr<VehicleShape> shape = nullptr);
  ~VehiclePlant();
  VehiclePlant(const VehiclePlant&) = delete;
  VehiclePlant& operator=(const VehiclePlant&) = delete;

  btRigidBody* body() { return body_.get(); }
  const btRigidBody* body() const { return body_.get(); }
  const VehicleParams& params() const { return model_ptr_->params; }
  const PlantDef& def() const { return def_; }

  // compound child indices: [0] body, [1..4] arms, [ring_first, ring_first + n) ring
  int ring_first_child() const { return ring_first_; }
  int ring_child_count() const { return ring_count_; }
  const VehicleShape& shape() const { return *shape_; }
  bool is_ring_child(int child) const {
    return child >= ring_first_ && child < ring_first_ + ring_count_;
  }

  // (ω_cmd, enabled) => ω after one physics step (exact discretisation of the lag;
  // command clamped to [ω_min, ω_max] when enabled, 0 when disabled; ω <= ω_max)
  void step_motors(const std::array<double, kNumRotors>& omega_cmd_radps, bool enabled);
  const std::array<double, kNumRotors>& rotor_speed_radps() const { return omega_; }
  void set_rotor_speed_radps(const std::array<double, kNumRotors>& omega) { omega_ = omega; }
  double hover_speed_radps() const { return omega_hover_; }

  // (ω, pose, velocity, wind, ground height) => rotor wrench; ground_z_m = NaN: no ground
  RotorWrench rotor_wrench(const Vec3& p_W_m, const Mat3& R_WB, const Vec3& v_W_mps,
                           const Vec3& omega_W_radps, const Vec3& wind_W_mps,
                           double ground_z_m) const;

  // true state read from Bullet (B frame = body frame)
  Vec3 p_W_m() const;
  Mat3 R_WB() const;
  Vec3 v_W_mps() const;
  Vec3 omega_W_radps() const;

  // Cache hints (vehicles/prefetch.hpp; never change a result; addresses only):
  // prefetch_plant() this object's first line, what the motors and the rotor wrench read
  // besides its (shared) params; prefetch_body_state(body())
  // the body's pose and velocities (what the accessors above read). It takes the body, so
  // that a caller holding its address asks for both lines at once (reading body_ here
  // would wait for the plant's line just requested).
  void prefetch_plant() const;
  static void prefetch_body_state(const btRigidBody& body);

 private:
  // Layout: the first cache line (the class is 64-byte aligned) holds everything a physics
  // step reads here (the motors and the rotor wrench): the model and body pointers, the
  // motor lag and speeds, the two aerodynamic switches (copies of def_'s). One line per
  // vehicle-step instead of the three that the declaration order of the parts gave. The
  // body is destroyed first (~VehiclePlant), before the shape it points to.
  const VehicleModel* model_ptr_ = nullptr;  // model_.get() (model_ is 16 bytes)
  std::unique_ptr<btRigidBody> body_;
  double motor_alpha_ = 0.0;                 // exp(−dt/τ_m)
  std::array<double, kNumRotors> omega_{};
  bool rotor_drag_ = false;     // def_.rotor_drag
  bool ground_effect_ = false;  // def_.ground_effect

  std::shared_ptr<const VehicleModel> model_;  // params (shared by plants with equal ones)
  PlantDef def_;
  std::shared_ptr<VehicleShape> shape_;
  int ring_first_ = 0;
  int ring_count_ = 0;
  double omega_hover_ = 0.0;
};

}  // namespace phui

#pragma once
// Avatar: a scripted human — a hand that really collides, on a spring-damper "arm".
//   pre_step:  (action, phase, target vehicle pose) => arm target x_t, v_t; arm force
//              F = K (x_t − x) + D (v_t − v), |F| <= max_force_N, applied to the hand
//              (while pressing, a saturated force keeps its component across the push
//              direction first, so a maximal push does not slide off the ring tube);
//              grip force (Pull) on hand and vehicle
//   post_step: (hand contacts of the step) => phase changes, contact force, events
//
// The hand is a dynamic Bullet sphere without gravity (the arm carries it) and without
// rotation (angular factor 0: a hand pushes, it does not roll). Contact forces are what
// Bullet's solver produces between the sphere and whatever it touches; the arm's
// impedance and force cap keep them bounded and human-like. The display body is a
// capsule without collision (filter mask 0), turned toward the hand.
//
// Actions (engine/world_def.hpp) and their phases:
//   PushSensor / PushAngle / PushPoint:  Reach → Press → BackOff → (finished) Idle
//   Impact:                              Reach (to 0.15 m out) → Launch → BackOff → Idle
//   Pull:                                Reach → Grab → Hold → BackOff → Idle
//   Release: BackOff → Idle (lets go of a grip);  Retreat: Return → Idle
// A contact is described by a point c on the surface's centreline (ring tube centre, or
// the pushed surface point for PushPoint) and the push direction d (toward the vehicle).
// The hand touches when its centre is at h = c − d (r_tube + r_hand).
//   Reach:  the target moves at max_hand_speed_mps toward h − d·standoff (following the
//           vehicle); arrives when within 1 cm and 0.2 m/s of it (or approach_timeout_s).
//           When the straight way there passes over the vehicle (closer to its centre than
//           clearance_radius_m + hand radius, seen from above), the target goes round it
//           instead, at most 0.75 m/s on a circle 8 cm outside that, as a person walks a
//           hand round to the far side of a ring (way_around_vehicle). Return does the
//           same on its way home.
//   Press:  target h + d·F/K, so the steady contact force is ≈ F (spring offset F/K).
//           follow: recomputed from the vehicle pose every step (target velocity = the
//           ring point's velocity, so damping does not brake the follow);
//           no follow: frozen in W when the press starts (a hand held still: the force
//           fades as the vehicle yields). The target approaches the surface at 0.25 m/s
//           at most, easing in. Lasts duration_s from the first touch (or from
//           approach_timeout_s into the phase if it never touches).
//   Launch: the hand is set moving at speed_mps along d (a throw of the forearm) and the
//           arm goes slack (target = hand, no force) until the hand has touched and
//           separated again (or passed 5 cm beyond the ring, or 1 s), then BackOff. The
//           impulse is then the contact's alone: (1 + e) μ v with μ = m_h m_v/(m_h + m_v)
//           for a radial hit and e the restitution of the soft hand contact.
//   Grab:   the target moves slowly (0.15 m/s) to 2 mm short of h (the hand closes around
//           the ring without pressing it); within 1 mm of that point (or at contact) the grip
//           closes: a spring-damper (grip_stiffness_Npm, ζ = grip_damping_ratio) joins
//           the hand centre to the anchor point fixed on the vehicle where the hand was.
//           Why a spring and not a Bullet point-to-point constraint: its force is known
//           exactly before the step (ground truth without solver error), it is
//           deterministic, and a grip of finite stiffness is what a human hand is.
//   Hold:   target anchor − d·F (1/K + 1/K_grip): steady pull force ≈ F outward;
//           follow as for Press. Lasts duration_s, then the grip opens.
//   BackOff:target h − d·standoff (vehicle-relative), then the action is finished.
//   Return: target home_W_m, then finished.
// Not thread-safe. Allocation-free in pre_step/post_step.
#include <array>
#include <cstdint>
#include <memory>

#include "engine/world_def.hpp"
#include "vehicles/linalg.hpp"

class btRigidBody;
class btCollisionObject;
class btCollisionShape;

namespace phui {

enum class AvatarPhase : uint8_t { Idle, Reach, Press, Launch, Grab, Hold, BackOff, Return };
const char* to_string(AvatarPhase p);

// The target vehicle as the avatar sees it (filled by the World each step).
struct AvatarVehicleView {
  bool present = false;
  Vec3 p_W_m = Vec3::Zero();
  Mat3 R_WB = Mat3::Identity();
  Vec3 v_W_mps = Vec3::Zero();
  Vec3 omega_W_radps = Vec3::Zero();
};

// (hand, goal, vehicle centre c_W, keep-out radius) => where the hand heads now: the goal
// when the straight way there stays keep_out_m from c_W seen from above (or the goal is
// inside that circle); else a point on the circle 8 cm outside it: straight out to it
// first (while within 4 cm of the keep-out circle), then round it toward the goal's side,
// at most 0.3 rad ahead at a time. `near`: the hand is at the circle (within 8 cm of it),
// where it goes round at most kAroundSpeed (0.75 m/s) and moves with the vehicle.
struct WayAround {
  Vec3 point_W_m;
  bool near = false;
};
WayAround way_around_vehicle(const Vec3& x_h, const Vec3& goal, const Vec3& c_W, double keep_out_m);

// A contact resolved by the World when an action starts: point c and push direction d,
// in B of the vehicle (vehicle_relative) or in W.
struct AvatarContactSpec {
  bool vehicle_relative = true;
  Vec3 c = Vec3::Zero();
  Vec3 d = -Vec3::UnitX();
  double surface_offset_m = 0.0;  // distance from c to the surface along −d (tube radius)
  // the vehicle's extent around its p_W seen from above (ring radius + tube radius): the
  // hand goes around it, not through it, on its way to the contact and home; 0: straight
  double clearance_radius_m = 0.0;
};

// Force of the grip spring this step (Pull).
struct GripForce {
  bool active = false;
  Vec3 point_W_m = Vec3::Zero();      // anchor on the vehicle
  Vec3 F_on_vehicle_W_N = Vec3::Zero();
};

enum class AvatarEventKind : uint8_t { ActionStarted, ActionFinished, ActionInterrupted };
struct AvatarEvent {
  AvatarEventKind kind = AvatarEventKind::ActionStarted;
  AvatarActionKind action = AvatarActionKind::PushSensor;
};

class Avatar {
 public:
  Avatar(const AvatarDef& def, double physics_dt_s);
  ~Avatar();
  Avatar(const Avatar&) = delete;
  Avatar& operator=(const Avatar&) = delete;

  const AvatarDef& def() const { return def_; }
  btRigidBody* hand() { return hand_.get(); }
  btCollisionObject* display_body() { return display_.get(); }
  double damping_Nspm() const { return D_; }

  // Starts an action now (the World resolves `spec` from the action and the vehicle).
  // Interrupts the current one (ActionInterrupted + ActionStarted events).
  void start(const AvatarAction& action, const AvatarContactSpec& spec, double t_s);

  // (t, target vehicle view) => arm force applied to the hand, grip force returned
  GripForce pre_step(double t_s, const AvatarVehicleView& view);

  // (contact of the hand this step: total force ON the hand, touching the target vehicle)
  void post_step(double t_s, const Vec3& contact_force_on_hand_W_N, bool touching_target,
                 bool touching_anything);

  // events produced since the last call (fixed capacity; the World drains every step)
  int n_events() const { return n_events_; }
  const AvatarEvent& event(int i) const { return events_[i]; }
  void clear_events() { n_events_ = 0; }

  // state
  AvatarPhase phase() const { return phase_; }
  bool busy() const { return phase_ != AvatarPhase::Idle; }
  const AvatarAction& action() const { return action_; }
  bool has_action() const { return has_action_; }
  Vec3 hand_p_W_m() const;
  Vec3 hand_v_W_mps() const;
  const Vec3& target_W_m() const { return x_t_; }
  const Vec3& target_v_W_mps() const { return v_t_; }
  const Vec3& arm_force_W_N() const { return F_arm_; }
  bool arm_force_capped() const { return capped_; }
  const Vec3& contact_force_W_N() const { return F_contact_; }  // on the hand
  bool in_contact() const { return touching_; }
  bool gripping() const { return gripping_; }
  const Vec3& grip_force_on_vehicle_W_N() const { return F_grip_; }
  const Vec3& body_W_m() const { return def_.body_W_m; }
  double body_yaw_rad() const { return body_yaw_; }

 private:
  void finish(double t_s);
  void push_event(AvatarEventKind k, AvatarActionKind a);
  void set_phase(AvatarPhase p, double t_s);
  // spec point/direction in W for the current view
  void contact_in_W(const AvatarVehicleView& view, Vec3& h_W, Vec3& d_W, Vec3& v_h_W) const;
  // moves the target toward `goal` (moving at v_goal) at most max speed; sets x_t_, v_t_
  void track(const Vec3& goal, const Vec3& v_goal, double speed_mps);
  // where to head for `goal` now: way_around_vehicle of the action's vehicle, or the goal
  WayAround way_around(const Vec3& x_h, const Vec3& goal, const AvatarVehicleView& view) const;

  AvatarDef def_;
  double dt_ = 0.001;
  double K_ = 300.0, D_ = 0.0;
  double K_grip_ = 0.0, D_grip_ = 0.0;
  std::unique_ptr<btCollisionShape> hand_shape_;
  std::unique_ptr<btRigidBody> hand_;
  std::unique_ptr<btCollisionShape> display_shape_;
  std::unique_ptr<btCollisionObject> display_;

  AvatarAction action_;
  AvatarContactSpec spec_;
  bool has_action_ = false;
  AvatarPhase phase_ = AvatarPhase::Idle;
  double phase_t0_s_ = 0.0;
  double press_t0_s_ = -1.0;            // first touch of the current press (< 0: not yet)
  Vec3 frozen_goal_W_ = Vec3::Zero();   // no-follow press/hold goal; BackOff/Idle hold point
  bool frozen_valid_ = false;
  Vec3 launch_start_W_ = Vec3::Zero();
  bool launch_touched_ = false;
  Vec3 anchor_B_ = Vec3::Zero();        // grip anchor on the vehicle (B)
  bool gripping_ = false;
  AvatarVehicleView last_view_;

  Vec3 x_t_ = Vec3::Zero(), v_t_ = Vec3::Zero();
  Vec3 F_arm_ = Vec3::Zero();
  bool capped_ = false;
  Vec3 F_contact_ = Vec3::Zero();
  Vec3 F_grip_ = Vec3::Zero();
  bool touching_ = false;
  bool touching_target_ = false;
  double body_yaw_ = 0.0;

  static constexpr int kEventCapacity = 16;
  std::array<AvatarEvent, kEventCapacity> events_{};
  int n_events_ = 0;
};

}  // namespace phui

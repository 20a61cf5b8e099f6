#include "engine/avatar.hpp"

#include <algorithm>
#include <cmath>

#include "engine/bullet_convert.hpp"

namespace phui {

namespace {

constexpr double kArriveDistance_m = 0.01;     // Reach/BackOff/Return: close enough
constexpr double kArriveSpeed_mps = 0.2;       // ... and moving with the goal
constexpr double kImpactStandoff_m = 0.15;     // Impact: launch distance
constexpr double kLaunchOvershoot_m = 0.05;    // Launch ends this far past the ring
constexpr double kPressSpeed_mps = 0.25;       // final approach onto the surface
constexpr double kGrabSpeed_mps = 0.15;
constexpr double kGrabGap_m = 0.002;            // the grab stops this short of touching
constexpr double kGrabCloseDistance_m = 0.001;  // ... and closes within this of that point
constexpr double kEase_s = 0.1;                // the target slows down within ~this of its goal
constexpr double kClearanceMargin_m = 0.08;    // the way round a vehicle: this outside its extent
constexpr double kArcStep_rad = 0.3;           // ... heading at most this far round at a time
constexpr double kAroundSpeed_mps = 0.75;      // ... at most this fast (the hand trails its target)

Vec3 clamp_norm(const Vec3& v, double max_norm) {
  const double n = v.norm();
  return (n > max_norm && n > 0.0) ? Vec3(v * (max_norm / n)) : v;
}

}  // namespace

WayAround way_around_vehicle(const Vec3& x_h, const Vec3& goal, const Vec3& c_W, double keep_out_m) {
  using Vec2 = Eigen::Vector2d;
  if (!(keep_out_m > 0.0)) return {goal, false};
  const Vec2 h(x_h.x() - c_W.x(), x_h.y() - c_W.y());
  const Vec2 g(goal.x() - c_W.x(), goal.y() - c_W.y());
  // a goal inside the keep-out circle (a point on the body, above or below it) cannot be
  // reached round the side; neither can one seen from directly above the centre
  if (g.norm() < keep_out_m - 1e-9 || h.norm() < 1e-9) return {goal, false};
  // the straight way: its closest approach to the centre, seen from above
  const Vec2 hg = g - h;
  const double L2 = hg.squaredNorm();
  const double s = L2 > 0.0 ? std::clamp(-h.dot(hg) / L2, 0.0, 1.0) : 0.0;
  // (with half the margin to spare, as the hand cuts corners behind its target; never more
  // than the goal's own distance, so that a way straight in to a goal near the surface stays straight)
  const double clear = std::min(keep_out_m + 0.5 * kClearanceMargin_m, g.norm());
  if ((h + s * hg).norm() >= clear - 1e-9) return {goal, false};
  const double R = keep_out_m + kClearanceMargin_m;
  const bool near = h.norm() < R + kClearanceMargin_m;
  const Vec2 u = h.normalized();
  // out first while inside the inner half of the margin (the hand trails its target, so
  // it may run a little inside the circle: that is not a reason to stop going round)
  if (h.norm() < keep_out_m + 0.5 * kClearanceMargin_m) {
    return {Vec3(c_W.x() + R * u.x(), c_W.y() + R * u.y(), x_h.z()), near};
  }
  // round the circle toward the goal's side, the shorter way
  const double to_goal = std::atan2(u.x() * g.y() - u.y() * g.x(), u.dot(g));
  const double a = std::clamp(to_goal, -kArcStep_rad, kArcStep_rad);
  const Vec2 w(std::cos(a) * u.x() - std::sin(a) * u.y(), std::sin(a) * u.x() + std::cos(a) * u.y());
  return {Vec3(c_W.x() + R * w.x(), c_W.y() + R * w.y(), goal.z()), near};
}

const char* to_string(AvatarPhase p) {
  switch (p) {
    case AvatarPhase::Idle: return "idle";
    case AvatarPhase::Reach: return "reach";
    case AvatarPhase::Press: return "press";
    case AvatarPhase::Launch: return "launch";
    case AvatarPhase::Grab: return "grab";
    case AvatarPhase::Hold: return "hold";
    case AvatarPhase::BackOff: return "back_off";
    case AvatarPhase::Return: return "return";
  }
  return "unknown";
}

const char* to_string(AvatarActionKind k) {
  switch (k) {
    case AvatarActionKind::PushSensor: return "push_sensor";
    case AvatarActionKind::PushAngle: return "push_angle";
    case AvatarActionKind::PushPoint: return "push_point";
    case AvatarActionKind::Impact: return "impact";
    case AvatarActionKind::Pull: return "pull";
    case AvatarActionKind::Release: return "release";
    case AvatarActionKind::Retreat: return "retreat";
  }
  return "unknown";
}

Avatar::Avatar(const AvatarDef& def, double physics_dt_s) : def_(def), dt_(physics_dt_s) {
  K_ = def.stiffness_Npm;
  D_ = def.damping_Nspm >= 0.0 ? def.damping_Nspm
                               : 2.0 * def.damping_ratio * std::sqrt(K_ * def.hand_mass_kg);
  K_grip_ = def.grip_stiffness_Npm;
  D_grip_ = 2.0 * def.grip_damping_ratio * std::sqrt(K_grip_ * def.hand_mass_kg);

  // hand: dynamic sphere, no gravity (set by the World after adding), no rotation,
  // compliant contact (skin and flesh) so that touches are not rigid-body impulses
  hand_shape_ = std::make_unique<btSphereShape>(def.hand_radius_m);
  const double I = 0.4 * def.hand_mass_kg * def.hand_radius_m * def.hand_radius_m;
  btRigidBody::btRigidBodyConstructionInfo info(def.hand_mass_kg, nullptr, hand_shape_.get(),
                                                btVector3(I, I, I));
  info.m_friction = def.hand_friction;
  info.m_restitution = 0.0;
  info.m_additionalDamping = false;  // the World relies on it (PooledDynamicsWorld::set_plain_damping)
  btTransform T;
  T.setIdentity();
  T.setOrigin(to_bt(def.home_W_m));
  info.m_startWorldTransform = T;
  hand_ = std::make_unique<btRigidBody>(info);
  hand_->setActivationState(DISABLE_DEACTIVATION);
  hand_->setAngularFactor(0.0);
  hand_->setFlags(hand_->getFlags() | BT_DISABLE_WORLD_GRAVITY);
  hand_->setContactStiffnessAndDamping(def.contact_stiffness_Npm, def.contact_damping_Nspm);

  // display body: capsule along z, standing on body_W_m
  display_shape_ = std::make_unique<btCapsuleShapeZ>(
      def.body_radius_m, std::max(0.0, def.body_height_m - 2.0 * def.body_radius_m));
  display_ = std::make_unique<btCollisionObject>();
  display_->setCollisionShape(display_shape_.get());
  btTransform Tb;
  Tb.setIdentity();
  Tb.setOrigin(to_bt(def.body_W_m + Vec3(0.0, 0.0, 0.5 * def.body_height_m)));
  display_->setWorldTransform(Tb);
  display_->setCollisionFlags(display_->getCollisionFlags() |
                              btCollisionObject::CF_NO_CONTACT_RESPONSE);

  x_t_ = def.home_W_m;
  frozen_goal_W_ = def.home_W_m;
  frozen_valid_ = true;
}

Avatar::~Avatar() = default;

Vec3 Avatar::hand_p_W_m() const { return to_eigen(hand_->getWorldTransform().getOrigin()); }
Vec3 Avatar::hand_v_W_mps() const { return to_eigen(hand_->getLinearVelocity()); }

void Avatar::push_event(AvatarEventKind k, AvatarActionKind a) {
  if (n_events_ < kEventCapacity) events_[n_events_++] = AvatarEvent{k, a};
}

void Avatar::set_phase(AvatarPhase p, double t_s) {
  phase_ = p;
  phase_t0_s_ = t_s;
}

void Avatar::start(const AvatarAction& action, const AvatarContactSpec& spec, double t_s) {
  if (has_action_ && phase_ != AvatarPhase::Idle) {
    push_event(AvatarEventKind::ActionInterrupted, action_.kind);
  }
  const Vec3 hand = hand_p_W_m();
  const bool was_gripping = gripping_;
  gripping_ = false;
  F_grip_.setZero();
  push_event(AvatarEventKind::ActionStarted, action.kind);

  switch (action.kind) {
    case AvatarActionKind::Release: {
      // back off from the last contact (if any) and hold there; keeps the last spec
      Vec3 d_W = Vec3::Zero();
      if (has_action_ && spec_.vehicle_relative && last_view_.present) {
        d_W = last_view_.R_WB * spec_.d;
      } else if (has_action_) {
        d_W = spec_.d;
      }
      (void)was_gripping;
      action_ = action;
      has_action_ = true;
      spec_.vehicle_relative = false;  // back off from where the hand is now, in W
      spec_.c = hand;
      spec_.d = d_W;
      spec_.surface_offset_m = -def_.hand_radius_m;  // h = c exactly
      set_phase(AvatarPhase::BackOff, t_s);
      return;
    }
    case AvatarActionKind::Retreat:
      action_ = action;
      has_action_ = true;
      set_phase(AvatarPhase::Return, t_s);
      return;
    default:
      break;
  }
  action_ = action;
  spec_ = spec;
  has_action_ = true;
  frozen_valid_ = false;
  set_phase(AvatarPhase::Reach, t_s);
}

void Avatar::contact_in_W(const AvatarVehicleView& view, Vec3& h_W, Vec3& d_W, Vec3& v_h_W) const {
  const double offset = spec_.surface_offset_m + def_.hand_radius_m;
  if (spec_.vehicle_relative) {
    const Mat3 R = view.R_WB;
    d_W = R * spec_.d;
    const Vec3 c_W = view.p_W_m + R * spec_.c;
    h_W = c_W - d_W * offset;
    v_h_W = view.v_W_mps + view.omega_W_radps.cross(h_W - view.p_W_m);
  } else {
    d_W = spec_.d;
    h_W = spec_.c - d_W * offset;
    v_h_W = Vec3::Zero();
  }
}

WayAround Avatar::way_around(const Vec3& x_h, const Vec3& goal, const AvatarVehicleView& view) const {
  if (!spec_.vehicle_relative || !view.present) return {goal, false};
  return way_around_vehicle(x_h, goal, view.p_W_m, spec_.clearance_radius_m + def_.hand_radius_m);
}

void Avatar::track(const Vec3& goal, const Vec3& v_goal, double speed_mps) {
  // target moves with the goal (feed-forward) and closes the gap at min(speed, gap/τ)
  x_t_ += v_goal * dt_;
  const Vec3 gap = goal - x_t_;
  const double gap_n = gap.norm();
  const double v = std::min(speed_mps, gap_n / kEase_s);
  Vec3 step = gap_n > 0.0 ? Vec3(gap * (std::min(v * dt_, gap_n) / gap_n)) : Vec3::Zero();
  x_t_ += step;
  v_t_ = v_goal + step / dt_;
}

void Avatar::finish(double t_s) {
  push_event(AvatarEventKind::ActionFinished, action_.kind);
  gripping_ = false;
  F_grip_.setZero();
  frozen_goal_W_ = x_t_;
  frozen_valid_ = true;
  set_phase(AvatarPhase::Idle, t_s);
}

GripForce Avatar::pre_step(double t_s, const AvatarVehicleView& view) {
  // (action, phase, vehicle view) => target x_t, v_t; arm force on the hand; grip force
  GripForce grip;
  const Vec3 x_h = hand_p_W_m();
  const Vec3 v_h = hand_v_W_mps();
  const double vmax = def_.max_hand_speed_mps;
  bool slack = false;

  const bool needs_vehicle = phase_ != AvatarPhase::Idle && phase_ != AvatarPhase::Return &&
                             spec_.vehicle_relative;
  if (needs_vehicle && !view.present) {
    finish(t_s);  // the vehicle is gone: stop where we are
  }
  if (spec_.vehicle_relative && view.present) last_view_ = view;

  Vec3 h = Vec3::Zero(), d = Vec3::UnitX(), vh = Vec3::Zero();
  if (phase_ != AvatarPhase::Idle && phase_ != AvatarPhase::Return) contact_in_W(view, h, d, vh);
  const double F = std::max(0.0, action_.force_N);
  const double t_in_phase = t_s - phase_t0_s_;

  switch (phase_) {
    case AvatarPhase::Idle:
      track(frozen_goal_W_, Vec3::Zero(), vmax);
      break;

    case AvatarPhase::Reach: {
      const double standoff =
          action_.kind == AvatarActionKind::Impact ? kImpactStandoff_m : def_.standoff_m;
      const Vec3 goal = h - d * standoff;
      const WayAround way = way_around(x_h, goal, view);
      track(way.point_W_m, vh, way.near ? std::min(vmax, kAroundSpeed_mps) : vmax);
      const bool arrived =
          (x_h - goal).norm() < kArriveDistance_m && (v_h - vh).norm() < kArriveSpeed_mps;
      if (arrived || t_in_phase >= def_.approach_timeout_s) {
        if (action_.kind == AvatarActionKind::Impact) {
          set_phase(AvatarPhase::Launch, t_s);
          launch_start_W_ = x_h;
          launch_touched_ = false;
          hand_->setLinearVelocity(to_bt(vh + d * action_.speed_mps));
          x_t_ = x_h;
          v_t_ = vh + d * action_.speed_mps;
          slack = true;
        } else if (action_.kind == AvatarActionKind::Pull) {
          set_phase(AvatarPhase::Grab, t_s);
        } else {
          set_phase(AvatarPhase::Press, t_s);
          press_t0_s_ = -1.0;
          // press target: surface + spring offset F/K + contact compression F/k_c
          frozen_goal_W_ = h + d * F * (1.0 / K_ + 1.0 / def_.contact_stiffness_Npm);
          frozen_valid_ = true;
        }
      }
      break;
    }

    case AvatarPhase::Press: {
      const double offset = F * (1.0 / K_ + 1.0 / def_.contact_stiffness_Npm);
      if (action_.follow) {
        track(h + d * offset, vh, kPressSpeed_mps);
      } else {
        track(frozen_goal_W_, Vec3::Zero(), kPressSpeed_mps);
      }
      // the press lasts duration_s from the first touch (or from approach_timeout_s into
      // the phase if the hand never arrives)
      if (press_t0_s_ < 0.0 && (touching_target_ || (!view.present && touching_))) press_t0_s_ = t_s;
      if (press_t0_s_ < 0.0 && t_in_phase >= def_.approach_timeout_s) press_t0_s_ = t_s;
      if (press_t0_s_ >= 0.0 && t_s - press_t0_s_ >= action_.duration_s) set_phase(AvatarPhase::BackOff, t_s);
      break;
    }

    case AvatarPhase::Launch: {
      // slack arm: the hand flies on its own momentum
      x_t_ = x_h;
      v_t_ = v_h;
      slack = true;
      // the arm stays slack through the whole impact (the contact alone decides its
      // impulse), and retracts once the hand has separated
      const double travelled = (x_h - launch_start_W_).dot(d);
      if (touching_target_) launch_touched_ = true;
      if ((launch_touched_ && !touching_) || travelled > kImpactStandoff_m + kLaunchOvershoot_m ||
          t_in_phase > 1.0) {
        set_phase(AvatarPhase::BackOff, t_s);
      }
      break;
    }

    case AvatarPhase::Grab: {
      // close around the ring without pressing it: stop just short of the surface
      const Vec3 goal = h - d * kGrabGap_m;
      track(goal, vh, kGrabSpeed_mps);
      if (touching_target_ ||
          ((x_h - goal).norm() < kGrabCloseDistance_m && (v_h - vh).norm() < 0.05) ||
          t_in_phase >= def_.approach_timeout_s) {
        gripping_ = true;
        anchor_B_ = view.R_WB.transpose() * (x_h - view.p_W_m);
        // pull target: anchor + spring offsets of arm and grip (steady pull force ≈ F)
        frozen_goal_W_ = x_h - d * F * (1.0 / K_ + 1.0 / K_grip_);
        frozen_valid_ = true;
        set_phase(AvatarPhase::Hold, t_s);
      }
      break;
    }

    case AvatarPhase::Hold: {
      const Vec3 anchor = view.p_W_m + view.R_WB * anchor_B_;
      const Vec3 v_anchor = view.v_W_mps + view.omega_W_radps.cross(anchor - view.p_W_m);
      const Vec3 goal = anchor - d * F * (1.0 / K_ + 1.0 / K_grip_);
      if (action_.follow) {
        track(goal, v_anchor, kPressSpeed_mps);
      } else {
        track(frozen_goal_W_, Vec3::Zero(), kPressSpeed_mps);
      }
      if (t_in_phase >= action_.duration_s) {
        gripping_ = false;
        set_phase(AvatarPhase::BackOff, t_s);
      }
      break;
    }

    case AvatarPhase::BackOff: {
      const Vec3 goal = h - d * def_.standoff_m;
      track(goal, vh, vmax);
      if ((x_h - goal).norm() < kArriveDistance_m) finish(t_s);
      break;
    }

    case AvatarPhase::Return:
    {
      // home, round the vehicle if it is in the way (moving with it while going round)
      const WayAround way = way_around(x_h, def_.home_W_m, view);
      if (way.near) {
        track(way.point_W_m, view.v_W_mps, std::min(vmax, kAroundSpeed_mps));
      } else {
        track(way.point_W_m, Vec3::Zero(), vmax);
      }
      if ((x_h - def_.home_W_m).norm() < kArriveDistance_m) finish(t_s);
      break;
    }
  }

  // arm: F = K (x_t − x) + D (v_t − v), capped
  if (slack) {
    F_arm_.setZero();
    capped_ = false;
  } else {
    const Vec3 Fa = K_ * (x_t_ - x_h) + D_ * (v_t_ - v_h);
    capped_ = Fa.norm() > def_.max_force_N;
    const bool pressing = phase_ == AvatarPhase::Press || phase_ == AvatarPhase::Hold;
    if (capped_ && pressing) {
      // a saturated push keeps its aim: the part across the push direction (which holds
      // the hand on the thin ring tube) has priority, the push along d gets the rest
      const Vec3 F_par = d * d.dot(Fa);
      const Vec3 F_perp = clamp_norm(Fa - F_par, def_.max_force_N);
      const double rest = std::sqrt(std::max(0.0, def_.max_force_N * def_.max_force_N - F_perp.squaredNorm()));
      F_arm_ = F_perp + clamp_norm(F_par, rest);
    } else {
      F_arm_ = clamp_norm(Fa, def_.max_force_N);
    }
  }
  Vec3 F_hand = F_arm_;

  // grip spring between the hand centre and the anchor on the vehicle
  F_grip_.setZero();
  if (gripping_ && view.present) {
    const Vec3 anchor = view.p_W_m + view.R_WB * anchor_B_;
    const Vec3 v_anchor = view.v_W_mps + view.omega_W_radps.cross(anchor - view.p_W_m);
    const Vec3 Fg_hand = K_grip_ * (anchor - x_h) + D_grip_ * (v_anchor - v_h);
    F_hand += Fg_hand;
    F_grip_ = -Fg_hand;
    grip.active = true;
    // the vehicle feels it where the hand holds the ring (its surface, toward the centre)
    grip.point_W_m = anchor + (view.R_WB * spec_.d) * def_.hand_radius_m;
    grip.F_on_vehicle_W_N = F_grip_;
  }
  hand_->applyCentralForce(to_bt(F_hand));

  // display body turns toward the hand
  const Vec3 to_hand = x_h - def_.body_W_m;
  body_yaw_ = std::atan2(to_hand.y(), to_hand.x());
  btTransform Tb;
  Tb.setIdentity();
  Tb.setOrigin(to_bt(def_.body_W_m + Vec3(0.0, 0.0, 0.5 * def_.body_height_m)));
  Tb.setBasis(to_bt_matrix(Rz(body_yaw_)));
  display_->setWorldTransform(Tb);
  return grip;
}

void Avatar::post_step(double /*t_s*/, const Vec3& contact_force_on_hand_W_N, bool touching_target,
                       bool touching_anything) {
  F_contact_ = contact_force_on_hand_W_N;
  touching_target_ = touching_target;
  touching_ = touching_anything;
}

}  // namespace phui

// Avatars against stack-controlled vehicles: a push at s3 (paper §9.1), an impact, a pull,
// the arm's force cap, two hands at once, and the event stream of a push.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "engine/avatar.hpp"
#include "engine/world.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui {
namespace {

struct Scene {
  World world;
  VehicleId vehicle;
  std::vector<AvatarId> avatars;
};

// A hovering stack-controlled vehicle at (0, 0, 1.5) that sees the exact state and tells
// its observer the wrench the rotors really produced (so the residual is the true external
// wrench through the observer's low-pass, nothing else).
void make_scene(Scene& s) {
  VehicleDef d;
  d.name = "uav";
  d.p_W_m = Vec3(0.0, 0.0, 1.5);
  d.trajectory.position_W_m = d.p_W_m;
  d.sensors.mode = SensorMode::Truth;
  d.nominal.observer.use_measured_wrench = true;
  const auto v = s.world.add_vehicle(d);
  ASSERT_TRUE(v) << v.error();
  s.vehicle = v.value();
}

AvatarId add_hand(Scene& s, const std::string& name, const Vec3& home, double max_force_N = 30.0) {
  AvatarDef ad;
  ad.name = name;
  ad.home_W_m = home;
  ad.max_force_N = max_force_N;
  const auto a = s.world.add_avatar(ad);
  EXPECT_TRUE(a) << a.error();
  s.avatars.push_back(a.value());
  return a.value();
}

int n_active(const VehicleSnapshot& v) {
  int n = 0;
  for (int i = 0; i < v.n_sensors; ++i) n += v.ring_reading[i].active ? 1 : 0;
  return n;
}

TEST(Avatar, PushAtS3OfAHoveringVehicle) {
  Scene s;
  make_scene(s);
  const AvatarId hand = add_hand(s, "human", Vec3(0.0, 0.7, 1.5));
  AvatarAction push;
  push.kind = AvatarActionKind::PushSensor;
  push.vehicle = s.vehicle;
  push.sensor = 3;
  push.force_N = 2.0;
  push.duration_s = 3.0;
  push.follow = true;
  push.start_s = 0.5;
  ASSERT_EQ(s.world.act(hand, push), "");

  World& w = s.world;
  const VehicleSnapshot& v = w.vehicle(s.vehicle);
  const AvatarSnapshot& a = w.avatar(hand);
  const VehicleParams& P = w.vehicle_def(s.vehicle).nominal;
  const Vec3 N3 = P.ring.sensors[2].normal_B;
  const double dt_ctrl = 1.0 / P.control_rate_Hz;
  const double decay = std::exp(-P.observer.K_I[0] * dt_ctrl);

  // first-order low-pass of the true external force, sampled like the observer: the mean
  // of the physics steps since the last tick, held over the tick (residual_observer.hpp)
  Vec3 lp_W = Vec3::Zero(), acc_W = Vec3::Zero();
  int acc_n = 0;
  double max_residual_err = 0.0;

  double t_touch = -1.0, t_active = -1.0, t_split = -1.0;
  double F_sum = 0.0, t_window0 = -1.0;
  Vec3 v_hand0 = Vec3::Zero(), v_hand1 = Vec3::Zero();
  double t_window1 = 0.0;
  int window_n = 0;
  while (w.time_s() < 4.5) {
    w.step();
    acc_W += v.ext_true.F_W_N;
    ++acc_n;
    if (v.control_tick) {
      lp_W = decay * lp_W + (1.0 - decay) * acc_W / acc_n;
      acc_W.setZero();
      acc_n = 0;
      const Vec3 r_W = R_WH_of(v.measurement.R_WB) * v.telemetry.residual.head<3>();
      max_residual_err = std::max(max_residual_err, (r_W - lp_W).norm());
    }
    // the ring pipeline: only s3 is ever pressed, and its reading is its force's threshold
    for (int i = 0; i < v.n_sensors; ++i) {
      if (i != 2) {
        ASSERT_FALSE(v.ring_reading[i].active) << "s" << i + 1 << " at t = " << w.time_s();
      }
    }
    ASSERT_EQ(v.ring_reading[2].active, v.ring_force_N[2] > P.ring.sensors[2].activation_N);
    if (t_touch < 0.0 && a.in_contact) t_touch = w.time_s();
    if (t_active < 0.0 && v.ring_reading[2].active) t_active = w.time_s();
    if (t_split < 0.0 && v.control_tick && v.telemetry.split.n_active == 1) {
      t_split = w.time_s();
      // an active button makes the split explain the residual by f N_3, f >= F_sa (§5.2)
      EXPECT_EQ(v.telemetry.split.sensor[0], 2);
      const Vec3 F = v.telemetry.split.F_int_B[0];
      EXPECT_NEAR(F.normalized().dot(N3), 1.0, 1e-9);
      EXPECT_GE(F.norm(), P.ring.sensors[2].activation_N - 1e-9);
    }
    // steady push: the last 1.5 s of the press
    if (a.phase == AvatarPhase::Press && t_touch > 0.0 && w.time_s() > t_touch + 1.5) {
      if (t_window0 < 0.0) {
        t_window0 = w.time_s();
        v_hand0 = a.hand_v_W_mps;
      }
      F_sum += v.int_true.F_W_N.dot(v.R_WB * N3);
      ++window_n;
      v_hand1 = a.hand_v_W_mps;
      t_window1 = w.time_s();
    }
  }
  ASSERT_GT(t_touch, 0.5);
  ASSERT_GT(t_active, 0.0);
  ASSERT_GT(window_n, 1000);
  // the button state reaches the stack at its next control tick (readout 1 kHz, stack 500 Hz)
  EXPECT_LE(t_split - t_active, dt_ctrl + 1e-9);
  // the residual is the true external force through the observer's low-pass: the only
  // differences are the observer's trapezoidal thrust direction against Bullet's
  // pre-step one, O(ω dt ρ) ≈ 1e-3 N at the attitude rates of a push
  EXPECT_LT(max_residual_err, 0.02);
  // steady contact force. On the hand: F_arm − F_c = m_h a_h with F_arm = F + (K/k_c)(F − F_c)
  // + D (v_t − v_h) (target offset F (1/K + 1/k_c), compression F_c/k_c). Averaged over the
  // window, m_h a_h = m_h Δv_h / T and the damping term averages out (bounded relative
  // position), so mean F_c = F − m_h Δv_h / T / (1 + K/k_c), along N_3.
  const AvatarDef ad;
  const double T = t_window1 - t_window0;
  const double dv = (v_hand1 - v_hand0).dot(-Vec3::UnitY());
  const double F_expected = 2.0 - ad.hand_mass_kg * dv / T / (1.0 + ad.stiffness_Npm / ad.contact_stiffness_Npm);
  EXPECT_NEAR(F_sum / window_n, F_expected, 0.1) << "mean contact force along N_3";
}

TEST(Avatar, ImpactProducesAShortContactWithTheImpulseOfACollision) {
  Scene s;
  make_scene(s);
  const AvatarId hand = add_hand(s, "boxer", Vec3(0.7, 0.0, 1.5));
  AvatarAction hit;
  hit.kind = AvatarActionKind::Impact;
  hit.vehicle = s.vehicle;
  hit.angle_rad = 0.0;  // s1, radial through the CoM: no rotation
  hit.speed_mps = 1.0;
  hit.start_s = 0.3;
  ASSERT_EQ(s.world.act(hand, hit), "");
  World& w = s.world;
  const VehicleSnapshot& v = w.vehicle(s.vehicle);
  const AvatarSnapshot& a = w.avatar(hand);
  double J = 0.0;  // impulse on the vehicle along −x (the hit direction)
  int contact_steps = 0, contacts_began = 0;
  bool s1_pressed = false, finished = false;
  double v_rel = 0.0;
  std::vector<WorldEvent> events;
  while (w.time_s() < 2.5) {
    const double v_rel_before = (a.hand_v_W_mps - v.v_W_mps).dot(-Vec3::UnitX());
    w.step();
    w.drain_events(events);
    for (const WorldEvent& e : events) {
      if (e.kind == WorldEventKind::ContactBegan && e.partner.kind == ContactPartnerKind::Avatar) ++contacts_began;
      if (e.kind == WorldEventKind::ActionFinished && e.action == AvatarActionKind::Impact) finished = true;
    }
    events.clear();
    if (v.int_true.F_W_N.norm() > 0.0) {
      if (contact_steps == 0) v_rel = v_rel_before;  // approach speed just before the touch
      ++contact_steps;
      J += v.int_true.F_W_N.dot(-Vec3::UnitX()) * w.dt_s();
    }
    s1_pressed = s1_pressed || v.ring_reading[0].active;
  }
  const AvatarDef ad;
  const double m_v = w.vehicle_def(s.vehicle).nominal.mass_kg;
  const double mu = ad.hand_mass_kg * m_v / (ad.hand_mass_kg + m_v);  // reduced mass, radial hit
  // Kelvin–Voigt contact (k_c, d_c): the contact lasts about half a damped period,
  // π / (ω_n sqrt(1 − ζ²)), ω_n = sqrt(k_c/μ), ζ = d_c / (2 sqrt(k_c μ)); it ends when the
  // force reaches zero, a little earlier (between a quarter and a half period).
  const double wn = std::sqrt(ad.contact_stiffness_Npm / mu);
  const double zeta = ad.contact_damping_Nspm / (2.0 * std::sqrt(ad.contact_stiffness_Npm * mu));
  const double half_period_s = kPi / (wn * std::sqrt(1.0 - zeta * zeta));
  EXPECT_EQ(contacts_began, 1) << "one short contact, then the hand is gone";
  EXPECT_GT(contact_steps * w.dt_s(), 0.5 * half_period_s);
  EXPECT_LE(contact_steps * w.dt_s(), half_period_s + 2e-3);
  // a collision's impulse lies between the plastic and the elastic one: (1 + e) μ v_rel;
  // 5 % slack for the thrust and arm forces the contact does not see (hover ±, 20 ms)
  EXPECT_GT(v_rel, 0.95);
  EXPECT_GE(J, 0.95 * mu * v_rel);
  EXPECT_LE(J, 2.0 * mu * v_rel);
  EXPECT_TRUE(s1_pressed);
  EXPECT_TRUE(finished);
  EXPECT_EQ(a.phase, AvatarPhase::Idle);
}

TEST(Avatar, PullOutwardPressesTheFarSide) {
  Scene s;
  make_scene(s);
  const AvatarId hand = add_hand(s, "puller", Vec3(0.0, 0.7, 1.5));
  AvatarAction pull;
  pull.kind = AvatarActionKind::Pull;
  pull.vehicle = s.vehicle;
  pull.angle_rad = kPi / 2;  // grab the ring at s3 and pull it outward (+y)
  pull.force_N = 2.0;
  pull.duration_s = 1.5;
  pull.follow = true;
  pull.start_s = 0.3;
  ASSERT_EQ(s.world.act(hand, pull), "");
  World& w = s.world;
  const VehicleSnapshot& v = w.vehicle(s.vehicle);
  const AvatarSnapshot& a = w.avatar(hand);
  int hold_steps = 0, s7_steps = 0;
  double F_out = 0.0;
  bool held = false;
  while (w.time_s() < 4.0) {
    w.step();
    if (a.phase == AvatarPhase::Hold) held = true;
    if (held && a.phase != AvatarPhase::Hold) break;
    ASSERT_FALSE(v.ring_reading[2].active) << "the grab does not press s3, t = " << w.time_s();
    if (a.phase != AvatarPhase::Hold) continue;
    ++hold_steps;
    // the grip pulls along +y = N_7: all of it lands on s7 (and nothing else is pressed)
    F_out += v.int_true.F_W_N.dot(v.R_WB * Vec3::UnitY());
    if (v.ring_force_N[6] > 0.6) {
      ++s7_steps;
      EXPECT_TRUE(v.ring_reading[6].active);
      EXPECT_EQ(n_active(v), 1);
    }
  }
  ASSERT_GT(hold_steps, 1400);
  EXPECT_GT(s7_steps, hold_steps * 3 / 4) << "s7 carries the pull most of the time";
  // mean pull within the impedance model's reach of 2 N (the vehicle yields toward the hand)
  EXPECT_NEAR(F_out / hold_steps, 2.0, 0.5);
  EXPECT_TRUE(a.gripping == false);
}

// A push on the far side from where the person stands: the hand goes round the ring, never
// over it. Before way_around_vehicle it went straight through, hit the ring from outside
// at the reach speed (~1 m/s, contact forces of tens of N) and dragged it along.
// Bound: while reaching and going home, the hand's centre stays outside the ring seen
// from above (ring radius + tube radius + hand radius from the vehicle's centre).
TEST(Avatar, PushOnTheFarSideGoesRoundTheVehicle) {
  Scene s;
  make_scene(s);
  const Vec3 home(0.3, -0.9, 1.5);  // in front of s7, not s3
  const AvatarId hand = add_hand(s, "human", home);
  AvatarAction push;
  push.kind = AvatarActionKind::PushSensor;
  push.vehicle = s.vehicle;
  push.sensor = 3;  // +y: the far side
  push.force_N = 2.0;
  push.duration_s = 1.0;
  push.follow = true;
  push.start_s = 0.2;
  ASSERT_EQ(s.world.act(hand, push), "");
  AvatarAction back;
  back.kind = AvatarActionKind::Retreat;
  back.start_s = 5.0;
  ASSERT_EQ(s.world.act(hand, back), "");
  World& w = s.world;
  const VehicleSnapshot& v = w.vehicle(s.vehicle);
  const AvatarSnapshot& a = w.avatar(hand);
  const RingParams& ring = w.vehicle_def(s.vehicle).nominal.ring;
  const double keep_out = ring.radius_m + ring.tube_radius_m + AvatarDef{}.hand_radius_m;
  double min_r = 1e9;
  int contact_steps_on_the_way = 0, s3_steps = 0, other_steps = 0;
  bool pressed = false, back_home = false;
  while (w.time_s() < 8.0) {
    w.step();
    const Vec3 rel = a.hand_p_W_m - v.p_W_m;
    const bool on_the_way = a.phase == AvatarPhase::Reach || a.phase == AvatarPhase::Return;
    if (on_the_way) {
      min_r = std::min(min_r, std::hypot(rel.x(), rel.y()));
      contact_steps_on_the_way += a.in_contact ? 1 : 0;
    }
    if (a.phase == AvatarPhase::Press) pressed = true;
    if (v.ring_reading[2].active) ++s3_steps;
    for (int i = 0; i < v.n_sensors; ++i) other_steps += (i != 2 && v.ring_reading[i].active) ? 1 : 0;
    if (pressed && a.phase == AvatarPhase::Idle && w.time_s() > 5.0) {
      back_home = (a.hand_p_W_m - home).norm() < 0.02;
      break;
    }
  }
  EXPECT_TRUE(pressed);
  EXPECT_TRUE(back_home);
  EXPECT_EQ(contact_steps_on_the_way, 0);
  EXPECT_GT(min_r, keep_out);
  EXPECT_GT(s3_steps, 800) << "the 1 s press lands on s3";
  // a neighbour may flicker at the touch: the hand's friction (μ = 0.1) tilts the force
  // by up to 6°, which gives a neighbour 14 % of it, above its 0.5 N threshold only during
  // the touch's force spike (~10 N for a few ms), never in the 2 N press itself
  EXPECT_LT(other_steps, 20);
}

// way_around_vehicle on its own: straight when the way is clear, out and round otherwise,
// the shorter way round, and straight to goals it cannot go round to.
TEST(Avatar, WayAroundVehicleGoesRoundTheShorterSide) {
  const Vec3 c(1.0, 2.0, 1.5);
  const double keep = 0.4;
  // radial approach to a goal outside the circle: straight
  const Vec3 near_goal = c + Vec3(0.45, 0.0, 0.0);
  WayAround w = way_around_vehicle(c + Vec3(1.5, 0.0, 0.0), near_goal, c, keep);
  EXPECT_EQ(w.point_W_m, near_goal);
  EXPECT_FALSE(w.near);
  // far side, hand a little on the −y side: round by −y, 0.3 rad at most, on the circle
  const Vec3 far_goal = c + Vec3(-0.45, 0.0, 0.0);
  w = way_around_vehicle(c + Vec3(0.5, -0.05, 0.0), far_goal, c, keep);
  const Vec3 r = w.point_W_m - c;
  EXPECT_NEAR(std::hypot(r.x(), r.y()), keep + 0.08, 1e-12);
  EXPECT_LT(r.y(), 0.0);
  EXPECT_NEAR(std::atan2(r.y(), r.x()), std::atan2(-0.05, 0.5) - 0.3, 1e-12);
  EXPECT_TRUE(w.near);
  // … and by +y from the +y side
  w = way_around_vehicle(c + Vec3(0.5, 0.05, 0.0), far_goal, c, keep);
  EXPECT_GT((w.point_W_m - c).y(), 0.0);
  // from far away, toward the circle (not yet near it)
  w = way_around_vehicle(c + Vec3(2.0, -0.1, 0.0), far_goal, c, keep);
  EXPECT_FALSE(w.near);
  EXPECT_NEAR(std::hypot((w.point_W_m - c).x(), (w.point_W_m - c).y()), keep + 0.08, 1e-12);
  // inside the inner half of the margin: straight out first, at the hand's height
  const Vec3 inside = c + Vec3(0.0, 0.41, 0.1);
  w = way_around_vehicle(inside, c + Vec3(0.0, -0.45, 0.0), c, keep);
  EXPECT_NEAR((w.point_W_m - c).x(), 0.0, 1e-12);
  EXPECT_NEAR((w.point_W_m - c).y(), keep + 0.08, 1e-12);
  EXPECT_EQ(w.point_W_m.z(), inside.z());
  // a goal inside the circle (on the body) or no keep-out: the goal itself
  EXPECT_EQ(way_around_vehicle(c + Vec3(1.0, 0.0, 0.0), c + Vec3(-0.1, 0.0, 0.3), c, keep).point_W_m,
            c + Vec3(-0.1, 0.0, 0.3));
  EXPECT_EQ(way_around_vehicle(c + Vec3(1.0, 0.0, 0.0), far_goal, c, 0.0).point_W_m, far_goal);
}

TEST(Avatar, ArmForceIsCappedAndSoIsTheSteadyContact) {
  Scene s;
  make_scene(s);
  const double cap = 4.0;
  const AvatarId hand = add_hand(s, "strong", Vec3(0.0, 0.7, 1.5), cap);
  AvatarAction push;
  push.kind = AvatarActionKind::PushSensor;
  push.vehicle = s.vehicle;
  push.sensor = 3;
  push.force_N = 8.0;  // asks for twice what the arm may give
  push.duration_s = 2.0;
  push.follow = true;
  push.start_s = 0.3;
  ASSERT_EQ(s.world.act(hand, push), "");
  World& w = s.world;
  const VehicleSnapshot& v = w.vehicle(s.vehicle);
  const AvatarSnapshot& a = w.avatar(hand);
  double max_arm = 0.0, F_sum = 0.0, F_arm_sum = 0.0, t0 = -1.0, t1 = 0.0;
  Vec3 vh0 = Vec3::Zero(), vh1 = Vec3::Zero();
  int n = 0, n_capped = 0;
  double t_touch = -1.0;
  while (w.time_s() < 3.5) {
    w.step();
    max_arm = std::max(max_arm, a.arm_force_W_N.norm());
    if (t_touch < 0.0 && a.in_contact) t_touch = w.time_s();
    if (a.phase != AvatarPhase::Press || t_touch < 0.0 || w.time_s() < t_touch + 0.5) continue;
    if (t0 < 0.0) {
      t0 = w.time_s();
      vh0 = a.hand_v_W_mps;
    }
    t1 = w.time_s();
    vh1 = a.hand_v_W_mps;
    const Vec3 d_W = v.R_WB * w.vehicle_def(s.vehicle).nominal.ring.sensors[2].normal_B;
    F_sum += v.int_true.F_W_N.dot(d_W);
    F_arm_sum += a.arm_force_W_N.dot(d_W);
    n_capped += a.arm_force_capped ? 1 : 0;
    ++n;
  }
  ASSERT_GT(n, 1000);
  EXPECT_LE(max_arm, cap * (1.0 + 1e-12));
  EXPECT_GT(n_capped, n * 9 / 10) << "the arm is saturated while it asks for 8 N";
  // what reaches the ring is the capped arm force less the hand's inertia (Newton on the
  // hand along the push, averaged: m_h Δv_h / T), so it stays below the cap; part of the
  // cap holds the hand on the tube (across the push), the rest pushes
  const double m_h = AvatarDef{}.hand_mass_kg;
  const double F_expected = F_arm_sum / n - m_h * (vh1 - vh0).dot(-Vec3::UnitY()) / (t1 - t0);
  EXPECT_NEAR(F_sum / n, F_expected, 0.02 * cap);
  EXPECT_LE(F_sum / n, cap);
  EXPECT_GT(F_sum / n, 0.6 * cap);
}

TEST(Avatar, TwoHandsAtS4AndS6PressTheirOwnButtons) {
  Scene s;
  make_scene(s);
  const VehicleParams& P = s.world.vehicle_def(s.vehicle).nominal;
  AvatarAction push;
  push.kind = AvatarActionKind::PushSensor;
  push.vehicle = s.vehicle;
  push.force_N = 1.5;
  push.duration_s = 1.5;
  push.follow = true;
  push.start_s = 0.3;
  for (const int sensor : {4, 6}) {
    const Vec3 p = P.ring.sensors[sensor - 1].position_B_m;
    const AvatarId h = add_hand(s, "hand" + std::to_string(sensor), Vec3(0.0, 0.0, 1.5) + 2.0 * p);
    push.sensor = sensor;
    ASSERT_EQ(s.world.act(h, push), "");
  }
  World& w = s.world;
  const VehicleSnapshot& v = w.vehicle(s.vehicle);
  int both = 0, only_both = 0, both_ticks = 0, split_two = 0;
  while (w.time_s() < 3.0) {
    w.step();
    // paper §9.1: two contacts at once; each hand presses its own button (superposition),
    // the one between them (s5) stays free although the resultant points along N_5
    ASSERT_FALSE(v.ring_reading[4].active) << "t = " << w.time_s();
    if (v.ring_reading[3].active && v.ring_reading[5].active) {
      ++both;
      only_both += n_active(v) == 2 ? 1 : 0;
      if (v.control_tick) {
        ++both_ticks;
        split_two += v.telemetry.split.n_active == 2 ? 1 : 0;
      }
    }
  }
  EXPECT_GT(both, 1000);
  // at the first touch the squeezed vehicle slides under both hands and friction tilts
  // each force toward the neighbours (s3, s7) for a few ms; otherwise exactly s4 and s6
  EXPECT_GT(only_both, both * 95 / 100);
  EXPECT_GT(split_two, both_ticks * 95 / 100) << "the stack sees the same two buttons";
}

TEST(Avatar, PushProducesAnOrderedEventStream) {
  Scene s;
  make_scene(s);
  const AvatarId hand = add_hand(s, "human", Vec3(0.0, 0.7, 1.5));
  AvatarAction push;
  push.kind = AvatarActionKind::PushSensor;
  push.vehicle = s.vehicle;
  push.sensor = 3;
  push.duration_s = 0.5;
  push.follow = true;
  ASSERT_EQ(s.world.act(hand, push), "");
  s.world.step_for(2.5);
  std::vector<WorldEvent> ev;
  s.world.drain_events(ev);
  EXPECT_TRUE(s.world.events().empty()) << "drained";
  // the first of each kind, in time order
  auto first = [&](WorldEventKind k, bool active = true) {
    for (const WorldEvent& e : ev) {
      if (e.kind == k && (k != WorldEventKind::ButtonChanged || (e.sensor == 3 && e.active == active))) return e.t_s;
    }
    return -1.0;
  };
  const double started = first(WorldEventKind::ActionStarted);
  const double began = first(WorldEventKind::ContactBegan);
  const double on = first(WorldEventKind::ButtonChanged, true);
  const double off = first(WorldEventKind::ButtonChanged, false);
  const double ended = first(WorldEventKind::ContactEnded);
  const double finished = first(WorldEventKind::ActionFinished);
  ASSERT_GE(started, 0.0);
  EXPECT_LE(started, began);
  EXPECT_LE(began, on);
  EXPECT_LT(on, off);
  EXPECT_LE(off, ended);
  EXPECT_LT(ended, finished);
  EXPECT_NEAR(off - on, 0.5, 0.1) << "the press lasts its duration from the first touch";
  for (const WorldEvent& e : ev) {
    if (e.kind == WorldEventKind::ContactBegan || e.kind == WorldEventKind::ButtonChanged) {
      EXPECT_EQ(e.vehicle, s.vehicle);
    }
    if (e.kind == WorldEventKind::ContactBegan) {
      EXPECT_EQ(e.partner.kind, ContactPartnerKind::Avatar);
      EXPECT_EQ(e.partner.avatar, hand);
    }
  }
}

}  // namespace
}  // namespace phui

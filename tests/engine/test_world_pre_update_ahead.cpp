// WorldDef::pre_update_ahead (here Always against Never): each vehicle's pre-update of the next step (pre-step state,
// motors, rotor forces, disturbances, drag) runs at the end of its post-update instead of
// in a pass at the start of the next step. It must change nothing: two worlds, one with it
// and one without, stepped side by side through everything that can come between two
// steps — commands for a vehicle (manual rotor speeds, a disturbance added and cleared,
// disarm and re-arm, new params, a new trajectory), a vehicle added and one removed, and
// finally an avatar added (whose grip forces must go before the rotors') — have the same
// world hash after every step and the same events. The run must contain vehicle–vehicle
// contacts (the crossing pairs of the stress layout bump), so that the contact lists the
// ahead pre-update no longer clears at the step's start are compared too.
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "engine/scenario_world.hpp"
#include "engine/stress_world.hpp"
#include "engine/world.hpp"

namespace phui {
namespace {

struct Pair {
  std::unique_ptr<World> ahead, plain;
  std::vector<VehicleId> ids;  // equal in both (same adds in the same order)
};

Pair make_pair_of_worlds(int threads) {
  StressConfig c;
  c.vehicles = 12;  // 4 columns: 3 crossing pairs, 3 circling, 3 hovering
  c.avatars = 0;
  c.spacing_m = 1.5;  // the crossing pairs' rings meet after ~2.2 s
  c.seed = 5;
  const Result<Scenario> sc = make_stress_scenario(c);
  EXPECT_TRUE(sc.ok()) << sc.error();
  Pair p;
  for (const bool ahead : {true, false}) {
    WorldDef d = sc.value().world;
    d.threads = threads;
    d.parallel_min_items = 0;
    d.pre_update_ahead = ahead ? PreUpdateAhead::Always : PreUpdateAhead::Never;
    auto w = std::make_unique<World>(d);
    std::vector<VehicleId> ids;
    for (std::size_t i = 0; i < sc.value().vehicles.size(); ++i) {
      const Result<VehicleId> id = add_scenario_vehicle(*w, sc.value().vehicles[i], i);
      EXPECT_TRUE(id.ok()) << id.error();
      ids.push_back(id.value());
    }
    VehicleDef manual;  // a manually driven vehicle, for set_manual_rotor_speeds
    manual.name = "manual";
    manual.control = VehicleControl::Manual;
    manual.p_W_m = Vec3(-3.0, -3.0, 1.0);
    const Result<VehicleId> m = w->add_vehicle(manual);
    EXPECT_TRUE(m.ok()) << m.error();
    ids.push_back(m.value());
    (ahead ? p.ahead : p.plain) = std::move(w);
    p.ids = ids;
  }
  return p;
}

// the same call on both worlds; both must accept it
template <class F>
void on_both(Pair& p, F&& f) {
  EXPECT_EQ(f(*p.ahead), "");
  EXPECT_EQ(f(*p.plain), "");
}

void run_side_by_side(int threads) {
  Pair p = make_pair_of_worlds(threads);
  const VehicleId v1 = p.ids[1], v2 = p.ids[2], v3 = p.ids[3], v6 = p.ids[6], manual = p.ids.back();
  std::vector<WorldEvent> ea, eb;
  int64_t differing = 0, vehicle_contacts = 0;
  for (int k = 0; k < 3200; ++k) {
    switch (k) {
      case 300:
        on_both(p, [&](World& w) { return w.set_manual_rotor_speeds(manual, {700.0, 700.0, 700.0, 700.0}); });
        break;
      case 500: {
        ConstantWrench cw;
        cw.F_N = Vec3(1.0, -0.5, 0.2);
        on_both(p, [&](World& w) { return w.add_disturbance(v1, cw); });
        break;
      }
      case 700:
        on_both(p, [&](World& w) { return w.set_armed(v2, false); });
        break;
      case 720:
        on_both(p, [&](World& w) { return w.set_armed(v2, true); });
        break;
      case 900: {
        VehicleParams np = p.ahead->vehicle_def(v3).nominal;
        np.mass_kg *= 1.1;
        on_both(p, [&](World& w) { return w.set_params(v3, np); });
        break;
      }
      case 1000: {
        TrajectorySpec ts;
        ts.position_W_m = p.ahead->vehicle(v6).p_W_m + Vec3(0.3, 0.0, 0.2);
        on_both(p, [&](World& w) { return w.set_trajectory(v6, ts); });
        break;
      }
      case 1200:
        on_both(p, [&](World& w) { return w.clear_disturbances(v1); });
        break;
      case 1400: {
        VehicleDef extra;
        extra.name = "extra";
        extra.p_W_m = Vec3(-3.0, 3.0, 1.2);
        extra.trajectory.position_W_m = extra.p_W_m;
        const Result<VehicleId> a = p.ahead->add_vehicle(extra), b = p.plain->add_vehicle(extra);
        ASSERT_TRUE(a.ok() && b.ok());
        break;
      }
      case 1600:
        EXPECT_TRUE(p.ahead->remove_vehicle(p.ids[10]));
        EXPECT_TRUE(p.plain->remove_vehicle(p.ids[10]));
        break;
      case 2600: {  // from here on there are avatars: the pre-update runs the normal way
        AvatarDef ad;
        ad.name = "pusher";
        ad.home_W_m = p.ahead->vehicle(v6).p_W_m + Vec3(0.8, 0.0, 0.0);
        const Result<AvatarId> a = p.ahead->add_avatar(ad), b = p.plain->add_avatar(ad);
        ASSERT_TRUE(a.ok() && b.ok());
        AvatarAction act;
        act.kind = AvatarActionKind::PushSensor;
        act.vehicle = v6;
        act.sensor = 1;
        act.start_s = p.ahead->time_s();
        act.force_N = 2.0;
        EXPECT_EQ(p.ahead->act(a.value(), act), "");
        EXPECT_EQ(p.plain->act(b.value(), act), "");
        break;
      }
      default:
        break;
    }
    p.ahead->step();
    p.plain->step();
    if (p.ahead->state_hash() != p.plain->state_hash()) ++differing;
    ea.clear();
    eb.clear();
    p.ahead->drain_events(ea);
    p.plain->drain_events(eb);
    ASSERT_EQ(ea.size(), eb.size()) << "step " << k;
    for (std::size_t i = 0; i < ea.size(); ++i) {
      EXPECT_EQ(ea[i].kind, eb[i].kind);
      EXPECT_EQ(ea[i].vehicle, eb[i].vehicle);
      EXPECT_EQ(ea[i].partner.kind, eb[i].partner.kind);
      EXPECT_EQ(ea[i].sensor, eb[i].sensor);
      if (ea[i].kind == WorldEventKind::ContactBegan && ea[i].partner.kind == ContactPartnerKind::Vehicle)
        ++vehicle_contacts;
    }
  }
  EXPECT_EQ(differing, 0) << threads << " threads";
  EXPECT_GT(vehicle_contacts, 0) << "the crossing pairs never bumped";
  // the ahead path was really taken (and undone for the commands and the avatar), and the
  // other world never took it
  EXPECT_GT(p.ahead->pre_updates_ahead(), 2000 * 12);
  EXPECT_GE(p.ahead->pre_updates_undone(), 6 + 12);
  EXPECT_EQ(p.plain->pre_updates_ahead(), 0);
  EXPECT_EQ(p.plain->pre_updates_undone(), 0);
}

TEST(WorldPreUpdateAhead, SameResultsAsThePassAtTheStepsStartOneThread) { run_side_by_side(1); }
TEST(WorldPreUpdateAhead, SameResultsAsThePassAtTheStepsStartTwoThreads) { run_side_by_side(2); }

// the default runs ahead with threads only
TEST(WorldPreUpdateAhead, DefaultRunsAheadWithThreadsOnly) {
  for (const int threads : {1, 2}) {
    WorldDef d;
    d.threads = threads;
    d.parallel_min_items = 0;
    World w(d);
    VehicleDef v;
    v.name = std::string(1, 'v');  // not = "v": GCC 12's -Wrestrict false positive (PR105329)
    v.p_W_m = Vec3(0.0, 0.0, 1.0);
    ASSERT_TRUE(w.add_vehicle(v).ok());
    w.step_for(0.01);
    if (threads == 1) {
      EXPECT_EQ(w.pre_updates_ahead(), 0);
    } else {
      EXPECT_EQ(w.pre_updates_ahead(), 9) << "every step but the first";
    }
  }
}

}  // namespace
}  // namespace phui

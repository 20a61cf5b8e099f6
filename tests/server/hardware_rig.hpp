#pragma once
// HardwareRig: the whole hardware path on loopback, in lockstep — the vehicle emulator
// (engine plant + PX4-like flight controller + ring companion + motion capture) behind
// its MAVLink face, and the ground side's HardwareLink (MavlinkBackend + Stack +
// failsafe), both on 127.0.0.1 with ephemeral ports. One tick: the emulator advances to
// t (sending its telemetry on the way), then the HardwareLink ticks at t. Sim time is the
// only clock, so assertions are about sim-time quantities, never about machine speed.
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "engine/vehicle_emulator.hpp"
#include "server/mavlink/emulator_link.hpp"
#include "server/mavlink/hardware_link.hpp"
#include "server/mavlink/mavlink_backend.hpp"

namespace phui::test {

inline VehicleEmulatorDef default_emulator_def() {
  VehicleEmulatorDef d;
  d.vehicle.name = "emulated";
  d.world.seed = 7;
  return d;
}

struct HardwareRig {
  std::unique_ptr<VehicleEmulator> emu;
  std::unique_ptr<mavlink::EmulatorLink> elink;
  std::unique_ptr<mavlink::HardwareLink> hw;
  std::vector<mavlink::LinkEvent> events;
  std::vector<EmulatorEvent> emu_events;
  double t = 0.0;
  double dt = 0.002;  // the stack's 500 Hz

  explicit HardwareRig(const VehicleEmulatorDef& def = default_emulator_def(),
                       mavlink::MavlinkBackendConfig bcfg = {}, mavlink::HardwareLinkConfig hcfg = {}) {
    emu = std::make_unique<VehicleEmulator>(def);
    t = emu->time_s();
    dt = 1.0 / def.vehicle.nominal.control_rate_Hz;
    // ground side first: its ports are where the emulator sends
    mavlink::UdpConfig uc;
    uc.bind = {"127.0.0.1", 0};
    auto udp = mavlink::UdpTransport::open(uc);
    EXPECT_TRUE(udp.ok()) << udp.error();
    mavlink::MocapReceiverConfig mc;
    mc.bind = {"127.0.0.1", 0};
    auto mocap = mavlink::MocapUdpReceiver::open(mc);
    EXPECT_TRUE(mocap.ok()) << mocap.error();
    mavlink::EmulatorLinkConfig ec;
    ec.send_to = {"127.0.0.1", udp.value()->local_port()};
    ec.listen = {"127.0.0.1", 0};
    ec.mocap_to = mavlink::UdpEndpoint{"127.0.0.1", mocap.value()->local_port()};
    auto el = mavlink::EmulatorLink::open(ec, *emu);
    EXPECT_TRUE(el.ok()) << el.error();
    elink = std::move(el).value();
    udp.value()->set_peer({"127.0.0.1", elink->local_port()});
    bcfg.name = "emulated";
    auto backend = std::make_unique<mavlink::MavlinkBackend>(bcfg, def.vehicle.nominal, std::move(udp).value(),
                                                             std::move(mocap).value());
    hw = std::make_unique<mavlink::HardwareLink>(hcfg, def.vehicle.nominal, std::move(backend));
  }

  // One lockstep tick. With the emulator's link killed, its physics still runs.
  void tick() {
    t += dt;
    if (elink) elink->step_to(t);
    else if (emu) emu->step_to(t);
    hw->tick(t);
    hw->drain_events(events);
    if (emu) emu->drain_events(emu_events);
  }
  void run_for(double seconds) {
    const int n = static_cast<int>(std::lround(seconds / dt));
    for (int i = 0; i < n; ++i) tick();
  }
  // Runs until pred() or `limit_s` more seconds; true if pred() held.
  template <class Pred>
  bool run_until(Pred pred, double limit_s) {
    const double end = t + limit_s;
    while (t < end) {
      tick();
      if (pred()) return true;
    }
    return false;
  }

  const mavlink::LinkEvent* find(mavlink::LinkEventKind k, uint16_t command = 0, double after_s = -1e300) const {
    for (const auto& e : events)
      if (e.kind == k && (command == 0 || e.command == command) && e.t_s >= after_s) return &e;
    return nullptr;
  }
  int index_of(mavlink::LinkEventKind k, uint16_t command = 0, double after_s = -1e300) const {
    for (size_t i = 0; i < events.size(); ++i)
      if (events[i].kind == k && (command == 0 || events[i].command == command) && events[i].t_s >= after_s)
        return static_cast<int>(i);
    return -1;
  }
  const EmulatorEvent* find_emu(const std::string& prefix, double after_s = -1e300) const {
    for (const auto& e : emu_events)
      if (e.what.rfind(prefix, 0) == 0 && e.t_s >= after_s) return &e;
    return nullptr;
  }
  std::string event_list() const {
    std::string s;
    for (const auto& e : events)
      s += std::to_string(e.t_s) + " " + mavlink::to_string(e.kind) + " " + std::to_string(e.command) + " " +
           e.detail + "\n";
    return s;
  }
};

}  // namespace phui::test

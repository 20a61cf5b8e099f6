// `phui emulate-vehicle` as a separate process on loopback (127.0.0.1), in real time:
// the ground side's HardwareLink sees it as a vehicle, and killing the process (SIGKILL)
// triggers the link-loss path. Waits are bounded generously; the latency is checked
// against the ticks this test actually made (robust on a loaded machine), not against
// machine speed.
#include <gtest/gtest.h>

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "server/mavlink/hardware_link.hpp"
#include "server/mavlink/mavlink_backend.hpp"
#include "server/mavlink/mocap_udp.hpp"
#include "server/mavlink/udp_transport.hpp"
#include "vehicles/backend.hpp"

extern char** environ;

using namespace phui;
using namespace phui::mavlink;

namespace {

const std::string kPhui = std::string(PHUI_BINARY_DIR) + "/phui";

pid_t spawn(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) return -1;
  return pid;
}

int wait_exit(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

}  // namespace

TEST(EmulateVehicleCli, BadUsageExitsTwo) {
  ASSERT_TRUE(std::filesystem::exists(kPhui)) << kPhui << " not built";
  EXPECT_EQ(wait_exit(spawn({kPhui, "emulate-vehicle", "--udp", "nowhere", "--quiet", "--duration", "1"})), 2);
  EXPECT_EQ(wait_exit(spawn({kPhui, "emulate-vehicle", "--udp", "127.0.0.1:14550", "--push", "1:x", "--duration", "1"})),
            2);
  EXPECT_EQ(wait_exit(spawn({kPhui, "emulate-vehicle"})), 2);  // --udp is required
}

TEST(EmulateVehicleCli, KillingTheEmulatorProcessTriggersTheLinkLossPath) {
  ASSERT_TRUE(std::filesystem::exists(kPhui)) << kPhui << " not built";
  UdpConfig uc;
  uc.bind = {"127.0.0.1", 0};
  auto udp = UdpTransport::open(uc);  // learns the emulator's address from its first datagram
  ASSERT_TRUE(udp.ok()) << udp.error();
  MocapReceiverConfig mc;
  mc.bind = {"127.0.0.1", 0};
  auto mocap = MocapUdpReceiver::open(mc);
  ASSERT_TRUE(mocap.ok()) << mocap.error();
  const std::string to = "127.0.0.1:" + std::to_string(udp.value()->local_port());
  const std::string mocap_to = "127.0.0.1:" + std::to_string(mocap.value()->local_port());
  const pid_t pid = spawn({kPhui, "emulate-vehicle", "--udp", to, "--listen", "0", "--mocap", mocap_to, "--quiet",
                           "--duration", "60"});
  ASSERT_GT(pid, 0);
  const VehicleParams v = default_vehicle_params();
  HardwareLink hw(HardwareLinkConfig{}, v,
                  std::make_unique<MavlinkBackend>(MavlinkBackendConfig{}, v, std::move(udp).value(),
                                                   std::move(mocap).value()));
  SteadyClock clock;
  std::vector<LinkEvent> events;
  double last_tick = clock.now_s(), max_gap = 0.0;
  const auto tick = [&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    const double t = clock.now_s();
    max_gap = std::max(max_gap, t - last_tick);
    last_tick = t;
    hw.tick(t);
    hw.drain_events(events);
    return t;
  };
  // healthy link within 15 s (process start, world creation)
  bool healthy = false;
  for (double t0 = clock.now_s(); !healthy && clock.now_s() - t0 < 15.0;) {
    tick();
    healthy = hw.health(clock.now_s()).healthy();
  }
  ASSERT_TRUE(healthy) << hw.health(clock.now_s()).reason;
  ASSERT_TRUE(hw.request("backend", "hardware", clock.now_s()).ok);
  for (double t0 = clock.now_s(); clock.now_s() - t0 < 0.5;) tick();
  ASSERT_TRUE(hw.backend().status(clock.now_s()).connected);
  EXPECT_EQ(hw.backend().commands_sent(), 0u);  // no operator request: nothing armed
  EXPECT_FALSE(hw.backend().status(clock.now_s()).armed);

  max_gap = 0.0;
  const double t_kill = clock.now_s();
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  EXPECT_EQ(wait_exit(pid), 128 + SIGKILL);
  const auto find = [&](LinkEventKind k) -> const LinkEvent* {
    for (const auto& e : events)
      if (e.kind == k && e.t_s >= t_kill) return &e;
    return nullptr;
  };
  for (double t0 = clock.now_s(); !find(LinkEventKind::LinkLost) && clock.now_s() - t0 < 5.0;) tick();
  const LinkEvent* lost = find(LinkEventKind::LinkLost);
  ASSERT_NE(lost, nullptr);
  // detected on the first tick after the 0.5 s link timeout (the last frame came before
  // the kill): within 0.5 s plus one tick of this loop
  EXPECT_LE(lost->t_s - t_kill, 0.5 + max_gap + 1e-3);
  RecordProperty("link_loss_detection_s", std::to_string(lost->t_s - t_kill));
  // the mocap stream (the same process) died too: the pose loss (0.1 s) comes first and
  // lands; the link loss is still reported
  const LinkEvent* land = find(LinkEventKind::LandEntered);
  ASSERT_NE(land, nullptr);
  EXPECT_NE(find(LinkEventKind::PoseLost), nullptr);
  EXPECT_LE(land->t_s, lost->t_s);
}

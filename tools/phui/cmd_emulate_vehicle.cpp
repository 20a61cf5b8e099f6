// phui emulate-vehicle: plays the vehicle end of the hardware link in real time — the
// Bullet plant with a PX4-like flight controller, the ring's companion computer and the
// motion-capture system — so the ground side (phui serve with a MAVLink backend, or any
// MAVLink tool) can be tested without hardware (docs/hardware.md "The emulator").
// (options) => (MAVLink telemetry to --udp, commands taken on --listen, mocap datagrams to
//   --mocap; emulator events on stderr; exit 0 on SIGINT/SIGTERM or after --duration,
//   2 on bad usage or a bad vehicle config)
//
//   phui emulate-vehicle --udp 127.0.0.1:14550 --listen 14540 --mocap 127.0.0.1:14560
//   phui emulate-vehicle --udp 127.0.0.1:14550 --vehicle configs/vehicles/mk-quadro.json
//       --push 12:3:2:1.5 --push 20:7   (one line: at t = 12 s press s3 with 2 N for 1.5 s, ...)
#include <csignal>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "engine/vehicle_emulator.hpp"
#include "server/mavlink/emulator_link.hpp"
#include "tools/phui/cli_command.hpp"
#include "tools/phui/option_values.hpp"
#include "vehicles/backend.hpp"
#include "vehicles/vehicle_params_json.hpp"

namespace phui::cli {
namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

// "T:SENSOR[:FORCE[:DURATION]]" => a PushSensor action (follow: the hand walks along)
Result<AvatarAction> parse_push(const std::string& spec, const std::string& where) {
  std::vector<double> v;
  std::stringstream ss(spec);
  std::string item;
  while (std::getline(ss, item, ':')) {
    try {
      std::size_t used = 0;
      v.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      return Result<AvatarAction>::failure(where + ": '" + spec + "': '" + item + "' is not a number");
    }
  }
  if (v.size() < 2 || v.size() > 4)
    return Result<AvatarAction>::failure(where + ": '" + spec + "': expected T:SENSOR[:FORCE_N[:DURATION_S]]");
  AvatarAction a;
  a.kind = AvatarActionKind::PushSensor;
  a.start_s = v[0];
  a.sensor = static_cast<int>(v[1]);
  if (v.size() > 2) a.force_N = v[2];
  if (v.size() > 3) a.duration_s = v[3];
  a.follow = true;
  if (!(a.start_s >= 0.0) || a.sensor < 1 || a.sensor != v[1] || !(a.force_N > 0.0) || !(a.duration_s > 0.0))
    return Result<AvatarAction>::failure(where + ": '" + spec +
                                         "': need T >= 0, SENSOR a positive integer, FORCE and DURATION > 0");
  return a;
}

int run(int argc, char** argv) {
  CLI::App app{"Emulate a PX4 vehicle (plant + flight controller + ring companion + mocap) over MAVLink/UDP.",
               "phui emulate-vehicle"};
  std::string udp_to, mocap_to, vehicle_path, push_script, bind_host;
  int listen_port = 14540;
  double duration_s = 0.0, mocap_rate = 120.0;
  bool airborne = false, quiet = false;
  std::vector<std::string> pushes;
  app.add_option("--udp", udp_to, "HOST:PORT the telemetry goes to (the ground side's MAVLink port)")->required();
  app.add_option("--listen", listen_port, "UDP port for setpoints and commands")->capture_default_str();
  app.add_option("--bind", bind_host, "address to listen on (default: 127.0.0.1 when --udp is local, else 0.0.0.0)");
  app.add_option("--mocap", mocap_to, "HOST:PORT for the motion-capture pose stream (unset: none)");
  app.add_option("--mocap-rate", mocap_rate, "mocap rate, Hz")->capture_default_str();
  app.add_option("--vehicle", vehicle_path, "vehicle config (configs/vehicles/*.json); default: the paper's");
  app.add_option("--push", pushes, "ring push T:SENSOR[:FORCE_N[:DURATION_S]] (sim time), repeatable");
  app.add_option("--push-script", push_script, "file with one push spec per line ('#' comments)");
  app.add_option("--duration", duration_s, "stop after this many seconds (0: until SIGINT)");
  app.add_flag("--airborne", airborne, "start armed and hovering (as a pilot left it) instead of landed");
  app.add_flag("--quiet", quiet, "no event lines on stderr");
  try {
    phui::cli::reject_option_values(app);
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  const auto fail = [](const std::string& msg) {
    std::fprintf(stderr, "phui emulate-vehicle: %s\n", msg.c_str());
    return 2;
  };

  VehicleEmulatorDef def;
  if (!vehicle_path.empty()) {
    auto p = load_vehicle_params(vehicle_path);
    if (!p) return fail(p.error());
    def.vehicle.nominal = p.value();
    def.vehicle.name = p.value().name;
  }
  def.start_landed = !airborne;
  // the hand waits beside the ring at hover height
  def.avatar.home_W_m = def.vehicle.p_W_m + Vec3(0.0, 0.8, 0.0);

  mavlink::EmulatorLinkConfig lc;
  auto to = mavlink::parse_udp_endpoint(udp_to, "--udp");
  if (!to) return fail(to.error());
  lc.send_to = to.value();
  if (listen_port < 0 || listen_port > 65535) return fail("--listen: port must be 0..65535");
  lc.listen = {bind_host.empty() ? (to->host == "127.0.0.1" ? "127.0.0.1" : "0.0.0.0") : bind_host,
               static_cast<uint16_t>(listen_port)};
  if (!mocap_to.empty()) {
    auto m = mavlink::parse_udp_endpoint(mocap_to, "--mocap");
    if (!m) return fail(m.error());
    lc.mocap_to = m.value();
  }
  if (!(mocap_rate > 0.0 && mocap_rate <= 1000.0)) return fail("--mocap-rate: must be in (0, 1000]");
  lc.mocap_rate_Hz = mocap_rate;

  std::vector<AvatarAction> actions;
  for (const std::string& s : pushes) {
    auto a = parse_push(s, "--push");
    if (!a) return fail(a.error());
    actions.push_back(a.value());
  }
  if (!push_script.empty()) {
    std::ifstream in(push_script);
    if (!in) return fail("--push-script " + push_script + ": cannot open");
    std::string line;
    for (int n = 1; std::getline(in, line); ++n) {
      if (const auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
      line.erase(0, line.find_first_not_of(" \t\r"));
      line.erase(line.find_last_not_of(" \t\r") + 1);
      if (line.empty()) continue;
      auto a = parse_push(line, push_script + ":" + std::to_string(n));
      if (!a) return fail(a.error());
      actions.push_back(a.value());
    }
  }

  std::unique_ptr<VehicleEmulator> emu;
  try {
    emu = std::make_unique<VehicleEmulator>(def);
  } catch (const std::exception& e) {
    return fail(e.what());
  }
  for (const AvatarAction& a : actions)
    if (std::string e = emu->schedule_push(a); !e.empty()) return fail("push: " + e);
  auto link = mavlink::EmulatorLink::open(lc, *emu);
  if (!link) return fail(link.error());
  std::fprintf(stderr, "emulate-vehicle: '%s' %s, MAVLink to %s, listening on %s:%u%s%s\n", def.vehicle.name.c_str(),
               airborne ? "airborne" : "landed", lc.send_to.to_string().c_str(), lc.listen.host.c_str(),
               link.value()->local_port(), lc.mocap_to ? ", mocap to " : "",
               lc.mocap_to ? lc.mocap_to->to_string().c_str() : "");

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  // real time: the emulator's sim time follows the steady clock, in 2 ms steps
  SteadyClock clock;
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<EmulatorEvent> events;
  for (int64_t k = 1; !g_stop; ++k) {
    const double t = clock.now_s();
    if (duration_s > 0.0 && t >= duration_s) break;
    link.value()->step_to(t);
    emu->drain_events(events);
    if (!quiet)
      for (const auto& e : events) std::fprintf(stderr, "[%8.3f] %s\n", e.t_s, e.what.c_str());
    events.clear();
    std::this_thread::sleep_until(t0 + std::chrono::microseconds(2000 * k));
  }
  const auto& s = link.value()->stats();
  std::fprintf(stderr,
               "emulate-vehicle: stopped at t = %.2f s: %llu setpoints, %llu odometry, %llu heartbeats, %llu "
               "commands received; %llu frames, %llu mocap datagrams sent\n",
               emu->time_s(), static_cast<unsigned long long>(s.setpoints_rx + s.rotor_setpoints_rx),
               static_cast<unsigned long long>(s.odometry_rx), static_cast<unsigned long long>(s.heartbeats_rx),
               static_cast<unsigned long long>(s.commands_rx), static_cast<unsigned long long>(s.frames_tx),
               static_cast<unsigned long long>(s.mocap_tx));
  return 0;
}

const CliRegistration kRegistration{"emulate-vehicle",
                                    "play a PX4 vehicle (plant, flight controller, ring, mocap) over MAVLink/UDP", run};

}  // namespace
}  // namespace phui::cli

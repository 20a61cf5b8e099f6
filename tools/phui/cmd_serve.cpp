// phui serve: the live sandbox — the world of a scenario (or the built-in default: two
// hovering vehicles, one avatar) stepped in real time on its own thread, served over
// websockets (native phui.v1 protocol and Foxglove) with the web client's files on the
// same port. Clean shutdown on SIGINT/SIGTERM (an open recording is finished).
//   phui serve
//   phui serve --scenario configs/scenarios/multi-uav.json --port 0 --web web/dist
//   phui serve --hardware uav1=udp:14550,mocap=14560    (then: phui emulate-vehicle
//       --udp 127.0.0.1:14550 --mocap 127.0.0.1:14560, or a real vehicle; docs/hardware.md)
// Prints "listening on ws://HOST:PORT" (port 0: the one the system chose), the token and
// one "hardware NAME: ..." line per attached link (with the ports actually bound).
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <pthread.h>

#include <CLI/CLI.hpp>

#include "engine/scenario.hpp"
#include "server/default_scenario.hpp"
#include "server/hardware_spec.hpp"
#include "server/world_runner.hpp"
#include "server/ws_server.hpp"
#include "tools/phui/cli_command.hpp"
#include "tools/phui/option_values.hpp"
#include "tools/phui/parallel_min_option.hpp"

namespace {

std::string random_token() {
  std::random_device rd;
  static const char* hex = "0123456789abcdef";
  std::string t;
  for (int i = 0; i < 32; ++i) t += hex[rd() & 0xf];
  return t;
}

int serve_main(int argc, char** argv) {
  CLI::App app{"phui serve: the live world over websockets (native phui.v1 and Foxglove) and HTTP"};
  std::string scenario_path, bind = "127.0.0.1", web, token, runs_dir = "runs";
  int port = 8765;
  double speed = 1.0, telemetry_rate = 250.0;
  bool paused = false;
  std::size_t max_clients = 64;
  std::vector<std::string> allow_origins;
  uint64_t seed = 0;
  int threads = 1;
  int parallel_min = phui::WorldDef{}.parallel_min_items;
  app.add_option("--scenario", scenario_path, "scenario file (default: two hovering vehicles and one avatar)")
      ->check(CLI::ExistingFile);
  app.add_option("--bind", bind, "address to listen on (default loopback)");
  app.add_option("--port", port, "port; 0 = any free port (printed)")->check(CLI::Range(0, 65535));
  app.add_option("--web", web, "serve the static files of this directory over HTTP")->check(CLI::ExistingDirectory);
  app.add_option("--token", token, "control token (default: $PHUI_TOKEN, else random and printed)");
  app.add_option("--allow-origin", allow_origins, "extra browser origin allowed to connect (repeatable; * = any)");
  app.add_option("--max-clients", max_clients, "maximum simultaneous websocket clients")->check(CLI::Range(1, 4096));
  app.add_option("--speed", speed, "real-time factor")->check(CLI::Range(0.01, 100.0));
  app.add_flag("--paused", paused, "start paused");
  app.add_option("--telemetry-rate", telemetry_rate, "snapshot rate in Hz (maximum subscription rate)")
      ->check(CLI::Range(1.0, 10000.0));
  app.add_option("--runs-dir", runs_dir, "where `record` writes run directories");
  CLI::Option* seed_opt = app.add_option("--seed", seed, "replace the scenario's world seed");
  app.add_option("--threads,-j", threads, "threads for the per-vehicle work and Bullet's per-body loops (results are identical for any)")
      ->check(CLI::Range(1, 64));
  phui::cli::add_parallel_min_option(app, parallel_min);
  std::vector<std::string> hardware;
  app.add_option("--hardware", hardware,
                 "attach a hardware link to a vehicle (repeatable): NAME=udp:LISTEN_PORT[:HOST:PORT] or "
                 "NAME=serial:DEVICE[:BAUD], then ,mocap=PORT ,bind=HOST ,body=N ,autopilot=px4|ardupilot "
                 ",setpoints=attitude|direct ,flow=on (docs/hardware.md)");
  phui::cli::reject_option_values(app);
  CLI11_PARSE(app, argc, argv);

  if (token.empty())
    if (const char* env = std::getenv("PHUI_TOKEN"); env && *env) token = env;
  const bool token_generated = token.empty();
  if (token_generated) token = random_token();

  // the scenario
  phui::Scenario scenario;
  if (scenario_path.empty()) {
    scenario = phui::server::default_serve_scenario();
  } else {
    auto s = phui::load_scenario(scenario_path);
    if (!s) {
      std::fprintf(stderr, "phui serve: %s\n", s.error().c_str());
      return 1;
    }
    scenario = std::move(s).value();
  }
  if (*seed_opt) scenario.world.seed = seed;

  // SIGINT/SIGTERM are taken by sigwait() below: block them before any thread starts so
  // that no other thread receives them
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  phui::server::WorldRunnerOptions wo;
  wo.speed = speed;
  wo.start_paused = paused;
  wo.telemetry_rate_Hz = telemetry_rate;
  wo.runs_dir = runs_dir;
  wo.threads = threads;
  wo.parallel_min_items = parallel_min;
  wo.load_scenario = [](const std::string& path) { return phui::load_scenario(path); };
  if (!scenario_path.empty())
    wo.scenario_roots.push_back(std::filesystem::absolute(scenario_path).parent_path().string());
  if (std::filesystem::is_directory("configs/scenarios")) wo.scenario_roots.push_back("configs/scenarios");
  std::vector<phui::server::HardwareSpec> hardware_specs;
  for (const std::string& text : hardware) {
    auto spec = phui::server::parse_hardware_spec(text);
    if (!spec) {
      std::fprintf(stderr, "phui serve: %s\n", spec.error().c_str());
      return 2;
    }
    hardware_specs.push_back(std::move(spec).value());
  }
  auto runner = phui::server::WorldRunner::create(scenario, wo);
  if (!runner) {
    std::fprintf(stderr, "phui serve: %s\n", runner.error().c_str());
    return 1;
  }
  std::vector<std::string> hardware_lines;
  for (const auto& spec : hardware_specs) {
    const auto description = runner.value()->describe();  // keeps *v alive
    const auto* v = description->find_vehicle(spec.vehicle);
    if (!v) {
      std::fprintf(stderr, "phui serve: --hardware %s: the scenario has no vehicle \"%s\"\n", spec.vehicle.c_str(),
                   spec.vehicle.c_str());
      return 1;
    }
    auto opened = phui::server::open_hardware(spec, v->params);
    if (!opened) {
      std::fprintf(stderr, "phui serve: %s\n", opened.error().c_str());
      return 1;
    }
    const phui::server::HardwareDescription d = opened.value().description;
    if (std::string e = runner.value()->attach_hardware(spec.vehicle, std::move(opened.value().link), d); !e.empty()) {
      std::fprintf(stderr, "phui serve: %s\n", e.c_str());
      return 1;
    }
    hardware_lines.push_back("hardware " + spec.vehicle + ": MAVLink " + d.link + ", pose " + d.pose_source + ", " +
                             d.setpoints + " setpoints (" + d.autopilot + "); on sim until {\"op\":\"backend\",\"to\":\"hardware\"}");
  }

  phui::server::ServerOptions so;
  so.bind = bind;
  so.port = static_cast<uint16_t>(port);
  so.web_root = web;
  so.allow_origins = allow_origins;
  so.max_clients = max_clients;
  so.hub.token = token;
  phui::server::WsServer server(*runner.value(), so);
  if (std::string e = server.start(); !e.empty()) {
    std::fprintf(stderr, "phui serve: %s\n", e.c_str());
    return 1;
  }
  runner.value()->start();

  const std::string host = bind.find(':') != std::string::npos ? "[" + bind + "]" : bind;
  const std::string where = host + ":" + std::to_string(server.port());
  std::printf("phui serve: scenario \"%s\", %zu vehicle(s), %.0f Hz physics, %.0f Hz telemetry\n",
              scenario.name.c_str(), scenario.vehicles.size(), runner.value()->describe()->physics_rate_Hz,
              runner.value()->describe()->telemetry_rate_Hz);
  std::printf("listening on ws://%s\n", where.c_str());
  if (!web.empty()) std::printf("web client: http://%s/\n", where.c_str());
  std::printf("token: %s%s\n", token.c_str(), token_generated ? " (random; set --token or PHUI_TOKEN to choose)" : "");
  for (const std::string& line : hardware_lines) std::printf("%s\n", line.c_str());
  std::printf("control: send {\"op\":\"hello\",\"token\":\"...\"} or connect with ?token=...; Ctrl-C stops\n");
  std::fflush(stdout);

  int sig = 0;
  sigwait(&signals, &sig);
  std::printf("phui serve: %s, shutting down\n", sig == SIGINT ? "SIGINT" : "SIGTERM");
  std::fflush(stdout);
  server.stop();
  runner.value()->stop();
  std::printf("phui serve: stopped\n");
  return 0;
}

const phui::cli::CliRegistration kServe("serve", "serve the live world over websockets (native + Foxglove) and HTTP",
                                        serve_main);

}  // namespace

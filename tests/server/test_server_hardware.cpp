// The hardware path through the server: `phui serve --hardware`'s parts (WorldRunner with a
// HardwareLink attached, WsServer) and a websocketpp client, against the vehicle emulator
// (PX4-like flight controller + ring companion + motion capture behind EmulatorLink) over
// UDP on loopback (127.0.0.1, ephemeral ports). The runner's links tick on the world's sim
// time (LinkClock::Sim) and the test steps world and emulator in lockstep (2 ms), so every
// assertion is about sim-time quantities carried in the messages, never about machine
// speed. Plus the ops' parser and the --hardware spec parser.
#include <gtest/gtest.h>

#include <cmath>
#include <thread>

#include "engine/vehicle_emulator.hpp"
#include "server/command_parser.hpp"
#include "server/default_scenario.hpp"
#include "server/hardware_spec.hpp"
#include "server/mavlink/emulator_link.hpp"
#include "server/mavlink/hardware_link.hpp"
#include "server/world_runner.hpp"
#include "server/ws_server.hpp"
#include "ws_test_client.hpp"

namespace phui::server::testing {
namespace {

using json = nlohmann::json;
namespace mav = phui::mavlink::mav;

// ---- the parsers ---------------------------------------------------------------------------

WorldDescription hardware_world(bool uav1_on_hardware) {
  WorldDescription d;
  d.version = 1;
  VehicleParams p = default_vehicle_params();
  VehicleDescription v1{"uav1", p};
  v1.hardware = HardwareDescription{"udp 127.0.0.1:14550", "mocap udp 127.0.0.1:14560", "attitude", "px4"};
  if (uav1_on_hardware) v1.backend = "hardware";
  d.vehicles.push_back(v1);
  d.vehicles.push_back({"uav2", p});
  d.avatars.push_back({"human"});
  return d;
}

// (code, message) of the refusal of `req`, or ("", "") when it parses
std::pair<std::string, std::string> refusal(const json& req, const WorldDescription& d) {
  try {
    parse_command(req.at("op").get<std::string>(), req, d);
    return {"", ""};
  } catch (const ProtocolError& e) {
    return {to_string(e.code()), e.what()};
  }
}

TEST(ServerHardwareOps, AreControlOpsParsedIntoHardwareCommands) {
  const WorldDescription d = hardware_world(true);
  for (const char* op : {"backend", "arm", "disarm", "land", "kill"}) EXPECT_TRUE(is_control_op(op)) << op;
  const auto c = parse_command("backend", {{"op", "backend"}, {"vehicle", "uav1"}, {"to", "sim"}}, d);
  ASSERT_TRUE(std::holds_alternative<HardwareCommand>(c));
  EXPECT_EQ(std::get<HardwareCommand>(c).vehicle, "uav1");
  EXPECT_EQ(std::get<HardwareCommand>(c).action, HardwareAction::ToSim);
  const std::pair<const char*, HardwareAction> ops[] = {
      {"arm", HardwareAction::Arm}, {"disarm", HardwareAction::Disarm}, {"land", HardwareAction::Land}, {"kill", HardwareAction::Kill}};
  for (const auto& [op, action] : ops) {
    const auto x = parse_command(op, {{"op", op}, {"vehicle", "uav1"}, {"id", 3}}, d);
    ASSERT_TRUE(std::holds_alternative<HardwareCommand>(x)) << op;
    EXPECT_EQ(std::get<HardwareCommand>(x).action, action) << op;
  }
}

TEST(ServerHardwareOps, BadInputNamesTheField) {
  const WorldDescription sim = hardware_world(false), hw = hardware_world(true);
  struct Case {
    json req;
    const WorldDescription* d;
    const char* code;
    const char* message_start;
  };
  const Case cases[] = {
      {{{"op", "backend"}, {"vehicle", "uav1"}}, &sim, "missing_field", "backend.to"},
      {{{"op", "backend"}, {"vehicle", "uav1"}, {"to", "mars"}}, &sim, "invalid_field", "backend.to"},
      {{{"op", "backend"}, {"vehicle", "uav1"}, {"to", 1}}, &sim, "invalid_field", "backend.to"},
      {{{"op", "backend"}, {"to", "hardware"}}, &sim, "missing_field", "backend.vehicle"},
      {{{"op", "backend"}, {"vehicle", "uav1"}, {"to", "hardware"}, {"now", true}}, &sim, "unknown_field", "backend: unknown field \"now\""},
      {{{"op", "backend"}, {"vehicle", "uav9"}, {"to", "hardware"}}, &sim, "unknown_vehicle", "backend.vehicle"},
      {{{"op", "backend"}, {"vehicle", "uav2"}, {"to", "hardware"}}, &sim, "not_available", "backend.vehicle"},
      {{{"op", "arm"}, {"vehicle", "uav2"}}, &sim, "not_available", "arm.vehicle"},
      {{{"op", "arm"}, {"vehicle", 7}}, &sim, "invalid_field", "arm.vehicle"},
      {{{"op", "arm"}, {"vehicle", "uav1"}, {"to", "hardware"}}, &sim, "unknown_field", "arm: unknown field \"to\""},
      {{{"op", "kill"}}, &sim, "missing_field", "kill.vehicle"},
      {{{"op", "land"}, {"vehicle", ""}}, &sim, "invalid_field", "land.vehicle"},
      // state the description tells: arm/land need the vehicle on hardware (OpResult not_on_hardware)
      {{{"op", "arm"}, {"vehicle", "uav1"}}, &sim, "failed", "arm: refused (not_on_hardware)"},
      {{{"op", "land"}, {"vehicle", "uav1"}}, &sim, "failed", "land: refused (not_on_hardware)"},
      // while uav1 flies on hardware: no simulated pushes/tuning, the world runs in real time
      {{{"op", "push"}, {"vehicle", "uav1"}, {"sensor", 3}, {"force_N", 2}, {"duration_s", 1}}, &hw, "not_available", "push.vehicle"},
      {{{"op", "impact"}, {"vehicle", "uav1"}, {"angle_rad", 0}, {"speed_mps", 1}}, &hw, "not_available", "impact.vehicle"},
      {{{"op", "set_params"}, {"vehicle", "uav1"}, {"params", {{"admittance", {{"sigma_Npm", 0.5}}}}}}, &hw, "not_available", "set_params.vehicle"},
      {{{"op", "disturbance"}, {"kind", "force"}, {"vehicle", "uav1"}, {"force_N", {1, 0, 0}}}, &hw, "not_available", "disturbance.vehicle"},
      {{{"op", "world"}, {"action", "pause"}}, &hw, "not_available", "world.action"},
      {{{"op", "world"}, {"action", "step"}, {"steps", 3}}, &hw, "not_available", "world.action"},
      {{{"op", "world"}, {"action", "speed"}, {"speed", 2}}, &hw, "not_available", "world.action"},
      {{{"op", "world"}, {"action", "reset"}}, &hw, "not_available", "world.action"},
      {{{"op", "world"}, {"action", "remove_vehicle"}, {"vehicle", "uav1"}}, &sim, "not_available", "world.vehicle"},
  };
  for (const Case& c : cases) {
    const auto [code, message] = refusal(c.req, *c.d);
    EXPECT_EQ(code, c.code) << c.req.dump() << " -> " << message;
    EXPECT_EQ(message.rfind(c.message_start, 0), 0u) << c.req.dump() << " -> " << message;
  }
  // and what stays allowed: the other vehicle, trajectories of the hardware vehicle, speed 1
  EXPECT_EQ(refusal({{"op", "push"}, {"vehicle", "uav2"}, {"sensor", 3}, {"force_N", 2}, {"duration_s", 1}}, hw).first, "");
  EXPECT_EQ(refusal({{"op", "trajectory"}, {"vehicle", "uav1"}, {"kind", "hover"}, {"position_W_m", {0, 0, 1}}}, hw).first, "");
  EXPECT_EQ(refusal({{"op", "world"}, {"action", "speed"}, {"speed", 1}}, hw).first, "");
  EXPECT_EQ(refusal({{"op", "kill"}, {"vehicle", "uav1"}}, sim).first, "");  // kill is always allowed
}

TEST(HardwareSpec, ParsesTransportsAndOptions) {
  auto a = parse_hardware_spec("uav1=udp:14550,mocap=14560");
  ASSERT_TRUE(a.ok()) << a.error();
  EXPECT_EQ(a.value().vehicle, "uav1");
  EXPECT_EQ(a.value().transport, HardwareTransport::Udp);
  EXPECT_EQ(a.value().udp.bind.host, "127.0.0.1");
  EXPECT_EQ(a.value().udp.bind.port, 14550);
  EXPECT_FALSE(a.value().udp.peer.has_value());
  ASSERT_TRUE(a.value().mocap.has_value());
  EXPECT_EQ(a.value().mocap->bind.port, 14560);
  EXPECT_EQ(a.value().backend.pose_source, mavlink::PoseSource::Mocap);
  EXPECT_EQ(a.value().backend.name, "uav1");

  auto b = parse_hardware_spec("uav2=udp:0:10.0.0.7:14540,bind=0.0.0.0,autopilot=ardupilot,setpoints=direct");
  ASSERT_TRUE(b.ok()) << b.error();
  ASSERT_TRUE(b.value().udp.peer.has_value());
  EXPECT_EQ(b.value().udp.peer->host, "10.0.0.7");
  EXPECT_EQ(b.value().udp.peer->port, 14540);
  EXPECT_EQ(b.value().udp.bind.host, "0.0.0.0");
  EXPECT_EQ(b.value().backend.autopilot, mavlink::AutopilotFlavor::ArduPilot);
  EXPECT_EQ(b.value().backend.setpoint_mode, mavlink::SetpointMode::Direct);
  EXPECT_EQ(b.value().backend.pose_source, mavlink::PoseSource::Autopilot);  // no mocap

  auto c = parse_hardware_spec("uav1=serial:/dev/ttyACM0:921600,flow=on");
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c.value().transport, HardwareTransport::Serial);
  EXPECT_EQ(c.value().serial.device, "/dev/ttyACM0");
  EXPECT_EQ(c.value().serial.baud, 921600);
  EXPECT_TRUE(c.value().serial.hardware_flow_control);
}

TEST(HardwareSpec, BadSpecsSayWhatIsWrong) {
  const std::pair<const char*, const char*> cases[] = {
      {"uav1", "expected NAME=udp:PORT"},
      {"=udp:1", "vehicle name"},
      {"uav 1=udp:1", "vehicle name"},
      {"uav1=", "missing the transport"},
      {"uav1=tcp:1", "unknown transport 'tcp:1'"},
      {"uav1=udp:x", "LISTEN_PORT must be 0..65535, got 'x'"},
      {"uav1=udp:70000", "LISTEN_PORT must be 0..65535"},
      {"uav1=udp:1:10.0.0.1", "expected udp:LISTEN_PORT or udp:LISTEN_PORT:HOST:PORT"},
      {"uav1=udp:1:nowhere:2", "dotted IPv4"},
      {"uav1=udp:1,mocap=", "mocap: expected a UDP port"},
      {"uav1=udp:1,speed=9", "unknown option 'speed'"},
      {"uav1=udp:1,mocap", "option 'mocap': expected key=value"},
      {"uav1=udp:1,autopilot=betaflight", "autopilot: expected px4 or ardupilot"},
      {"uav1=udp:1,setpoints=rates", "setpoints: expected attitude or direct"},
      {"uav1=udp:1,body=2", "body: only with mocap=PORT"},
      {"uav1=udp:1,bind=localhost", "bind: expected a dotted IPv4 address"},
      {"uav1=serial:", "serial: expected serial:DEVICE"},
  };
  for (const auto& [text, what] : cases) {
    auto r = parse_hardware_spec(text);
    ASSERT_FALSE(r.ok()) << text;
    EXPECT_EQ(r.error().rfind(std::string("--hardware ") + text + ": ", 0), 0u) << r.error();
    EXPECT_NE(r.error().find(what), std::string::npos) << text << " -> " << r.error();
  }
}

// ---- the server with a hardware link -----------------------------------------------------------

Vec3 vec(const json& j) { return Vec3(j[0].get<double>(), j[1].get<double>(), j[2].get<double>()); }

// Events of type "link" of `c` (kind "" = any) with link_t_s >= after_s, in order.
std::vector<json> link_events(const WsTestClient& c, const std::string& kind = "", double after_s = -1e300) {
  std::vector<json> out;
  for (const auto& f : c.frames())
    if (f.json.is_object() && f.json.value("op", "") == "events")
      for (const auto& e : f.json["events"])
        if (e.value("type", "") == "link" && (kind.empty() || e["kind"] == kind) && e["link_t_s"].get<double>() >= after_s)
          out.push_back(e);
  return out;
}

std::string event_list(const WsTestClient& c) {
  std::string s;
  for (const auto& e : link_events(c)) s += e.dump() + "\n";
  return s;
}

class ServerHardwareTest : public ::testing::Test {
 protected:
  static constexpr double kDt = 0.002;  // the stack's control period (500 Hz), two physics steps

  void SetUp() override {
    WorldRunnerOptions wo;
    wo.link_clock = LinkClock::Sim;  // lockstep with the emulator
    auto r = WorldRunner::create(default_serve_scenario(), wo);
    ASSERT_TRUE(r.ok()) << r.error();
    runner = std::move(r).value();
    // the ground side of uav1 exactly as `phui serve --hardware uav1=udp:0,mocap=0` opens it
    auto spec = parse_hardware_spec("uav1=udp:0,mocap=0");
    ASSERT_TRUE(spec.ok()) << spec.error();
    auto opened = open_hardware(spec.value(), runner->describe()->find_vehicle("uav1")->params);
    ASSERT_TRUE(opened.ok()) << opened.error();
    mavlink_port = dynamic_cast<const mavlink::UdpTransport&>(opened.value().link->backend().transport()).local_port();
    mocap_port = opened.value().link->backend().mocap()->local_port();
    ASSERT_EQ(runner->attach_hardware("uav1", std::move(opened.value().link), opened.value().description), "");
    ServerOptions so;
    so.port = 0;
    so.hub.token = "secret";
    server = std::make_unique<WsServer>(*runner, so);
    ASSERT_EQ(server->start(), "");
    ASSERT_EQ(observer.connect(url()), "");
    ASSERT_EQ(op.connect(url() + "?token=secret"), "");
    ASSERT_TRUE(observer.request({{"op", "subscribe"}, {"channel", "events"}})["ok"].get<bool>());
    ASSERT_TRUE(observer.request({{"op", "subscribe"}, {"channel", "vehicle/uav1"}, {"rate_Hz", 50}})["ok"].get<bool>());
  }
  void TearDown() override {
    if (server) server->stop();
  }
  std::string url() const { return "ws://127.0.0.1:" + std::to_string(server->port()) + "/"; }

  // The vehicle emulator (the paper's vehicle at the origin, landed, same nominal params
  // as uav1) sending to uav1's link.
  void start_emulator() {
    VehicleEmulatorDef def;
    def.vehicle.name = "uav1";
    def.vehicle.nominal = runner->describe()->find_vehicle("uav1")->params;
    def.vehicle.p_W_m = Vec3(0.0, 0.0, 1.0);
    def.world.seed = 7;
    emu = std::make_unique<VehicleEmulator>(def);
    mavlink::EmulatorLinkConfig ec;
    ec.send_to = {"127.0.0.1", mavlink_port};
    ec.listen = {"127.0.0.1", 0};
    ec.mocap_to = mavlink::UdpEndpoint{"127.0.0.1", mocap_port};
    auto el = mavlink::EmulatorLink::open(ec, *emu);
    ASSERT_TRUE(el.ok()) << el.error();
    elink = std::move(el).value();
  }

  // Lockstep: the emulator advances one control period (sending what fell due), then the
  // world steps the same 2 ms (the link ticks inside, on sim time).
  void run_for(double seconds) {
    const int n = static_cast<int>(std::lround(seconds / kDt));
    for (int i = 0; i < n; ++i) {
      if (elink) elink->step_to(emu->time_s() + kDt);
      else if (emu) emu->step_to(emu->time_s() + kDt);
      runner->step_now(2);
    }
  }
  double t() const { return runner->latest()->t_s; }  // = the link clock (LinkClock::Sim, no reset)

  // The first uav1 telemetry frame at or after sim time t_s (steps on until it is due).
  json frame_at(double t_s) {
    while (t() < t_s + 0.05) run_for(0.01);
    auto f = observer.wait_for(
        [&](const Frame& x) {
          return x.json.value("op", "") == "telemetry" && x.json.value("channel", "") == "vehicle/uav1" &&
                 x.json["t_s"].get<double>() >= t_s - 1e-9;
        },
        std::chrono::seconds(10));
    EXPECT_TRUE(f.has_value()) << "no uav1 frame at t >= " << t_s;
    return f ? f->json["data"] : json::object();
  }

  // Waits (wall time, nothing stepped) until `n` link events of `kind` after `after_s` arrived.
  bool await_events(const std::string& kind, double after_s, std::size_t n = 1) {
    for (int i = 0; i < 500; ++i) {
      if (link_events(observer, kind, after_s).size() >= n) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }

  json request(json req) { return op.request(std::move(req)); }

  std::unique_ptr<WorldRunner> runner;
  std::unique_ptr<WsServer> server;
  WsTestClient observer, op;
  uint16_t mavlink_port = 0, mocap_port = 0;
  std::unique_ptr<VehicleEmulator> emu;
  std::unique_ptr<mavlink::EmulatorLink> elink;
};

TEST_F(ServerHardwareTest, SwitchIsRefusedWithoutTokenAndWhileTheLinkIsUnhealthy) {
  run_for(1.0);  // no emulator: the link hears nothing
  json hello = observer.request({{"op", "hello"}});
  const json& v1 = hello["world"]["vehicles"][0];
  ASSERT_EQ(v1["name"], "uav1");
  EXPECT_EQ(v1["backend"], "sim");
  EXPECT_EQ(v1["hardware"]["pose_source"].get<std::string>().rfind("mocap udp 127.0.0.1:", 0), 0u);
  EXPECT_FALSE(hello["world"]["vehicles"][1].contains("hardware"));  // uav2 has no link
  EXPECT_EQ(hello["world"]["vehicles"][1]["backend"], "sim");

  // the observer may not switch, arm or kill
  for (const char* o : {"backend", "arm", "kill"}) {
    json req = {{"op", o}, {"vehicle", "uav1"}};
    if (std::string(o) == "backend") req["to"] = "hardware";
    EXPECT_EQ(observer.request(req)["error"]["code"], "unauthorized") << o;
  }
  // with the token: refused, the link is not healthy (nothing heard)
  json r = request({{"op", "backend"}, {"vehicle", "uav1"}, {"to", "hardware"}});
  ASSERT_FALSE(r["ok"].get<bool>()) << r.dump();
  EXPECT_EQ(r["error"]["code"], "failed");
  EXPECT_NE(r["error"]["message"].get<std::string>().find("link_unhealthy"), std::string::npos) << r.dump();
  // arming a vehicle on sim, or one without a link
  EXPECT_NE(request({{"op", "arm"}, {"vehicle", "uav1"}})["error"]["message"].get<std::string>().find("not_on_hardware"),
            std::string::npos);
  EXPECT_EQ(request({{"op", "arm"}, {"vehicle", "uav2"}})["error"]["code"], "not_available");
  // the telemetry says why: no frame ever arrived
  const json f = frame_at(t());
  EXPECT_EQ(f["backend"], "sim");
  EXPECT_FALSE(f["link"]["connected"].get<bool>());
  EXPECT_FALSE(f["link"]["healthy"].get<bool>());
  EXPECT_FALSE(f["link"]["reason"].get<std::string>().empty());
  EXPECT_GE(f["link"]["link_age_s"].get<double>(), 0.5);  // the 0.5 s link timeout has passed
  // nothing was queued: uav1 still flies in the simulation, no switch was announced
  // (refusals decided on the world thread are covered by the killed arm in the next test)
  run_for(0.1);
  EXPECT_EQ(runner->describe()->find_vehicle("uav1")->backend, "sim");
  EXPECT_TRUE(link_events(observer, "backend_switched").empty());
}

TEST_F(ServerHardwareTest, SwitchArmHoverLandKillThenADeadRadioTriggersTheLinkFailsafe) {
  start_emulator();
  const Vec3 p0 = emu->truth().p_W_m;  // landed at the origin
  // 1.5 s: link up, mocap flowing, zero-thrust setpoints streaming
  run_for(1.5);
  {
    const json f = frame_at(t());
    ASSERT_TRUE(f["link"]["healthy"].get<bool>()) << f["link"].dump();
    EXPECT_LT(f["link"]["heartbeat_age_s"].get<double>(), 1.0 + 0.01);  // HEARTBEAT at 1 Hz
    EXPECT_LT(f["link"]["pose_age_s"].get<double>(), 0.2);
    EXPECT_EQ(f["link"]["failsafe"], "nominal");
  }
  EXPECT_EQ(elink->stats().commands_rx, 0u) << "nothing armed or mode-switched without an operator";
  const Vec3 twin_p = [&] {  // uav1's simulated twin, hovering
    const auto s = runner->latest();
    return s->vehicles[static_cast<std::size_t>(s->find_vehicle("uav1"))].truth.p_W_m;
  }();

  // ---- switch: an event, the description says hardware, the twin leaves the physics
  const double t_switch = t();
  json r = request({{"op", "backend"}, {"vehicle", "uav1"}, {"to", "hardware"}});
  ASSERT_TRUE(r["ok"].get<bool>()) << r.dump();
  run_for(0.02);
  ASSERT_TRUE(await_events("backend_switched", t_switch)) << event_list(observer);
  EXPECT_EQ(link_events(observer, "backend_switched", t_switch)[0]["backend"], "hardware");
  ASSERT_TRUE(observer.wait_for([](const Frame& x) {
    return x.json.value("op", "") == "world_changed" && x.json["world"]["vehicles"].size() == 2 &&
           x.json["world"]["vehicles"][1]["name"] == "uav1" && x.json["world"]["vehicles"][1]["backend"] == "hardware";
  }));
  EXPECT_EQ(runner->describe()->find_vehicle("uav1")->backend, "hardware");
  {
    const json f = frame_at(t());
    EXPECT_EQ(f["backend"], "hardware");
    // the frame is the hardware link's: the emulated vehicle on the ground, not the twin at 1 m
    EXPECT_NEAR(vec(f["measured"]["p_W_m"]).z(), p0.z(), 0.01);
  }
  // a vehicle on hardware flies in real time: no pause; no simulated push on it
  EXPECT_EQ(request({{"op", "world"}, {"action", "pause"}})["error"]["code"], "not_available");
  EXPECT_EQ(request({{"op", "push"}, {"vehicle", "uav1"}, {"sensor", 3}, {"force_N", 2}, {"duration_s", 1}})["error"]["code"],
            "not_available");

  // ---- arm: offboard first, then the arm command, the vehicle reports armed; take-off to 1 m
  const Vec3 p_arm = vec(frame_at(t())["measured"]["p_W_m"]);  // the take-off starts here
  EXPECT_LT((p_arm - p0).norm(), 0.01);
  const double t_arm = t();
  r = request({{"op", "arm"}, {"vehicle", "uav1"}});
  ASSERT_TRUE(r["ok"].get<bool>()) << r.dump();
  run_for(7.0);  // take-off (3 s) and 4 s to settle
  ASSERT_TRUE(await_events("vehicle_armed", t_arm)) << event_list(observer);
  {
    SCOPED_TRACE(event_list(observer));
    const auto sent = link_events(observer, "command_sent", t_arm);
    const auto accepted = link_events(observer, "command_accepted", t_arm);
    ASSERT_GE(sent.size(), 2u);
    ASSERT_GE(accepted.size(), 2u);
    EXPECT_EQ(sent[0]["command"], mav::kCmdDoSetMode);
    EXPECT_EQ(sent[0]["command_name"], "do_set_mode");
    EXPECT_EQ(accepted[0]["command"], mav::kCmdDoSetMode);
    EXPECT_EQ(sent[1]["command"], mav::kCmdComponentArmDisarm);
    EXPECT_EQ(accepted[1]["command"], mav::kCmdComponentArmDisarm);
    EXPECT_EQ(accepted[1]["result"], mav::kResultAccepted);
    // in that order (offboard accepted before the arm command went out)
    EXPECT_LE(accepted[0]["link_t_s"].get<double>(), sent[1]["link_t_s"].get<double>());
    EXPECT_LE(accepted[1]["link_t_s"].get<double>(), link_events(observer, "vehicle_armed", t_arm)[0]["link_t_s"].get<double>());
  }
  // hovering 1 m above the arming point. Tolerance from the tracker: its PD transient
  // decays as exp(-K_d/(2m) t) (< 0.2 % after 4 s), what remains is a static sag F/K_p for
  // an unmodelled vertical force F up to 1 N (autopilot thrust curve vs the plant's rotors,
  // ~6 % of the weight) plus the ground side's mocap+IMU estimate (1 cm)
  const VehicleParams& params = runner->describe()->find_vehicle("uav1")->params;
  const double decay = std::exp(-params.tracker.K_d.z() / (2.0 * params.mass_kg) * 4.0);
  ASSERT_LT(decay, 0.002);
  const double tol_z = 1.0 / params.tracker.K_p.z() + 0.01;
  const double takeoff_m = mavlink::HardwareLinkConfig{}.takeoff_altitude_m;
  Vec3 hover;
  {
    const json f = frame_at(t());
    hover = vec(f["measured"]["p_W_m"]);
    EXPECT_TRUE(f["armed"].get<bool>());
    EXPECT_TRUE(f["link"]["armed"].get<bool>());
    EXPECT_TRUE(f["link"]["offboard"].get<bool>());
    EXPECT_NEAR(hover.z(), p_arm.z() + takeoff_m, tol_z);
    EXPECT_NEAR(hover.x(), p_arm.x(), tol_z);
    EXPECT_NEAR(hover.y(), p_arm.y(), tol_z);
    EXPECT_LT(vec(f["measured"]["v_W_mps"]).norm(), 0.05);
    // the reference is the take-off's end point (1 m above where the vehicle was when it armed)
    EXPECT_NEAR(vec(f["stack"]["p_d_W_m"]).z(), p_arm.z() + takeoff_m, 0.002);
    // the telemetry is the real vehicle's: the emulator's true position agrees
    // (frame_at steps up to 0.07 s past the frame: at < 5 cm/s that is < 3.5 mm)
    EXPECT_LT((hover - emu->truth().p_W_m).norm(), 0.01 + 0.05 * 0.07);
  }

  // ---- trajectory on hardware: the link's stack follows it
  r = request({{"op", "trajectory"}, {"vehicle", "uav1"}, {"kind", "hover"},
               {"position_W_m", {hover.x(), hover.y(), hover.z() + 0.3}}});
  ASSERT_TRUE(r["ok"].get<bool>()) << r.dump();
  run_for(5.0);
  EXPECT_NEAR(vec(frame_at(t())["measured"]["p_W_m"]).z(), hover.z() + 0.3, tol_z);

  // ---- land (the failsafe's operator land: the stack's Land trajectory at 0.3 m/s)
  const double t_land = t();
  ASSERT_TRUE(request({{"op", "land"}, {"vehicle", "uav1"}})["ok"].get<bool>());
  for (double limit = t() + 12.0; t() < limit && !emu->landed();) run_for(0.1);
  ASSERT_TRUE(await_events("land_entered", t_land)) << event_list(observer);
  EXPECT_NE(link_events(observer, "land_entered", t_land)[0]["detail"].get<std::string>().find("operator"),
            std::string::npos);
  EXPECT_TRUE(emu->landed());
  // the descent took at least the climb height at the land speed
  const double land_speed = mavlink::HardwareLinkConfig{}.land_speed_mps;
  EXPECT_GE(t() - t_land, (hover.z() + 0.3 - p0.z()) / land_speed - 0.1);
  EXPECT_EQ(frame_at(t())["link"]["failsafe"], "land");

  // ---- kill: force disarm, the motors stop
  const double t_kill = t();
  ASSERT_TRUE(request({{"op", "kill"}, {"vehicle", "uav1"}})["ok"].get<bool>());
  run_for(0.3);
  ASSERT_TRUE(await_events("killed", t_kill)) << event_list(observer);
  ASSERT_TRUE(await_events("vehicle_disarmed", t_kill)) << event_list(observer);
  EXPECT_FALSE(emu->armed());
  for (const double u : emu->outputs()) EXPECT_EQ(u, 0.0);
  {
    const json f = frame_at(t());
    EXPECT_EQ(f["link"]["failsafe"], "killed");
    EXPECT_FALSE(f["link"]["armed"].get<bool>());
    EXPECT_FALSE(f["armed"].get<bool>());
  }
  // killed: arming is refused until the vehicle is switched again (command_failed to the sender)
  const double t_refused = t();
  ASSERT_TRUE(request({{"op", "arm"}, {"vehicle", "uav1"}})["ok"].get<bool>());  // queued
  run_for(0.02);
  auto failed = op.wait_for([](const Frame& x) {
    if (x.json.value("op", "") != "events") return false;
    for (const auto& e : x.json["events"])
      if (e["type"] == "command_failed" && e["op"] == "arm") return true;
    return false;
  });
  ASSERT_TRUE(failed);
  for (const auto& e : failed->json["events"])
    if (e["type"] == "command_failed") {
      EXPECT_EQ(e["error"]["code"], "failed");
      EXPECT_EQ(e["error"]["message"].get<std::string>().rfind("arm: refused (killed)", 0), 0u) << e.dump();
    }
  ASSERT_TRUE(await_events("request_refused", t_refused));

  // ---- back to sim: the twin returns where it was, at rest
  ASSERT_TRUE(request({{"op", "backend"}, {"vehicle", "uav1"}, {"to", "sim"}})["ok"].get<bool>());
  run_for(0.02);
  EXPECT_EQ(runner->describe()->find_vehicle("uav1")->backend, "sim");
  {
    const auto s = runner->latest();
    const VehicleFrame& v = s->vehicles[static_cast<std::size_t>(s->find_vehicle("uav1"))];
    EXPECT_EQ(v.backend, "sim");
    EXPECT_LT((v.truth.p_W_m - twin_p).norm(), 0.01);  // 20 ms of hovering from rest
  }

  // the vehicle left offboard when it was disarmed; its next HEARTBEAT (1 Hz) says so.
  // (Arming before that would still work: HardwareLink::request(Arm) always requests
  // offboard first instead of trusting the last HEARTBEAT's mode.)
  run_for(1.1);
  EXPECT_FALSE(frame_at(t())["link"]["offboard"].get<bool>());

  // ---- switch and arm again, take off, then the radio dies (the mocap still streams):
  // link lost within 0.5 s (the link timeout) → hold at once → land 2 s later
  ASSERT_TRUE(request({{"op", "backend"}, {"vehicle", "uav1"}, {"to", "hardware"}})["ok"].get<bool>());
  run_for(0.02);
  ASSERT_TRUE(request({{"op", "arm"}, {"vehicle", "uav1"}})["ok"].get<bool>());
  run_for(7.0);
  ASSERT_NEAR(vec(frame_at(t())["measured"]["p_W_m"]).z(), p_arm.z() + takeoff_m, tol_z) << event_list(observer);
  const double t_dead = t();
  elink->kill_mavlink();
  run_for(3.0);
  SCOPED_TRACE(event_list(observer));
  ASSERT_TRUE(await_events("land_entered", t_dead));
  const auto lost = link_events(observer, "link_lost", t_dead);
  const auto hold = link_events(observer, "hold_entered", t_dead);
  const auto land = link_events(observer, "land_entered", t_dead);
  ASSERT_EQ(lost.size(), 1u);
  ASSERT_EQ(hold.size(), 1u);
  ASSERT_EQ(land.size(), 1u);
  const double tol_t = 2 * kDt;  // detected on a control tick
  const mavlink::HardwareLinkConfig hc;
  EXPECT_LE(lost[0]["link_t_s"].get<double>() - t_dead, hc.failsafe.link_silent_s + tol_t);
  EXPECT_GE(lost[0]["link_t_s"].get<double>() - t_dead, hc.failsafe.link_silent_s - 0.02);  // not before (100 Hz telemetry)
  EXPECT_NEAR(hold[0]["link_t_s"].get<double>(), lost[0]["link_t_s"].get<double>(), tol_t);
  EXPECT_NEAR(land[0]["link_t_s"].get<double>() - hold[0]["link_t_s"].get<double>(), hc.failsafe.hold_to_land_s, tol_t);
  EXPECT_TRUE(link_events(observer, "pose_lost", t_dead).empty()) << "the mocap kept streaming";
  const json f = frame_at(t());
  EXPECT_FALSE(f["link"]["connected"].get<bool>());
  EXPECT_FALSE(f["link"]["healthy"].get<bool>());
  EXPECT_EQ(f["link"]["failsafe"], "land");
}

}  // namespace
}  // namespace phui::server::testing

// Units of the server without sockets: token bucket, event log, origin policy, static file
// resolution, field checking and the command parser's all-or-nothing validation.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "server/command_parser.hpp"
#include "server/event_log.hpp"
#include "server/json_fields.hpp"
#include "server/origin_policy.hpp"
#include "server/static_files.hpp"
#include "server/telemetry_json.hpp"
#include "server/token_bucket.hpp"

namespace phui::server {
namespace {

using json = nlohmann::json;
namespace fs = std::filesystem;

TEST(TokenBucket, PassesBurstThenRefillsAtItsRate) {
  TokenBucket b(10.0, 5.0);
  int ok = 0;
  for (int i = 0; i < 20; ++i) ok += b.take(0.0);
  EXPECT_EQ(ok, 5);                 // the burst
  EXPECT_FALSE(b.take(0.05));       // 0.5 token after 50 ms
  EXPECT_TRUE(b.take(0.1));         // 1 token after 100 ms
  EXPECT_FALSE(b.take(0.1));
  EXPECT_NEAR(b.tokens(10.0), 5.0, 1e-12);  // capped at the burst
  EXPECT_TRUE(b.take(9.0));         // a clock stepping back adds nothing...
  EXPECT_NEAR(b.tokens(9.0), 4.0, 1e-12);   // ...and takes nothing either
}

TEST(EventLog, EachReaderHasItsCursorAndLearnsWhatItMissed) {
  EventLog log(4);
  const uint64_t start = log.next_seq();
  for (int i = 0; i < 3; ++i) log.publish(i, "button", {{"sensor", i + 1}});
  std::vector<std::shared_ptr<const Event>> out;
  auto r = log.read(start, 100, out);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(r.dropped, 0u);
  EXPECT_EQ(json::parse(out[2]->json)["sensor"], 3);
  EXPECT_EQ(json::parse(out[0]->json)["type"], "button");
  // 6 more: the ring (capacity 4) overwrote the oldest ones
  for (int i = 0; i < 6; ++i) log.publish(10 + i, "contact_begin", json::object());
  out.clear();
  r = log.read(r.next, 100, out);
  EXPECT_EQ(out.size(), 4u);
  EXPECT_EQ(r.dropped, 2u);
  EXPECT_EQ(r.next, log.next_seq());
  // max_events limits one read
  out.clear();
  r = log.read(log.next_seq() - 3, 2, out);
  EXPECT_EQ(out.size(), 2u);
}

TEST(OriginPolicy, LoopbackAndBindHostByDefaultExtraOnRequest) {
  OriginPolicy p("192.168.1.20", {"https://lab.example.org"});
  EXPECT_TRUE(p.allowed(""));  // no Origin header: not a browser
  EXPECT_TRUE(p.allowed("http://localhost:5173"));
  EXPECT_TRUE(p.allowed("http://127.0.0.1:8765"));
  EXPECT_TRUE(p.allowed("http://[::1]:8765"));
  EXPECT_TRUE(p.allowed("http://192.168.1.20:8765"));
  EXPECT_TRUE(p.allowed("https://LAB.example.org/"));
  EXPECT_FALSE(p.allowed("http://evil.example.com"));
  EXPECT_FALSE(p.allowed("http://localhost.evil.com"));
  EXPECT_FALSE(p.allowed("null"));
  EXPECT_FALSE(p.allowed("file://"));
  EXPECT_TRUE(OriginPolicy("127.0.0.1", {"*"}).allowed("http://anything.example"));
  // binding to all interfaces does not allow every host
  EXPECT_FALSE(OriginPolicy("0.0.0.0", {}).allowed("http://0.0.0.0:1"));
}

class StaticFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root = fs::path(PHUI_BINARY_DIR) / "test-static-files";
    fs::remove_all(root);
    fs::create_directories(root / "js");
    std::ofstream(root / "index.html") << "<html>phui</html>";
    std::ofstream(root / "js" / "app.js") << "console.log(1)";
    std::ofstream(root / ".secret") << "token";
    std::ofstream(fs::path(PHUI_BINARY_DIR) / "outside.txt") << "outside";
    fs::create_symlink(fs::path(PHUI_BINARY_DIR) / "outside.txt", root / "link.txt");
  }
  fs::path root;
};

TEST_F(StaticFilesTest, ServesFilesWithTheirTypesAndNothingOutsideTheRoot) {
  StaticFiles files(root.string());
  auto r = files.serve("GET", "/");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.body, "<html>phui</html>");
  EXPECT_EQ(r.content_type, "text/html; charset=utf-8");
  r = files.serve("GET", "/js/app.js?v=3#x");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.content_type, "text/javascript; charset=utf-8");
  EXPECT_EQ(files.serve("GET", "/js/%61pp.js").status, 200);  // percent-decoded
  EXPECT_EQ(files.serve("GET", "/missing.html").status, 404);
  for (const char* bad : {"/../outside.txt", "/js/../../outside.txt", "/%2e%2e/outside.txt", "/..%2foutside.txt",
                          "/.secret", "/link.txt", "/js\\..\\..\\outside.txt", "/%00", "/%zz", "relative", "/%"}) {
    EXPECT_EQ(files.serve("GET", bad).status, 404) << bad;
    EXPECT_FALSE(files.resolve(bad)) << bad;
  }
  EXPECT_EQ(files.serve("POST", "/").status, 405);
  auto head = files.serve("HEAD", "/");
  EXPECT_EQ(head.status, 200);
  EXPECT_TRUE(head.head_only);
  EXPECT_EQ(StaticFiles("").serve("GET", "/").status, 404);  // no --web
}

TEST(MimeTypes, CommonWebFiles) {
  EXPECT_STREQ(mime_type("a.css"), "text/css; charset=utf-8");
  EXPECT_STREQ(mime_type("a.JSON"), "application/json");
  EXPECT_STREQ(mime_type("a.wasm"), "application/wasm");
  EXPECT_STREQ(mime_type("a.svg"), "image/svg+xml");
  EXPECT_STREQ(mime_type("noext"), "application/octet-stream");
}

WorldDescription two_vehicles() {
  WorldDescription d;
  for (const char* n : {"alpha", "beta"}) {
    VehicleParams p = default_vehicle_params();
    p.name = n;
    d.vehicles.push_back({n, p});
  }
  d.avatars.push_back({"hand"});
  return d;
}

ErrorCode code_of(const std::string& op, const json& req, const WorldDescription& d, std::string* msg = nullptr) {
  try {
    parse_command(op, req, d);
  } catch (const ProtocolError& e) {
    if (msg) *msg = e.what();
    return e.code();
  }
  return ErrorCode::InternalError;  // "no error"
}

TEST(CommandParser, BuildsTypedCommandsWithDefaults) {
  const auto d = two_vehicles();
  auto c = parse_command("push", {{"vehicle", "beta"}, {"angle_rad", 0.5}, {"force_N", 3.0}, {"duration_s", 2.0}}, d);
  const auto& a = std::get<AvatarActCommand>(c);
  EXPECT_EQ(a.kind, AvatarActionKind::PushAngle);
  EXPECT_EQ(a.angle_rad, 0.5);
  EXPECT_EQ(a.avatar, "");  // the operator's hand
  EXPECT_TRUE(a.follow);

  auto t = std::get<TrajectoryCommand>(parse_command(
      "trajectory", {{"vehicle", "alpha"}, {"kind", "circle"}, {"position_W_m", {0, 0, 1.5}}, {"diameter_m", 3.0}}, d));
  EXPECT_EQ(t.spec.kind, TrajectoryKind::Circle);
  EXPECT_EQ(t.spec.diameter_m, 3.0);
  EXPECT_EQ(t.spec.speed_mps, TrajectorySpec{}.speed_mps);  // default kept

  auto w = std::get<DisturbanceCommand>(parse_command(
      "disturbance", {{"kind", "force"}, {"vehicle", "alpha"}, {"force_N", {2, -2, 0}}, {"frame", "H"}}, d));
  EXPECT_TRUE(w.in_H);
  EXPECT_EQ(w.force_N, Vec3(2, -2, 0));  // paper §7
}

TEST(CommandParser, SetParamsIsAllOrNothingAndNamesTheKeyPath) {
  const auto d = two_vehicles();
  std::string msg;
  // one good and one bad key: refused as a whole
  EXPECT_EQ(code_of("set_params",
                    {{"vehicle", "alpha"}, {"params", {{"admittance", {{"sigma_Npm", 0.5}, {"t_f_s", -1}}}}}}, d, &msg),
            ErrorCode::InvalidField);
  EXPECT_NE(msg.find("set_params.params.admittance.t_f_s"), std::string::npos) << msg;
  // vectors per axis and scalars for all axes
  auto c = std::get<SetParamsCommand>(parse_command(
      "set_params", {{"vehicle", "alpha"}, {"params", {{"admittance", {{"sigma_Npm", {0.1, 0.2, 0.0}}}}}}}, d));
  EXPECT_EQ(c.params.admittance.sigma_Npm, Vec3(0.1, 0.2, 0.0));
  EXPECT_EQ(c.params.admittance.delta_Nspm, d.vehicles[0].params.admittance.delta_Nspm);  // untouched
  // solver choice and gains
  auto s = std::get<SetParamsCommand>(parse_command(
      "set_params", {{"vehicle", "alpha"}, {"params", {{"splitter", {{"solver", "cgal"}, {"w", 10}}}, {"observer", {{"K_I", 8}}}}}}, d));
  EXPECT_EQ(s.params.splitter.solver, SplitSolver::Cgal);
  EXPECT_EQ(s.params.splitter.w, 10.0);
  EXPECT_EQ(s.params.observer.K_I, Vec6::Constant(8.0));
  // not tunable while flying
  EXPECT_EQ(code_of("set_params", {{"vehicle", "alpha"}, {"params", {{"ring", {{"radius_m", 0.3}}}}}}, d, &msg),
            ErrorCode::InvalidField);
  EXPECT_NE(msg.find("not tunable"), std::string::npos);
}

TEST(CommandParser, RefusesWhatTheWorldDoesNotHave) {
  auto d = two_vehicles();
  EXPECT_EQ(code_of("push", {{"vehicle", "alpha"}, {"sensor", 9}, {"force_N", 1}, {"duration_s", 1}}, d), ErrorCode::UnknownSensor);
  EXPECT_EQ(code_of("avatar", {{"avatar", "op-x"}, {"action", "spawn"}}, d), ErrorCode::InvalidField);  // reserved
  EXPECT_EQ(code_of("disturbance", {{"kind", "wind"}, {"mean_W_mps", {1, 0, 0}}}, d), ErrorCode::NotAvailable);
  EXPECT_EQ(code_of("record", {{"action", "start"}}, d), ErrorCode::NotAvailable);
  d.features.record = true;
  EXPECT_EQ(code_of("record", {{"action", "stop"}, {"name", "x"}}, d), ErrorCode::InvalidField);
  d.features.avatars = false;
  EXPECT_EQ(code_of("push", {{"vehicle", "alpha"}, {"sensor", 1}, {"force_N", 1}, {"duration_s", 1}}, d), ErrorCode::NotAvailable);
}

TEST(JsonFields, MessagesNameThePathAndWhatWasGiven) {
  const json j = {{"force_N", "strong"}, {"p", {1, 2}}, {"n", 3.5}};
  const JsonFields f(j, "push");
  try {
    f.number("force_N", Range::left_open(0, 20));
    FAIL();
  } catch (const ProtocolError& e) {
    EXPECT_STREQ(e.what(), "push.force_N: expected a finite number in (0, 20], got \"strong\"");
  }
  try {
    f.integer("n", 1, 8);
    FAIL();
  } catch (const ProtocolError& e) {
    EXPECT_STREQ(e.what(), "push.n: expected an integer in [1, 8], got 3.5");
  }
  try {
    f.vec3("p", 10);
    FAIL();
  } catch (const ProtocolError& e) {
    EXPECT_EQ(e.code(), ErrorCode::InvalidField);
    EXPECT_NE(std::string(e.what()).find("push.p: expected 3 finite numbers"), std::string::npos);
  }
  EXPECT_EQ(check_name("uav-1.a_b"), "");
  EXPECT_NE(check_name("../x"), "");
  EXPECT_NE(check_name(".."), "");
  EXPECT_NE(check_name(std::string(65, 'a')), "");
}

TEST(TelemetryJson, VehicleFrameCarriesEveryStageAndIsValidJson) {
  VehicleFrame v;
  v.name = "uav\"1";  // escaped
  v.measurement.n_sensors = 8;
  v.measurement.ring[2].active = true;
  v.telemetry.flags = kFlagMixerSaturated | kFlagPoseInvalid;
  v.telemetry.residual << 1, 2, 3, 4, 5, 6;
  v.telemetry.split.status = SplitStatus::Ok;
  v.telemetry.split.n_active = 1;
  v.telemetry.split.sensor[0] = 2;
  v.telemetry.split.F_int_B[0] = Vec3(0, -1.5, 0);
  v.truth.R_WB = Rz(kPi / 2);
  const json j = json::parse(encode_vehicle_frame(v, 1.25));
  EXPECT_EQ(j["name"], "uav\"1");
  EXPECT_EQ(j["t_s"], 1.25);
  EXPECT_EQ(j["measured"]["buttons"].size(), 8u);
  EXPECT_EQ(j["measured"]["buttons"][2], true);
  EXPECT_EQ(j["stack"]["F_ext_H_N"], json::array({1, 2, 3}));
  EXPECT_EQ(j["stack"]["tau_ext_B_Nm"], json::array({4, 5, 6}));
  EXPECT_EQ(j["stack"]["flag_names"], json::array({"mixer_saturated", "pose_invalid"}));
  EXPECT_EQ(j["stack"]["split"]["active"], json::array({2}));
  EXPECT_EQ(j["stack"]["split"]["F_int_B_N"][0], json::array({0, -1.5, 0}));
  // yaw of 90°: q = (cos 45°, 0, 0, sin 45°)
  EXPECT_NEAR(j["truth"]["q_WB_wxyz"][0].get<double>(), std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(j["truth"]["q_WB_wxyz"][3].get<double>(), std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(j["truth"]["rpy_rad"][2].get<double>(), kPi / 2, 1e-12);
  // doubles round-trip exactly (shortest form)
  v.truth.p_W_m = Vec3(0.1, 1.0 / 3.0, 1e-300);
  const json k = json::parse(encode_vehicle_frame(v, 0.0));
  EXPECT_EQ(k["truth"]["p_W_m"][1].get<double>(), 1.0 / 3.0);
  EXPECT_EQ(k["truth"]["p_W_m"][2].get<double>(), 1e-300);
}

}  // namespace
}  // namespace phui::server

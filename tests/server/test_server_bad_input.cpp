// Bad input never crashes or stalls the server and never changes state half-way: each
// malformed request gets the right error code and a message naming the field, nothing is
// queued, and a second, well-behaved client keeps receiving telemetry throughout.
#include <gtest/gtest.h>

#include <thread>

#include "server_fixture.hpp"

namespace phui::server::testing {
namespace {

using json = nlohmann::json;

struct BadCase {
  const char* name;
  std::string frame;
  const char* code;
  const char* message_has;  // substring of error.message ("" = any)
  bool echoes_id;           // the reply carries the request's id 99
  bool binary = false;
};

std::string push_with(const std::string& fields) {
  return R"({"op":"push","id":99,"vehicle":"alpha",)" + fields + "}";
}

std::vector<BadCase> bad_cases() {
  std::string deep = R"({"op":"ping","id":99,"x":)";
  for (int i = 0; i < 100; ++i) deep += "[";
  for (int i = 0; i < 100; ++i) deep += "]";
  deep += "}";
  return {
      {"not json", "hello there", "parse_error", "not JSON", false},
      {"empty frame", "", "parse_error", "not JSON", false},
      {"truncated object", R"({"op":"hello","id":99)", "parse_error", "not JSON", false},
      {"trailing garbage", R"({"op":"ping","id":99} x)", "parse_error", "not JSON", false},
      {"array instead of object", "[1,2,3]", "invalid_request", "expected a JSON object", false},
      {"bare string", R"("hello")", "invalid_request", "expected a JSON object", false},
      {"missing op", R"({"id":99})", "invalid_request", "op: missing", true},
      {"op not a string", R"({"op":5,"id":99})", "invalid_request", "op: expected a string", true},
      {"unknown op", R"({"op":"fly","id":99})", "unknown_op", "\"fly\"", true},
      {"id is an object", R"({"op":"ping","id":{"a":1}})", "invalid_request", "id:", false},
      {"id too long", R"({"op":"ping","id":")" + std::string(200, 'x') + "\"}", "invalid_request", "id:", false},
      {"number overflow 1e400", push_with(R"("sensor":3,"force_N":1e400,"duration_s":1)"), "number_out_of_range",
       "1e400", false},
      {"nested 100 deep", deep, "invalid_request", "nested deeper", false},
      {"missing force", push_with(R"("sensor":3,"duration_s":1)"), "missing_field", "push.force_N", true},
      {"force is a string", push_with(R"("sensor":3,"force_N":"strong","duration_s":1)"), "invalid_field",
       "push.force_N: expected a finite number in (0, 20]", true},
      {"force negative", push_with(R"("sensor":3,"force_N":-1,"duration_s":1)"), "invalid_field", "push.force_N", true},
      {"force above range", push_with(R"("sensor":3,"force_N":25,"duration_s":1)"), "invalid_field", "(0, 20]", true},
      {"force null", push_with(R"("sensor":3,"force_N":null,"duration_s":1)"), "invalid_field", "got null", true},
      {"force is a bool", push_with(R"("sensor":3,"force_N":true,"duration_s":1)"), "invalid_field", "push.force_N", true},
      {"duration zero", push_with(R"("sensor":3,"force_N":2,"duration_s":0)"), "invalid_field", "push.duration_s", true},
      {"sensor 9 of 8", push_with(R"("sensor":9,"force_N":2,"duration_s":1)"), "unknown_sensor", "sensors 1..8", true},
      {"sensor 0 (1-based)", push_with(R"("sensor":0,"force_N":2,"duration_s":1)"), "unknown_sensor", "push.sensor", true},
      {"sensor not an integer", push_with(R"("sensor":2.5,"force_N":2,"duration_s":1)"), "invalid_field",
       "push.sensor", true},
      {"two targets", push_with(R"("sensor":3,"angle_rad":1,"force_N":2,"duration_s":1)"), "invalid_field",
       "exactly one of", true},
      {"no target", push_with(R"("force_N":2,"duration_s":1)"), "missing_field", "sensor | angle_rad | point_W_m", true},
      {"typo in a field", push_with(R"("sensor":3,"forse_N":2,"duration_s":1)"), "unknown_field", "\"forse_N\"", true},
      {"unknown vehicle", R"({"op":"push","id":99,"vehicle":"zeta","sensor":1,"force_N":2,"duration_s":1})",
       "unknown_vehicle", "zeta", true},
      {"vehicle name with a slash", R"({"op":"push","id":99,"vehicle":"../alpha","sensor":1,"force_N":2,"duration_s":1})",
       "invalid_field", "push.vehicle", true},
      {"point with 2 coordinates", push_with(R"("point_W_m":[1,2],"force_N":2,"duration_s":1)"), "invalid_field",
       "push.point_W_m: expected 3 finite numbers", true},
      {"impact too fast", R"({"op":"impact","id":99,"vehicle":"alpha","angle_rad":0,"speed_mps":100})", "invalid_field",
       "impact.speed_mps", true},
      {"subscribe unknown vehicle", R"({"op":"subscribe","id":99,"channel":"vehicle/zeta"})", "unknown_vehicle",
       "zeta", true},
      {"subscribe unknown channel", R"({"op":"subscribe","id":99,"channel":"radio"})", "unknown_channel", "radio", true},
      {"subscribe rate zero", R"({"op":"subscribe","id":99,"channel":"world","rate_Hz":0})", "invalid_field",
       "subscribe.rate_Hz", true},
      {"subscribe rate above telemetry", R"({"op":"subscribe","id":99,"channel":"world","rate_Hz":1000000})",
       "invalid_field", "subscribe.rate_Hz", true},
      {"set_params not tunable", R"({"op":"set_params","id":99,"vehicle":"alpha","params":{"mass_kg":3}})",
       "invalid_field", "set_params.params.mass_kg: not tunable", true},
      {"set_params negative sigma",
       R"({"op":"set_params","id":99,"vehicle":"alpha","params":{"admittance":{"sigma_Npm":-1}}})", "invalid_field",
       "set_params.params.admittance.sigma_Npm", true},
      {"set_params typo", R"({"op":"set_params","id":99,"vehicle":"alpha","params":{"admittance":{"sigmaa":1}}})",
       "unknown_field", "sigmaa", true},
      {"set_params half bad (all-or-nothing)",
       R"({"op":"set_params","id":99,"vehicle":"alpha","params":{"admittance":{"sigma_Npm":0.5,"t_f_s":-2}}})",
       "invalid_field", "t_f_s", true},
      {"set_params empty", R"({"op":"set_params","id":99,"vehicle":"alpha","params":{}})", "invalid_field",
       "at least one", true},
      {"trajectory unknown kind", R"({"op":"trajectory","id":99,"vehicle":"alpha","kind":"loop"})", "invalid_field",
       "trajectory.kind", true},
      {"waypoints empty", R"({"op":"trajectory","id":99,"vehicle":"alpha","kind":"waypoints","waypoints_W_m":[]})",
       "invalid_field", "trajectory.waypoints_W_m", true},
      {"waypoint underground",
       R"({"op":"trajectory","id":99,"vehicle":"alpha","kind":"waypoints","waypoints_W_m":[[0,0,1],[0,0,-1]]})",
       "invalid_field", "waypoints_W_m[1]", true},
      {"world unknown action", R"({"op":"world","id":99,"action":"explode"})", "invalid_field", "world.action", true},
      {"world step zero", R"({"op":"world","id":99,"action":"step","steps":0})", "invalid_field", "world.steps", true},
      {"world speed too high", R"({"op":"world","id":99,"action":"speed","speed":1000})", "invalid_field",
       "world.speed", true},
      {"world load unavailable", R"({"op":"world","id":99,"action":"load","scenario":"x.json"})", "not_available",
       "world.load", true},
      {"spawn existing vehicle", R"({"op":"world","id":99,"action":"spawn_vehicle","vehicle":"alpha"})",
       "already_exists", "alpha", true},
      {"avatar unknown", R"({"op":"avatar","id":99,"avatar":"ghost","action":"release"})", "unknown_avatar", "ghost",
       true},
      {"avatar spawn existing", R"({"op":"avatar","id":99,"avatar":"hand","action":"spawn"})", "already_exists",
       "hand", true},
      {"disturbance force of 2 numbers", R"({"op":"disturbance","id":99,"kind":"force","vehicle":"alpha","force_N":[1,2]})",
       "invalid_field", "disturbance.force_N", true},
      {"record path traversal", R"({"op":"record","id":99,"action":"start","name":"../etc"})", "invalid_field",
       "record.name", true},
      {"get_params unknown vehicle", R"({"op":"get_params","id":99,"vehicle":"zeta"})", "unknown_vehicle", "zeta", true},
      {"binary frame", std::string("\x01\x02\x03", 3), "binary_not_supported", "binary", false, true},
  };
}

TEST_F(ServerTest, EveryMalformedRequestGetsItsErrorWhileAnotherClientKeepsReceiving) {
  start();
  auto good = client();
  ASSERT_TRUE(good->request({{"op", "subscribe"}, {"channel", "vehicle/alpha"}, {"rate_Hz", 50}})["ok"].get<bool>());
  ASSERT_TRUE(good->wait_for([](const Frame& f) { return is_telemetry(f, "vehicle/alpha"); }));

  auto bad = client();
  ASSERT_TRUE(bad->request({{"op", "auth"}, {"token", "secret"}})["ok"].get<bool>());
  const auto cases = bad_cases();
  ASSERT_GE(cases.size(), 30u);
  for (const BadCase& c : cases) {
    SCOPED_TRACE(c.name);
    const std::size_t from = bad->frame_count();
    if (c.binary) bad->send_binary(c.frame);
    else bad->send_text(c.frame);
    auto reply = bad->wait_for([](const Frame& f) { return f.json.is_object() && f.json.contains("ok"); },
                               std::chrono::milliseconds(3000), from);
    ASSERT_TRUE(reply) << "no reply";
    const json& r = reply->json;
    EXPECT_EQ(r["ok"], false);
    EXPECT_EQ(r["error"]["code"], c.code) << r.dump();
    EXPECT_NE(r["error"]["message"].get<std::string>().find(c.message_has), std::string::npos) << r.dump();
    if (c.echoes_id) EXPECT_EQ(r.value("id", -1), 99) << r.dump();
    else EXPECT_FALSE(r.contains("id")) << r.dump();
  }
  // nothing was queued: no request changed the world, not even partly
  EXPECT_TRUE(sim->commands().empty());
  // the bad client is still connected and served
  EXPECT_TRUE(bad->request({{"op", "ping"}})["ok"].get<bool>());

  // the good client received telemetry throughout: no gap in sim time of more than
  // 0.25 s between consecutive frames (a stalled server would leave holes; the margin is
  // for scheduling on a loaded machine: the fake world runs 2x real time). The malformed
  // requests may all be answered within a few frames' time: wait for at least five.
  good->wait_count([](const Frame& f) { return is_telemetry(f, "vehicle/alpha"); }, 5);
  const auto frames = good->frames();
  std::vector<double> t;
  for (const auto& f : frames)
    if (is_telemetry(f, "vehicle/alpha")) t.push_back(f.json["t_s"].get<double>());
  ASSERT_GE(t.size(), 5u);
  double max_gap = 0.0;
  for (std::size_t i = 1; i < t.size(); ++i) max_gap = std::max(max_gap, t[i] - t[i - 1]);
  EXPECT_LE(max_gap, 0.25) << t.size() << " frames";
}

TEST_F(ServerTest, ControlOpsWithoutTokenAreUnauthorizedBeforeValidation) {
  start();
  auto c = client();
  // even a malformed control request only learns that it needs the token
  for (const char* op : {"push", "impact", "avatar", "set_params", "trajectory", "disturbance", "world", "record"}) {
    json r = c->request({{"op", op}});
    EXPECT_EQ(r["error"]["code"], "unauthorized") << op;
  }
  EXPECT_TRUE(sim->commands().empty());
}

TEST_F(ServerTest, OversizedFrameClosesOnlyThatClientWith1009) {
  start();
  auto good = client();
  ASSERT_TRUE(good->request({{"op", "subscribe"}, {"channel", "world"}, {"rate_Hz", 50}})["ok"].get<bool>());
  auto bad = client();
  bad->send_text(R"({"op":"ping","pad":")" + std::string(70 * 1024, 'x') + "\"}");
  ASSERT_TRUE(bad->wait_closed());
  EXPECT_EQ(bad->close_code(), 1009);  // RFC 6455: message too big
  // the other client is unaffected
  const std::size_t n = good->wait_count([](const Frame& f) { return is_telemetry(f, "world"); }, 1);
  EXPECT_GE(good->wait_count([](const Frame& f) { return is_telemetry(f, "world"); }, n + 10), n + 10);
  // a frame just under the limit is fine
  auto ok = client();
  json r = ok->request({{"op", "ping"}, {"pad", std::string(60 * 1024, 'x')}});
  EXPECT_EQ(r["error"]["code"], "unknown_field");  // answered (ping takes no fields), not closed
}

// (Invalid UTF-8 in a text frame: websocketpp's client refuses to send it, so that case is
// in tests/node/server.test.mjs, which expects close code 1007.)

TEST_F(ServerTest, FloodsBeyondTheRateLimitAreRefusedAndCounted) {
  ServerOptions o = test_options();
  o.hub.requests_per_s = 20.0;
  o.hub.request_burst = 40.0;
  start(o);
  auto good = client();
  ASSERT_TRUE(good->request({{"op", "subscribe"}, {"channel", "world"}, {"rate_Hz", 50}})["ok"].get<bool>());
  auto flood = client();
  const int n = 300;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < n; ++i) flood->send_json({{"op", "ping"}, {"id", i}});
  ASSERT_EQ(flood->wait_count([](const Frame& f) { return f.json.contains("ok"); }, n), static_cast<std::size_t>(n));
  const double elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  int ok = 0, limited = 0;
  for (const auto& f : flood->frames()) {
    if (f.json.value("ok", false)) ++ok;
    else if (f.json["error"]["code"] == "rate_limited") ++limited;
  }
  EXPECT_EQ(ok + limited, n);
  // a token bucket passes at most burst + rate · elapsed
  EXPECT_LE(ok, 40 + static_cast<int>(20.0 * elapsed_s) + 1);
  EXPECT_GE(ok, 40);
  EXPECT_GT(limited, 0);
  // the well-behaved client is still served
  const std::size_t m = good->wait_count([](const Frame& f) { return is_telemetry(f, "world"); }, 1);
  EXPECT_GE(good->wait_count([](const Frame& f) { return is_telemetry(f, "world"); }, m + 10), m + 10);
  EXPECT_EQ(server->stats().hub.rate_limited, static_cast<uint64_t>(limited));
}

}  // namespace
}  // namespace phui::server::testing

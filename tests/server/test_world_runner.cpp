// WorldRunner over the real Bullet world: commands applied at step boundaries, pushes that
// really press the ring, live tuning that really changes the admittance, recording.
// Stepped on the test's thread (step_now) unless a test needs the paced thread, so the
// physics assertions are deterministic.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include "server/command_parser.hpp"
#include "server/default_scenario.hpp"
#include "server/world_runner.hpp"

namespace phui::server {
namespace {

using json = nlohmann::json;

std::unique_ptr<WorldRunner> make_runner(WorldRunnerOptions o = {}) {
  auto r = WorldRunner::create(default_serve_scenario(), std::move(o));
  EXPECT_TRUE(r.ok()) << r.error();
  return std::move(r).value();
}

// A control request as a client would send it, through the same parser.
SubmitResult send(WorldRunner& r, const std::string& op, json req) {
  req["op"] = op;
  CommandEnvelope env{parse_command(op, req, *r.describe()), op, 1, json(7)};
  return r.submit(std::move(env));
}

int vehicle_index(const Snapshot& s, const std::string& name) { return s.find_vehicle(name); }

// cosine of the angle between a and b (0 if either is zero)
double cos_angle(const Vec3& a, const Vec3& b) {
  return a.norm() > 0 && b.norm() > 0 ? a.dot(b) / (a.norm() * b.norm()) : 0.0;
}

TEST(WorldRunner, PushOnASensorActivatesThatButtonAndTheEstimatePointsAlongItsNormal) {
  auto r = make_runner();
  r->step_now(500);  // settle the hover (0.5 s)
  const uint64_t cursor = r->events().next_seq();
  ASSERT_TRUE(send(*r, "push", {{"vehicle", "uav1"}, {"sensor", 3}, {"force_N", 2.0}, {"duration_s", 1.5}}).ok);

  const VehicleParams& p = r->describe()->find_vehicle("uav1")->params;
  const Vec3 N3_B = p.ring.sensors[2].normal_B;  // inward normal of s3 (paper §4)
  double t_active = -1.0, t_aligned = -1.0;
  double t_end = 4.0;
  Vec3 est_late = Vec3::Zero(), truth_late = Vec3::Zero();
  while (r->latest()->t_s < t_end) {
    r->step_now(2);  // one control period (500 Hz)
    const auto s = r->latest();
    const VehicleFrame& v = s->vehicles[vehicle_index(*s, "uav1")];
    const Measurement& m = v.measurement;
    if (t_active < 0 && m.ring[2].active) t_active = s->t_s;
    if (t_active >= 0 && t_aligned < 0) {
      // the split attributes the interaction to s3 alone: F̂_int^B = f_3 N_3 with f_3 >= F_sa
      const Vec3 F_int_W = v.telemetry.F_int_W;
      const Vec3 N3_W = v.truth.R_WB * N3_B;
      if (v.telemetry.split.n_active == 1 && v.telemetry.split.sensor[0] == 2 && cos_angle(F_int_W, N3_W) > 0.999 &&
          F_int_W.norm() >= p.ring.sensors[2].activation_N - 1e-9)
        t_aligned = s->t_s;
    }
    // while pressed and settled (1 s into the press), the estimate matches the truth
    if (t_active >= 0 && s->t_s <= t_active + 1.0 + 1e-9) {
      est_late = v.telemetry.F_int_W;
      truth_late = v.truth.F_int_W_N;
    }
    if (t_active >= 0) t_end = std::min(t_end, t_active + 1.2);
  }
  ASSERT_GE(t_active, 0.0) << "s3 never activated";
  ASSERT_GE(t_aligned, 0.0) << "F_int never along N_3";
  EXPECT_LE(t_aligned - t_active, 0.100) << "activation at " << t_active << " s, aligned at " << t_aligned << " s";

  // only s3 was pressed: the button events name it and no other
  std::vector<std::shared_ptr<const Event>> ev;
  r->events().read(cursor, 10000, ev);
  int s3_on = 0, others = 0;
  for (const auto& e : ev) {
    const json j = json::parse(e->json);
    if (j["type"] != "button" || j["vehicle"] != "uav1") continue;
    if (j["sensor"] == 3 && j["active"] == true) ++s3_on;
    if (j["sensor"] != 3) ++others;
  }
  EXPECT_GE(s3_on, 1);
  EXPECT_EQ(others, 0);

  // one second into the press the residual (time constant 1/K_I = 0.2 s) has converged to
  // within e^-5 of a constant force; the hand's force is nearly constant by then. The
  // estimate points like the true force (a pure N_3 push: the split's model is exact here)
  ASSERT_GT(truth_late.norm(), 1.0);
  EXPECT_GT(cos_angle(est_late, truth_late), 0.95) << est_late.transpose() << " vs " << truth_late.transpose();
  EXPECT_NEAR(est_late.norm(), truth_late.norm(), 0.25 * truth_late.norm());
}

TEST(WorldRunner, SetParamsSigmaMakesAPushedVehicleReturnToItsTrajectory) {
  // Paper §9.2: with σ = 0 the admittance has no spring and a pushed vehicle stays where it
  // was pushed; with σ > 0 it returns to p_d. Same push on both vehicles, uav2 tuned live.
  auto r = make_runner();
  r->step_now(500);
  ASSERT_TRUE(send(*r, "set_params", {{"vehicle", "uav2"}, {"params", {{"admittance", {{"sigma_Npm", 2.0}}}}}}).ok);
  r->step_now(1);
  EXPECT_EQ(r->describe()->find_vehicle("uav2")->params.admittance.sigma_Npm, Vec3::Constant(2.0));
  EXPECT_EQ(r->describe()->find_vehicle("uav1")->params.admittance.sigma_Npm, Vec3::Zero());
  for (const char* v : {"uav1", "uav2"})
    ASSERT_TRUE(send(*r, "push", {{"vehicle", v}, {"sensor", 1}, {"force_N", 2.0}, {"duration_s", 1.0}}).ok);

  // run until both pushes are over, then 5 s more
  double t_free = 0.0;
  double peak[2] = {0, 0};
  const char* names[2] = {"uav1", "uav2"};
  for (int k = 0; k < 8000; ++k) {
    r->step_now(1);
    const auto s = r->latest();
    bool any_contact = false;
    for (int i = 0; i < 2; ++i) {
      const VehicleFrame& v = s->vehicles[vehicle_index(*s, names[i])];
      any_contact = any_contact || v.truth.in_contact;
      peak[i] = std::max(peak[i], (v.telemetry.p_a_W - v.telemetry.p_d_W).norm());
    }
    if (any_contact) t_free = s->t_s;
  }
  ASSERT_GT(t_free, 0.5) << "the pushes never touched";
  const auto s = r->latest();
  ASSERT_GT(s->t_s - t_free, 4.0);
  const double off1 = (s->vehicles[vehicle_index(*s, "uav1")].telemetry.p_a_W - s->vehicles[vehicle_index(*s, "uav1")].telemetry.p_d_W).norm();
  const double off2 = (s->vehicles[vehicle_index(*s, "uav2")].telemetry.p_a_W - s->vehicles[vehicle_index(*s, "uav2")].telemetry.p_d_W).norm();
  // both were really moved
  EXPECT_GT(peak[0], 0.05);
  EXPECT_GT(peak[1], 0.05);
  // σ = 0: no restoring force, the reference stays displaced (damping only stops it)
  EXPECT_GT(off1, 0.5 * peak[0]);
  // σ = 2 N/m, μ = 1 kg, δ = 1 N·s/m: ω_n = √2 rad/s, ζ = δ/(2√(σμ)) = 0.35, envelope
  // e^(−ζ ω_n t) = e^(−0.5 t): more than 4 s after release below e^-2 ≈ 0.14 of the peak
  EXPECT_LT(off2, 0.2 * peak[1]) << "peak " << peak[1];
}

TEST(WorldRunner, CommandsThatFailWhenAppliedAreReportedToTheirSender) {
  auto r = make_runner();
  ASSERT_TRUE(send(*r, "push", {{"vehicle", "uav1"}, {"sensor", 1}, {"force_N", 1.0}, {"duration_s", 1.0}}).ok);
  // uav2 is removed before the trajectory for it is applied (queued: applied in order)
  ASSERT_TRUE(send(*r, "world", {{"action", "remove_vehicle"}, {"vehicle", "uav2"}}).ok);
  CommandEnvelope late{parse_command("trajectory", {{"op", "trajectory"}, {"vehicle", "uav2"}, {"kind", "land"}}, *r->describe()),
                       "trajectory", 42, json("abc")};
  ASSERT_TRUE(r->submit(std::move(late)).ok);
  const uint64_t cursor = r->events().next_seq();
  r->step_now(1);
  std::vector<std::shared_ptr<const Event>> ev;
  r->events().read(cursor, 1000, ev);
  bool reported = false;
  for (const auto& e : ev) {
    const json j = json::parse(e->json);
    if (j["type"] != "command_failed") continue;
    reported = true;
    EXPECT_EQ(e->session, 42u);
    EXPECT_EQ(j["id"], "abc");
    EXPECT_EQ(j["error"]["code"], "unknown_vehicle");
  }
  EXPECT_TRUE(reported);
  EXPECT_EQ(r->describe()->vehicles.size(), 1u);
}

TEST(WorldRunner, TelemetryRateAndSnapshotsFollowPhysicsSteps) {
  WorldRunnerOptions o;
  o.telemetry_rate_Hz = 250.0;
  auto r = make_runner(o);
  EXPECT_DOUBLE_EQ(r->describe()->physics_rate_Hz, 1000.0);
  EXPECT_DOUBLE_EQ(r->describe()->telemetry_rate_Hz, 250.0);
  const uint64_t seq0 = r->latest()->seq;
  r->step_now(400);
  const auto s = r->latest();
  EXPECT_NEAR(s->t_s, 0.4, 1e-12);
  // one snapshot per 4 steps, plus the one step_now publishes at the end
  EXPECT_EQ(s->seq - seq0, 100u + 1u);
  ASSERT_EQ(s->vehicles.size(), 2u);
  EXPECT_EQ(s->vehicles[0].measurement.n_sensors, 8);
  // hovering: near the initial position, true state in the snapshot
  EXPECT_NEAR(s->vehicles[0].truth.p_W_m.z(), 1.0, 0.05);
  EXPECT_NEAR(s->vehicles[1].truth.p_W_m.y(), 2.0, 0.05);
}

// every vehicle's true state, measurement and stack output in two snapshots, bit for bit
void expect_same_vehicles(const Snapshot& a, const Snapshot& b) {
  ASSERT_EQ(a.vehicles.size(), b.vehicles.size());
  EXPECT_EQ(a.t_s, b.t_s);
  for (size_t i = 0; i < a.vehicles.size(); ++i) {
    const VehicleFrame &va = a.vehicles[i], &vb = b.vehicles[i];
    EXPECT_EQ(va.truth.p_W_m, vb.truth.p_W_m) << va.name;
    EXPECT_EQ(va.truth.v_W_mps, vb.truth.v_W_mps) << va.name;
    EXPECT_EQ(va.measurement.p_W_m, vb.measurement.p_W_m) << va.name;
    EXPECT_EQ(va.telemetry.residual, vb.telemetry.residual) << va.name;
    EXPECT_EQ(va.telemetry.F_int_W, vb.telemetry.F_int_W) << va.name;
    EXPECT_EQ(va.telemetry.rotor_speed_radps, vb.telemetry.rotor_speed_radps) << va.name;
  }
}

TEST(WorldRunner, TwoThreadsServeTheSameWorldAsOne) {
  // the same push on the default scenario, stepped on the test's thread by a one-thread
  // and a two-thread world: equal while the avatar presses s3 and after it let go
  WorldRunnerOptions two;
  two.threads = 2;
  two.parallel_min_items = 0;  // 3 vehicles: below the default, the passes would run on one
  auto a = make_runner();
  auto b = make_runner(two);
  for (WorldRunner* r : {a.get(), b.get()}) {
    r->step_now(300);
    ASSERT_TRUE(send(*r, "push", {{"vehicle", "uav1"}, {"sensor", 3}, {"force_N", 2.0}, {"duration_s", 0.8}}).ok);
    r->step_now(700);
  }
  const auto pa = a->latest();
  EXPECT_GT(pa->vehicles[vehicle_index(*pa, "uav1")].telemetry.F_int_W.norm(), 0.5) << "the push presses the ring";
  expect_same_vehicles(*pa, *b->latest());
  a->step_now(800);
  b->step_now(800);
  expect_same_vehicles(*a->latest(), *b->latest());
}

TEST(WorldRunner, PauseStepAndResetOnTheWorldThread) {
  auto r = make_runner();
  r->start();
  ASSERT_TRUE(send(*r, "world", {{"action", "pause"}}).ok);
  // wait until paused
  for (int i = 0; i < 500 && !r->latest()->world.paused; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  ASSERT_TRUE(r->latest()->world.paused);
  const auto before = r->latest();
  std::this_thread::sleep_for(std::chrono::milliseconds(60));
  EXPECT_EQ(r->latest()->t_s, before->t_s) << "a paused world does not advance";
  ASSERT_TRUE(send(*r, "world", {{"action", "step"}, {"steps", 250}}).ok);
  for (int i = 0; i < 1000 && r->latest()->t_s < before->t_s + 0.25 - 1e-9; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  EXPECT_NEAR(r->latest()->t_s, before->t_s + 0.25, 1e-9) << "exactly 250 steps of 1 ms";
  ASSERT_TRUE(send(*r, "world", {{"action", "reset"}}).ok);
  for (int i = 0; i < 500 && r->latest()->epoch == before->epoch; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  EXPECT_EQ(r->latest()->epoch, before->epoch + 1);
  EXPECT_LT(r->latest()->t_s, 0.05);
  r->stop();
}

TEST(WorldRunner, RecordsARunDirectoryWhileServing) {
  const std::filesystem::path runs = std::filesystem::path(PHUI_BINARY_DIR) / "test-runs-server";
  std::filesystem::remove_all(runs);
  WorldRunnerOptions o;
  o.runs_dir = runs.string();
  auto r = make_runner(o);
  ASSERT_TRUE(send(*r, "record", {{"action", "start"}, {"name", "live"}}).ok);
  r->step_now(100);
  EXPECT_TRUE(r->latest()->world.recording);
  EXPECT_EQ(send(*r, "record", {{"action", "start"}}).code, ErrorCode::Failed);  // already recording
  r->step_now(400);
  ASSERT_TRUE(send(*r, "record", {{"action", "stop"}}).ok);
  r->step_now(1);
  EXPECT_FALSE(r->latest()->world.recording);
  const auto dir = runs / "live";
  for (const char* f : {"telemetry_uav1.csv", "telemetry_uav2.csv", "summary.json", "scenario.json", "events.jsonl"})
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
  // rows at the scenario's telemetry rate (100 Hz) over the 0.5 s recorded, plus the header
  std::ifstream csv(dir / "telemetry_uav1.csv");
  int lines = 0;
  for (std::string line; std::getline(csv, line);) ++lines;
  EXPECT_NEAR(lines - 1, 50, 2);
  std::ifstream sj(dir / "summary.json");
  const json summary = json::parse(sj);
  EXPECT_NEAR(summary["record_from_s"].get<double>(), 0.0, 1e-9);
  EXPECT_NEAR(summary["record_to_s"].get<double>(), 0.5, 0.002);
  EXPECT_TRUE(summary["vehicles"].is_object() || summary["vehicles"].is_array());
}

}  // namespace
}  // namespace phui::server

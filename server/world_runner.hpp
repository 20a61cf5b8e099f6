#pragma once
// WorldRunner: the real SimulationService — an engine World (built from a Scenario)
// stepped on its own thread, paced to real time × speed, pausable and single-steppable.
//   network threads: submit() queues typed commands (bounded); describe()/latest() read
//                    immutable objects swapped under a mutex
//   world thread:    per loop: apply queued commands (at a step boundary, also while
//                    paused) → step the World as many physics steps as wall time allows →
//                    after each step: recorder/metrics (while recording), World events →
//                    EventLog, failsafe flags → events, and every publish_every steps a
//                    Snapshot (the telemetry rate)
// Nothing the network does can block a step for longer than a queue push; a slow
// client cannot slow the world (the server reads snapshots, the world never waits on it).
// If the machine cannot keep the requested pace the runner does not burst to catch up
// more than max_catch_up_s: it drops the debt, flags `behind` and says so in an event.
//
// Recording: `record start` opens a run directory (engine RunRecorder: telemetry CSV per
// vehicle, avatars.csv, events.jsonl, scenario.json) under runs_dir and tracks RunMetrics
// from then on; `record stop` (or reset/load/shutdown) writes summary.json and closes it.
//
// The operator's hand: `push`/`impact` without an avatar use a hidden avatar per vehicle
// ("op-<vehicle>", not listed in the description), placed just outside the ring point it
// is about to press, so the push starts at once and never has to travel around the ring.
//
// Hardware links (attach_hardware, phui serve --hardware; docs/hardware.md): the runner
// owns each vehicle's HardwareLink on the world thread and ticks it at the vehicle's
// control rate on the link clock — wall time (LinkClock::Wall: seconds since the runner
// was made, independent of pause and speed; the real vehicle does not pause) or the
// world's sim time (LinkClock::Sim: lockstep with an emulator in tests). It ticks whether
// the vehicle is on sim or on hardware (health, the zero-thrust setpoint stream PX4 wants
// before offboard). The ops backend/arm/disarm/land/kill go to HardwareLink::request;
// its refusals come back as `command_failed` (code failed, "refused (<OpResult code>)").
// While a vehicle is on hardware its simulated twin is out of the physics (removed from
// the World, its definition kept); its snapshot frame (measurement, stack telemetry) comes
// from the HardwareLink; switched back to sim, the twin returns at rest, hovering where it
// was taken out. Every LinkEvent is an event {type: "link", vehicle, kind, ...}.
#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "engine/metrics.hpp"
#include "engine/run_recorder.hpp"
#include "engine/scenario.hpp"
#include "engine/world.hpp"
#include "server/simulation_service.hpp"
#include "server/mavlink/link_event.hpp"
#include "vehicles/result.hpp"

namespace phui::mavlink {
class HardwareLink;
}  // namespace phui::mavlink

namespace phui::server {

// The time base of the hardware links (see the header comment).
enum class LinkClock { Wall, Sim };

struct WorldRunnerOptions {
  double speed = 1.0;               // real-time factor (sim seconds per wall second)
  bool start_paused = false;
  double telemetry_rate_Hz = 250.0; // snapshots per sim second (rounded to whole physics steps)
  std::size_t max_queued_commands = 1024;
  double max_catch_up_s = 0.1;      // wall-time debt the world may make up in a burst
  int max_steps_per_batch = 50;     // commands are applied at least this often (steps)
  std::string runs_dir = "runs";    // `record` writes run directories here
  // `world load`: reads a scenario (nullptr: not available). Called on the network
  // thread; the path has been checked against scenario_roots.
  std::function<Result<Scenario>(const std::string& path)> load_scenario;
  std::vector<std::string> scenario_roots;  // directories `world load` may read from
  std::size_t event_capacity = 4096;
  LinkClock link_clock = LinkClock::Wall;  // hardware links' time base
  int threads = 1;  // WorldDef::threads of every world built (start, reset, load): 1..64
  int parallel_min_items = WorldDef{}.parallel_min_items;  // WorldDef::parallel_min_items, likewise
};

class WorldRunner final : public SimulationService {
 public:
  // Builds the World from `scenario` (vehicles, HIL button windows, avatars and their
  // scripts, as ScenarioRunner does). Errors name the scenario part that was rejected.
  static Result<std::unique_ptr<WorldRunner>> create(const Scenario& scenario, WorldRunnerOptions options = {});
  ~WorldRunner() override;  // stop()

  // Starts the world thread (paced stepping). Idempotent.
  void start();
  // Stops and joins the world thread; finishes a recording (summary.json). Idempotent.
  // The hardware links stay open until the runner is destroyed (their setpoint streams
  // stop with the thread: the autopilot's own offboard-loss failsafe takes over).
  void stop();

  // Attaches a hardware link to the scenario vehicle `vehicle` (before start(); at most
  // one per vehicle). "" or what is wrong.
  std::string attach_hardware(const std::string& vehicle, std::unique_ptr<mavlink::HardwareLink> link,
                              HardwareDescription description);

  // ---- SimulationService ----
  std::shared_ptr<const WorldDescription> describe() const override;
  SubmitResult submit(CommandEnvelope cmd) override;
  std::shared_ptr<const Snapshot> latest() const override;
  const EventLog& events() const override { return events_; }

  // ---- without the thread (tests, benchmarks): run on the caller's thread ----
  // Applies queued commands and steps `n` physics steps unpaced (ignores pause), with
  // everything a step does (events, snapshots, recording). Must not be called while the
  // thread runs.
  void step_now(int64_t n);

  // Wall-clock pacing statistics (world thread, informative only).
  struct PacingStats {
    int64_t steps = 0;
    uint64_t behind_episodes = 0;  // times the debt was dropped
    double max_step_batch_ms = 0;  // longest batch of steps between two command checks
  };
  PacingStats pacing() const;

 private:
  struct Queued {
    CommandEnvelope env;
    std::shared_ptr<const Scenario> scenario;  // `world load`: loaded on the network thread
  };

  // One hardware link and the simulated twin it replaces while on hardware.
  struct Hardware {
    std::string vehicle;
    std::unique_ptr<mavlink::HardwareLink> link;
    HardwareDescription description;
    double period_s = 0.002;         // the vehicle's control period
    double next_tick_s = -1e300;     // link clock
    std::optional<VehicleDef> twin;  // set while on hardware: the twin out of the physics
    std::vector<mavlink::LinkEvent> events;  // scratch for drain_events
  };

  WorldRunner(const Scenario& scenario, WorldRunnerOptions options);
  std::string build_world(const Scenario& scenario);  // "" or error; replaces world_
  void loop();
  void apply_commands();
  void apply(Queued& q);
  void apply_avatar_act(const CommandEnvelope& env, const AvatarActCommand& c);
  void apply_world(Queued& q, const WorldCommand& c);
  void apply_record(const CommandEnvelope& env, const RecordCommand& c);
  void fail(const CommandEnvelope& env, ErrorCode code, const std::string& message);
  void step_once();
  void after_step();
  void publish_snapshot();
  void publish_description();
  void publish_world_events();
  void check_failsafes();
  // hardware links (world thread)
  double link_now() const;
  double next_link_tick_wall_s() const;  // steady-clock seconds (wall_now_s() base); +inf if none
  void service_links();
  void publish_link_events(Hardware& h);
  void apply_hardware(const CommandEnvelope& env, const HardwareCommand& c);
  void take_twin_out(Hardware& h);
  void put_twin_back(Hardware& h);
  Hardware* hardware_of(const std::string& vehicle) const;
  bool on_hardware(const std::string& vehicle) const;
  const Hardware* first_on_hardware() const;
  LinkFrame link_frame(const Hardware& h, double t) const;
  std::string start_recording(const std::string& name);
  void stop_recording(const std::string& why);
  std::optional<AvatarId> operator_hand(const std::string& vehicle, const Vec3& home_W_m);
  void anchor_pacing();

  WorldRunnerOptions opt_;
  Scenario scenario_;  // what reset rebuilds (world thread)

  // world-thread state
  std::unique_ptr<World> world_;
  std::vector<WorldEvent> world_events_;
  std::map<std::string, uint32_t> last_flags_;  // per vehicle, for failsafe events
  int64_t publish_every_ = 4;
  uint64_t epoch_ = 0;
  uint64_t seq_ = 0;
  uint64_t description_version_ = 0;
  bool paused_ = false;
  double speed_ = 1.0;
  int64_t pending_steps_ = 0;
  bool description_dirty_ = false;  // republish after the next step (queued World changes)
  bool behind_ = false;
  double behind_until_wall_s_ = 0.0;
  double anchor_wall_s_ = 0.0;
  int64_t anchor_step_ = 0;
  double rtf_wall_s_ = 0.0, rtf_sim_s_ = 0.0, rtf_ = 0.0;
  std::unique_ptr<RunRecorder> recorder_;
  std::unique_ptr<RunMetrics> metrics_;
  double record_start_s_ = 0.0;
  std::string record_dir_;

  // shared state
  mutable std::mutex state_mu_;
  std::shared_ptr<const WorldDescription> description_;
  std::shared_ptr<const Snapshot> latest_;
  PacingStats pacing_;

  std::mutex queue_mu_;
  std::condition_variable wake_;
  std::deque<Queued> queue_;
  bool stop_requested_ = false;  // guarded by queue_mu_

  std::vector<std::unique_ptr<Hardware>> hardware_;
  double link_wall0_s_ = 0.0;     // LinkClock::Wall: wall_now_s() at construction
  double sim_link_base_s_ = 0.0;  // LinkClock::Sim: sim time of earlier epochs (monotonic link time)

  std::atomic<bool> recording_{false};
  EventLog events_;
  std::thread thread_;
  bool started_ = false;
};

}  // namespace phui::server

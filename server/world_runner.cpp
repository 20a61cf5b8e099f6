#include "server/world_runner.hpp"

#include "engine/scenario_world.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <limits>

#include "server/command_parser.hpp"
#include "server/mavlink/hardware_link.hpp"
#include "vehicles/vehicle_params_json.hpp"

namespace phui::server {

namespace {

using json = nlohmann::json;
namespace fs = std::filesystem;

double wall_now_s() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

std::chrono::steady_clock::time_point wall_time_point(double s) {
  using namespace std::chrono;
  return steady_clock::time_point(duration_cast<steady_clock::duration>(duration<double>(s)));
}

int64_t steady_ns() {
  using namespace std::chrono;
  return duration_cast<nanoseconds>(steady_clock::now().time_since_epoch()).count();
}

const std::string kOperatorPrefix = "op-";

// The flags that are failsafes (the stack degraded its behaviour to stay safe).
constexpr uint32_t kFailsafeFlags = kFlagBadMeasurement | kFlagSplitFallback | kFlagDisarmed | kFlagPoseInvalid;
const char* failsafe_name(uint32_t bit) {
  switch (bit) {
    case kFlagBadMeasurement: return "bad_measurement";
    case kFlagSplitFallback: return "split_fallback";
    case kFlagDisarmed: return "disarmed";
    case kFlagPoseInvalid: return "pose_invalid";
    default: return "unknown";
  }
}

const char* command_name(uint16_t command) {
  switch (command) {
    case mavlink::mav::kCmdNavLand: return "nav_land";
    case mavlink::mav::kCmdDoSetMode: return "do_set_mode";
    case mavlink::mav::kCmdComponentArmDisarm: return "component_arm_disarm";
    default: return "other";
  }
}

mavlink::HardwareOp hardware_op(HardwareAction a) {
  switch (a) {
    case HardwareAction::ToHardware: return mavlink::HardwareOp::SwitchToHardware;
    case HardwareAction::ToSim: return mavlink::HardwareOp::SwitchToSim;
    case HardwareAction::Arm: return mavlink::HardwareOp::Arm;
    case HardwareAction::Disarm: return mavlink::HardwareOp::Disarm;
    case HardwareAction::Land: return mavlink::HardwareOp::Land;
    case HardwareAction::Kill: return mavlink::HardwareOp::Kill;
  }
  return mavlink::HardwareOp::Kill;
}

// `path` resolved inside one of `roots` (canonical), or "" if it is not.
std::string resolve_in_roots(const std::string& path, const std::vector<std::string>& roots) {
  std::error_code ec;
  std::vector<fs::path> candidates;
  if (fs::path(path).is_absolute()) candidates.emplace_back(path);
  else
    for (const auto& r : roots) candidates.push_back(fs::path(r) / path);
  for (const auto& c : candidates) {
    const fs::path canon = fs::canonical(c, ec);
    if (ec) continue;
    for (const auto& r : roots) {
      const fs::path root = fs::canonical(r, ec);
      if (ec) continue;
      auto [ri, ci] = std::mismatch(root.begin(), root.end(), canon.begin(), canon.end());
      if (ri == root.end()) return canon.string();
    }
  }
  return "";
}

}  // namespace

// ---- construction ---------------------------------------------------------------------------

WorldRunner::WorldRunner(const Scenario& scenario, WorldRunnerOptions options)
    : opt_(std::move(options)), scenario_(scenario), events_(opt_.event_capacity) {
  paused_ = opt_.start_paused;
  speed_ = std::clamp(opt_.speed, limits::kMinSpeed, limits::kMaxSpeed);
  link_wall0_s_ = wall_now_s();
}

Result<std::unique_ptr<WorldRunner>> WorldRunner::create(const Scenario& scenario, WorldRunnerOptions options) {
  using R = Result<std::unique_ptr<WorldRunner>>;
  if (!(options.telemetry_rate_Hz > 0.0) || !std::isfinite(options.telemetry_rate_Hz))
    return R::failure("telemetry_rate_Hz: expected a positive number");
  std::unique_ptr<WorldRunner> r(new WorldRunner(scenario, std::move(options)));
  try {
    if (std::string e = r->build_world(scenario); !e.empty()) return R::failure(scenario.source + ": " + e);
  } catch (const std::exception& e) {
    return R::failure(scenario.source + ": " + e.what());
  }
  r->publish_description();
  r->publish_snapshot();
  return R(std::move(r));
}

WorldRunner::~WorldRunner() { stop(); }

std::string WorldRunner::attach_hardware(const std::string& vehicle, std::unique_ptr<mavlink::HardwareLink> link,
                                         HardwareDescription description) {
  const std::string where = "hardware link of \"" + vehicle + "\"";
  if (started_) return where + ": attach before start()";
  if (!link) return where + ": no link";
  const auto id = world_->vehicle_by_name(vehicle);
  if (!id) {
    std::string list;
    for (VehicleId v : world_->vehicle_ids()) list += (list.empty() ? "" : ", ") + world_->vehicle(v).name;
    return where + ": the scenario has no vehicle \"" + vehicle + "\" (vehicles: " + (list.empty() ? "none" : list) + ")";
  }
  if (hardware_of(vehicle)) return where + ": the vehicle already has one";
  auto h = std::make_unique<Hardware>();
  h->vehicle = vehicle;
  h->link = std::move(link);
  h->description = std::move(description);
  h->period_s = 1.0 / world_->vehicle_def(*id).nominal.control_rate_Hz;
  h->events.reserve(64);
  hardware_.push_back(std::move(h));
  publish_description();
  publish_snapshot();
  return "";
}

std::string WorldRunner::build_world(const Scenario& scenario) {
  WorldDef wd = scenario.world;
  wd.threads = opt_.threads;  // results are identical for any; a loaded scenario keeps it
  wd.parallel_min_items = opt_.parallel_min_items;
  wd.reserve_vehicles = std::max<int>(wd.reserve_vehicles, static_cast<int>(scenario.vehicles.size()) + 4);
  wd.reserve_avatars = std::max<int>(wd.reserve_avatars, static_cast<int>(scenario.avatars.size() + scenario.vehicles.size()));
  if (std::string e = validate_world_def(wd); !e.empty()) return e;
  auto w = std::make_unique<World>(wd);
  for (std::size_t i = 0; i < scenario.vehicles.size(); ++i) {
    Result<VehicleId> id = add_scenario_vehicle(*w, scenario.vehicles[i], i);
    if (!id) return id.error();
  }
  if (std::string e = add_scenario_avatars(*w, scenario.avatars); !e.empty()) return e;
  // only now replace the running world (a failed load keeps the old one)
  if (world_) sim_link_base_s_ += world_->time_s();  // the link clock never runs backwards
  world_ = std::move(w);
  // a vehicle on hardware keeps its twin out of the physics (reset/load are refused while
  // one is, so this only keeps the invariant)
  for (auto& h : hardware_)
    if (h->twin)
      if (auto vid = world_->vehicle_by_name(h->vehicle)) world_->remove_vehicle(*vid);
  world_events_.reserve(1024);
  last_flags_.clear();
  publish_every_ = std::max<int64_t>(1, std::llround(1.0 / (world_->dt_s() * opt_.telemetry_rate_Hz)));
  return "";
}

// ---- SimulationService ----------------------------------------------------------------------

std::shared_ptr<const WorldDescription> WorldRunner::describe() const {
  std::lock_guard lock(state_mu_);
  return description_;
}

std::shared_ptr<const Snapshot> WorldRunner::latest() const {
  std::lock_guard lock(state_mu_);
  return latest_;
}

WorldRunner::PacingStats WorldRunner::pacing() const {
  std::lock_guard lock(state_mu_);
  return pacing_;
}

SubmitResult WorldRunner::submit(CommandEnvelope cmd) {
  Queued q{std::move(cmd), nullptr};
  if (const auto* w = std::get_if<WorldCommand>(&q.env.command); w && w->action == WorldAction::Load) {
    if (!opt_.load_scenario) return SubmitResult::refused(ErrorCode::NotAvailable, "world.load: not available");
    const std::string path = resolve_in_roots(w->scenario, opt_.scenario_roots);
    if (path.empty()) {
      std::string roots;
      for (const auto& r : opt_.scenario_roots) roots += (roots.empty() ? "" : ", ") + r;
      return SubmitResult::refused(ErrorCode::Failed, "world.scenario: no file \"" + w->scenario +
                                                          "\" in the scenario directories (" + roots + ")");
    }
    Result<Scenario> s = opt_.load_scenario(path);  // parsed and validated here, off the world thread
    if (!s) return SubmitResult::refused(ErrorCode::Failed, "world.scenario: " + s.error());
    q.scenario = std::make_shared<const Scenario>(std::move(s).value());
  }
  if (const auto* r = std::get_if<RecordCommand>(&q.env.command)) {
    if (r->start && recording_) return SubmitResult::refused(ErrorCode::Failed, "record: already recording");
    if (!r->start && !recording_) return SubmitResult::refused(ErrorCode::Failed, "record: not recording");
  }
  if (const auto* hc = std::get_if<HardwareCommand>(&q.env.command); hc && hc->action == HardwareAction::ToHardware) {
    // what the latest snapshot already tells; the world thread decides for good
    const auto snap = latest();
    const int i = snap->find_vehicle(hc->vehicle);
    if (i >= 0) {
      const VehicleFrame& f = snap->vehicles[static_cast<std::size_t>(i)];
      if (f.backend == "sim" && f.link && !f.link->healthy)
        return SubmitResult::refused(ErrorCode::Failed, "backend: refused (link_unhealthy): the hardware link of \"" +
                                                            hc->vehicle + "\" is not healthy: " + f.link->reason);
    }
    if (snap->world.paused || snap->world.speed != 1.0)
      return SubmitResult::refused(ErrorCode::Failed,
                                   "backend: refused: a vehicle on hardware flies in real time: resume the world and "
                                   "set speed 1 first");
  }
  if (const auto* d = std::get_if<DisturbanceCommand>(&q.env.command); d && d->kind == DisturbanceKind::Wind)
    return SubmitResult::refused(ErrorCode::NotAvailable,
                                 "disturbance.wind: the wind is set by the scenario (world.wind); live changes are "
                                 "not supported");
  {
    std::lock_guard lock(queue_mu_);
    if (queue_.size() >= opt_.max_queued_commands)
      return SubmitResult::refused(ErrorCode::Busy, "the command queue is full (" +
                                                        std::to_string(opt_.max_queued_commands) + "): try again");
    queue_.push_back(std::move(q));
  }
  wake_.notify_one();
  return SubmitResult::accepted({{"queued", true}});
}

// ---- the world thread --------------------------------------------------------------------------

void WorldRunner::start() {
  if (started_) return;
  started_ = true;
  thread_ = std::thread([this] { loop(); });
}

void WorldRunner::stop() {
  if (started_) {
    {
      std::lock_guard lock(queue_mu_);
      stop_requested_ = true;
    }
    wake_.notify_all();
    if (thread_.joinable()) thread_.join();
    started_ = false;
  }
  stop_recording("shutdown");  // the world thread is gone: safe on this thread
}

void WorldRunner::anchor_pacing() {
  anchor_wall_s_ = wall_now_s();
  anchor_step_ = world_->step_count();
}

void WorldRunner::loop() {
  anchor_pacing();
  rtf_wall_s_ = anchor_wall_s_;
  rtf_sim_s_ = world_->time_s();
  for (;;) {
    {
      std::lock_guard lock(queue_mu_);
      if (stop_requested_) break;
    }
    apply_commands();

    service_links();  // hardware links tick on their own clock, paused or not

    if (paused_ && pending_steps_ == 0) {  // wait for a command (or the next link tick)
      const double wake = std::min(wall_now_s() + 0.05, next_link_tick_wall_s());
      std::unique_lock lock(queue_mu_);
      wake_.wait_until(lock, wall_time_point(wake), [&] { return stop_requested_ || !queue_.empty(); });
      continue;
    }
    if (pending_steps_ > 0) {  // single-stepping: as fast as possible, in batches
      const int64_t n = std::min<int64_t>(pending_steps_, opt_.max_steps_per_batch);
      for (int64_t i = 0; i < n; ++i) step_once();
      pending_steps_ -= n;
      if (pending_steps_ == 0) publish_snapshot();
      anchor_pacing();
      continue;
    }

    // paced: the steps that wall time × speed allows since the anchor
    const double now = wall_now_s();
    const double dt = world_->dt_s();
    const int64_t due = anchor_step_ + static_cast<int64_t>(std::floor((now - anchor_wall_s_) * speed_ / dt));
    int64_t n = due - world_->step_count();
    if (n <= 0) {
      const double next_wall = std::min(
          anchor_wall_s_ + static_cast<double>(world_->step_count() + 1 - anchor_step_) * dt / speed_,
          next_link_tick_wall_s());
      std::unique_lock lock(queue_mu_);
      wake_.wait_until(lock, wall_time_point(next_wall), [&] { return stop_requested_ || !queue_.empty(); });
      continue;
    }
    const int64_t max_debt = std::max<int64_t>(1, std::llround(opt_.max_catch_up_s * speed_ / dt));
    if (n > max_debt) {  // the machine cannot keep this pace: drop the debt, say so
      {
        std::lock_guard lock(state_mu_);
        ++pacing_.behind_episodes;
      }
      if (!behind_)
        events_.publish(world_->time_s(), "behind",
                        {{"debt_s", static_cast<double>(n) * dt / speed_}, {"speed", speed_}});
      behind_ = true;
      behind_until_wall_s_ = now + 1.0;
      anchor_wall_s_ = now;
      anchor_step_ = world_->step_count();
      n = 1;
    } else if (behind_ && now > behind_until_wall_s_) {
      behind_ = false;
    }
    n = std::min<int64_t>(n, opt_.max_steps_per_batch);
    const double t0 = wall_now_s();
    for (int64_t i = 0; i < n; ++i) step_once();
    const double batch_ms = (wall_now_s() - t0) * 1e3;
    std::lock_guard lock(state_mu_);
    pacing_.max_step_batch_ms = std::max(pacing_.max_step_batch_ms, batch_ms);
  }
}

void WorldRunner::step_now(int64_t n) {
  apply_commands();
  for (int64_t i = 0; i < n; ++i) {
    step_once();
    if ((i + 1) % opt_.max_steps_per_batch == 0) apply_commands();
  }
  publish_snapshot();
}

void WorldRunner::step_once() {
  world_->step();
  after_step();
}

void WorldRunner::after_step() {
  World& w = *world_;
  if (recorder_) {
    recorder_->on_tick(w);
    metrics_->on_step(w);
  }
  world_events_.clear();
  w.drain_events(world_events_);
  if (!world_events_.empty()) {
    if (recorder_) recorder_->on_events(w, world_events_);
    publish_world_events();
  }
  if (recorder_ && !recorder_->ok()) {
    events_.publish(w.time_s(), "error", {{"message", "recording stopped: " + recorder_->error()}});
    stop_recording("error");
  }
  service_links();
  if (description_dirty_) {
    description_dirty_ = false;
    publish_description();
  }
  if (w.step_count() % publish_every_ == 0) publish_snapshot();
}

// ---- publishing --------------------------------------------------------------------------------

void WorldRunner::publish_world_events() {
  World& w = *world_;
  std::vector<AvatarId> finished_hands;
  for (const WorldEvent& e : world_events_) {
    json f = json::object();
    const VehicleSnapshot* v = w.find_vehicle(e.vehicle);
    const AvatarSnapshot* a = w.find_avatar(e.avatar);
    std::string type;
    switch (e.kind) {
      case WorldEventKind::ButtonChanged:
        type = "button";
        f = {{"sensor", e.sensor}, {"active", e.active}, {"level", e.level}};
        break;
      case WorldEventKind::ContactBegan:
      case WorldEventKind::ContactEnded: {
        type = e.kind == WorldEventKind::ContactBegan ? "contact_begin" : "contact_end";
        json partner = {{"kind", to_string(e.partner.kind)}};
        if (e.partner.kind == ContactPartnerKind::Vehicle)
          if (const auto* pv = w.find_vehicle(e.partner.vehicle)) partner["name"] = pv->name;
        if (e.partner.kind == ContactPartnerKind::Avatar)
          if (const auto* pa = w.find_avatar(e.partner.avatar)) partner["name"] = pa->name;
        f = {{"partner", partner}};
        break;
      }
      case WorldEventKind::ActionStarted: type = "action_started"; break;
      case WorldEventKind::ActionFinished: type = "action_finished"; break;
      case WorldEventKind::ActionInterrupted: type = "action_interrupted"; break;
    }
    if (e.kind == WorldEventKind::ActionStarted || e.kind == WorldEventKind::ActionFinished ||
        e.kind == WorldEventKind::ActionInterrupted)
      f = {{"action", to_string(e.action)}};
    if (v) f["vehicle"] = v->name;
    if (a) f["avatar"] = a->name;
    events_.publish(e.t_s, type, f);
    // an operator's hand goes away when its push is done (it would stand in the way of
    // the vehicle returning to its trajectory)
    if (e.kind == WorldEventKind::ActionFinished && a && a->name.rfind(kOperatorPrefix, 0) == 0)
      finished_hands.push_back(e.avatar);
  }
  for (AvatarId id : finished_hands) w.remove_avatar(id);
  notify();
}

void WorldRunner::publish_description() {
  auto d = std::make_shared<WorldDescription>();
  d->version = ++description_version_;
  d->scenario = scenario_.name;
  d->physics_rate_Hz = 1.0 / world_->dt_s();
  d->telemetry_rate_Hz = 1.0 / (world_->dt_s() * static_cast<double>(publish_every_));
  d->features.load_scenario = static_cast<bool>(opt_.load_scenario);
  d->features.record = true;
  d->features.spawn_vehicle = true;
  d->features.avatars = true;
  d->features.disturbances = true;
  d->features.wind = false;
  for (VehicleId id : world_->vehicle_ids()) {
    const VehicleDef& def = world_->vehicle_def(id);
    VehicleDescription v{def.name, def.nominal};
    if (const Hardware* h = hardware_of(def.name)) {
      v.hardware = h->description;
      v.hardware->link = h->link->backend().transport().describe();  // with the peer once learned
    }
    d->vehicles.push_back(std::move(v));
  }
  for (const auto& h : hardware_)  // on hardware: the twin is out of the World
    if (h->twin) {
      VehicleDescription v{h->vehicle, h->twin->nominal};
      v.backend = "hardware";
      v.hardware = h->description;
      v.hardware->link = h->link->backend().transport().describe();
      d->vehicles.push_back(std::move(v));
    }
  for (AvatarId id : world_->avatar_ids()) {
    const std::string& name = world_->avatar(id).name;
    if (name.rfind(kOperatorPrefix, 0) != 0) d->avatars.push_back({name});
  }
  {
    std::lock_guard lock(state_mu_);
    description_ = std::move(d);
  }
  notify();
}

void WorldRunner::check_failsafes() {
  for (VehicleId id : world_->vehicle_ids()) {
    const VehicleSnapshot& v = world_->vehicle(id);
    const uint32_t now = v.telemetry.flags & kFailsafeFlags;
    auto [it, fresh] = last_flags_.try_emplace(v.name, 0u);
    const uint32_t changed = now ^ it->second;
    it->second = now;
    for (uint32_t bit = 1; bit != 0 && bit <= kFailsafeFlags; bit <<= 1)
      if (changed & bit)
        events_.publish(v.t_s, "failsafe", {{"vehicle", v.name}, {"flag", failsafe_name(bit)}, {"active", (now & bit) != 0}});
  }
}

void WorldRunner::publish_snapshot() {
  const World& w = *world_;
  check_failsafes();
  auto s = std::make_shared<Snapshot>();
  s->seq = ++seq_;
  s->epoch = epoch_;
  s->description_version = description_version_;
  s->t_s = w.time_s();
  const double now = wall_now_s();
  if (paused_) {
    rtf_ = 0.0;
  } else if (now - rtf_wall_s_ >= 0.5) {
    rtf_ = (s->t_s - rtf_sim_s_) / (now - rtf_wall_s_);
    rtf_wall_s_ = now;
    rtf_sim_s_ = s->t_s;
  }
  s->world = {paused_, speed_, rtf_, behind_, static_cast<uint64_t>(w.step_count()), recorder_ != nullptr};
  const auto ids = w.vehicle_ids();
  s->vehicles.reserve(ids.size());
  for (VehicleId id : ids) {
    const VehicleSnapshot& v = w.vehicle(id);
    VehicleFrame f;
    f.name = v.name;
    f.armed = v.armed;
    f.measurement = v.measurement;
    if (f.measurement.n_sensors == 0) f.measurement.n_sensors = v.n_sensors;
    f.telemetry = v.telemetry;
    f.truth.p_W_m = v.p_W_m;
    f.truth.v_W_mps = v.v_W_mps;
    f.truth.R_WB = v.R_WB;
    f.truth.omega_B_radps = v.omega_B_radps;
    f.truth.F_int_W_N = v.int_true.F_W_N;
    f.truth.tau_int_B_Nm = v.int_true.tau_B_Nm;
    f.truth.F_dis_W_N = v.dis_true.F_W_N;
    f.truth.tau_dis_B_Nm = v.dis_true.tau_B_Nm;
    f.truth.sensor_force_N = v.ring_force_N;
    f.truth.in_contact = v.n_contacts > 0;
    if (const Hardware* h = hardware_of(v.name)) f.link = link_frame(*h, link_now());
    s->vehicles.push_back(std::move(f));
  }
  for (const auto& h : hardware_) {
    if (!h->twin) continue;
    // on hardware: what the HardwareLink's stack saw and did; no ground truth exists, so
    // `truth` repeats the measured state (forces zero)
    const mavlink::HardwareLink& link = *h->link;
    VehicleFrame f;
    f.name = h->vehicle;
    f.backend = "hardware";
    f.armed = link.stack().armed();
    f.measurement = link.measurement();
    if (f.measurement.n_sensors == 0) f.measurement.n_sensors = static_cast<int>(h->twin->nominal.ring.sensors.size());
    f.telemetry = link.stack().telemetry();
    f.truth.p_W_m = f.measurement.p_W_m;
    f.truth.v_W_mps = f.measurement.v_W_mps;
    f.truth.R_WB = f.measurement.R_WB;
    f.truth.omega_B_radps = f.measurement.omega_B_radps;
    f.link = link_frame(*h, link_now());
    s->vehicles.push_back(std::move(f));
  }
  for (AvatarId id : w.avatar_ids()) {
    const AvatarSnapshot& a = w.avatar(id);
    AvatarFrame f;
    f.name = a.name;
    f.hand_p_W_m = a.hand_p_W_m;
    f.body_p_W_m = a.body_W_m;
    f.action = a.has_action ? to_string(a.action.kind) : "idle";
    f.phase = to_string(a.phase);
    if (a.has_action)
      if (const auto* tv = w.find_vehicle(a.action.vehicle)) f.target = tv->name;
    f.in_contact = a.in_contact;
    s->avatars.push_back(std::move(f));
  }
  s->seal();
  s->published_ns = steady_ns();
  {
    std::lock_guard lock(state_mu_);
    latest_ = std::move(s);
    pacing_.steps = w.step_count();
  }
  notify();
}

// ---- commands ----------------------------------------------------------------------------------

void WorldRunner::apply_commands() {
  std::deque<Queued> todo;
  {
    std::lock_guard lock(queue_mu_);
    todo.swap(queue_);
  }
  for (Queued& q : todo) {
    try {
      apply(q);
    } catch (const ProtocolError& e) {
      fail(q.env, e.code(), e.what());
    } catch (const std::exception& e) {
      fail(q.env, ErrorCode::InternalError, q.env.op + ": " + e.what());
    }
  }
}

void WorldRunner::fail(const CommandEnvelope& env, ErrorCode code, const std::string& message) {
  events_.publish(world_->time_s(), "command_failed",
                  {{"op", env.op}, {"id", env.request_id}, {"error", {{"code", to_string(code)}, {"message", message}}}},
                  env.session);
  notify();
}

void WorldRunner::apply(Queued& q) {
  World& w = *world_;
  const CommandEnvelope& env = q.env;
  const double t = w.time_s();
  auto vehicle_id = [&](const std::string& name) {
    if (on_hardware(name))
      throw ProtocolError(ErrorCode::NotAvailable,
                          env.op + ".vehicle: vehicle \"" + name + "\" flies on hardware (backend hardware)");
    const auto id = w.vehicle_by_name(name);
    if (!id) throw ProtocolError(ErrorCode::UnknownVehicle, env.op + ".vehicle: no vehicle \"" + name + "\" (any more)");
    return *id;
  };
  auto check = [&](const std::string& e) {
    if (!e.empty()) throw ProtocolError(ErrorCode::InvalidField, env.op + ": " + e);
  };
  auto broadcast = [&](const std::string& type, json fields) {
    events_.publish(t, type, fields);
    notify();
  };

  std::visit(
      [&](const auto& c) {
        using T = std::decay_t<decltype(c)>;
        if constexpr (std::is_same_v<T, AvatarActCommand>) {
          apply_avatar_act(env, c);
        } else if constexpr (std::is_same_v<T, AvatarSpawnCommand>) {
          AvatarDef def;
          def.name = c.avatar;
          def.home_W_m = c.home_W_m;
          def.body_W_m = c.body_W_m.value_or(Vec3(c.home_W_m.x() + 0.5, c.home_W_m.y(), 0.0));
          Result<AvatarId> id = w.add_avatar(def);
          if (!id) throw ProtocolError(ErrorCode::InvalidField, "avatar: " + id.error());
          publish_description();
          broadcast("avatar_added", {{"avatar", c.avatar}});
        } else if constexpr (std::is_same_v<T, AvatarRemoveCommand>) {
          const auto id = w.avatar_by_name(c.avatar);
          if (!id) throw ProtocolError(ErrorCode::UnknownAvatar, "avatar.avatar: no avatar \"" + c.avatar + "\" (any more)");
          w.remove_avatar(*id);
          publish_description();
          broadcast("avatar_removed", {{"avatar", c.avatar}});
        } else if constexpr (std::is_same_v<T, SetParamsCommand>) {
          const VehicleId id = vehicle_id(c.vehicle);
          // merged onto the parameters as they are now (another set_params may have landed
          // since the request was checked), validated again
          const VehicleParams p = apply_params_patch(c.patch, w.vehicle_def(id).nominal, "set_params.params");
          check(w.set_params(id, p));
          description_dirty_ = true;  // World::set_params lands at the next step boundary
          broadcast("params_changed", {{"vehicle", c.vehicle}, {"params", c.patch}});
        } else if constexpr (std::is_same_v<T, TrajectoryCommand>) {
          if (Hardware* h = hardware_of(c.vehicle); h && h->twin) {
            h->link->set_trajectory(c.spec, link_now());  // the hardware vehicle's stack
          } else {
            check(w.set_trajectory(vehicle_id(c.vehicle), c.spec));
          }
          broadcast("trajectory", {{"vehicle", c.vehicle}});
        } else if constexpr (std::is_same_v<T, DisturbanceCommand>) {
          std::vector<VehicleId> targets;
          if (c.vehicle.empty()) targets = w.vehicle_ids();
          else targets.push_back(vehicle_id(c.vehicle));
          const char* kind = "clear";
          for (VehicleId id : targets) {
            switch (c.kind) {
              case DisturbanceKind::Force: {
                ConstantWrench cw;
                cw.F_N = c.force_N;
                cw.frame = c.in_H ? ForceFrame::H : ForceFrame::W;
                cw.tau_B_Nm = c.torque_B_Nm;
                cw.start_s = t;
                check(w.add_disturbance(id, cw));
                kind = "force";
                break;
              }
              case DisturbanceKind::Weight: {
                HangingWeight hw;
                hw.mass_kg = c.mass_kg;
                hw.attachment_B_m = c.position_B_m;
                hw.add_s = t;
                hw.gravity_mps2 = -w.def().gravity_W_mps2.z();
                check(w.add_disturbance(id, hw));
                kind = "weight";
                break;
              }
              case DisturbanceKind::Clear: check(w.clear_disturbances(id)); break;
              case DisturbanceKind::Wind:
                throw ProtocolError(ErrorCode::NotAvailable, "disturbance.wind: not available");
            }
          }
          broadcast("disturbance", {{"vehicle", c.vehicle}, {"kind", kind}});
        } else if constexpr (std::is_same_v<T, WorldCommand>) {
          apply_world(q, c);
        } else if constexpr (std::is_same_v<T, RecordCommand>) {
          apply_record(env, c);
        } else if constexpr (std::is_same_v<T, HardwareCommand>) {
          apply_hardware(env, c);
        }
      },
      env.command);
}

std::optional<AvatarId> WorldRunner::operator_hand(const std::string& vehicle, const Vec3& home_W_m) {
  World& w = *world_;
  const std::string name = kOperatorPrefix + vehicle;
  if (auto old = w.avatar_by_name(name)) w.remove_avatar(*old);
  AvatarDef def;
  def.name = name;
  def.home_W_m = home_W_m;
  def.body_W_m = Vec3(home_W_m.x(), home_W_m.y(), 0.0);
  Result<AvatarId> id = w.add_avatar(def);
  if (!id) throw ProtocolError(ErrorCode::Failed, "push: cannot place the operator's hand: " + id.error());
  return id.value();
}

void WorldRunner::apply_avatar_act(const CommandEnvelope& env, const AvatarActCommand& c) {
  World& w = *world_;
  AvatarAction a;
  a.kind = c.kind;
  a.start_s = w.time_s();
  a.sensor = c.sensor;
  a.angle_rad = c.angle_rad;
  a.point_W_m = c.point_W_m;
  a.force_N = c.force_N;
  a.duration_s = c.duration_s;
  a.speed_mps = c.speed_mps;
  a.follow = c.follow;
  const bool needs_vehicle = c.kind != AvatarActionKind::Release && c.kind != AvatarActionKind::Retreat;
  if (needs_vehicle) {
    const auto vid = w.vehicle_by_name(c.vehicle);
    if (!vid) throw ProtocolError(ErrorCode::UnknownVehicle, env.op + ".vehicle: no vehicle \"" + c.vehicle + "\" (any more)");
    a.vehicle = *vid;
    const VehicleSnapshot& v = w.vehicle(*vid);
    if (c.kind == AvatarActionKind::PushPoint) {
      const Vec3 towards = v.p_W_m - c.point_W_m;
      a.direction_W = c.direction_W.value_or(towards.norm() > 1e-9 ? Vec3(towards.normalized()) : Vec3(-Vec3::UnitX()));
    }
  }

  AvatarId avatar;
  if (!c.avatar.empty()) {
    const auto id = w.avatar_by_name(c.avatar);
    if (!id) throw ProtocolError(ErrorCode::UnknownAvatar, env.op + ".avatar: no avatar \"" + c.avatar + "\" (any more)");
    avatar = *id;
  } else {
    // the operator's hand appears just outside the ring point it will press
    const VehicleSnapshot& v = w.vehicle(a.vehicle);
    const RingParams& ring = w.vehicle_def(a.vehicle).nominal.ring;
    Vec3 home;
    if (c.kind == AvatarActionKind::PushPoint) {
      home = c.point_W_m - a.direction_W * 0.2;
    } else {
      Vec3 ring_point_B;
      if (c.kind == AvatarActionKind::PushSensor) {
        ring_point_B = ring.sensors.at(static_cast<std::size_t>(c.sensor - 1)).position_B_m;
      } else {
        ring_point_B = ring.radius_m * Vec3(std::cos(c.angle_rad), std::sin(c.angle_rad), 0.0);
      }
      Vec3 out_B(ring_point_B.x(), ring_point_B.y(), 0.0);
      out_B = out_B.norm() > 1e-9 ? Vec3(out_B.normalized()) : Vec3(Vec3::UnitX());
      const double clearance = c.kind == AvatarActionKind::Impact ? 0.35 : 0.2;
      home = v.p_W_m + v.R_WB * (ring_point_B + out_B * clearance);
    }
    avatar = *operator_hand(c.vehicle, home);
  }
  if (std::string e = w.act(avatar, a); !e.empty()) throw ProtocolError(ErrorCode::InvalidField, env.op + ": " + e);
}

void WorldRunner::apply_world(Queued& q, const WorldCommand& c) {
  World& w = *world_;
  auto broadcast = [&](json fields) {
    events_.publish(world_->time_s(), "world", fields);
    notify();
  };
  // a vehicle on hardware flies in real time (see command_parser.cpp); checked again here:
  // a switch may have landed after the request was parsed
  if (const Hardware* h = first_on_hardware()) {
    const bool refused = c.action == WorldAction::Pause || c.action == WorldAction::Step ||
                         c.action == WorldAction::Reset || c.action == WorldAction::Load ||
                         (c.action == WorldAction::Speed && c.speed != 1.0);
    if (refused)
      throw ProtocolError(ErrorCode::NotAvailable, "world.action: not available while vehicle \"" + h->vehicle +
                                                       "\" flies on hardware (switch it back to sim first)");
  }
  if (c.action == WorldAction::RemoveVehicle && hardware_of(c.vehicle))
    throw ProtocolError(ErrorCode::NotAvailable,
                        "world.vehicle: vehicle \"" + c.vehicle + "\" has a hardware link: it cannot be removed");
  switch (c.action) {
    case WorldAction::Pause:
      paused_ = true;
      pending_steps_ = 0;
      publish_snapshot();
      broadcast({{"action", "paused"}});
      break;
    case WorldAction::Resume:
      paused_ = false;
      pending_steps_ = 0;
      anchor_pacing();
      publish_snapshot();
      broadcast({{"action", "resumed"}});
      break;
    case WorldAction::Step:
      paused_ = true;
      pending_steps_ += c.steps;
      broadcast({{"action", "step"}, {"steps", c.steps}});
      break;
    case WorldAction::Speed:
      speed_ = c.speed;
      anchor_pacing();
      publish_snapshot();
      broadcast({{"action", "speed"}, {"speed", c.speed}});
      break;
    case WorldAction::Reset:
    case WorldAction::Load: {
      const bool load = c.action == WorldAction::Load;
      const Scenario& next = load ? *q.scenario : scenario_;
      stop_recording(load ? "load" : "reset");
      if (std::string e = build_world(next); !e.empty())
        throw ProtocolError(ErrorCode::Failed, "world." + std::string(load ? "load" : "reset") + ": " + e);
      if (load) scenario_ = next;
      ++epoch_;
      pending_steps_ = 0;
      anchor_pacing();
      publish_description();
      publish_snapshot();
      broadcast({{"action", load ? "loaded" : "reset"}, {"scenario", scenario_.name}});
      break;
    }
    case WorldAction::SpawnVehicle: {
      VehicleDef def;
      def.name = c.vehicle;
      def.nominal = c.params;
      def.p_W_m = c.position_W_m;
      def.trajectory.kind = TrajectoryKind::Hover;
      def.trajectory.position_W_m = c.position_W_m;
      Result<VehicleId> id = w.add_vehicle(def);
      if (!id) throw ProtocolError(ErrorCode::InvalidField, "world.spawn_vehicle: " + id.error());
      if (metrics_) metrics_->add_vehicle(w, id.value());
      publish_description();
      broadcast({{"action", "vehicle_added"}, {"vehicle", c.vehicle}});
      break;
    }
    case WorldAction::RemoveVehicle: {
      const auto id = w.vehicle_by_name(c.vehicle);
      if (!id) throw ProtocolError(ErrorCode::UnknownVehicle, "world.vehicle: no vehicle \"" + c.vehicle + "\" (any more)");
      if (auto hand = w.avatar_by_name(kOperatorPrefix + c.vehicle)) w.remove_avatar(*hand);
      w.remove_vehicle(*id);
      last_flags_.erase(c.vehicle);
      publish_description();
      broadcast({{"action", "vehicle_removed"}, {"vehicle", c.vehicle}});
      break;
    }
  }
}

void WorldRunner::apply_record(const CommandEnvelope& env, const RecordCommand& c) {
  (void)env;
  if (c.start) {
    if (recorder_) throw ProtocolError(ErrorCode::Failed, "record: already recording to " + record_dir_);
    if (std::string e = start_recording(c.name); !e.empty()) throw ProtocolError(ErrorCode::Failed, "record: " + e);
  } else {
    if (!recorder_) throw ProtocolError(ErrorCode::Failed, "record: not recording");
    stop_recording("stopped");
  }
}

std::string WorldRunner::start_recording(const std::string& name) {
  std::string dir_name = name;
  if (dir_name.empty()) {
    char buf[64];
    const std::time_t now = std::time(nullptr);
    std::tm tm{};
    localtime_r(&now, &tm);
    std::strftime(buf, sizeof buf, "serve-%Y%m%d-%H%M%S", &tm);
    dir_name = buf;
  }
  const fs::path dir = fs::path(opt_.runs_dir) / dir_name;
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_empty(dir, ec)) return "run directory " + dir.string() + " already exists";
  json description = scenario_to_json(scenario_);
  description["served"] = {{"record_from_s", world_->time_s()},
                           {"note", "recorded by phui serve: the world was live-controlled"}};
  auto rec = std::make_unique<RunRecorder>();
  if (std::string e = rec->open(dir.string(), *world_, description, scenario_.telemetry_rate_Hz); !e.empty()) return e;
  metrics_ = std::make_unique<RunMetrics>(scenario_.metrics);
  for (VehicleId id : world_->vehicle_ids()) metrics_->add_vehicle(*world_, id);
  recorder_ = std::move(rec);
  record_dir_ = dir.string();
  record_start_s_ = world_->time_s();
  recording_ = true;
  events_.publish(world_->time_s(), "record", {{"action", "started"}, {"dir", record_dir_}});
  notify();
  return "";
}

void WorldRunner::stop_recording(const std::string& why) {
  if (!recorder_) return;
  const double t = world_->time_s();
  metrics_->finish(t);
  json summary = {{"scenario", scenario_.name},
                  {"source", scenario_.source},
                  {"seed", scenario_.world.seed},
                  {"recorded_by", "phui serve"},
                  {"record_from_s", record_start_s_},
                  {"record_to_s", t},
                  {"sim_s", t - record_start_s_},
                  {"steps", world_->step_count()},
                  {"stopped", why},
                  {"vehicles", metrics_->to_json()},
                  {"note", "live-controlled: no expectations are evaluated"}};
  std::string err = recorder_->write_json("summary.json", summary);
  recorder_->close();
  if (err.empty()) err = recorder_->error();
  events_.publish(t, "record", {{"action", "stopped"}, {"dir", record_dir_}, {"why", why}, {"io_error", err}});
  recorder_.reset();
  metrics_.reset();
  recording_ = false;
  notify();
}

}  // namespace phui::server

// ---- hardware links (world thread) -------------------------------------------------------------

namespace phui::server {

WorldRunner::Hardware* WorldRunner::hardware_of(const std::string& vehicle) const {
  for (const auto& h : hardware_)
    if (h->vehicle == vehicle) return h.get();
  return nullptr;
}

bool WorldRunner::on_hardware(const std::string& vehicle) const {
  const Hardware* h = hardware_of(vehicle);
  return h && h->twin.has_value();
}

const WorldRunner::Hardware* WorldRunner::first_on_hardware() const {
  for (const auto& h : hardware_)
    if (h->twin) return h.get();
  return nullptr;
}

double WorldRunner::link_now() const {
  if (opt_.link_clock == LinkClock::Sim) return sim_link_base_s_ + world_->time_s();
  return wall_now_s() - link_wall0_s_;
}

double WorldRunner::next_link_tick_wall_s() const {
  if (opt_.link_clock == LinkClock::Sim || hardware_.empty()) return std::numeric_limits<double>::infinity();
  double next = std::numeric_limits<double>::infinity();
  for (const auto& h : hardware_) next = std::min(next, link_wall0_s_ + std::max(h->next_tick_s, 0.0));
  return next;
}

// Ticks every link whose control period is due (at most once per call: after a stall the
// next tick simply sees the longer dt, as a real control loop would).
void WorldRunner::service_links() {
  if (hardware_.empty()) return;
  const double t = link_now();
  for (auto& hp : hardware_) {
    Hardware& h = *hp;
    if (t + 1e-9 < h.next_tick_s) continue;
    h.link->tick(t);
    h.next_tick_s = h.next_tick_s < -1e299 ? t + h.period_s : h.next_tick_s + h.period_s;
    if (h.next_tick_s <= t + 1e-9) h.next_tick_s = t + h.period_s;
    publish_link_events(h);
  }
}

void WorldRunner::publish_link_events(Hardware& h) {
  h.events.clear();
  h.link->drain_events(h.events);
  if (h.events.empty()) return;
  const double t = world_->time_s();
  for (const mavlink::LinkEvent& e : h.events) {
    json f = {{"vehicle", h.vehicle}, {"kind", mavlink::to_string(e.kind)}, {"link_t_s", e.t_s}};
    if (!e.detail.empty()) f["detail"] = e.detail;
    if (e.command != 0) {
      f["command"] = e.command;
      f["command_name"] = command_name(e.command);
    }
    if (e.kind == mavlink::LinkEventKind::CommandAccepted || e.kind == mavlink::LinkEventKind::CommandRejected)
      f["result"] = e.result;
    if (e.sensor > 0) f["sensor"] = e.sensor;
    if (e.kind == mavlink::LinkEventKind::BackendSwitched)
      f["backend"] = e.detail.find("-> hardware") != std::string::npos ? "hardware" : "sim";
    events_.publish(t, "link", f);
  }
  notify();
}

LinkFrame WorldRunner::link_frame(const Hardware& h, double t) const {
  const mavlink::HardwareLink& link = *h.link;
  const LinkStatus st = link.backend().status(t);
  const mavlink::LinkHealth health = link.health(t);
  LinkFrame f;
  f.t_s = t;
  f.connected = st.connected;
  f.healthy = health.healthy();
  f.reason = health.reason;
  // (the link reports "silent for 1e+300 s" for a vehicle never heard from)
  if (!health.link_ok && st.link_age_s >= 1e9) f.reason = "nothing heard from the vehicle yet";
  else if (health.link_ok && !health.heartbeat_ok && st.heartbeat_age_s >= 1e9) f.reason = "no HEARTBEAT yet";
  f.link_age_s = std::min(st.link_age_s, 1e9);
  f.heartbeat_age_s = std::min(st.heartbeat_age_s, 1e9);
  f.pose_age_s = std::min(st.pose_age_s, 1e9);
  f.armed = st.armed;
  f.offboard = st.offboard;
  f.custom_mode = st.custom_mode;
  f.failsafe = mavlink::to_string(link.failsafe_state());
  f.button_mask = link.failsafe().button_mask();
  f.frames_rx = st.frames_rx;
  f.rx_errors = st.rx_errors;
  f.setpoints_tx = st.setpoints_tx;
  return f;
}

void WorldRunner::apply_hardware(const CommandEnvelope& env, const HardwareCommand& c) {
  Hardware* h = hardware_of(c.vehicle);
  if (!h)
    throw ProtocolError(ErrorCode::NotAvailable, env.op + ".vehicle: vehicle \"" + c.vehicle + "\" has no hardware link");
  if (c.action == HardwareAction::ToHardware && !h->twin) {
    if (paused_ || speed_ != 1.0)
      throw ProtocolError(ErrorCode::Failed, "backend: refused: a vehicle on hardware flies in real time: resume the "
                                             "world and set speed 1 first");
    if (!world_->vehicle_by_name(c.vehicle))
      throw ProtocolError(ErrorCode::UnknownVehicle, "backend.vehicle: no vehicle \"" + c.vehicle + "\" (any more)");
  }
  const mavlink::OpResult r = h->link->request(hardware_op(c.action), link_now());
  // the backend follows the link: the twin leaves the physics exactly while on hardware
  if (h->link->on_hardware() && !h->twin) take_twin_out(*h);
  else if (!h->link->on_hardware() && h->twin) put_twin_back(*h);
  publish_link_events(*h);
  if (!r.ok)
    throw ProtocolError(r.code == "bad_request" ? ErrorCode::InvalidField : ErrorCode::Failed,
                        env.op + ": refused (" + r.code + "): " + r.message);
}

void WorldRunner::take_twin_out(Hardware& h) {
  World& w = *world_;
  const auto id = w.vehicle_by_name(h.vehicle);
  if (!id) return;
  VehicleDef def = w.vehicle_def(*id);
  const VehicleSnapshot& v = w.vehicle(*id);
  // frozen as it is now, at rest, hovering where it was
  def.p_W_m = v.p_W_m;
  def.R_WB = v.R_WB;
  def.v_W_mps = Vec3::Zero();
  def.omega_B_radps = Vec3::Zero();
  def.trajectory = TrajectorySpec{};
  def.trajectory.kind = TrajectoryKind::Hover;
  def.trajectory.position_W_m = v.p_W_m;
  def.trajectory.yaw_rad = yaw_of(v.R_WB);
  def.armed = v.armed;
  if (auto hand = w.avatar_by_name(kOperatorPrefix + h.vehicle)) w.remove_avatar(*hand);
  w.remove_vehicle(*id);
  last_flags_.erase(h.vehicle);
  h.twin = std::move(def);
  publish_description();
}

void WorldRunner::put_twin_back(Hardware& h) {
  if (!h.twin) return;
  Result<VehicleId> id = world_->add_vehicle(*h.twin);
  if (!id)
    events_.publish(world_->time_s(), "error",
                    {{"vehicle", h.vehicle}, {"message", "backend sim: the simulated twin of \"" + h.vehicle +
                                                             "\" could not be put back: " + id.error()}});
  else if (metrics_)
    metrics_->add_vehicle(*world_, id.value());
  h.twin.reset();
  publish_description();
}

}  // namespace phui::server

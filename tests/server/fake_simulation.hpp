#pragma once
// FakeSimulation: a SimulationService without physics, for the transport/protocol tests.
// Two vehicles ("alpha", "beta", default parameters) and one avatar ("hand"). A publisher
// thread emits a snapshot every `dt_s` of sim time (as fast as `wall_period` allows);
// vehicle i's true position is (t, i, 1) so a client can tell frames apart. By default
// 4 ms of sim time every 2 ms of wall time (2x real time). Commands are
// recorded; set_params and spawn/remove change the description like the real world does.
#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>
#include <vector>

#include "server/simulation_service.hpp"

namespace phui::server::testing {

class FakeSimulation final : public SimulationService {
 public:
  explicit FakeSimulation(double dt_s = 0.004, std::chrono::microseconds wall_period = std::chrono::microseconds(2000))
      : dt_s_(dt_s), wall_period_(wall_period) {
    auto d = std::make_shared<WorldDescription>();
    d->version = 1;
    d->scenario = "fake";
    d->physics_rate_Hz = 1000.0;
    d->telemetry_rate_Hz = 1.0 / dt_s;
    d->features.record = true;
    for (const char* n : {"alpha", "beta"}) {
      VehicleParams p = default_vehicle_params();
      p.name = n;
      d->vehicles.push_back({n, p});
    }
    d->avatars.push_back({"hand"});
    description_ = d;
    publish(0.0);
  }
  ~FakeSimulation() override { stop(); }

  void start() {
    running_ = true;
    thread_ = std::thread([this] {
      double t = 0.0;
      while (running_) {
        if (!paused_) {
          t += dt_s_;
          publish(t);
        }
        std::this_thread::sleep_for(wall_period_);
      }
    });
  }
  void stop() {
    running_ = false;
    if (thread_.joinable()) thread_.join();
  }
  void pause(bool p) { paused_ = p; }

  std::shared_ptr<const WorldDescription> describe() const override {
    std::lock_guard lock(mu_);
    return description_;
  }
  std::shared_ptr<const Snapshot> latest() const override {
    std::lock_guard lock(mu_);
    return latest_;
  }
  const EventLog& events() const override { return events_; }

  SubmitResult submit(CommandEnvelope cmd) override {
    std::lock_guard lock(mu_);
    if (refuse_all_) return SubmitResult::refused(ErrorCode::Busy, "command queue full");
    if (auto* sp = std::get_if<SetParamsCommand>(&cmd.command)) {
      auto d = std::make_shared<WorldDescription>(*description_);
      d->version++;
      for (auto& v : d->vehicles)
        if (v.name == sp->vehicle) v.params = sp->params;
      description_ = d;
    }
    if (auto* w = std::get_if<WorldCommand>(&cmd.command)) {
      if (w->action == WorldAction::SpawnVehicle || w->action == WorldAction::RemoveVehicle) {
        auto d = std::make_shared<WorldDescription>(*description_);
        d->version++;
        if (w->action == WorldAction::SpawnVehicle) {
          d->vehicles.push_back({w->vehicle, w->params});
        } else {
          std::erase_if(d->vehicles, [&](const VehicleDescription& v) { return v.name == w->vehicle; });
        }
        description_ = d;
      }
    }
    commands_.push_back(std::move(cmd));
    return SubmitResult::accepted({{"queued", true}});
  }

  // Publishes an event (as the world thread would).
  void event(const std::string& type, const nlohmann::json& fields, uint64_t session = 0) {
    events_.publish(latest()->t_s, type, fields, session);
    notify();
  }

  std::vector<CommandEnvelope> commands() const {
    std::lock_guard lock(mu_);
    return commands_;
  }
  void refuse_all(bool r) {
    std::lock_guard lock(mu_);
    refuse_all_ = r;
  }

  void publish(double t) {
    auto s = std::make_shared<Snapshot>();
    {
      std::lock_guard lock(mu_);
      s->seq = ++seq_;
      s->epoch = 0;
      s->description_version = description_->version;
      s->t_s = t;
      s->published_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                            std::chrono::steady_clock::now().time_since_epoch())
                            .count();
      for (std::size_t i = 0; i < description_->vehicles.size(); ++i) {
        VehicleFrame f;
        f.name = description_->vehicles[i].name;
        f.truth.p_W_m = Vec3(t, static_cast<double>(i), 1.0);
        f.measurement.n_sensors = 8;
        f.measurement.t_s = t;
        f.telemetry.t_s = t;
        s->vehicles.push_back(std::move(f));
      }
      AvatarFrame a;
      a.name = "hand";
      a.action = "idle";
      s->avatars.push_back(a);
      s->seal();
      latest_ = s;
    }
    notify();
  }

 private:
  double dt_s_;
  std::chrono::microseconds wall_period_;
  mutable std::mutex mu_;
  std::shared_ptr<const WorldDescription> description_;
  std::shared_ptr<const Snapshot> latest_;
  EventLog events_{256};
  std::vector<CommandEnvelope> commands_;
  uint64_t seq_ = 0;
  bool refuse_all_ = false;
  std::atomic<bool> running_{false}, paused_{false};
  std::thread thread_;
};

}  // namespace phui::server::testing

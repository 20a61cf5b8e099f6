// The websocket server under load (issue: 10 vehicles at 50 Hz to 50 loopback clients
// while the world keeps real time):
//   latency  — from a snapshot's publication (steady clock, on the world thread) to its
//              receipt by a client (same process, same clock): p50 / p99 / max
//   CPU      — of the server side (world thread + network thread): the process's CPU
//              time minus the client thread's, per wall second (100 % = one core)
//   memory   — process RSS growth over the run, and the most any client had queued
//              (with one client that subscribes to everything and never reads)
//   pacing   — sim seconds per wall second, and how often the world dropped its debt
// Every client subscribes to every vehicle channel at the case's rate (10 vehicles at 50 Hz:
// 500 messages of ~3.5 kB per second each). The world is a real WorldRunner (Bullet, stacks, sensors)
// paced to real time. Run time: PHUI_BENCH_SECONDS (default 10) after 1 s of warm-up.
//   build/bench_server --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <sys/resource.h>
#include <pthread.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>

#include <websocketpp/client.hpp>
#include <websocketpp/config/asio_no_tls_client.hpp>

#include "server/world_runner.hpp"
#include "server/ws_server.hpp"

namespace phui::server {
namespace {

using Client = websocketpp::client<websocketpp::config::asio_client>;
using Clock = std::chrono::steady_clock;

int64_t now_ns() { return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count(); }

double process_cpu_s() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double thread_cpu_s(pthread_t t) {
  clockid_t id;
  if (pthread_getcpuclockid(t, &id) != 0) return 0.0;
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double rss_MB() {
  std::ifstream f("/proc/self/status");
  for (std::string line; std::getline(f, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return 0.0;
}

// The runner, remembering when each snapshot the server reads was published.
class TimedService final : public SimulationService {
 public:
  explicit TimedService(WorldRunner& r) : r_(r) { r_.set_notifier([this] { notify(); }); }
  ~TimedService() override { r_.set_notifier(nullptr); }
  std::shared_ptr<const WorldDescription> describe() const override { return r_.describe(); }
  SubmitResult submit(CommandEnvelope c) override { return r_.submit(std::move(c)); }
  const EventLog& events() const override { return r_.events(); }
  std::shared_ptr<const Snapshot> latest() const override {
    auto s = r_.latest();
    std::lock_guard lock(mu_);
    published_[s->seq] = s->published_ns;
    return s;
  }
  int64_t published_ns(uint64_t seq) const {
    std::lock_guard lock(mu_);
    auto it = published_.find(seq);
    return it == published_.end() ? -1 : it->second;
  }

 private:
  WorldRunner& r_;
  mutable std::mutex mu_;
  mutable std::map<uint64_t, int64_t> published_;
};

Scenario grid_scenario(int n_vehicles) {
  Scenario s;
  s.name = "bench-server";
  s.source = "(bench_server)";
  s.duration_s = 1e9;
  for (int i = 0; i < n_vehicles; ++i) {
    ScenarioVehicle v;
    v.def.name = "uav" + std::to_string(i + 1);
    v.def.nominal.name = v.def.name;
    v.def.p_W_m = Vec3(2.0 * (i % 5), 2.0 * (i / 5), 1.0);
    v.def.trajectory.kind = TrajectoryKind::Hover;
    v.def.trajectory.position_W_m = v.def.p_W_m;
    // the default geofence is a 10 m box at the origin; the grid is up to 40 m long (outside
    // the box every reference would be clamped to it and the vehicles would pile up there)
    v.def.nominal.admittance.geofence.min_W_m = Vec3(-10.0, -10.0, 0.0);
    v.def.nominal.admittance.geofence.max_W_m = Vec3(20.0, 50.0, 4.0);
    s.vehicles.push_back(std::move(v));
  }
  return s;
}

// "seq":123 in a telemetry message (cheaper than parsing 25k messages per second)
uint64_t seq_of(const std::string& m) {
  const std::size_t at = m.find("\"seq\":");
  return at == std::string::npos ? 0 : std::strtoull(m.c_str() + at + 6, nullptr, 10);
}

void BM_ServerStream(benchmark::State& state) {
  const int n_vehicles = static_cast<int>(state.range(0));
  const int n_clients = static_cast<int>(state.range(1));
  const bool stalled_client = state.range(2) != 0;
  const double rate_Hz = static_cast<double>(state.range(3));
  const char* env = std::getenv("PHUI_BENCH_SECONDS");
  const double seconds = env ? std::atof(env) : 10.0;

  for (auto _ : state) {
    WorldRunnerOptions wo;
    wo.speed = 1.0;
    auto runner = std::move(WorldRunner::create(grid_scenario(n_vehicles), wo)).value();
    TimedService timed(*runner);
    ServerOptions so;
    so.port = 0;
    so.max_clients = static_cast<std::size_t>(n_clients + 8);
    so.hub.token = "bench";
    WsServer server(timed, so);
    if (!server.start().empty()) {
      state.SkipWithError("server did not start");
      return;
    }
    runner->start();

    // the clients: one endpoint, one thread, every connection on it
    Client ep;
    ep.clear_access_channels(websocketpp::log::alevel::all);
    ep.clear_error_channels(websocketpp::log::elevel::all);
    ep.init_asio();
    ep.start_perpetual();
    std::thread client_thread([&] { ep.run(); });
    std::atomic<bool> measuring{false};
    std::vector<int64_t> latency_ns;  // client thread only
    latency_ns.reserve(static_cast<std::size_t>(seconds * n_clients * n_vehicles * rate_Hz * 1.2));
    std::vector<uint64_t> frames(static_cast<std::size_t>(n_clients + 1), 0);
    std::atomic<int> opened{0};
    const std::string url = "ws://127.0.0.1:" + std::to_string(server.port()) + "/";
    for (int c = 0; c <= n_clients; ++c) {
      const bool is_stalled = c == n_clients;
      if (is_stalled && !stalled_client) break;
      websocketpp::lib::error_code ec;
      auto con = ep.get_connection(url, ec);
      con->set_open_handler([&, con, is_stalled](websocketpp::connection_hdl) {
        const int k = is_stalled ? 250 : static_cast<int>(rate_Hz);  // the stalled one asks for everything
        for (int v = 0; v < n_vehicles; ++v)
          con->send("{\"op\":\"subscribe\",\"channel\":\"vehicle/uav" + std::to_string(v + 1) + "\",\"rate_Hz\":" +
                    std::to_string(k) + "}");
        if (is_stalled) {
          con->send("{\"op\":\"subscribe\",\"channel\":\"world\",\"rate_Hz\":250}");
          con->pause_reading();  // never reads again
        }
        ++opened;
      });
      con->set_message_handler([&, c](websocketpp::connection_hdl, Client::message_ptr m) {
        const int64_t t = now_ns();
        if (!measuring) return;
        const std::string& p = m->get_payload();
        if (p.compare(0, 20, "{\"op\":\"telemetry\",\"c") != 0) return;
        ++frames[static_cast<std::size_t>(c)];
        const int64_t pub = timed.published_ns(seq_of(p));
        if (pub > 0) latency_ns.push_back(t - pub);
      });
      ep.connect(con);
    }
    const int expected = n_clients + (stalled_client ? 1 : 0);
    for (int i = 0; i < 500 && opened < expected; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));

    std::this_thread::sleep_for(std::chrono::seconds(1));  // warm-up
    const double rss0 = rss_MB();
    const double cpu0 = process_cpu_s(), ccpu0 = thread_cpu_s(client_thread.native_handle());
    const double sim0 = runner->latest()->t_s;
    const uint64_t behind0 = runner->pacing().behind_episodes;
    const auto wall0 = Clock::now();
    measuring = true;
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    measuring = false;
    const double wall = std::chrono::duration<double>(Clock::now() - wall0).count();
    const double cpu = process_cpu_s() - cpu0, ccpu = thread_cpu_s(client_thread.native_handle()) - ccpu0;
    const double sim = runner->latest()->t_s - sim0;
    const double rss1 = rss_MB();
    const ServerStats st = server.stats();
    const uint64_t behind = runner->pacing().behind_episodes - behind0;

    ep.stop_perpetual();
    ep.stop();
    client_thread.join();
    server.stop();
    runner->stop();

    std::sort(latency_ns.begin(), latency_ns.end());
    auto pct = [&](double q) {
      return latency_ns.empty() ? 0.0 : 1e-6 * static_cast<double>(latency_ns[static_cast<std::size_t>(q * static_cast<double>(latency_ns.size() - 1))]);
    };
    uint64_t fmin = ~0ull, fmax = 0, total = 0;
    for (int c = 0; c < n_clients; ++c) {
      fmin = std::min(fmin, frames[static_cast<std::size_t>(c)]);
      fmax = std::max(fmax, frames[static_cast<std::size_t>(c)]);
      total += frames[static_cast<std::size_t>(c)];
    }
    state.SetIterationTime(wall);
    state.counters["p50_ms"] = pct(0.50);
    state.counters["p99_ms"] = pct(0.99);
    state.counters["max_ms"] = pct(1.0);
    state.counters["msgs_per_s"] = static_cast<double>(total) / wall;
    state.counters["client_rate_min_Hz"] = static_cast<double>(fmin) / wall / n_vehicles;  // per channel
    state.counters["client_rate_max_Hz"] = static_cast<double>(fmax) / wall / n_vehicles;
    state.counters["server_cpu_pct"] = 100.0 * (cpu - ccpu) / wall;
    state.counters["client_cpu_pct"] = 100.0 * ccpu / wall;
    state.counters["sim_per_wall"] = sim / wall;
    state.counters["behind_episodes"] = static_cast<double>(behind);
    state.counters["rss_growth_MB"] = rss1 - rss0;
    state.counters["max_queued_kB"] = static_cast<double>(st.hub.max_buffered_bytes) / 1024.0;
    state.counters["dropped_frames"] = static_cast<double>(st.hub.telemetry_dropped);
  }
}
// (vehicles, clients, with a stalled client, subscription rate Hz): the server issue's case
// (10 vehicles at 50 Hz to 50 clients, with and without a stalled one), references with
// fewer clients, and the scale issue's (100 vehicles, 20 clients at 30 Hz)
BENCHMARK(BM_ServerStream)
    ->Args({10, 50, 1, 50})
    ->Args({10, 50, 0, 50})
    ->Args({10, 10, 0, 50})
    ->Args({10, 0, 0, 50})
    ->Args({100, 20, 0, 30})
    ->Args({100, 10, 0, 30})
    ->Args({100, 0, 0, 30})
    ->Iterations(1)
    ->UseManualTime()
    ->Unit(benchmark::kSecond);

}  // namespace
}  // namespace phui::server

BENCHMARK_MAIN();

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
// Clients: BM_ServerStream uses websocketpp clients (one thread); BM_ServerStreamLean
// the same loads with LeanClients, raw-socket readers that cost the shared cores less.
//   build/bench_server --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <pthread.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <string_view>
#include <thread>
#include <vector>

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
uint64_t seq_of(std::string_view m) {
  const std::size_t at = m.find("\"seq\":");
  if (at == std::string_view::npos) return 0;
  uint64_t v = 0;
  for (std::size_t i = at + 6; i < m.size() && m[i] >= '0' && m[i] <= '9'; ++i) v = 10 * v + static_cast<uint64_t>(m[i] - '0');
  return v;
}

// Lean clients: minimal RFC 6455 readers on raw sockets, all polled by one thread. They do
// what a client must (handshake, masked frames out, frame parsing in) and no more — no
// UTF-8 check, no payload copy — so that on these 2 shared cores the load generator takes
// little CPU from the server it measures (the websocketpp client spends ≈ 50 % of a core
// at 60 000 messages/s, most of it validating UTF-8 byte by byte).
class LeanClients {
 public:
  using OnText = std::function<void(int client, const char* data, std::size_t n, int64_t t_ns)>;

  // Connects and upgrades n sockets to 127.0.0.1:port; "" or what failed.
  std::string connect(int n, uint16_t port) {
    for (int c = 0; c < n; ++c) {
      const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
      if (fd < 0) return "socket() failed";
      sockaddr_in a{};
      a.sin_family = AF_INET;
      a.sin_port = htons(port);
      a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
      if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) return "connect() failed";
      const int one = 1;
      ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      const std::string req =
          "GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
          "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n"
          "Sec-WebSocket-Protocol: phui.v1\r\n\r\n";
      if (::send(fd, req.data(), req.size(), 0) != static_cast<ssize_t>(req.size())) return "handshake send failed";
      std::string head;
      char ch;
      while (head.size() < 4096 && head.find("\r\n\r\n") == std::string::npos) {
        if (::recv(fd, &ch, 1, 0) != 1) return "handshake: connection closed";
        head.push_back(ch);
      }
      if (head.rfind("HTTP/1.1 101", 0) != 0) return "handshake refused: " + head.substr(0, head.find('\r'));
      conns_.push_back({fd, {}});
    }
    return "";
  }

  // Sends one masked text frame (client to server frames must be masked, RFC 6455 §5.3).
  void send_text(int c, const std::string& text) {
    std::string f;
    f.push_back(static_cast<char>(0x81));
    if (text.size() < 126) {
      f.push_back(static_cast<char>(0x80 | text.size()));
    } else {
      f.push_back(static_cast<char>(0x80 | 126));
      f.push_back(static_cast<char>(text.size() >> 8));
      f.push_back(static_cast<char>(text.size() & 0xFF));
    }
    const unsigned char mask[4] = {0x12, 0x34, 0x56, 0x78};
    f.append(reinterpret_cast<const char*>(mask), 4);
    for (std::size_t i = 0; i < text.size(); ++i) f.push_back(static_cast<char>(text[i] ^ mask[i % 4]));
    ::send(conns_[static_cast<std::size_t>(c)].fd, f.data(), f.size(), 0);
  }

  // Reads on its own thread until stop(); every complete text frame goes to on_text.
  void start(OnText on_text) {
    on_text_ = std::move(on_text);
    thread_ = std::thread([this] { loop(); });
  }
  void stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    for (auto& c : conns_) ::close(c.fd);
    conns_.clear();
  }
  pthread_t native_handle() { return thread_.native_handle(); }
  ~LeanClients() { stop(); }

 private:
  struct Conn {
    int fd;
    std::vector<char> buf;  // unparsed bytes
  };

  void loop() {
    std::vector<pollfd> fds;
    for (auto& c : conns_) fds.push_back({c.fd, POLLIN, 0});
    std::vector<char> chunk(256 * 1024);
    while (!stop_) {
      if (::poll(fds.data(), fds.size(), 20) <= 0) continue;
      const int64_t t = now_ns();  // receipt: when the bytes are readable
      for (std::size_t i = 0; i < fds.size(); ++i) {
        if (!(fds[i].revents & POLLIN)) continue;
        const ssize_t n = ::recv(fds[i].fd, chunk.data(), chunk.size(), 0);
        if (n <= 0) {
          fds[i].fd = -1;  // closed: poll ignores negative fds
          continue;
        }
        Conn& c = conns_[i];
        c.buf.insert(c.buf.end(), chunk.data(), chunk.data() + n);
        std::size_t at = 0;
        for (;;) {  // whole frames (server frames are unmasked)
          if (c.buf.size() - at < 2) break;
          const auto* b = reinterpret_cast<const unsigned char*>(c.buf.data() + at);
          std::size_t len = b[1] & 0x7F, hdr = 2;
          if (len == 126) {
            if (c.buf.size() - at < 4) break;
            len = (static_cast<std::size_t>(b[2]) << 8) | b[3];
            hdr = 4;
          } else if (len == 127) {
            if (c.buf.size() - at < 10) break;
            len = 0;
            for (int k = 2; k < 10; ++k) len = (len << 8) | b[k];
            hdr = 10;
          }
          if (c.buf.size() - at < hdr + len) break;
          if ((b[0] & 0x0F) == 1) on_text_(static_cast<int>(i), c.buf.data() + at + hdr, len, t);
          at += hdr + len;
        }
        c.buf.erase(c.buf.begin(), c.buf.begin() + static_cast<std::ptrdiff_t>(at));
      }
    }
  }

  std::vector<Conn> conns_;
  OnText on_text_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
};

enum class ClientKind { Websocketpp, Lean };

void stream_case(benchmark::State& state, ClientKind kind) {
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

    std::atomic<bool> measuring{false};
    std::vector<int64_t> latency_ns;  // client thread only
    latency_ns.reserve(static_cast<std::size_t>(seconds * n_clients * n_vehicles * rate_Hz * 1.2));
    std::vector<uint64_t> frames(static_cast<std::size_t>(n_clients + 1), 0);
    auto on_text = [&](int c, std::string_view p, int64_t t) {
      if (!measuring) return;
      if (p.compare(0, 20, "{\"op\":\"telemetry\",\"c") != 0) return;
      ++frames[static_cast<std::size_t>(c)];
      const int64_t pub = timed.published_ns(seq_of(p));
      if (pub > 0) latency_ns.push_back(t - pub);
    };
    auto subscribe_all = [&](auto&& send, int rate) {
      for (int v = 0; v < n_vehicles; ++v)
        send("{\"op\":\"subscribe\",\"channel\":\"vehicle/uav" + std::to_string(v + 1) + "\",\"rate_Hz\":" +
             std::to_string(rate) + "}");
    };

    // lean clients: raw sockets on their own thread
    LeanClients lean;
    if (kind == ClientKind::Lean) {
      if (const std::string e = lean.connect(n_clients, server.port()); !e.empty()) {
        state.SkipWithError(e.c_str());
        return;
      }
      for (int c = 0; c < n_clients; ++c) subscribe_all([&](const std::string& m) { lean.send_text(c, m); }, static_cast<int>(rate_Hz));
      lean.start([&](int c, const char* d, std::size_t n, int64_t t) { on_text(c, std::string_view(d, n), t); });
    }

    // websocketpp clients: one endpoint, one thread, every connection on it
    Client ep;
    ep.clear_access_channels(websocketpp::log::alevel::all);
    ep.clear_error_channels(websocketpp::log::elevel::all);
    ep.init_asio();
    ep.start_perpetual();
    std::thread client_thread([&] { ep.run(); });
    std::atomic<int> opened{kind == ClientKind::Lean ? n_clients : 0};
    const std::string url = "ws://127.0.0.1:" + std::to_string(server.port()) + "/";
    for (int c = kind == ClientKind::Lean ? n_clients : 0; c <= n_clients; ++c) {
      const bool is_stalled = c == n_clients;
      if (is_stalled && !stalled_client) break;
      websocketpp::lib::error_code ec;
      auto con = ep.get_connection(url, ec);
      con->set_open_handler([&, con, is_stalled](websocketpp::connection_hdl) {
        const int k = is_stalled ? 250 : static_cast<int>(rate_Hz);  // the stalled one asks for everything
        subscribe_all([&](const std::string& m) { con->send(m); }, k);
        if (is_stalled) {
          con->send("{\"op\":\"subscribe\",\"channel\":\"world\",\"rate_Hz\":250}");
          con->pause_reading();  // never reads again
        }
        ++opened;
      });
      con->set_message_handler([&, c](websocketpp::connection_hdl, Client::message_ptr m) {
        on_text(c, m->get_payload(), now_ns());
      });
      ep.connect(con);
    }
    const int expected = n_clients + (stalled_client ? 1 : 0);
    for (int i = 0; i < 500 && opened < expected; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));

    std::this_thread::sleep_for(std::chrono::seconds(1));  // warm-up
    const double rss0 = rss_MB();
    auto client_cpu_s = [&] {
      return thread_cpu_s(client_thread.native_handle()) + (kind == ClientKind::Lean ? thread_cpu_s(lean.native_handle()) : 0.0);
    };
    const double cpu0 = process_cpu_s(), ccpu0 = client_cpu_s();
    const double sim0 = runner->latest()->t_s;
    const uint64_t behind0 = runner->pacing().behind_episodes;
    const auto wall0 = Clock::now();
    measuring = true;
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    measuring = false;
    const double wall = std::chrono::duration<double>(Clock::now() - wall0).count();
    const double cpu = process_cpu_s() - cpu0, ccpu = client_cpu_s() - ccpu0;
    const double sim = runner->latest()->t_s - sim0;
    const double rss1 = rss_MB();
    const ServerStats st = server.stats();
    const uint64_t behind = runner->pacing().behind_episodes - behind0;

    lean.stop();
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
void BM_ServerStream(benchmark::State& state) { stream_case(state, ClientKind::Websocketpp); }
void BM_ServerStreamLean(benchmark::State& state) { stream_case(state, ClientKind::Lean); }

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
// the same loads with lean clients (no stalled one): the server's latency with a load
// generator that leaves it the cores
BENCHMARK(BM_ServerStreamLean)
    ->Args({10, 50, 0, 50})
    ->Args({100, 20, 0, 30})
    ->Iterations(1)
    ->UseManualTime()
    ->Unit(benchmark::kSecond);

}  // namespace
}  // namespace phui::server

BENCHMARK_MAIN();

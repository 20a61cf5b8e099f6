#pragma once
// UdpTransport: a non-blocking IPv4 UDP socket for the MAVLink link and the motion-capture
// stream. (bind address/port, optional peer) => Transport
//
// Peer: configured (`peer`), or learned from the first datagram received (PX4's
// "onboard" MAVLink instance and mavlink-router both answer the address they hear from).
// With a configured peer and learn_peer false, datagrams from any other address are
// dropped (counted in foreign_datagrams): a stray sender on the lab network cannot inject
// frames. Nothing here blocks; nothing is sent before a peer is known.
#include <netinet/in.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "server/mavlink/transport.hpp"
#include "vehicles/result.hpp"

namespace phui::mavlink {

struct UdpEndpoint {
  std::string host = "127.0.0.1";  // dotted IPv4 ("0.0.0.0" to bind every interface)
  uint16_t port = 0;               // 0 when binding: an ephemeral port
  std::string to_string() const { return host + ":" + std::to_string(port); }
};

// "HOST:PORT" (or ":PORT" / "PORT" meaning 127.0.0.1) => endpoint, or an error naming the
// text, e.g. "--udp 'x:99999': port must be 1..65535".
Result<UdpEndpoint> parse_udp_endpoint(const std::string& text, const std::string& what);

struct UdpConfig {
  UdpEndpoint bind{"127.0.0.1", 0};   // local address; port 0 = ephemeral
  std::optional<UdpEndpoint> peer;     // where to send (unset: learned from the first datagram)
  bool learn_peer = true;              // follow the address of the newest sender
  int recv_buffer_bytes = 1 << 18;     // SO_RCVBUF request (0: system default)
};

class UdpTransport final : public Transport {
 public:
  // Opens and binds the socket (non-blocking). Errors name the address and the reason.
  static Result<std::unique_ptr<UdpTransport>> open(const UdpConfig& config);
  ~UdpTransport() override;
  UdpTransport(const UdpTransport&) = delete;
  UdpTransport& operator=(const UdpTransport&) = delete;

  long read(std::span<uint8_t> buf) override;
  bool write(std::span<const uint8_t> bytes) override;
  bool datagram() const override { return true; }
  std::string describe() const override;
  const TransportStats& stats() const override { return stats_; }

  uint16_t local_port() const { return local_port_; }
  bool has_peer() const { return has_peer_; }
  UdpEndpoint peer() const;
  void set_peer(const UdpEndpoint& peer);  // must be a valid dotted IPv4 address
  uint64_t foreign_datagrams() const { return foreign_; }

 private:
  UdpTransport() = default;
  int fd_ = -1;
  uint16_t local_port_ = 0;
  std::string bind_host_;
  bool learn_peer_ = true;
  bool has_peer_ = false;
  sockaddr_in peer_{};
  uint64_t foreign_ = 0;
  TransportStats stats_;
};

}  // namespace phui::mavlink

#pragma once
// Transport: a non-blocking byte pipe under the MAVLink link (UDP or serial).
// (bytes out) => wire ;  wire => (bytes in, datagram boundaries)
// UDP delivers whole datagrams (a MAVLink frame never spans two: the parser's finish() is
// called after each); a serial line delivers a byte stream in arbitrary chunks.
// Not thread-safe: one owner thread. Never blocks: read() returns 0 when nothing waits.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

namespace phui::mavlink {

struct TransportStats {
  uint64_t bytes_rx = 0;
  uint64_t bytes_tx = 0;
  uint64_t reads = 0;        // successful read() calls that returned data
  uint64_t writes = 0;       // successful write() calls
  uint64_t write_errors = 0; // failed or short writes (data dropped), or no peer yet
  uint64_t read_errors = 0;
};

class Transport {
 public:
  virtual ~Transport() = default;
  // Reads what is waiting into buf: the number of bytes (0: nothing), -1 on an error
  // (counted; the transport stays usable). UDP: one datagram per call (truncated to buf).
  virtual long read(std::span<uint8_t> buf) = 0;
  // Sends bytes (UDP: one datagram). false when dropped (no peer yet, buffer full, error).
  virtual bool write(std::span<const uint8_t> bytes) = 0;
  virtual bool datagram() const = 0;       // true: read() returns whole datagrams
  virtual std::string describe() const = 0;  // e.g. "udp 127.0.0.1:14540 -> 127.0.0.1:14580"
  virtual const TransportStats& stats() const = 0;
};

}  // namespace phui::mavlink

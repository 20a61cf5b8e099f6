#pragma once
// SerialTransport: a serial line to the flight controller (TELEM port, USB CDC), raw 8N1.
// (device path, baud) => Transport
//
// termios raw mode (cfmakeraw: no echo, no canonical line editing, no CR/LF translation,
// no XON/XOFF, no signals from ^C), 8 data bits, no parity, 1 stop bit, CLOCAL | CREAD,
// optional RTS/CTS hardware flow control (PX4 TELEM ports have it; SER_TEL1_BAUD sets the
// rate on the FC side). VMIN = 0, VTIME = 0 and O_NONBLOCK: read() never waits.
// The line is a byte stream: frames arrive in arbitrary chunks (datagram() is false).
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "server/mavlink/transport.hpp"
#include "vehicles/result.hpp"

namespace phui::mavlink {

struct SerialConfig {
  std::string device;          // e.g. /dev/ttyAMA0, /dev/ttyACM0, /dev/serial/by-id/...
  int baud = 921600;           // one of supported_bauds()
  bool hardware_flow_control = false;  // RTS/CTS
};

// The baud rates this build can set (termios B* constants), ascending.
const std::vector<int>& supported_bauds();

class SerialTransport final : public Transport {
 public:
  // Opens and configures the device. Errors name the device and the reason
  // ("serial /dev/ttyX: baud 12345 not supported (supported: 9600, ...)").
  static Result<std::unique_ptr<SerialTransport>> open(const SerialConfig& config);
  ~SerialTransport() override;
  SerialTransport(const SerialTransport&) = delete;
  SerialTransport& operator=(const SerialTransport&) = delete;

  long read(std::span<uint8_t> buf) override;
  // Writes all bytes or none counted as sent: a partial write (output buffer full) is
  // retried until done or the line stalls (then counted as a write error).
  bool write(std::span<const uint8_t> bytes) override;
  bool datagram() const override { return false; }
  std::string describe() const override;
  const TransportStats& stats() const override { return stats_; }

  int fd() const { return fd_; }
  int baud() const { return baud_; }

 private:
  SerialTransport() = default;
  int fd_ = -1;
  int baud_ = 0;
  std::string device_;
  TransportStats stats_;
};

}  // namespace phui::mavlink

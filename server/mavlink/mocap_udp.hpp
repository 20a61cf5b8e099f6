#pragma once
// Motion-capture pose stream over UDP: what a VICON/OptiTrack bridge sends (docs/hardware.md).
//   encode_mocap_datagram / decode_mocap_datagram   (pose) <=> (80-byte datagram)
//   MocapUdpSender    (pose, t) => datagram to one address (the emulator plays the mocap)
//   MocapUdpReceiver  datagrams => PoseSamples on the local clock, dropout detection
//
// Datagram (little-endian, 80 bytes, one rigid body per datagram):
//   off  type     field
//   0    u32      magic        0x434D4850 ("PHMC" in memory order)
//   4    u32      seq          per-body counter, +1 per capture (gaps = lost samples)
//   8    u32      body_id      rigid-body id in the mocap system
//   12   u32      flags        bit 0: tracked (0: occluded, pose not valid)
//   16   f64      t_capture_s  capture time on the mocap's clock (seconds, any epoch)
//   24   f64[3]   p_W_m        CoM position in the world frame W (North-West-Up), metres
//   48   f64[4]   q_WB         attitude of B (Forward-Left-Up) in W, (w, x, y, z), unit
// The bridge does the mocap-frame → W and marker-frame → CoM transforms; this stream is
// already in the project's frames (the NED conversion happens once, in ned_nwu, for the
// autopilot's ODOMETRY).
//
// Clock: t_capture_s is on the mocap's clock. The receiver maps it to the local clock with
// the smallest observed (t_arrival − t_capture) (a one-way offset estimate that includes
// the minimum transport latency), so a PoseSample's t_s is on the backend's time base and
// its age there is the real extra latency. A jump of the offset by more than
// offset_reset_s (mocap restarted, clock changed) restarts the estimate.
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>

#include "server/mavlink/udp_transport.hpp"
#include "vehicles/linalg.hpp"
#include "vehicles/result.hpp"
#include "vehicles/sensor_samples.hpp"

namespace phui::mavlink {

inline constexpr uint32_t kMocapMagic = 0x434D4850u;
inline constexpr std::size_t kMocapDatagramLen = 80;
inline constexpr uint32_t kMocapFlagTracked = 1u << 0;

struct MocapDatagram {
  uint32_t seq = 0;
  uint32_t body_id = 0;
  uint32_t flags = kMocapFlagTracked;
  double t_capture_s = 0.0;
  Vec3 p_W_m = Vec3::Zero();
  Eigen::Quaterniond q_WB = Eigen::Quaterniond::Identity();
};

std::array<uint8_t, kMocapDatagramLen> encode_mocap_datagram(const MocapDatagram& d);
// Errors: wrong size, wrong magic, non-finite values, |q| not within 1e-3 of 1.
Result<MocapDatagram> decode_mocap_datagram(std::span<const uint8_t> bytes);

class MocapUdpSender {
 public:
  static Result<std::unique_ptr<MocapUdpSender>> open(const UdpEndpoint& to, uint32_t body_id);
  // Sends one capture (seq increments). false when the datagram could not be sent.
  bool send(double t_capture_s, const Vec3& p_W_m, const Mat3& R_WB, bool tracked = true);
  uint32_t seq() const { return seq_; }

 private:
  std::unique_ptr<UdpTransport> udp_;
  uint32_t body_id_ = 0;
  uint32_t seq_ = 0;
};

struct MocapReceiverConfig {
  UdpEndpoint bind{"127.0.0.1", 0};
  std::optional<uint32_t> body_id;  // unset: accept the first body heard, then only it
  double timeout_s = 0.1;           // no sample for longer → dropped out
  double offset_reset_s = 1.0;
};

struct MocapReceiverStats {
  uint64_t accepted = 0;
  uint64_t rejected = 0;      // bad size/magic/values
  uint64_t other_body = 0;
  uint64_t untracked = 0;     // flags without "tracked"
  uint64_t lost = 0;          // sequence gaps
  uint64_t out_of_order = 0;  // seq not newer than the last: dropped
  uint64_t dropouts = 0;      // transitions into "dropped out"
};

class MocapUdpReceiver {
 public:
  static Result<std::unique_ptr<MocapUdpReceiver>> open(const MocapReceiverConfig& config);

  // Reads every waiting datagram at local time t_s; calls on_pose(const PoseSample&) for
  // each valid, tracked, in-order sample of our body, in arrival order.
  template <class OnPose>
  void poll(double t_s, OnPose&& on_pose) {
    std::array<uint8_t, 256> buf{};
    for (;;) {
      const long n = udp_->read(buf);
      if (n <= 0) break;
      if (auto s = accept(std::span<const uint8_t>(buf.data(), static_cast<std::size_t>(n)), t_s)) on_pose(*s);
    }
    update_dropout(t_s);
  }

  // A sample from bytes that did not come through the socket (tests, other transports).
  std::optional<PoseSample> accept(std::span<const uint8_t> bytes, double t_arrival_s);

  bool dropped_out(double t_s) const { return !have_sample_ || t_s - last_arrival_s_ > config_.timeout_s; }
  double age_s(double t_s) const { return have_sample_ ? t_s - last_arrival_s_ : 1e9; }
  double clock_offset_s() const { return offset_s_; }  // local − mocap
  uint16_t local_port() const { return udp_->local_port(); }
  const MocapReceiverStats& stats() const { return stats_; }
  std::optional<PoseSample> last() const { return last_; }

 private:
  void update_dropout(double t_s);
  MocapReceiverConfig config_;
  std::unique_ptr<UdpTransport> udp_;
  std::optional<uint32_t> body_;
  bool have_sample_ = false;
  bool have_seq_ = false;
  bool was_dropped_ = true;
  uint32_t last_seq_ = 0;
  double last_arrival_s_ = 0.0;
  bool have_offset_ = false;
  double offset_s_ = 0.0;
  std::optional<PoseSample> last_;
  MocapReceiverStats stats_;
};

}  // namespace phui::mavlink

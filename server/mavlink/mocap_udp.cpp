// Motion-capture UDP stream (see mocap_udp.hpp).
#include "server/mavlink/mocap_udp.hpp"

#include <bit>
#include <cmath>

namespace phui::mavlink {

namespace {

void put_u32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}
void put_f64(uint8_t* p, double d) {
  const auto v = std::bit_cast<uint64_t>(d);
  for (int i = 0; i < 8; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}
uint32_t get_u32(const uint8_t* p) {
  uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
double get_f64(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return std::bit_cast<double>(v);
}

}  // namespace

std::array<uint8_t, kMocapDatagramLen> encode_mocap_datagram(const MocapDatagram& d) {
  std::array<uint8_t, kMocapDatagramLen> b{};
  put_u32(&b[0], kMocapMagic);
  put_u32(&b[4], d.seq);
  put_u32(&b[8], d.body_id);
  put_u32(&b[12], d.flags);
  put_f64(&b[16], d.t_capture_s);
  for (int i = 0; i < 3; ++i) put_f64(&b[24 + 8 * i], d.p_W_m[i]);
  put_f64(&b[48], d.q_WB.w());
  put_f64(&b[56], d.q_WB.x());
  put_f64(&b[64], d.q_WB.y());
  put_f64(&b[72], d.q_WB.z());
  return b;
}

Result<MocapDatagram> decode_mocap_datagram(std::span<const uint8_t> b) {
  using R = Result<MocapDatagram>;
  if (b.size() != kMocapDatagramLen)
    return R::failure("mocap datagram: " + std::to_string(b.size()) + " bytes (expected " +
                      std::to_string(kMocapDatagramLen) + ")");
  if (get_u32(&b[0]) != kMocapMagic) return R::failure("mocap datagram: bad magic");
  MocapDatagram d;
  d.seq = get_u32(&b[4]);
  d.body_id = get_u32(&b[8]);
  d.flags = get_u32(&b[12]);
  d.t_capture_s = get_f64(&b[16]);
  for (int i = 0; i < 3; ++i) d.p_W_m[i] = get_f64(&b[24 + 8 * i]);
  d.q_WB = Eigen::Quaterniond(get_f64(&b[48]), get_f64(&b[56]), get_f64(&b[64]), get_f64(&b[72]));
  if (!std::isfinite(d.t_capture_s) || !d.p_W_m.allFinite() || !d.q_WB.coeffs().allFinite())
    return R::failure("mocap datagram: non-finite time, position or attitude");
  if (std::abs(d.q_WB.norm() - 1.0) > 1e-3) return R::failure("mocap datagram: attitude quaternion not unit");
  d.q_WB.normalize();
  return d;
}

Result<std::unique_ptr<MocapUdpSender>> MocapUdpSender::open(const UdpEndpoint& to, uint32_t body_id) {
  using R = Result<std::unique_ptr<MocapUdpSender>>;
  UdpConfig c;
  c.bind = UdpEndpoint{"127.0.0.1", 0};
  if (to.host != "127.0.0.1") c.bind.host = "0.0.0.0";
  c.peer = to;
  c.learn_peer = false;
  auto udp = UdpTransport::open(c);
  if (!udp) return R::failure("mocap sender: " + udp.error());
  auto s = std::make_unique<MocapUdpSender>();
  s->udp_ = std::move(udp).value();
  s->body_id_ = body_id;
  return R(std::move(s));
}

bool MocapUdpSender::send(double t_capture_s, const Vec3& p_W_m, const Mat3& R_WB, bool tracked) {
  MocapDatagram d;
  d.seq = seq_++;
  d.body_id = body_id_;
  d.flags = tracked ? kMocapFlagTracked : 0u;
  d.t_capture_s = t_capture_s;
  d.p_W_m = p_W_m;
  d.q_WB = Eigen::Quaterniond(R_WB).normalized();
  const auto bytes = encode_mocap_datagram(d);
  return udp_->write(bytes);
}

Result<std::unique_ptr<MocapUdpReceiver>> MocapUdpReceiver::open(const MocapReceiverConfig& config) {
  using R = Result<std::unique_ptr<MocapUdpReceiver>>;
  if (!(config.timeout_s > 0.0)) return R::failure("mocap receiver: timeout_s must be > 0");
  UdpConfig c;
  c.bind = config.bind;
  c.learn_peer = true;
  auto udp = UdpTransport::open(c);
  if (!udp) return R::failure("mocap receiver: " + udp.error());
  auto r = std::make_unique<MocapUdpReceiver>();
  r->config_ = config;
  r->udp_ = std::move(udp).value();
  r->body_ = config.body_id;
  return R(std::move(r));
}

std::optional<PoseSample> MocapUdpReceiver::accept(std::span<const uint8_t> bytes, double t_arrival_s) {
  auto d = decode_mocap_datagram(bytes);
  if (!d) {
    ++stats_.rejected;
    return std::nullopt;
  }
  if (!body_) body_ = d->body_id;
  if (d->body_id != *body_) {
    ++stats_.other_body;
    return std::nullopt;
  }
  if (have_seq_) {
    const auto ahead = static_cast<int32_t>(d->seq - last_seq_);  // wrap-safe
    if (ahead <= 0) {
      ++stats_.out_of_order;
      return std::nullopt;
    }
    stats_.lost += static_cast<uint64_t>(ahead - 1);
  }
  have_seq_ = true;
  last_seq_ = d->seq;
  if ((d->flags & kMocapFlagTracked) == 0u) {
    ++stats_.untracked;  // occluded: no pose, and it does not keep the stream alive
    return std::nullopt;
  }
  // clock offset: smallest (arrival − capture) seen (restart on a large jump)
  const double offset = t_arrival_s - d->t_capture_s;
  if (!have_offset_ || std::abs(offset - offset_s_) > config_.offset_reset_s) {
    offset_s_ = offset;
    have_offset_ = true;
  } else if (offset < offset_s_) {
    offset_s_ = offset;
  }
  PoseSample s;
  s.t_s = d->t_capture_s + offset_s_;
  s.p_W_m = d->p_W_m;
  s.R_WB = d->q_WB.toRotationMatrix();
  have_sample_ = true;
  last_arrival_s_ = t_arrival_s;
  last_ = s;
  ++stats_.accepted;
  return s;
}

void MocapUdpReceiver::update_dropout(double t_s) {
  const bool dropped = dropped_out(t_s);
  if (dropped && !was_dropped_) ++stats_.dropouts;
  was_dropped_ = dropped;
}

}  // namespace phui::mavlink

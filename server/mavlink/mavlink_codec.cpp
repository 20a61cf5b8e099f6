#include "server/mavlink/mavlink_codec.hpp"

#include <algorithm>
#include <cstring>

#include "server/mavlink/sha256.hpp"

namespace phui::mavlink {

namespace {

constexpr uint64_t kMaxTimestamp = (uint64_t{1} << 48) - 1;

uint32_t read_u24(const uint8_t* p) { return uint32_t{p[0]} | (uint32_t{p[1]} << 8) | (uint32_t{p[2]} << 16); }

uint64_t read_u48(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 5; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

// CRC of a frame: bytes 1 .. 9+len, then CRC_EXTRA   (PROTOCOLS.md)
uint16_t frame_crc(const uint8_t* frame, std::size_t payload_len, uint8_t crc_extra) {
  const uint16_t crc = crc_x25(std::span<const uint8_t>(frame + 1, kHeaderLen - 1 + payload_len));
  return crc_accumulate(crc_extra, crc);
}

}  // namespace

const char* to_string(EncodeError e) {
  switch (e) {
    case EncodeError::None: return "none";
    case EncodeError::PayloadTooLong: return "payload longer than the message's full length";
    case EncodeError::BufferTooSmall: return "output buffer too small for the frame";
    case EncodeError::MsgIdOutOfRange: return "message id does not fit in 24 bits";
    case EncodeError::TimestampOutOfRange: return "signing timestamp does not fit in 48 bits";
  }
  return "unknown";
}

std::array<uint8_t, 6> compute_signature(const SigningKey& key, std::span<const uint8_t> frame) {
  // SHA-256(secret_key | header | payload | CRC | link_id | timestamp), first 6 bytes
  Sha256 hash;
  hash.update(key.bytes);
  hash.update(frame.first(frame.size() - 6));
  const Sha256Digest digest = hash.finish();
  std::array<uint8_t, 6> out{};
  std::copy_n(digest.begin(), out.size(), out.begin());
  return out;
}

// (info, ids, payload, signing) => (frame bytes in out)
EncodeResult encode_frame(const MessageInfo& info, const FrameIds& ids, std::span<const uint8_t> payload,
                          std::span<uint8_t> out, const SignRequest* sign) {
  if (payload.size() > info.payload_len) return {0, EncodeError::PayloadTooLong};
  if (info.id > kMaxMsgId) return {0, EncodeError::MsgIdOutOfRange};
  if (sign && sign->timestamp > kMaxTimestamp) return {0, EncodeError::TimestampOutOfRange};

  // trim trailing zeros, keep at least one byte (MAVLink 2 serialization rules)
  std::size_t len = payload.size();
  while (len > 1 && payload[len - 1] == 0) --len;
  if (len == 0) len = 1;  // an empty payload goes out as one zero byte
  const std::size_t total = kHeaderLen + len + kChecksumLen + (sign ? kSignatureLen : 0);
  if (out.size() < total) return {0, EncodeError::BufferTooSmall};

  uint8_t* p = out.data();
  p[0] = kStx;
  p[1] = static_cast<uint8_t>(len);
  p[2] = sign ? kIncompatSigned : 0;
  p[3] = ids.compat_flags;
  p[4] = ids.seq;
  p[5] = ids.sysid;
  p[6] = ids.compid;
  p[7] = static_cast<uint8_t>(info.id);
  p[8] = static_cast<uint8_t>(info.id >> 8);
  p[9] = static_cast<uint8_t>(info.id >> 16);
  std::memset(p + kHeaderLen, 0, len);
  std::copy_n(payload.data(), std::min(len, payload.size()), p + kHeaderLen);

  const uint16_t crc = frame_crc(p, len, info.crc_extra);
  p[kHeaderLen + len] = static_cast<uint8_t>(crc);
  p[kHeaderLen + len + 1] = static_cast<uint8_t>(crc >> 8);

  if (sign) {
    uint8_t* s = p + kHeaderLen + len + kChecksumLen;
    s[0] = sign->link_id;
    for (int i = 0; i < 6; ++i) s[1 + i] = static_cast<uint8_t>(sign->timestamp >> (8 * i));
    const auto sig = compute_signature(sign->key, std::span<const uint8_t>(p, total));
    std::copy(sig.begin(), sig.end(), s + 7);
  }
  return {total, EncodeError::None};
}

// ---- parser

void Parser::reset() {
  n_ = 0;
  consume_ = 0;
  at_end_ = false;
  stats_ = {};
}

void Parser::push(uint8_t byte) {
  // next() resolves every candidate once it holds total + kLookahead bytes: always room
  if (n_ < buf_.size()) {
    buf_[n_++] = byte;
  } else {
    // unreachable by construction; keep the invariant instead of overflowing
    drop(1);
    ++stats_.garbage_bytes;
    buf_[n_++] = byte;
  }
}

void Parser::drop(std::size_t count) {
  count = std::min(count, n_);
  std::memmove(buf_.data(), buf_.data() + count, n_ - count);
  n_ -= count;
}

Parser::Step Parser::drop_garbage(std::size_t count) {
  stats_.garbage_bytes += count;
  drop(count);
  return Step::Progress;
}

Parser::Step Parser::skip_frame(std::size_t total, uint64_t& counter) {
  ++counter;
  stats_.skipped_bytes += total;
  drop(total);
  return Step::Progress;
}

const Frame* Parser::next() {
  if (consume_ > 0) {
    drop(consume_);
    consume_ = 0;
  }
  for (;;) {
    switch (step()) {
      case Step::NeedMore: return nullptr;
      case Step::Yield: return &frame_;
      case Step::Progress: break;
    }
  }
}

// Whether a complete, CRC-valid frame of a known message starts at buf_[pos].
bool Parser::known_frame_valid_at(std::size_t pos) const {
  const uint8_t* p = buf_.data() + pos;
  const std::size_t avail = n_ - pos;
  if (avail < kHeaderLen + kChecksumLen || p[0] != kStx || (p[2] & ~kIncompatSupported)) return false;
  const MessageInfo* info = find_message(read_u24(p + 7));
  const std::size_t len = p[1];
  if (!info || len > info->payload_len) return false;
  const std::size_t total = kHeaderLen + len + kChecksumLen + ((p[2] & kIncompatSigned) ? kSignatureLen : 0);
  if (avail < total) return false;
  return frame_crc(p, len, info->crc_extra) == static_cast<uint16_t>(p[kHeaderLen + len] | (p[kHeaderLen + len + 1] << 8));
}

// Whether the bytes after a candidate of `total` bytes start like a v2 frame (or the input
// ends there).
bool Parser::next_header_plausible(std::size_t total) const {
  if (n_ == total) return at_end_;
  if (buf_[total] != kStx) return false;
  if (n_ < total + 3) return at_end_;  // input ends inside the next header
  return (buf_[total + 2] & ~kIncompatSupported) == 0;
}

// (buffer) => (one decision about the candidate at the front of the buffer)
Parser::Step Parser::step() {
  if (n_ == 0) return Step::NeedMore;

  // hunt for a start byte
  if (buf_[0] != kStx) {
    const auto* it = std::find(buf_.begin() + 1, buf_.begin() + static_cast<std::ptrdiff_t>(n_), kStx);
    return drop_garbage(static_cast<std::size_t>(it - buf_.begin()));
  }
  // an incomplete candidate: wait, or at the end of input count it and rescan inside it
  auto incomplete = [&]() {
    if (!at_end_) return Step::NeedMore;
    ++stats_.truncated;
    return drop_garbage(1);
  };

  if (n_ < 3) return incomplete();
  const uint8_t incompat = buf_[2];
  if (incompat & ~kIncompatSupported) {
    ++stats_.unsupported_incompat_flags;
    return drop_garbage(1);
  }
  if (n_ < kHeaderLen) return incomplete();

  const std::size_t len = buf_[1];
  const bool is_signed = (incompat & kIncompatSigned) != 0;
  const std::size_t total = kHeaderLen + len + kChecksumLen + (is_signed ? kSignatureLen : 0);
  const uint32_t msgid = read_u24(buf_.data() + 7);
  const MessageInfo* info = find_message(msgid);

  if (!info) {
    // cannot validate: trust the length only if it is confirmed by what follows
    if (n_ < total + kLookahead && !at_end_) return Step::NeedMore;
    if (n_ < total) return incomplete();
    bool hides_valid_frame = false;
    for (std::size_t pos = 1; pos < total && !hides_valid_frame; ++pos) hides_valid_frame = known_frame_valid_at(pos);
    if (next_header_plausible(total) && !hides_valid_frame) return skip_frame(total, stats_.unknown_ids);
    return drop_garbage(1);
  }

  if (len > info->payload_len) {
    ++stats_.bad_length;
    return drop_garbage(1);
  }
  if (n_ < total) return incomplete();

  const uint16_t crc_rx = static_cast<uint16_t>(buf_[kHeaderLen + len] | (buf_[kHeaderLen + len + 1] << 8));
  if (frame_crc(buf_.data(), len, info->crc_extra) != crc_rx) {
    ++stats_.crc_errors;
    return drop_garbage(1);
  }

  // the frame is well framed from here on: rejections skip it whole
  const std::span<const uint8_t> raw(buf_.data(), total);
  Signature sig;
  bool verified = false;
  if (is_signed) {
    const uint8_t* s = buf_.data() + kHeaderLen + len + kChecksumLen;
    sig.link_id = s[0];
    sig.timestamp = read_u48(s + 1);
    std::copy_n(s + 7, sig.value.size(), sig.value.begin());
    if (config_.key) {
      if (compute_signature(*config_.key, raw) != sig.value) return skip_frame(total, stats_.bad_signature);
      verified = true;
    } else if (!config_.accept_signed_without_key) {
      return skip_frame(total, stats_.signed_rejected);
    }
  } else if (config_.key && !config_.accept_unsigned) {
    return skip_frame(total, stats_.unsigned_rejected);
  }

  frame_.header = {static_cast<uint8_t>(len), incompat, buf_[3], buf_[4], buf_[5], buf_[6], msgid};
  frame_.info = info;
  std::fill(std::copy_n(buf_.data() + kHeaderLen, len, frame_.payload.begin()), frame_.payload.end(), uint8_t{0});
  frame_.is_signed = is_signed;
  frame_.signature_verified = verified;
  frame_.signature = sig;
  frame_.raw = raw;
  ++stats_.frames_ok;
  stats_.frame_bytes += total;
  consume_ = total;
  return Step::Yield;
}

}  // namespace phui::mavlink

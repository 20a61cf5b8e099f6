#pragma once
// TokenBucket: per-client request rate limit. Holds up to `burst` tokens, refilled at
// `rate_per_s`; each request takes one. Time is passed in (monotonic seconds) so the
// bucket is a pure function of its inputs and testable without clocks.
// Not thread-safe (one per session, used on the network thread).
#include <algorithm>

namespace phui::server {

class TokenBucket {
 public:
  TokenBucket(double rate_per_s, double burst) : rate_(rate_per_s), burst_(burst), tokens_(burst) {}

  // (now) => whether a token was available (and taken)
  bool take(double now_s) {
    refill(now_s);
    if (tokens_ < 1.0) return false;
    tokens_ -= 1.0;
    return true;
  }

  double tokens(double now_s) {
    refill(now_s);
    return tokens_;
  }
  double rate_per_s() const { return rate_; }
  double burst() const { return burst_; }

 private:
  void refill(double now_s) {
    if (!started_) {
      started_ = true;
      last_s_ = now_s;
    }
    if (now_s > last_s_) {  // a clock that steps back never adds tokens
      tokens_ = std::min(burst_, tokens_ + (now_s - last_s_) * rate_);
      last_s_ = now_s;
    }
  }

  double rate_, burst_, tokens_;
  double last_s_ = 0.0;
  bool started_ = false;
};

}  // namespace phui::server

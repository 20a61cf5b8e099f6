#include "engine/ring_sensor.hpp"

#include <algorithm>
#include <cmath>

#include "vehicles/prefetch.hpp"

namespace phui {

RingSensor::RingSensor(const RingParams& ring) {
  n_ = static_cast<int>(std::min<size_t>(ring.sensors.size(), kMaxSensors));
  period_s_ = ring.readout_rate_Hz > 0.0 ? 1.0 / ring.readout_rate_Hz : 0.0;
  for (int i = 0; i < n_; ++i) {
    const SensorParams& s = ring.sensors[i];
    Channel& c = ch_[i];
    c.kind = s.kind;
    c.activation_N = s.activation_N;
    c.release_N = s.activation_N - std::max(0.0, s.hysteresis_N);
    c.debounce_s = std::max(0.0, s.debounce_s);
    c.quantum_N = s.quantum_N > 0.0 ? s.quantum_N : 1.0;
    const int bits = std::clamp(s.bits, 1, 8);
    c.max_level = (1 << bits) - 1;
    if (c.kind == SensorKind::PushButton && !(c.activation_N >= 0.0)) zero_is_idle_ = false;
  }
  reset();
}

void RingSensor::reset() {
  sampled_once_ = false;
  sample_index_ = 0;
  t0_s_ = 0.0;
  for (int i = 0; i < n_; ++i) {
    ch_[i].pending = false;
    ch_[i].pending_t_s = 0.0;
    reading_[i] = SensorReading{};
  }
  idle_ = zero_is_idle_;
  changed_ = true;  // the readings went back to their defaults
}

void RingSensor::prefetch_head() const {
  prefetch_range(this, &ch_);
}

void RingSensor::prefetch_channels() const { prefetch(&ch_, static_cast<size_t>(n_) * sizeof(Channel)); }

bool RingSensor::update(double t_s, const std::array<double, kMaxSensors>& f_N) { return sample(t_s, f_N, false); }

bool RingSensor::update_zero(double t_s) {
  static const std::array<double, kMaxSensors> kZero{};
  return sample(t_s, kZero, true);
}

bool RingSensor::sample(double t_s, const std::array<double, kMaxSensors>& f_N, bool zero) {
  changed_ = false;
  // sample-and-hold at the readout rate: sample k at t0 + k·period (no drift)
  if (!sampled_once_) {
    sampled_once_ = true;
    changed_ = true;  // the first sample (since construction or reset()): report a change
    t0_s_ = t_s;
    sample_index_ = 1;
  } else {
    if (period_s_ > 0.0) {
      const double t_next = t0_s_ + static_cast<double>(sample_index_) * period_s_;
      if (t_s < t_next - 1e-9 * period_s_) return false;
      // skip samples that fell between two calls (slow callers)
      sample_index_ = static_cast<int64_t>(std::floor((t_s - t0_s_) / period_s_ + 1e-9)) + 1;
    }
  }

  if (idle_) {  // zero forces change nothing (see idle()): the channels are not read
    if (zero) return true;
    bool any_force = false;
    for (int i = 0; i < n_; ++i) any_force = any_force || (std::isfinite(f_N[i]) && f_N[i] > 0.0);
    if (!any_force) return true;
  }
  bool idle = zero_is_idle_;
  for (int i = 0; i < n_; ++i) {
    Channel& c = ch_[i];
    const double f = std::isfinite(f_N[i]) ? std::max(0.0, f_N[i]) : 0.0;
    SensorReading& r = reading_[i];
    if (c.kind == SensorKind::ForceSensor) {
      const double q = std::floor(f / c.quantum_N);
      const uint8_t level = static_cast<uint8_t>(std::clamp(q, 0.0, static_cast<double>(c.max_level)));
      changed_ = changed_ || level != r.level;
      r.level = level;
      r.active = r.level > 0;
      continue;
    }
    // push button: threshold with hysteresis, then debounce
    const bool raw = r.active ? (f >= c.release_N) : (f > c.activation_N);
    if (raw == r.active) {
      c.pending = false;
      continue;
    }
    if (!c.pending) {
      c.pending = true;
      c.pending_t_s = t_s;
    }
    if (t_s - c.pending_t_s >= c.debounce_s - 1e-12) {
      r.active = raw;
      r.level = raw ? 1 : 0;
      c.pending = false;
      changed_ = true;
    }
  }
  for (int i = 0; i < n_; ++i) idle = idle && !reading_[i].active && !ch_[i].pending;
  idle_ = idle;
  return true;
}

}  // namespace phui

#include "engine/motion_capture.hpp"

#include <cmath>
#include <stdexcept>

#include "vehicles/prefetch.hpp"

namespace phui {

namespace {

// Physics times arrive as accumulated sums (n·dt); a slot at exactly that time must not
// be missed by a rounding error.
constexpr double kTimeEps_s = 1e-9;

bool finite_positive(double x) { return std::isfinite(x) && x > 0.0; }
bool finite_nonnegative(double x) { return std::isfinite(x) && x >= 0.0; }

std::string got(double x) { return " (got " + std::to_string(x) + ")"; }

// Exp(mean) draw: -mean·ln(1 - u), u in [0, 1) so the log argument is in (0, 1].
double exponential(Rng& rng, double mean) { return -mean * std::log(1.0 - rng.uniform()); }

// Exp(θ) of so(3) via Eigen's angle-axis (identity for a zero vector).
Mat3 rotation_exp(const Vec3& theta) {
  const double angle = theta.norm();
  if (angle < 1e-300) return Mat3::Identity();
  return Eigen::AngleAxisd(angle, theta / angle).toRotationMatrix();
}

}  // namespace

std::string validate_mocap_params(const MocapParams& p) {
  if (!finite_positive(p.rate_Hz)) return "mocap.rate_Hz: must be > 0" + got(p.rate_Hz);
  if (!finite_nonnegative(p.latency_s)) return "mocap.latency_s: must be >= 0" + got(p.latency_s);
  if (p.latency_s * p.rate_Hz + 2.0 > kMocapQueueCapacity) {
    return "mocap.latency_s: latency_s·rate_Hz = " + std::to_string(p.latency_s * p.rate_Hz) +
           " samples in flight exceeds the queue capacity of " +
           std::to_string(kMocapQueueCapacity - 2);
  }
  if (!std::isfinite(p.start_time_s)) return "mocap.start_time_s: must be finite";
  if (!finite_nonnegative(p.position_noise_m)) {
    return "mocap.position_noise_m: must be >= 0" + got(p.position_noise_m);
  }
  if (!finite_nonnegative(p.attitude_noise_rad) || p.attitude_noise_rad > 0.5) {
    return "mocap.attitude_noise_rad: must be in [0, 0.5] rad" + got(p.attitude_noise_rad);
  }
  if (!finite_nonnegative(p.dropout_rate_per_s)) {
    return "mocap.dropout_rate_per_s: must be >= 0" + got(p.dropout_rate_per_s);
  }
  if (!finite_positive(p.dropout_mean_duration_s)) {
    return "mocap.dropout_mean_duration_s: must be > 0" + got(p.dropout_mean_duration_s);
  }
  if (p.dropout_windows.size() > static_cast<size_t>(kMaxDropoutWindows)) {
    return "mocap.dropout_windows: at most " + std::to_string(kMaxDropoutWindows) +
           " windows (got " + std::to_string(p.dropout_windows.size()) + ")";
  }
  for (size_t i = 0; i < p.dropout_windows.size(); ++i) {
    const TimeWindow& w = p.dropout_windows[i];
    if (!std::isfinite(w.start_s) || !std::isfinite(w.end_s) || w.end_s <= w.start_s) {
      return "mocap.dropout_windows[" + std::to_string(i) +
             "]: need finite start_s < end_s (got " + std::to_string(w.start_s) + ", " +
             std::to_string(w.end_s) + ")";
    }
  }
  return "";
}

MotionCapture::MotionCapture(const MocapParams& params, uint64_t seed)
    : params_(params), noise_rng_(derive_seed(seed, 1)), dropout_rng_(derive_seed(seed, 2)) {
  if (const std::string err = validate_mocap_params(params_); !err.empty()) {
    throw std::invalid_argument(err);
  }
  period_s_ = 1.0 / params_.rate_Hz;
  start_time_s_ = params_.start_time_s;
  for (const TimeWindow& w : params_.dropout_windows) windows_[n_windows_++] = w;
  // random dropout process: no dropout yet, first start one exponential gap after t0
  drop_start_s_ = drop_end_s_ = params_.start_time_s;
  next_drop_start_s_ = params_.dropout_rate_per_s > 0.0
                           ? params_.start_time_s + exponential(dropout_rng_, 1.0 / params_.dropout_rate_per_s)
                           : INFINITY;
}

bool MotionCapture::add_dropout_window(double start_s, double end_s) {
  if (n_windows_ >= kMaxDropoutWindows) return false;
  if (!std::isfinite(start_s) || !std::isfinite(end_s) || end_s <= start_s) return false;
  windows_[n_windows_++] = TimeWindow{start_s, end_s};
  return true;
}

void MotionCapture::advance_random_dropouts(double t_s) {
  // renew the alternating process (gap ~ Exp(1/rate), dropout ~ Exp(mean)) up to t
  while (t_s >= next_drop_start_s_) {
    drop_start_s_ = next_drop_start_s_;
    drop_end_s_ = drop_start_s_ + exponential(dropout_rng_, params_.dropout_mean_duration_s);
    next_drop_start_s_ = drop_end_s_ + exponential(dropout_rng_, 1.0 / params_.dropout_rate_per_s);
  }
}

bool MotionCapture::in_dropout(double t_s) const {
  for (int i = 0; i < n_windows_; ++i) {
    if (windows_[i].contains(t_s)) return true;
  }
  return t_s >= drop_start_s_ && t_s < drop_end_s_;
}

bool MotionCapture::delivers_at(double t_s) const { return next_deliver_t_s_ <= t_s + kTimeEps_s; }  // as step()

void MotionCapture::prefetch_state() const {
  // (this) => the lines every step reads requested (addresses only, no reads)
  prefetch_range(this, &params_);
}

void MotionCapture::prefetch_step(double t_s) const {
  // (the head in cache, the step's time) => the lines that step will read besides
  if (t_s + kTimeEps_s >= start_time_s_ + static_cast<double>(next_slot_) * period_s_) {  // a capture
    prefetch_range(&params_, &queue_);
    prefetch_object(&queue_[static_cast<size_t>((queue_head_ + queue_size_) % kMocapQueueCapacity)]);
  }
  if (delivers_at(t_s)) {
    prefetch_object(&queue_[static_cast<size_t>(queue_head_)]);
    prefetch_object(&delivered_[0]);
  }
}

void MotionCapture::step(double t_s, const Vec3& p_W_m, const Mat3& R_WB) {
  n_delivered_ = 0;
  if (!std::isfinite(t_s) || t_s < last_t_s_ || !all_finite(p_W_m) || !all_finite(R_WB)) {
    ++n_rejected_;
    return;
  }
  last_t_s_ = t_s;

  // capture: at most one sample per step, stamped with the step's time
  const double t_slot = start_time_s_ + static_cast<double>(next_slot_) * period_s_;
  if (t_s + kTimeEps_s >= t_slot) {
    // skip every slot up to t (a coarse physics step cannot produce more than one truth)
    next_slot_ = static_cast<int64_t>(std::floor((t_s + kTimeEps_s - start_time_s_) / period_s_)) + 1;

    PoseSample s;
    s.t_s = t_s;
    s.p_W_m = p_W_m;
    s.R_WB = R_WB;
    if (params_.noise_enabled) {
      // always six draws per slot, so the noise of a sample does not depend on dropouts
      Vec3 n_p, n_theta;
      for (int k = 0; k < 3; ++k) n_p[k] = noise_rng_.normal();
      for (int k = 0; k < 3; ++k) n_theta[k] = noise_rng_.normal();
      s.p_W_m += params_.position_noise_m * n_p;
      s.R_WB = R_WB * rotation_exp(params_.attitude_noise_rad * n_theta);
    }
    if (params_.dropout_rate_per_s > 0.0) advance_random_dropouts(t_s);
    if (in_dropout(t_s)) {
      ++n_dropped_;
    } else if (queue_size_ >= kMocapQueueCapacity) {
      ++n_dropped_;  // cannot happen with validated params; never overwrite silently
    } else {
      Pending& slot = queue_[(queue_head_ + queue_size_) % kMocapQueueCapacity];
      slot.deliver_t_s = t_s + params_.latency_s;
      slot.sample = s;
      if (queue_size_ == 0) next_deliver_t_s_ = slot.deliver_t_s;
      ++queue_size_;
      ++n_captured_;
    }
  }

  // delivery: everything whose transport delay has elapsed (queue is in capture order)
  while (next_deliver_t_s_ <= t_s + kTimeEps_s) {  // INFINITY when the queue is empty
    delivered_[n_delivered_++] = queue_[queue_head_].sample;
    queue_head_ = (queue_head_ + 1) % kMocapQueueCapacity;
    --queue_size_;
    ++n_delivered_total_;
    next_deliver_t_s_ = queue_size_ > 0 ? queue_[queue_head_].deliver_t_s : INFINITY;
  }
}

}  // namespace phui

#pragma once
// MotionCapture: a VICON/OptiTrack-like pose sensor for one simulated vehicle.
// (t, true p_W, true R_WB every physics step) => (PoseSamples at rate_Hz, delivered
// latency_s after capture, with seeded noise and dropouts)
//
// Model (one capture per slot t_k = start_time_s + k / rate_Hz):
//  - the capture happens at the first physics step with t >= t_k; the sample is stamped
//    with that step's time (the time of the truth it was taken from), so a physics step
//    slower than the mocap period skips slots rather than inventing samples;
//  - position noise: p_W + σ_p·n, n ~ N(0, I3);
//  - attitude noise: R_WB·Exp(σ_θ·n) (a small rotation in the body frame, per axis σ_θ);
//  - dropouts: scripted windows [start, end) and random dropouts (Poisson starts with
//    dropout_rate_per_s, exponential durations with mean dropout_mean_duration_s). A slot
//    inside a dropout produces no sample;
//  - the noise stream is drawn for every slot, dropped or not, and dropouts have their
//    own stream, so adding a dropout window never changes the noise of other samples;
//  - delivery: a captured sample waits in a fixed-capacity queue and is delivered by the
//    first step with t >= t_capture + latency_s (the hardware-like transport delay).
// Events are read after the step (Box2D-style): delivered() is valid until the next step.
// Deterministic given the seed; allocation-free in step(). Not thread-safe: one per vehicle.
#include <array>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "engine/rng.hpp"
#include "vehicles/linalg.hpp"
#include "vehicles/sensor_samples.hpp"

namespace phui {

inline constexpr int kMaxDropoutWindows = 16;  // scripted windows per sensor
inline constexpr int kMocapQueueCapacity = 32;  // samples in flight (latency·rate + 2 must fit)

// A closed-open time interval [start_s, end_s).
struct TimeWindow {
  double start_s = 0.0;
  double end_s = 0.0;
  bool contains(double t_s) const { return t_s >= start_s && t_s < end_s; }
};

struct MocapParams {
  double rate_Hz = 120.0;       // paper §4: VICON at 120 Hz
  double latency_s = 0.005;     // capture → delivery (chosen: typical VICON + network)
  double start_time_s = 0.0;    // time of the first capture slot
  bool noise_enabled = true;    // false: exact truth (timing, latency, dropouts still apply)
  double position_noise_m = 0.0005;                   // σ_p per axis (chosen: 0.5 mm)
  double attitude_noise_rad = 0.1 * kPi / 180.0;      // σ_θ per axis (chosen: 0.1°)
  double dropout_rate_per_s = 0.0;       // mean random dropout starts per second (0: none)
  double dropout_mean_duration_s = 0.1;  // mean length of a random dropout
  std::vector<TimeWindow> dropout_windows;  // scripted dropouts, at most kMaxDropoutWindows
};

// "" when valid, else what is wrong, e.g. "mocap.latency_s: ... (got -1)".
std::string validate_mocap_params(const MocapParams& p);

class MotionCapture {
 public:
  // Throws std::invalid_argument with validate_mocap_params()'s message on bad params
  // (construction happens at scenario load; callers may validate first).
  // seed: typically derive_seed(world_seed, stream::kMotionCapture, vehicle_key).
  MotionCapture(const MocapParams& params, uint64_t seed);

  // One physics step: (t, truth) => captures due at t, deliveries due at t.
  // Time must not go backwards and the truth must be finite; otherwise the call is
  // ignored (counted in rejected_inputs()) and nothing is captured or delivered.
  void step(double t_s, const Vec3& p_W_m, const Mat3& R_WB);

  // Samples delivered by the last step(), in capture order. Valid until the next step().
  std::span<const PoseSample> delivered() const {
    return {delivered_.data(), static_cast<size_t>(n_delivered_)};
  }

  // Adds a scripted dropout [start_s, end_s) at run time (e.g. a failsafe test).
  // Returns false (and changes nothing) if full or if the window is empty/non-finite.
  bool add_dropout_window(double start_s, double end_s);

  // True if a capture at t_s would be dropped (scripted window or the current random
  // dropout). For random dropouts only meaningful for t_s up to the last step's time.
  bool in_dropout(double t_s) const;
  // Whether a step() at t_s would deliver a sample captured before it (a cache hint's
  // question: a sample captured and delivered by the same step, at zero latency, is not
  // counted).
  bool delivers_at(double t_s) const;

  const MocapParams& params() const { return params_; }
  int64_t captured_count() const { return n_captured_; }    // samples taken and queued
  int64_t dropped_count() const { return n_dropped_; }      // slots lost to dropouts
  int64_t delivered_count() const { return n_delivered_total_; }
  int64_t rejected_inputs() const { return n_rejected_; }
  int pending_count() const { return queue_size_; }         // captured, not yet delivered

  // Cache hints before step() (vehicles/prefetch.hpp), not the whole ~7 KiB of buffers;
  // they change nothing. prefetch_state(): what every step() reads (the clock, the next
  // capture slot and delivery time, the queue's head; computes addresses only: safe to
  // call while this object is not in cache); prefetch_step(t_s), once that has landed: what
  // a step() at t_s reads besides — on a capture slot the parameters, noise and dropout
  // state and the free queue entry, on a delivery the queue's head entry and the first
  // delivered one (most steps do neither: 120 Hz against 1 kHz physics).
  void prefetch_state() const;
  void prefetch_step(double t_s) const;

 private:
  struct Pending {
    double deliver_t_s = 0.0;
    PoseSample sample;
  };
  void advance_random_dropouts(double t_s);

  // Layout: what every step() reads first (prefetch_state), captures' state next, the
  // queue and delivery buffers last.
  double last_t_s_ = -1e300;
  double period_s_ = 0.0;
  double start_time_s_ = 0.0;          // params_.start_time_s
  int64_t next_slot_ = 0;              // index k of the next capture slot
  // delivery time of the queue's head (infinity: the queue is empty)
  double next_deliver_t_s_ = std::numeric_limits<double>::infinity();
  int queue_head_ = 0;
  int queue_size_ = 0;
  int n_delivered_ = 0;

  MocapParams params_;
  Rng noise_rng_;
  Rng dropout_rng_;

  // scripted windows (fixed capacity; params_.dropout_windows copied here at construction)
  std::array<TimeWindow, kMaxDropoutWindows> windows_{};
  int n_windows_ = 0;

  // random dropout process: the current (or last) dropout and the next start
  double drop_start_s_ = 0.0;
  double drop_end_s_ = 0.0;
  double next_drop_start_s_ = 0.0;

  int64_t n_captured_ = 0;
  int64_t n_dropped_ = 0;
  int64_t n_delivered_total_ = 0;
  int64_t n_rejected_ = 0;

  std::array<Pending, kMocapQueueCapacity> queue_{};  // ring buffer, oldest at queue_head_
  std::array<PoseSample, kMocapQueueCapacity> delivered_{};
};

}  // namespace phui

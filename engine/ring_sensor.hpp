#pragma once
// RingSensor: the buttons' electronics. (t, true pressing forces f_i) => readings
//   PushButton:  raw state = f_i > activation_N; once active it stays active while
//                f_i >= activation_N − hysteresis_N (hysteresis 0: plain threshold).
//                A change of the raw state must persist for debounce_s before the
//                reported state follows (debounce 0: immediately).
//   ForceSensor: level = clamp(floor(f_i / quantum_N), 0, 2^bits − 1), active = level > 0
//                (PAPER-NOTES §3: level q means q·Δ <= f < (q+1)·Δ).
// Readings are sampled at ring.readout_rate_Hz and held between samples (the first call
// samples). Hysteresis and debounce are evaluated at the sample instants, as a
// microcontroller polling the buttons would.
// Not thread-safe (one per vehicle). Allocation-free after construction.
#include <array>
#include <cstdint>

#include "vehicles/measurement.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui {

class alignas(64) RingSensor {
 public:
  explicit RingSensor(const RingParams& ring);

  // Forget all state; the next update() samples.
  void reset();

  // (t, f) => readings (held between samples). Returns true when this call sampled.
  bool update(double t_s, const std::array<double, kMaxSensors>& f_N);
  // update() with every force 0 (the same result, without reading the forces)
  bool update_zero(double t_s);
  // the last update changed a reading (an active state or a level)
  bool changed() const { return changed_; }

  const std::array<SensorReading, kMaxSensors>& readings() const { return reading_; }
  int n_sensors() const { return n_; }

  // Nothing reported active and no change pending: an update with zero forces only
  // advances the sampling clock (it does not read the channels). False whenever a zero
  // force could activate a button (activation_N < 0).
  bool idle() const { return idle_; }

  // Cache hints (vehicles/prefetch.hpp; never change a result): prefetch_head() the
  // sampling clock and readings (addresses only); prefetch_channels() the per-channel
  // parameters and debounce state, needed unless idle() and the forces are zero.
  void prefetch_head() const;
  void prefetch_channels() const;

 private:
  // update(); zero: f_N is known to be all zeros
  bool sample(double t_s, const std::array<double, kMaxSensors>& f_N, bool zero);

  struct Channel {
    SensorKind kind = SensorKind::PushButton;
    double activation_N = 0.5;
    double release_N = 0.5;   // activation − hysteresis
    double debounce_s = 0.0;
    double quantum_N = 0.5;
    int max_level = 1;
    bool pending = false;     // raw state differs from the reported one since pending_t_s
    double pending_t_s = 0.0;
  };

  // what every update reads first (prefetch_head), the channels last (prefetch_channels)
  int n_ = 0;
  double period_s_ = 0.0;
  bool sampled_once_ = false;
  bool zero_is_idle_ = true;  // no push button activates at zero force
  bool idle_ = true;
  bool changed_ = false;
  int64_t sample_index_ = 0;  // index of the next sample after t0
  double t0_s_ = 0.0;
  std::array<SensorReading, kMaxSensors> reading_{};
  std::array<Channel, kMaxSensors> ch_{};
};

}  // namespace phui

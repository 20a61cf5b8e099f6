// Ring sensor electronics: thresholds, hysteresis, debounce, readout rate, m-bit levels,
// and the idle state (zero forces skip the channels only when they could change nothing).
#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "engine/ring_sensor.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui {
namespace {

std::array<double, kMaxSensors> force_on(int i, double f) {
  std::array<double, kMaxSensors> a{};
  a[i] = f;
  return a;
}

TEST(RingSensor, PushButtonThresholdIsStrict) {
  RingParams ring = paper_ring(0.34, 0.5);
  RingSensor s(ring);
  s.update(0.0, force_on(2, 0.5));
  EXPECT_FALSE(s.readings()[2].active) << "f == activation is not above it";
  s.update(0.001, force_on(2, 0.5000001));
  EXPECT_TRUE(s.readings()[2].active);
  EXPECT_EQ(s.readings()[2].level, 1);
  for (int j = 0; j < 8; ++j) {
    if (j != 2) {
      EXPECT_FALSE(s.readings()[j].active);
    }
  }
}

TEST(RingSensor, HysteresisHoldsUntilTheReleaseLevel) {
  RingParams ring = paper_ring(0.34, 0.5);
  for (auto& p : ring.sensors) p.hysteresis_N = 0.2;
  RingSensor s(ring);
  double t = 0.0;
  auto at = [&](double f) {
    s.update(t, force_on(0, f));
    t += 0.001;
    return s.readings()[0].active;
  };
  EXPECT_FALSE(at(0.45));
  EXPECT_TRUE(at(0.6));
  EXPECT_TRUE(at(0.35)) << "below activation but above activation − hysteresis";
  EXPECT_TRUE(at(0.31)) << "just above the release level still holds";
  EXPECT_FALSE(at(0.29));
  EXPECT_FALSE(at(0.45)) << "must exceed the activation level again";
}

// One button of a paper ring read out at 1 kHz with a debounce time, fed one force per
// millisecond: step(f) returns whether the button is reported active after that sample.
struct DebouncedButton {
  RingSensor s;
  int sensor;
  int64_t k = 0;  // samples so far
  DebouncedButton(double debounce_s, int sensor_index) : s(ring_with(debounce_s)), sensor(sensor_index) {}
  static RingParams ring_with(double debounce_s) {
    RingParams ring = paper_ring(0.34, 0.5);
    ring.readout_rate_Hz = 1000.0;
    for (auto& p : ring.sensors) p.debounce_s = debounce_s;
    return ring;
  }
  bool step(double f) {
    s.update(0.001 * static_cast<double>(k++), force_on(sensor, f));
    return s.readings()[static_cast<size_t>(sensor)].active;
  }
};

TEST(RingSensor, DebounceRejectsShortPulses) {
  DebouncedButton b(0.010, 1);
  int64_t& k = b.k;
  auto step = [&](double f) { return b.step(f); };
  // a 5 ms pulse is never reported
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(step(1.0));
  for (int i = 0; i < 20; ++i) EXPECT_FALSE(step(0.0));
  // a long press is reported once it has lasted the debounce time (10 samples after onset)
  const int64_t onset = k;
  int64_t reported = -1;
  for (int i = 0; i < 30; ++i) {
    if (step(1.0) && reported < 0) reported = k - 1;
  }
  EXPECT_EQ(reported - onset, 10);
}

TEST(RingSensor, IdleOnlyWhileNothingIsReportedOrPending) {
  DebouncedButton b(0.003, 4);
  const RingSensor& s = b.s;
  auto step = [&](double f) { return b.step(f); };
  EXPECT_TRUE(s.idle());
  EXPECT_FALSE(step(0.0));
  EXPECT_TRUE(s.idle());
  // a press starts a debounce: not reported yet, but no longer idle; zero force then
  // must reach the channel to cancel it, and a new press must count from its own onset
  EXPECT_FALSE(step(1.0));
  EXPECT_FALSE(s.idle());
  EXPECT_FALSE(step(0.0));
  EXPECT_TRUE(s.idle());
  EXPECT_FALSE(step(1.0));
  EXPECT_FALSE(step(1.0));
  EXPECT_FALSE(step(1.0));
  EXPECT_TRUE(step(1.0)) << "reported 3 ms after the onset";
  EXPECT_FALSE(s.idle());
  // released: the release is debounced as well, then the sensor is idle again
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(step(0.0));
  EXPECT_FALSE(step(0.0));
  EXPECT_TRUE(s.idle());
}

TEST(RingSensor, AButtonThatZeroForceActivatesIsNeverIdle) {
  // activation_N < 0 (possible in code, refused in files): f = 0 is above it
  RingParams ring = paper_ring(0.34, -0.1);
  RingSensor s(ring);
  EXPECT_FALSE(s.idle());
  s.update(0.0, force_on(0, 0.0));
  for (int j = 0; j < s.n_sensors(); ++j) EXPECT_TRUE(s.readings()[j].active) << "sensor " << j + 1;
}

TEST(RingSensor, ReadoutRateHoldsBetweenSamples) {
  RingParams ring = paper_ring(0.34, 0.5);
  ring.readout_rate_Hz = 100.0;  // every 10 ms
  RingSensor s(ring);
  EXPECT_TRUE(s.update(0.0, force_on(4, 0.0)));
  EXPECT_FALSE(s.update(0.003, force_on(4, 2.0)));
  EXPECT_FALSE(s.readings()[4].active) << "held since the sample at t = 0";
  EXPECT_FALSE(s.update(0.009, force_on(4, 2.0)));
  EXPECT_TRUE(s.update(0.010, force_on(4, 2.0)));
  EXPECT_TRUE(s.readings()[4].active);
}

TEST(RingSensor, ForceSensorLevelsAreQuantisedAndClamped) {
  RingParams ring = paper_ring(0.34, 0.5);
  for (auto& p : ring.sensors) {
    p.kind = SensorKind::ForceSensor;
    p.bits = 3;
    p.quantum_N = 0.5;
  }
  RingSensor s(ring);
  struct Case {
    double f;
    int level;
  };
  double t = 0.0;
  for (const Case c : {Case{0.0, 0}, Case{0.49, 0}, Case{0.5, 1}, Case{1.7, 3}, Case{3.49, 6},
                       Case{3.5, 7}, Case{100.0, 7}, Case{-1.0, 0}, Case{std::nan(""), 0}}) {
    s.update(t, force_on(0, c.f));
    t += 0.001;
    EXPECT_EQ(s.readings()[0].level, c.level) << "f = " << c.f;
    EXPECT_EQ(s.readings()[0].active, c.level > 0) << "f = " << c.f;
  }
}

// update_zero(t) is update(t, zeros); changed() says whether that call changed a reading
// (the World skips re-copying the readings otherwise). A sequence of pushes and releases
// through a debounced button, a hysteresis button and an m-bit force sensor, at a readout
// rate slower than the calls.
TEST(RingSensor, UpdateZeroIsUpdateWithZerosAndChangedFlagsEveryChange) {
  RingParams ring = paper_ring(0.34, 0.5);
  ring.readout_rate_Hz = 500.0;
  ring.sensors[1].hysteresis_N = 0.2;
  ring.sensors[2].debounce_s = 0.003;
  ring.sensors[3].kind = SensorKind::ForceSensor;
  ring.sensors[3].bits = 3;
  RingSensor a(ring), b(ring);
  int changes = 0;
  for (int k = 0; k < 400; ++k) {
    const double t = 0.001 * k;
    std::array<double, kMaxSensors> f{};
    const int phase = (k / 25) % 4;  // pushes on, off, on (stronger), off
    if (phase == 0 || phase == 2) {
      f[1] = phase == 0 ? 0.8 : 0.4;
      f[2] = 0.9;
      f[3] = phase == 0 ? 0.7 : 2.2;
    }
    const bool zero = phase == 1 || phase == 3;
    const std::array<SensorReading, kMaxSensors> before = a.readings();
    const bool sampled_a = zero ? a.update_zero(t) : a.update(t, f);
    const bool sampled_b = b.update(t, f);
    EXPECT_EQ(sampled_a, sampled_b) << "k " << k;
    bool differs = false;
    for (int i = 0; i < kMaxSensors; ++i) {
      EXPECT_EQ(a.readings()[i].active, b.readings()[i].active) << "k " << k << " sensor " << i;
      EXPECT_EQ(a.readings()[i].level, b.readings()[i].level) << "k " << k << " sensor " << i;
      differs = differs || a.readings()[i].active != before[i].active || a.readings()[i].level != before[i].level;
    }
    EXPECT_EQ(a.changed(), b.changed()) << "k " << k;
    if (k > 0) {
      EXPECT_EQ(a.changed(), differs) << "k " << k;  // the first sample always reports one
    }
    if (differs) ++changes;
  }
  EXPECT_GE(changes, 16) << "4 channels, 8 pushes and releases each";
  a.reset();
  EXPECT_TRUE(a.changed());
}

}  // namespace
}  // namespace phui

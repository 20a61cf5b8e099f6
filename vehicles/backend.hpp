#pragma once
// Backend: the one seam between a vehicle's Stack and the thing that flies.
// (time) => Measurement ;  Command => (the vehicle)
//
// Two implementations:
//   SimBackend      (engine/sim_backend.hpp)            a World vehicle: Bullet plant,
//                                                        simulated sensors, sim time
//   MavlinkBackend  (server/mavlink/mavlink_backend.hpp) a flight controller over MAVLink
//                                                        (PX4 offboard / ArduPilot guided,
//                                                        or the direct rotor mode), the
//                                                        link's steady clock
// The Stack never knows which one it flies: a control tick is always
//     backend.poll(t);  m = backend.measurement(t);  c = stack.step(m, dt);  backend.apply(c, t);
// and nothing in vehicles/ stack code depends on which backend produced m.
//
// Time source: every call takes the caller's time t (seconds on the backend's own time
// base: the World's sim time, or the hardware link's steady clock), so a backend never
// reads a clock by itself and stays deterministic under a virtual clock in tests.
// Clock (below) is the time source a caller uses to produce t.
//
// Threads: a backend is owned and driven by one thread (the world/control thread); none
// of the methods is thread-safe. Lifetime: a backend outlives nothing it returns (the
// returned references are valid until the next non-const call).
#include <chrono>
#include <cstdint>
#include <string>

#include "vehicles/command.hpp"
#include "vehicles/measurement.hpp"

namespace phui {

enum class BackendKind : uint8_t {
  Sim,     // the Bullet plant of a World vehicle
  Mavlink  // a flight controller over a MAVLink link
};
inline const char* to_string(BackendKind k) { return k == BackendKind::Sim ? "sim" : "mavlink"; }

// Link / health status a backend reports next to its Measurement. A sim backend is always
// connected, with zero ages.
struct LinkStatus {
  bool connected = false;            // heard from the vehicle within the link timeout
  double link_age_s = 1e9;           // since the last valid frame of the vehicle (any message)
  double connected_for_s = 0.0;      // since the link came up (0 while not connected)
  double heartbeat_age_s = 1e9;      // since its last HEARTBEAT
  double pose_age_s = 1e9;           // since the last pose sample (motion capture or autopilot)
  double imu_age_s = 1e9;            // since the last IMU sample
  bool armed = false;                // as the vehicle reports it (HEARTBEAT base_mode)
  bool offboard = false;             // the vehicle is in the mode that follows our setpoints
  uint32_t custom_mode = 0;          // autopilot-specific mode word (PX4: main mode << 16)
  uint8_t system_status = 0;         // MAV_STATE of the vehicle
  uint64_t frames_rx = 0;            // valid frames received from the vehicle
  uint64_t frames_tx = 0;            // frames sent to it
  uint64_t rx_errors = 0;            // CRC/length/flag rejections + transport errors
  uint64_t setpoints_tx = 0;         // setpoint messages sent
  uint64_t odometry_tx = 0;          // external-pose messages sent
  bool applied_valid = false;        // Measurement::applied is filled (actuator outputs seen)
};

class Backend {
 public:
  virtual ~Backend() = default;
  virtual BackendKind kind() const = 0;
  virtual std::string name() const = 0;  // the vehicle's name / the link's description

  // Do the I/O that is due at time t: receive everything pending, send periodic output
  // (heartbeats, external pose, retries). Never blocks. Sim: nothing to do.
  virtual void poll(double t_s) = 0;

  // The measurement for the control tick at time t (state, ring readings, applied wrench).
  // Never NaN: while the pose is unknown pose_valid is false and p, v are the last values.
  virtual const Measurement& measurement(double t_s) = 0;

  // The stack's command for this tick. Sim: rotor speeds through the motor lag. MAVLink:
  // the setpoint stream (attitude + normalised thrust, or rotor setpoints in direct mode);
  // motors_enabled == false streams zero thrust. Never arms or changes modes by itself.
  virtual void apply(const Command& cmd, double t_s) = 0;

  virtual LinkStatus status(double t_s) const = 0;
};

// A time source. SteadyClock for the hardware link; a ManualClock for tests.
class Clock {
 public:
  virtual ~Clock() = default;
  virtual double now_s() const = 0;
};

// Seconds since construction on std::chrono::steady_clock (monotonic, not wall time).
class SteadyClock final : public Clock {
 public:
  SteadyClock() : t0_(std::chrono::steady_clock::now()) {}
  double now_s() const override {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
  }

 private:
  std::chrono::steady_clock::time_point t0_;
};

// A clock that only moves when told (deterministic tests, lockstep simulation).
class ManualClock final : public Clock {
 public:
  explicit ManualClock(double t_s = 0.0) : t_(t_s) {}
  double now_s() const override { return t_; }
  void set(double t_s) { t_ = t_s; }
  void advance(double dt_s) { t_ += dt_s; }

 private:
  double t_;
};

}  // namespace phui

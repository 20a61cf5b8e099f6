#pragma once
// Stack: the paper's whole per-vehicle pipeline, one control tick at a time
//   ResidualObserver → WrenchSplitter → Admittance → GeometricTracker → Mixer
// (Measurement, dt) => (Command, StackTelemetry). Knows nothing of Bullet, sockets or
// threads; allocation-free in step(). Not thread-safe: one Stack per vehicle, stepped
// by one thread at a time.
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>

#include "vehicles/command.hpp"
#include "vehicles/measurement.hpp"
#include "vehicles/vehicle_model.hpp"
#include "vehicles/stack_telemetry.hpp"
#include "vehicles/trajectory_spec.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui {

// Per-stage wall-clock time of Stack::step (profiling only: never part of any output, never
// hashed). Plain accumulators in ns; see Stack::set_stage_times.
struct StackStageTimes {
  enum Stage : int { kObserver, kSplit, kTrajectory, kAdmittance, kTracker, kMixer, kCount };
  std::array<int64_t, kCount> ns{};
  int64_t ticks = 0;  // steps measured (bad-measurement/uninitialised holds are not)
  void add(const StackStageTimes& o) {
    for (int i = 0; i < kCount; ++i) ns[i] += o.ns[i];
    ticks += o.ticks;
  }
};

class Stack {
 public:
  explicit Stack(const VehicleParams& params);
  // With a model that other stacks may share (vehicle_model.hpp). Throws std::invalid_argument
  // for a null model.
  explicit Stack(std::shared_ptr<const VehicleModel> model);
  ~Stack();
  Stack(Stack&&) noexcept;
  Stack& operator=(Stack&&) noexcept;

  // Re-initialise every stage from a measurement: observer momentum Q(0) (eq. 20),
  // admittance reference at the measured pose, integrators zeroed.
  void reset(const Measurement& m);

  // One control tick: (measurement, dt) => command. Non-finite input never produces
  // NaN: the last safe command is held and kFlagBadMeasurement is raised.
  const Command& step(const Measurement& m, double dt_s);
  // The same tick with its telemetry written to `out` instead of the stack's own storage
  // (telemetry() keeps the last tick written there). The World passes the vehicle's
  // snapshot on the ticks a snapshot will show and a per-thread scratch on the others, so
  // that a tick nobody reads writes its ~1.3 kB where they stay in cache. A held tick (bad
  // measurement, not initialised) writes only out.t_s and out.flags.
  const Command& step(const Measurement& m, double dt_s, StackTelemetry& out);

  // Desired trajectory p_d(t), starting at t_now_s (absolute time of the measurements).
  void set_trajectory(const TrajectorySpec& spec, double t_now_s);

  // Live tuning: replaces the parameters, keeps the state (callers validate first).
  void set_params(const VehicleParams& params);
  // The same with a model that other stacks may share (null: ignored).
  void set_model(std::shared_ptr<const VehicleModel> model);

  // Profiling hook: while `times` is non-null, step() adds the steady_clock time of each
  // stage to it (one clock read per stage boundary, ~20 ns each); nullptr (the default)
  // measures nothing. The caller owns *times; one accumulator per concurrently stepped stack.
  void set_stage_times(StackStageTimes* times);

  // Explicit arming: disarmed stacks command zero rotor speed.
  void set_armed(bool armed);
  bool armed() const;

  const VehicleParams& params() const;
  const std::shared_ptr<const VehicleModel>& model() const;
  const StackTelemetry& telemetry() const;  // of the last step(m, dt) (its own storage)

  // Cache hint: asks the CPU to bring the stack's state into the cache ahead of a step()
  // (the ~3 kB that step() reads and writes, not its own telemetry storage, which the
  // World's ticks do not use). Never changes a result.
  void prefetch() const;
  const Command& command() const;

  // Where the stack's state lives (its private part, one block): for tools that attribute
  // memory traffic to objects (World::vehicle_memory). Addresses only; read nothing there.
  std::span<const std::byte> state_memory() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace phui

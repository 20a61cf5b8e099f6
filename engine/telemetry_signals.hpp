#pragma once
// TelemetrySignals: the named scalar signals of one vehicle at one tick — the columns of
// the run's telemetry CSV and the `signal`s an expectation can take a window statistic of.
// (VehicleSnapshot) => (t_s, p_W.x, ..., F_int_H.y, ..., rotor.4, flags)
//
// One table, so that a CSV column and an expectation signal of the same name are the
// same number. Frames and units follow the stack: forces in H, torques in B (paper §2),
// positions in W. Naming:
//   <quantity>.<x|y|z|norm>     estimates as the stack saw them (F_ext_H = the residual)
//   <quantity>_true...          ground truth from the World (never seen by the stack)
//   err_<quantity>...           estimate − truth;  err_p_a / err_p_d: true p − p_a / p_d
//   meas.<...>                  the state the stack measured (sensors + estimator)
//   button.sK / ring_force.sK   reading the stack saw / true pressing force of sensor K
// Signals flagged wall_clock (the solver's measured solve time) are not deterministic:
// determinism hashes and expectations skip them.
#include <cstdint>
#include <string>
#include <vector>

#include "engine/world.hpp"

namespace phui {

struct TelemetrySignal {
  std::string name;   // "F_int_H.y"
  const char* unit;   // "N", "m", "" (dimensionless), ...
  bool wall_clock = false;
  // either a scalar getter (arg: sensor / rotor index) or a component of a vector getter
  // (arg: 0, 1, 2 = x, y, z; 3 = norm)
  double (*scalar)(const VehicleSnapshot& s, int arg) = nullptr;
  Vec3 (*vector)(const VehicleSnapshot& s) = nullptr;
  int arg = 0;

  double operator()(const VehicleSnapshot& s) const {
    if (!vector) return scalar(s, arg);
    const Vec3 v = vector(s);
    return arg < 3 ? v[arg] : v.norm();
  }
};

// (signals, snapshot) => f(value) for every signal in order: the same numbers as
// signals[i](s), but each vector getter is called once for its consecutive components
// (x, y, z, norm), not once per component.
template <class F>
void for_each_telemetry_value(const std::vector<TelemetrySignal>& signals, const VehicleSnapshot& s, F&& f) {
  Vec3 (*last)(const VehicleSnapshot&) = nullptr;
  Vec3 v = Vec3::Zero();
  for (const TelemetrySignal& sig : signals) {
    if (!sig.vector) {
      f(sig.scalar(s, sig.arg));
      continue;
    }
    if (sig.vector != last) {
      v = sig.vector(s);
      last = sig.vector;
    }
    f(sig.arg < 3 ? v[sig.arg] : v.norm());
  }
}

// Every signal of a vehicle with `n_sensors` ring sensors, in CSV column order.
std::vector<TelemetrySignal> telemetry_signals(int n_sensors);

// The signal called `name` for a vehicle with `n_sensors` sensors, or nullptr.
const TelemetrySignal* find_telemetry_signal(const std::vector<TelemetrySignal>& signals,
                                             const std::string& name);

// All signal names for a vehicle with `n_sensors` sensors (for validation messages).
std::vector<std::string> telemetry_signal_names(int n_sensors);

}  // namespace phui

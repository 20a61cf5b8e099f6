#pragma once
// LowPassFilter (paper §6.1 eq. 38, PAPER-NOTES §5): the second-order, critically damped
// low-pass 1/(t_f·s + 1)² applied to each axis of a 3-vector. Two identical first-order
// stages in cascade, discretised exactly for an input held over the step (zero-order
// hold), so the response does not depend on the step size. Allocation-free.
// (t_f, u, dt) => y
#include "vehicles/linalg.hpp"

namespace phui {

class LowPassFilter {
 public:
  // Both stages at `value` (the filter's steady state for a constant input `value`).
  void reset(const Vec3& value = Vec3::Zero());

  // One step of length dt_s with input u held constant over it; returns the output.
  // t_f_s <= 0 (or not finite) passes u straight through; dt_s <= 0 changes nothing.
  // Non-finite u is the caller's responsibility (the filter would keep it).
  const Vec3& step(double t_f_s, const Vec3& u, double dt_s);

  const Vec3& value() const { return y_; }

 private:
  double cached_dt_ = -1.0, cached_t_f_ = -1.0, cached_E_ = 0.0;  // exp(−dt/t_f) cache
  Vec3 x1_ = Vec3::Zero();  // output of the first stage
  Vec3 y_ = Vec3::Zero();   // output of the second stage (the filter output)
};

}  // namespace phui

#include "vehicles/low_pass_filter.hpp"

#include <cmath>

namespace phui {

void LowPassFilter::reset(const Vec3& value) {
  x1_ = value;
  y_ = value;
}

const Vec3& LowPassFilter::step(double t_f_s, const Vec3& u, double dt_s) {
  if (!(dt_s > 0.0)) return y_;
  if (!(t_f_s > 0.0) || !std::isfinite(t_f_s)) {
    x1_ = u;
    y_ = u;
    return y_;
  }
  // ẋ1 = a(u − x1), ẏ = a(x1 − y), a = 1/t_f. Exact solution over dt for constant u:
  //   x1' = E x1 + (1 − E) u
  //   y'  = E y + a·dt·E x1 + (1 − E − a·dt·E) u,        E = exp(−a·dt)
  // (step response from rest: y(t) = 1 − e^{−t/t_f}(1 + t/t_f); at t = t_f: 1 − 2/e).
  const double a_dt = dt_s / t_f_s;
  if (dt_s != cached_dt_ || t_f_s != cached_t_f_) {
    cached_E_ = std::exp(-a_dt);
    cached_dt_ = dt_s;
    cached_t_f_ = t_f_s;
  }
  const double E = cached_E_;
  const Vec3 x1_old = x1_;
  x1_ = E * x1_old + (1.0 - E) * u;
  y_ = E * y_ + (a_dt * E) * x1_old + (1.0 - E - a_dt * E) * u;
  return y_;
}

}  // namespace phui

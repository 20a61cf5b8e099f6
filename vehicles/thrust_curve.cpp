// ThrustCurve (see thrust_curve.hpp).
#include "vehicles/thrust_curve.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace phui {

namespace {
double clamp01(double x) { return std::isfinite(x) ? std::clamp(x, 0.0, 1.0) : 0.0; }
std::string num(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", x);
  return b;
}
}  // namespace

std::string validate_thrust_curve(const ThrustCurveParams& p) {
  if (!(p.exponent > 0.0) || !std::isfinite(p.exponent))
    return "thrust_curve.exponent: must be > 0 (got " + num(p.exponent) + ")";
  if (!(p.rho_max_N >= 0.0) || !std::isfinite(p.rho_max_N))
    return "thrust_curve.rho_max_N: must be >= 0 (0: from k_f and omega_max) (got " + num(p.rho_max_N) + ")";
  if (!std::isfinite(p.pwm_min_us) || !std::isfinite(p.pwm_max_us) || !(p.pwm_max_us > p.pwm_min_us))
    return "thrust_curve.pwm_max_us: must be > pwm_min_us";
  std::array<bool, kNumRotors> seen{};
  for (int j = 0; j < kNumRotors; ++j) {
    const int r = p.output_to_rotor[j];
    if (r < 0 || r >= kNumRotors || seen[r])
      return "thrust_curve.output_to_rotor[" + std::to_string(j) + "]: must be a permutation of 0.." +
             std::to_string(kNumRotors - 1) + " (got " + std::to_string(r) + ")";
    seen[r] = true;
  }
  return "";
}

ThrustCurve::ThrustCurve(const VehicleParams& v, const ThrustCurveParams& p) : p_(p), k_f_(v.k_f_N_per_radps2) {
  rho_max_N_ = p.rho_max_N > 0.0 ? p.rho_max_N : kNumRotors * v.k_f_N_per_radps2 * v.omega_max_radps * v.omega_max_radps;
  omega_top_ = k_f_ > 0.0 ? std::sqrt(rho_max_N_ / kNumRotors / k_f_) : 0.0;
}

double ThrustCurve::thrust_norm_from_rho(double rho_N) const {
  if (!std::isfinite(rho_N) || rho_N <= 0.0 || rho_max_N_ <= 0.0) return 0.0;
  return clamp01(std::pow(rho_N / rho_max_N_, 1.0 / p_.exponent));
}

double ThrustCurve::rho_from_thrust_norm(double t) const { return rho_max_N_ * std::pow(clamp01(t), p_.exponent); }

double ThrustCurve::omega_from_output(double u) const { return omega_top_ * std::pow(clamp01(u), 0.5 * p_.exponent); }

double ThrustCurve::output_from_omega(double w) const {
  if (!std::isfinite(w) || w <= 0.0 || omega_top_ <= 0.0) return 0.0;
  return clamp01(std::pow(w / omega_top_, 2.0 / p_.exponent));
}

double ThrustCurve::output_from_pwm(double us) const {
  return clamp01((us - p_.pwm_min_us) / (p_.pwm_max_us - p_.pwm_min_us));
}

double ThrustCurve::pwm_from_output(double u) const { return p_.pwm_min_us + clamp01(u) * (p_.pwm_max_us - p_.pwm_min_us); }

std::array<double, kNumRotors> ThrustCurve::rotor_speeds_from_outputs(const std::array<double, kNumRotors>& u) const {
  std::array<double, kNumRotors> w{};
  for (int j = 0; j < kNumRotors; ++j) w[p_.output_to_rotor[j]] = omega_from_output(u[j]);
  return w;
}

std::array<double, kNumRotors> ThrustCurve::outputs_from_rotor_speeds(const std::array<double, kNumRotors>& w) const {
  std::array<double, kNumRotors> u{};
  for (int j = 0; j < kNumRotors; ++j) u[j] = output_from_omega(w[p_.output_to_rotor[j]]);
  return u;
}

}  // namespace phui

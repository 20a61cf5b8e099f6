#include "engine/wind.hpp"

#include <cmath>
#include <stdexcept>

namespace phui {

namespace {

constexpr double kFtPerM = 1.0 / 0.3048;
constexpr double kMaxLowAltitude_m = 304.8;  // 1000 ft: upper limit of the low-altitude model
const double kSqrt3 = std::sqrt(3.0);

std::string got(double x) { return " (got " + std::to_string(x) + ")"; }

// Integrals of the noise covariance of the two-state Dryden realisation, x = 2aΔt:
//   h(x) = 1 − e^−x,  g(x) = 1 − e^−x (1 + x),  f(x) = 2 − e^−x (2 + 2x + x²),
// with Taylor series for small x where the closed forms cancel catastrophically:
//   g = Σ_{n≥2} (−1)^n (n−1)/n! xⁿ,   f = Σ_{n≥3} (−1)^(n+1) (n−1)(n−2)/n! xⁿ.
double h_fn(double x) { return -std::expm1(-x); }
double g_fn(double x) {
  if (x > 0.1) return 1.0 - std::exp(-x) * (1.0 + x);
  double sum = 0.0, xn_over_fact = x;  // xⁿ/n! starting at n = 1
  for (int n = 2; n <= 14; ++n) {
    xn_over_fact *= x / n;
    sum += ((n % 2 == 0) ? 1.0 : -1.0) * (n - 1) * xn_over_fact;
  }
  return sum;
}
double f_fn(double x) {
  if (x > 0.1) return 2.0 - std::exp(-x) * (2.0 + 2.0 * x + x * x);
  double sum = 0.0, xn_over_fact = x * x / 2.0;  // n = 2
  for (int n = 3; n <= 16; ++n) {
    xn_over_fact *= x / n;
    sum += ((n % 2 == 1) ? 1.0 : -1.0) * (n - 1) * (n - 2) * xn_over_fact;
  }
  return sum;
}

}  // namespace

std::string validate_wind_params(const WindParams& p) {
  if (!all_finite(p.mean_W_mps)) return "wind.mean_W_mps: must be finite";
  if (!std::isfinite(p.wind_speed_at_6m_mps) || p.wind_speed_at_6m_mps < 0.0) {
    return "wind.wind_speed_at_6m_mps: must be >= 0" + got(p.wind_speed_at_6m_mps);
  }
  if (!std::isfinite(p.altitude_m) || p.altitude_m < 0.0 || p.altitude_m > kMaxLowAltitude_m) {
    return "wind.altitude_m: must be in [0, 304.8] m (the low-altitude Dryden model)" + got(p.altitude_m);
  }
  if (!std::isfinite(p.min_altitude_m) || p.min_altitude_m <= 0.0 || p.min_altitude_m > kMaxLowAltitude_m) {
    return "wind.min_altitude_m: must be in (0, 304.8] m" + got(p.min_altitude_m);
  }
  if (!std::isfinite(p.min_advection_speed_mps) || p.min_advection_speed_mps <= 0.0) {
    return "wind.min_advection_speed_mps: must be > 0" + got(p.min_advection_speed_mps);
  }
  if (p.gusts.size() > static_cast<size_t>(kMaxGusts)) {
    return "wind.gusts: at most " + std::to_string(kMaxGusts) + " gusts (got " + std::to_string(p.gusts.size()) + ")";
  }
  for (size_t i = 0; i < p.gusts.size(); ++i) {
    const Gust& g = p.gusts[i];
    const std::string where = "wind.gusts[" + std::to_string(i) + "]";
    if (!std::isfinite(g.start_s)) return where + ".start_s: must be finite";
    if (!std::isfinite(g.duration_s) || g.duration_s <= 0.0) return where + ".duration_s: must be > 0" + got(g.duration_s);
    if (!all_finite(g.amplitude_W_mps)) return where + ".amplitude_W_mps: must be finite";
  }
  return "";
}

DrydenScales dryden_scales(const WindParams& p) {
  // MIL-F-8785C low altitude, in feet, then back to SI
  const double h_ft = std::max(p.altitude_m, p.min_altitude_m) * kFtPerM;
  const double base = 0.177 + 0.000823 * h_ft;
  const double L_w_ft = h_ft;
  const double L_uv_ft = h_ft / std::pow(base, 1.2);
  const double sigma_w = 0.1 * p.wind_speed_at_6m_mps;
  const double sigma_uv = sigma_w / std::pow(base, 0.4);
  DrydenScales s;
  s.sigma_mps = Vec3(sigma_uv, sigma_uv, sigma_w);
  s.length_m = Vec3(L_uv_ft, L_uv_ft, L_w_ft) / kFtPerM;
  s.advection_speed_mps = std::max(p.mean_W_mps.norm(), p.min_advection_speed_mps);
  return s;
}

Wind::Wind(const WindParams& params, uint64_t seed, double t0_s) : params_(params), rng_(seed), t_s_(t0_s) {
  if (const std::string err = validate_wind_params(params_); !err.empty()) throw std::invalid_argument(err);
  if (!std::isfinite(t0_s)) throw std::invalid_argument("wind: t0_s must be finite");
  scales_ = dryden_scales(params_);

  // turbulence axes: u along the horizontal mean wind, v = z × u, w = z
  Vec3 u_axis(params_.mean_W_mps.x(), params_.mean_W_mps.y(), 0.0);
  u_axis = u_axis.norm() > 1e-9 ? Vec3(u_axis.normalized()) : Vec3(Vec3::UnitX());
  R_W_uvw_.col(0) = u_axis;
  R_W_uvw_.col(1) = Vec3::UnitZ().cross(u_axis);
  R_W_uvw_.col(2) = Vec3::UnitZ();

  // outputs of the two-state filters, scaled so that Var(y) = σ² (derivation in step())
  const Vec3 T = scales_.time_constant_s();
  c_v_ = scales_.sigma_mps.y() * std::pow(T.y(), -1.5) * Eigen::Vector2d(kSqrt3 * T.y(), 1.0 - kSqrt3);
  c_w_ = scales_.sigma_mps.z() * std::pow(T.z(), -1.5) * Eigen::Vector2d(kSqrt3 * T.z(), 1.0 - kSqrt3);

  // start in the stationary distribution (no transient): u ~ N(0, σ_u²),
  // x ~ N(0, P∞) with P∞ = [[1/(2a), 1/(4a²)], [1/(4a²), 1/(4a³)]], a = 1/T
  if (scales_.sigma_mps.maxCoeff() > 0.0) {
    u_ = scales_.sigma_mps.x() * rng_.normal();
    auto init2 = [this](double Tc, Eigen::Vector2d& x) {
      const double a = 1.0 / Tc;
      const double l11 = std::sqrt(1.0 / (2.0 * a));
      const double l21 = 1.0 / (4.0 * a * a) / l11;
      const double l22 = std::sqrt(1.0 / (8.0 * a * a * a));
      const double n1 = rng_.normal(), n2 = rng_.normal();
      x = Eigen::Vector2d(l11 * n1, l21 * n1 + l22 * n2);
    };
    init2(T.y(), x_v_);
    init2(T.z(), x_w_);
    v_ = c_v_.dot(x_v_);
    w_ = c_w_.dot(x_w_);
  }
  wind_W_ = params_.mean_W_mps + R_W_uvw_ * Vec3(u_, v_, w_) + gust_W_mps(t_s_);
}

// Exact discretisation for a step Δt.
//  u: OU process, u(k+1) = e^(−Δt/T) u(k) + σ √(1 − e^(−2Δt/T)) n.
//  v, w: (1 + √3 T s)/(1 + T s)² = √3 T/(s + a)·(1/T²) + (1 − √3)/(s + a)²·(1/T²), a = 1/T,
//  realised as ẋ1 = −a x1 + ξ, ẋ2 = x1 − a x2 (ξ unit white noise), y = c·x with
//  c ∝ (√3 T, 1 − √3). Then Φ = e^(−aΔt) [[1, 0], [Δt, 1]] and
//  Q_d = ∫₀^Δt e^(−2aτ) [[1, τ], [τ, τ²]] dτ = [[h/(2a), g/(4a²)], [g/(4a²), f/(8a³)]],
//  (h, g, f at 2aΔt, see above). With P∞ the stationary covariance, c·P∞·cᵀ = k²T³ for
//  c = k (√3 T, 1 − √3), so k = σ T^(−3/2) gives Var(y) = σ².
void Wind::update_coeffs(double dt) {
  c_.dt = dt;
  const Vec3 T = scales_.time_constant_s();
  c_.a_u = std::exp(-dt / T.x());
  c_.s_u = scales_.sigma_mps.x() * std::sqrt(h_fn(2.0 * dt / T.x()));
  for (int i = 0; i < 2; ++i) {
    const double a = 1.0 / (i == 0 ? T.y() : T.z());
    const double x = 2.0 * a * dt;
    const double q11 = h_fn(x) / (2.0 * a);
    const double q12 = g_fn(x) / (4.0 * a * a);
    const double q22 = f_fn(x) / (8.0 * a * a * a);
    c_.decay[i] = std::exp(-a * dt);
    c_.l11[i] = std::sqrt(q11);
    c_.l21[i] = q12 / c_.l11[i];
    c_.l22[i] = std::sqrt(std::max(0.0, q22 - c_.l21[i] * c_.l21[i]));
  }
}

const Vec3& Wind::step(double dt_s) {
  if (!std::isfinite(dt_s) || dt_s <= 0.0) return wind_W_;
  t_s_ += dt_s;
  if (scales_.sigma_mps.maxCoeff() > 0.0) {
    if (dt_s != c_.dt) update_coeffs(dt_s);
    // fixed draw order: u, v (2), w (2)
    u_ = c_.a_u * u_ + c_.s_u * rng_.normal();
    Eigen::Vector2d* xs[2] = {&x_v_, &x_w_};
    for (int i = 0; i < 2; ++i) {
      Eigen::Vector2d& x = *xs[i];
      const double n1 = rng_.normal(), n2 = rng_.normal();
      const Eigen::Vector2d x_next(c_.decay[i] * x[0] + c_.l11[i] * n1,
                                   c_.decay[i] * (dt_s * x[0] + x[1]) + c_.l21[i] * n1 + c_.l22[i] * n2);
      x = x_next;
    }
    v_ = c_v_.dot(x_v_);
    w_ = c_w_.dot(x_w_);
  }
  wind_W_ = params_.mean_W_mps + R_W_uvw_ * Vec3(u_, v_, w_) + gust_W_mps(t_s_);
  return wind_W_;
}

Vec3 Wind::gust_W_mps(double t_s) const {
  Vec3 sum = Vec3::Zero();
  for (const Gust& g : params_.gusts) {
    const double tau = t_s - g.start_s;
    if (tau < 0.0) continue;
    if (g.hold) {
      // MIL-F-8785C discrete gust: half-cosine ramp over d, then held at A
      sum += tau >= g.duration_s ? g.amplitude_W_mps
                                 : Vec3(0.5 * (1.0 - std::cos(kPi * tau / g.duration_s)) * g.amplitude_W_mps);
    } else if (tau <= g.duration_s) {
      sum += 0.5 * (1.0 - std::cos(2.0 * kPi * tau / g.duration_s)) * g.amplitude_W_mps;
    }
  }
  return sum;
}

// ---- drag ---------------------------------------------------------------------------------

std::string validate_drag_params(const DragParams& p) {
  const struct {
    const char* name;
    double value;
  } checks[] = {{"drag.air_density_kgpm3", p.air_density_kgpm3},
                {"drag.drag_coefficient", p.drag_coefficient},
                {"drag.area_horizontal_m2", p.area_horizontal_m2},
                {"drag.area_vertical_m2", p.area_vertical_m2}};
  for (const auto& c : checks) {
    if (!std::isfinite(c.value) || c.value < 0.0) return std::string(c.name) + ": must be >= 0" + got(c.value);
  }
  if (!all_finite(p.center_of_pressure_B_m)) return "drag.center_of_pressure_B_m: must be finite";
  if (!all_finite(p.rotational_damping_Nms) || p.rotational_damping_Nms.minCoeff() < 0.0) {
    return "drag.rotational_damping_Nms: must be finite and >= 0";
  }
  return "";
}

// (drag params, wind, vehicle velocity, attitude, rates) => (F_W, τ_B)
DragWrench aerodynamic_drag(const DragParams& p, const Vec3& v_wind_W_mps, const Vec3& v_W_mps, const Mat3& R_WB,
                            const Vec3& omega_B_radps) {
  DragWrench d;
  const Vec3 v_rel_W = v_wind_W_mps - v_W_mps;
  const Vec3 v_rel_B = R_WB.transpose() * v_rel_W;
  const Vec3 CdA = p.drag_coefficient * Vec3(p.area_horizontal_m2, p.area_horizontal_m2, p.area_vertical_m2);
  const Vec3 F_B = 0.5 * p.air_density_kgpm3 * v_rel_W.norm() * CdA.cwiseProduct(v_rel_B);
  d.F_W_N = R_WB * F_B;
  d.tau_B_Nm = p.center_of_pressure_B_m.cross(F_B) - p.rotational_damping_Nms.cwiseProduct(omega_B_radps);
  if (!all_finite(d.F_W_N) || !all_finite(d.tau_B_Nm)) d = DragWrench{};  // never NaN out
  return d;
}

}  // namespace phui

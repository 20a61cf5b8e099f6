#include "vehicles/trajectory_generator.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace phui {

namespace {

// peak speed and acceleration of a rest-to-rest minimum-jerk segment of length d over T:
// v_max = 1.875 d/T, a_max = (10/√3) d/T² ≈ 5.7735 d/T²
constexpr double kMinJerkPeakSpeed = 1.875;
constexpr double kMinJerkPeakAccel = 5.773502691896258;

// quintic coefficients from (x0, v0, a0) to (x1, v1, a1) over T
std::array<double, 6> quintic_coeffs(double x0, double v0, double a0, double x1, double v1,
                                     double a1, double T) {
  const double T2 = T * T, T3 = T2 * T, T4 = T3 * T, T5 = T4 * T;
  const double d = x1 - x0;
  return {x0,
          v0,
          0.5 * a0,
          (20.0 * d - (8.0 * v1 + 12.0 * v0) * T - (3.0 * a0 - a1) * T2) / (2.0 * T3),
          (-30.0 * d + (14.0 * v1 + 16.0 * v0) * T + (3.0 * a0 - 2.0 * a1) * T2) / (2.0 * T4),
          (12.0 * d - 6.0 * (v1 + v0) * T - (a1 - a0) * T2) / (2.0 * T5)};
}

// value, first and second derivative of Σ c_k τ^k
void eval_poly(const double* c, int stride, double tau, double& x, double& v, double& a) {
  x = v = a = 0.0;
  for (int k = 5; k >= 0; --k) x = x * tau + c[k * stride];
  for (int k = 5; k >= 1; --k) v = v * tau + k * c[k * stride];
  for (int k = 5; k >= 2; --k) a = a * tau + k * (k - 1) * c[k * stride];
}

double wrap_pi(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a < 0.0) a += 2.0 * kPi;
  return a - kPi;
}

std::string fmt(double x) {
  std::ostringstream os;
  os << x;
  return os.str();
}

}  // namespace

std::string validate_trajectory_spec(const TrajectorySpec& s) {
  if (!std::isfinite(s.yaw_rad)) return "yaw_rad must be finite (got " + fmt(s.yaw_rad) + ")";
  switch (s.kind) {
    case TrajectoryKind::Hover:
      if (!all_finite(s.position_W_m)) return "hover: position_W_m must be 3 finite numbers";
      if (!(s.speed_mps > 0.0) || !std::isfinite(s.speed_mps))
        return "hover: speed_mps must be > 0 (got " + fmt(s.speed_mps) + ")";
      return "";
    case TrajectoryKind::Takeoff:
      if (!all_finite(s.position_W_m)) return "takeoff: position_W_m must be 3 finite numbers";
      if (!(s.duration_s > 0.0) || !std::isfinite(s.duration_s))
        return "takeoff: duration_s must be > 0 (got " + fmt(s.duration_s) + ")";
      return "";
    case TrajectoryKind::Land:
      if (!(s.duration_s > 0.0) || !std::isfinite(s.duration_s))
        return "land: duration_s must be > 0 (got " + fmt(s.duration_s) + ")";
      if (!(s.speed_mps > 0.0) || !std::isfinite(s.speed_mps))
        return "land: speed_mps must be > 0 (got " + fmt(s.speed_mps) + ")";
      return "";
    case TrajectoryKind::Circle:
      if (!all_finite(s.position_W_m)) return "circle: position_W_m (centre) must be 3 finite numbers";
      if (!(s.diameter_m > 0.0) || !std::isfinite(s.diameter_m))
        return "circle: diameter_m must be > 0 (got " + fmt(s.diameter_m) + ")";
      if (!(s.speed_mps > 0.0) || !std::isfinite(s.speed_mps))
        return "circle: speed_mps must be > 0 (got " + fmt(s.speed_mps) + ")";
      return "";
    case TrajectoryKind::Waypoints:
      if (s.waypoints_W_m.empty()) return "waypoints: waypoints_W_m must not be empty";
      if (s.waypoints_W_m.size() > static_cast<size_t>(kMaxWaypoints))
        return "waypoints: at most " + std::to_string(kMaxWaypoints) + " waypoints (got " +
               std::to_string(s.waypoints_W_m.size()) + ")";
      for (size_t i = 0; i < s.waypoints_W_m.size(); ++i)
        if (!all_finite(s.waypoints_W_m[i]))
          return "waypoints: waypoints_W_m[" + std::to_string(i) + "] must be 3 finite numbers";
      if (!(s.speed_mps > 0.0) || !std::isfinite(s.speed_mps))
        return "waypoints: speed_mps must be > 0 (got " + fmt(s.speed_mps) + ")";
      return "";
  }
  return "unknown trajectory kind";
}

TrajectoryGenerator::TrajectoryGenerator(TrajectoryGeneratorParams params) : params_(params) {}

void TrajectoryGenerator::reset(const Vec3& p_W_m, double yaw_rad) {
  kind_ = TrajectoryKind::Hover;
  segments_.clear();
  has_circle_ = false;
  ends_done_ = true;
  hold_p_W_m_ = all_finite(p_W_m) ? p_W_m : Vec3::Zero();
  t_start_ = 0.0;
  yaw_ = Yaw{};
  yaw_hold_ = std::isfinite(yaw_rad) ? yaw_rad : 0.0;
}

TrajectoryGenerator::Quintic TrajectoryGenerator::make_quintic(double t0, double T,
                                                               const DesiredState& from,
                                                               const Vec3& p1) {
  Quintic q;
  q.t0 = t0;
  q.T = T;
  for (int k = 0; k < 3; ++k) {
    const auto c = quintic_coeffs(from.p_W_m[k], from.v_W_mps[k], from.a_W_mps2[k], p1[k], 0.0, 0.0, T);
    for (int j = 0; j < 6; ++j) q.c(k, j) = c[j];
  }
  return q;
}

double TrajectoryGenerator::transfer_duration(const DesiredState& from, const Vec3& p1,
                                              double speed) const {
  // start from the rest-to-rest estimate, then lengthen until the quintic from the
  // (possibly moving) start keeps |ṗ| <= max(speed, |v0|) and |p̈| <= max(a_nom, |a0|)
  const double d = (p1 - from.p_W_m).norm();
  const double a = std::max(params_.nominal_accel_mps2, 1e-3);
  double T = params_.min_segment_s;
  T = std::max(T, kMinJerkPeakSpeed * d / speed);
  T = std::max(T, std::sqrt(kMinJerkPeakAccel * d / a));
  T = std::max(T, from.v_W_mps.norm() / a);
  const double v_cap = std::max(speed, from.v_W_mps.norm()) * (1.0 + 1e-9);
  const double a_cap = std::max(a, from.a_W_mps2.norm()) * (1.0 + 1e-9);
  for (int iter = 0; iter < 60; ++iter) {
    const Quintic q = make_quintic(0.0, T, from, p1);
    double v_peak = 0.0, a_peak = 0.0;
    constexpr int kSamples = 64;
    for (int i = 0; i <= kSamples; ++i) {
      const double tau = T * i / kSamples;
      Vec3 x, v, acc;
      for (int k = 0; k < 3; ++k) eval_poly(q.c.data() + k, 3, tau, x[k], v[k], acc[k]);
      v_peak = std::max(v_peak, v.norm());
      a_peak = std::max(a_peak, acc.norm());
    }
    if (v_peak <= v_cap && a_peak <= a_cap) break;
    T *= 1.1;
  }
  return T;
}

std::string TrajectoryGenerator::set(const TrajectorySpec& spec, double t_now_s) {
  return set_from(spec, t_now_s, evaluate(t_now_s));
}

std::string TrajectoryGenerator::set_from(const TrajectorySpec& spec, double t_now_s,
                                          const DesiredState& start_in) {
  if (std::string err = validate_trajectory_spec(spec); !err.empty()) return err;
  if (!std::isfinite(t_now_s)) return "t_now_s must be finite";
  DesiredState start = start_in;
  if (!all_finite(start.p_W_m)) return "start position must be finite";
  if (!all_finite(start.v_W_mps)) start.v_W_mps.setZero();
  if (!all_finite(start.a_W_mps2)) start.a_W_mps2.setZero();
  if (!std::isfinite(start.yaw_rad)) start.yaw_rad = 0.0;
  if (!std::isfinite(start.yaw_rate_radps)) start.yaw_rate_radps = 0.0;

  segments_.clear();
  has_circle_ = false;
  ends_done_ = true;
  kind_ = spec.kind;
  t_start_ = t_now_s;
  const bool at_rest = start.v_W_mps.norm() < 1e-9 && start.a_W_mps2.norm() < 1e-9;
  auto add_transfer = [&](const Vec3& target, double T) {
    if (at_rest && (target - start.p_W_m).norm() < 1e-9) return;  // already there
    segments_.push_back(make_quintic(t_now_s, T, start, target));
  };

  switch (spec.kind) {
    case TrajectoryKind::Hover: {
      const Vec3 target = spec.position_W_m;
      add_transfer(target, transfer_duration(start, target, spec.speed_mps));
      hold_p_W_m_ = target;
      break;
    }
    case TrajectoryKind::Takeoff:
    case TrajectoryKind::Land: {
      // straight up/down; a horizontal velocity at the start is shed on the way
      // (the horizontal target is where a quintic stop from that velocity ends)
      const bool up = spec.kind == TrajectoryKind::Takeoff;
      Vec3 target = start.p_W_m;
      target.z() = up ? spec.position_W_m.z() : 0.0;
      double T = spec.duration_s;
      if (!up) T = std::max(T, transfer_duration(start, target, spec.speed_mps));
      target.x() += 0.5 * start.v_W_mps.x() * T;
      target.y() += 0.5 * start.v_W_mps.y() * T;
      add_transfer(target, T);
      hold_p_W_m_ = target;
      break;
    }
    case TrajectoryKind::Circle: {
      const Vec3 c = spec.position_W_m;
      const double R = 0.5 * spec.diameter_m;
      const Vec3 rel = start.p_W_m - c;
      const double phase0 = std::hypot(rel.x(), rel.y()) > 1e-6 ? std::atan2(rel.y(), rel.x()) : 0.0;
      const Vec3 entry = c + R * Vec3(std::cos(phase0), std::sin(phase0), 0.0);
      add_transfer(entry, transfer_duration(start, entry, spec.speed_mps));
      has_circle_ = true;
      ends_done_ = false;
      circle_.t0 = segments_.empty() ? t_now_s : segments_.back().t0 + segments_.back().T;
      circle_.centre = c;
      circle_.radius = R;
      circle_.phase0 = phase0;
      circle_.direction = spec.clockwise ? -1.0 : 1.0;
      circle_.omega = spec.speed_mps / R;
      circle_.T_ramp = std::max(params_.min_segment_s,
                                1.5 * spec.speed_mps / std::max(params_.nominal_accel_mps2, 1e-3));
      hold_p_W_m_ = entry;
      break;
    }
    case TrajectoryKind::Waypoints: {
      DesiredState from = start;
      double t0 = t_now_s;
      bool first = true;
      for (const Vec3& wp : spec.waypoints_W_m) {
        const bool moving = first && !at_rest;
        if ((wp - from.p_W_m).norm() < 1e-9 && !moving) continue;
        const double T = transfer_duration(from, wp, spec.speed_mps);
        segments_.push_back(make_quintic(t0, T, from, wp));
        t0 += T;
        from = DesiredState{};
        from.p_W_m = wp;
        first = false;
      }
      hold_p_W_m_ = spec.waypoints_W_m.back();
      break;
    }
  }

  // yaw: shortest way to the requested heading
  const double target_yaw = start.yaw_rad + wrap_pi(spec.yaw_rad - start.yaw_rad);
  const double dyaw = std::abs(target_yaw - start.yaw_rad);
  yaw_.t0 = t_now_s;
  yaw_.T = std::max({params_.min_segment_s,
                     kMinJerkPeakSpeed * dyaw / std::max(params_.max_yaw_rate_radps, 1e-3),
                     2.0 * std::abs(start.yaw_rate_radps) / std::max(params_.max_yaw_rate_radps, 1e-3)});
  yaw_.c = quintic_coeffs(start.yaw_rad, start.yaw_rate_radps, 0.0, target_yaw, 0.0, 0.0, yaw_.T);
  yaw_hold_ = target_yaw;
  return "";
}

DesiredState TrajectoryGenerator::evaluate(double t_s) const {
  DesiredState d;
  bool on_segment = false;
  if (!segments_.empty()) {
    // last segment that has started (segments are consecutive)
    auto it = std::upper_bound(segments_.begin(), segments_.end(), t_s,
                               [](double t, const Quintic& q) { return t < q.t0; });
    const Quintic& q = it == segments_.begin() ? segments_.front() : *std::prev(it);
    const double tau = std::clamp(t_s - q.t0, 0.0, q.T);
    if (t_s - q.t0 < q.T || &q != &segments_.back()) {
      for (int k = 0; k < 3; ++k) eval_poly(q.c.data() + k, 3, tau, d.p_W_m[k], d.v_W_mps[k], d.a_W_mps2[k]);
      on_segment = true;
    }
  }
  const double t_after = segments_.empty() ? t_start_ : segments_.back().t0 + segments_.back().T;
  if (!on_segment) {
    if (has_circle_) {
      const Circle& c = circle_;
      const double tau = std::max(0.0, t_s - c.t0);
      const double u = tau / c.T_ramp;
      double phi, dphi, ddphi;
      if (u < 1.0) {  // smoothstep ramp of the angular speed
        phi = c.omega * c.T_ramp * (u * u * u - 0.5 * u * u * u * u);
        dphi = c.omega * (3.0 * u * u - 2.0 * u * u * u);
        ddphi = c.omega * (6.0 * u - 6.0 * u * u) / c.T_ramp;
      } else {
        phi = c.omega * (0.5 * c.T_ramp + (tau - c.T_ramp));
        dphi = c.omega;
        ddphi = 0.0;
      }
      const double th = c.phase0 + c.direction * phi;
      const Vec3 radial(std::cos(th), std::sin(th), 0.0);
      const Vec3 tangent(-std::sin(th), std::cos(th), 0.0);
      d.p_W_m = c.centre + c.radius * radial;
      d.v_W_mps = c.radius * c.direction * dphi * tangent;
      d.a_W_mps2 = c.radius * c.direction * ddphi * tangent - c.radius * dphi * dphi * radial;
    } else {
      d.p_W_m = hold_p_W_m_;
      d.done = ends_done_ && t_s >= t_after;
    }
  }
  // yaw
  if (yaw_.T > 0.0 && t_s - yaw_.t0 < yaw_.T) {
    double a;
    eval_poly(yaw_.c.data(), 1, std::max(0.0, t_s - yaw_.t0), d.yaw_rad, d.yaw_rate_radps, a);
  } else {
    d.yaw_rad = yaw_hold_;
  }
  return d;
}

}  // namespace phui

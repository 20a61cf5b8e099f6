#include "vehicles/admittance.hpp"

#include <algorithm>
#include <cmath>

namespace phui {

namespace {

// exp(M) of a small 3×3 matrix: scaling and squaring with a Taylor series (the norm is
// brought below 0.5, where 14 terms are exact to double precision). Allocation-free.
Mat3 expm3(Mat3 M) {
  const double norm = M.cwiseAbs().rowwise().sum().maxCoeff();
  int squarings = 0;
  if (norm > 0.5) squarings = std::min(60, static_cast<int>(std::ceil(std::log2(norm / 0.5))));
  M /= std::ldexp(1.0, squarings);
  Mat3 E = Mat3::Identity();
  Mat3 term = Mat3::Identity();
  for (int k = 1; k <= 14; ++k) {
    term = term * M / static_cast<double>(k);
    E += term;
  }
  for (int i = 0; i < squarings; ++i) E = E * E;
  return E;
}

bool finite_desired(const AdmittanceInput& in) {
  return all_finite(in.p_d_W_m) && all_finite(in.v_d_W_mps) && all_finite(in.a_d_W_mps2);
}

}  // namespace

void Admittance::reset(const Vec3& p_a_W_m, const Vec3& v_a_W_mps, const AdmittanceInput& desired) {
  filter_.reset(Vec3::Zero());
  out_ = AdmittanceOutput{};
  out_.p_a_W_m = all_finite(p_a_W_m) ? p_a_W_m : desired.p_d_W_m;
  out_.v_a_W_mps = all_finite(v_a_W_mps) ? v_a_W_mps : Vec3::Zero();
  e_W_m_ = out_.p_a_W_m - desired.p_d_W_m;
  de_W_mps_ = out_.v_a_W_mps - desired.v_d_W_mps;
  out_.a_a_W_mps2 = desired.a_d_W_mps2;
  if (!all_finite(e_W_m_) || !all_finite(de_W_mps_)) {
    e_W_m_.setZero();
    de_W_mps_.setZero();
  }
}

const AdmittanceOutput& Admittance::follow(const Vec3& p_W_m, const AdmittanceInput& desired) {
  if (!all_finite(p_W_m) || !finite_desired(desired)) return hold(desired);
  filter_.reset(Vec3::Zero());
  out_ = AdmittanceOutput{};
  out_.p_a_W_m = p_W_m;
  e_W_m_ = p_W_m - desired.p_d_W_m;
  de_W_mps_ = -desired.v_d_W_mps;
  return out_;
}

const AdmittanceOutput& Admittance::hold(const AdmittanceInput& desired) {
  filter_.reset(Vec3::Zero());
  out_.F_a_W_N.setZero();
  out_.v_a_W_mps.setZero();
  out_.a_a_W_mps2.setZero();
  out_.limited = false;
  out_.bad_input = false;
  if (finite_desired(desired)) {
    e_W_m_ = out_.p_a_W_m - desired.p_d_W_m;
    de_W_mps_ = -desired.v_d_W_mps;
  }
  return out_;
}

void Admittance::rebase(const AdmittanceInput& desired) {
  if (!finite_desired(desired)) return;
  e_W_m_ = out_.p_a_W_m - desired.p_d_W_m;
  de_W_mps_ = out_.v_a_W_mps - desired.v_d_W_mps;
}

const AdmittanceOutput& Admittance::step(const AdmittanceParams& params, const AdmittanceInput& in,
                                         double dt_s) {
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) return out_;
  if (!finite_desired(in)) {
    hold(in);  // keep the reference where it is
    out_.bad_input = true;
    out_.limited = true;
    return out_;
  }
  AdmittanceOutput o;

  // 1. input sanitation
  Vec3 F_W = in.F_int_W_N;
  if (!all_finite(F_W)) {
    F_W.setZero();
    o.bad_input = true;
    o.limited = true;
  }
  const double F_norm = F_W.norm();
  if (F_norm > kMaxInputForce_N) {
    F_W *= kMaxInputForce_N / F_norm;
    o.limited = true;
  }

  // eq. 38: F_a = lowpass(Σ R_B^W F̂_int_i^B)
  o.F_a_W_N = filter_.step(params.t_f_s, F_W, dt_s);

  // eq. 39-40 in deviation form μ ë + δ ė + σ e = F_a, integrated exactly per axis:
  // d/dt (e, ė, F_a) = [[0, 1, 0], [−σ/μ, −δ/μ, 1/μ], [0, 0, 0]] (e, ė, F_a)
  Vec3 mu, delta, sigma;
  for (int k = 0; k < 3; ++k) {
    mu[k] = std::isfinite(params.mu_kg[k]) ? std::max(params.mu_kg[k], 1e-6) : 1.0;
    delta[k] = std::isfinite(params.delta_Nspm[k]) ? std::max(params.delta_Nspm[k], 0.0) : 0.0;
    sigma[k] = std::isfinite(params.sigma_Npm[k]) ? std::max(params.sigma_Npm[k], 0.0) : 0.0;
    // an axis with the same (μ, δ, σ) as an earlier one uses that one's transition (the
    // same function of the same numbers): isotropic gains touch one Transition, not three
    int j = 0;
    while (j < k && !(mu[j] == mu[k] && delta[j] == delta[k] && sigma[j] == sigma[k])) ++j;
    Transition& tr = transition_[j];
    if (tr.dt != dt_s || tr.mu != mu[k] || tr.delta != delta[k] || tr.sigma != sigma[k]) {
      Mat3 M;
      M << 0.0, 1.0, 0.0,
           -sigma[k] / mu[k], -delta[k] / mu[k], 1.0 / mu[k],
           0.0, 0.0, 0.0;
      tr.E = expm3(M * dt_s);
      tr.dt = dt_s;
      tr.mu = mu[k];
      tr.delta = delta[k];
      tr.sigma = sigma[k];
    }
    const Mat3& E = tr.E;
    const double e = e_W_m_[k], de = de_W_mps_[k], F = o.F_a_W_N[k];
    e_W_m_[k] = E(0, 0) * e + E(0, 1) * de + E(0, 2) * F;
    de_W_mps_[k] = E(1, 0) * e + E(1, 1) * de + E(1, 2) * F;
  }
  Vec3 p_a = in.p_d_W_m + e_W_m_;
  Vec3 v_a = in.v_d_W_mps + de_W_mps_;
  Vec3 a_a = in.a_d_W_mps2 +
             (o.F_a_W_N - delta.cwiseProduct(de_W_mps_) - sigma.cwiseProduct(e_W_m_)).cwiseQuotient(mu);

  const Vec3 p_prev = out_.p_a_W_m;
  const Vec3 v_prev = out_.v_a_W_mps;
  const double a_lim = std::max(std::max(params.max_accel_mps2, 0.0), in.a_d_W_mps2.norm());
  const double v_lim = std::max(std::max(params.max_speed_mps, 0.0), in.v_d_W_mps.norm());
  const double offset_lim = std::max(params.max_offset_m, 0.0);
  Vec3 box_lo = params.geofence.min_W_m.cwiseMin(params.geofence.max_W_m);
  Vec3 box_hi = params.geofence.min_W_m.cwiseMax(params.geofence.max_W_m);
  bool v_limited = false;

  // 2. braking: never approach the offset limit or a wall faster than one can stop.
  // With the trapezoidal position update, the largest outward speed v that still stops
  // within the remaining distance x at deceleration a_b solves
  //   v = sqrt(2 a_b (x_prev − (v_prev + v) dt/2))
  // (x_prev, v_prev: distance and outward speed at the previous step); along that curve
  // the outward speed falls by exactly a_b·dt per step. a_b = a_lim/2 so that a corner
  // (several walls and the offset sphere braking at once) still decelerates within a_lim.
  const double a_brake = 0.5 * a_lim;
  auto brake_speed = [&](double x_prev, double v_prev_out) {
    const double arg = std::max(0.0, x_prev - 0.5 * v_prev_out * dt_s);
    return 0.5 * (-a_brake * dt_s + std::sqrt(a_brake * a_brake * dt_s * dt_s + 8.0 * a_brake * arg));
  };
  {
    const Vec3 dev_prev = p_prev - in.p_d_W_m;
    const Vec3 dev = dev_prev.norm() > 1e-12 ? dev_prev : Vec3(p_a - in.p_d_W_m);
    if (dev.norm() > 1e-12) {
      const Vec3 n = dev.normalized();
      const double radial = (v_a - in.v_d_W_mps).dot(n);
      const double v_max = brake_speed(offset_lim - dev_prev.dot(n), (v_prev - in.v_d_W_mps).dot(n));
      if (radial > v_max) {
        v_a -= (radial - v_max) * n;
        v_limited = true;
      }
    }
    for (int k = 0; k < 3; ++k) {
      const double v_lo = -brake_speed(p_prev[k] - box_lo[k], -v_prev[k]);
      const double v_hi = brake_speed(box_hi[k] - p_prev[k], v_prev[k]);
      if (v_a[k] < v_lo) {
        v_a[k] = v_lo;
        v_limited = true;
      } else if (v_a[k] > v_hi) {
        v_a[k] = v_hi;
        v_limited = true;
      }
    }
  }
  // 3. acceleration: |Δṗ_a| <= a_lim·dt
  const Vec3 dv = v_a - v_prev;
  const double dv_max = a_lim * dt_s;
  if (dv.norm() > dv_max * (1.0 + 1e-9)) {
    v_a = v_prev + dv * (dv_max / dv.norm());
    v_limited = true;
  }
  // 4. absolute speed (projection on the ball: never increases |Δṗ_a|)
  if (v_a.norm() > v_lim) {
    v_a *= v_lim / v_a.norm();
    v_limited = true;
  }
  if (v_limited) {
    p_a = p_prev + 0.5 * (v_prev + v_a) * dt_s;
    a_a = (v_a - v_prev) / dt_s;  // a limited reference reports the acceleration it has
  }

  // 5. offset and geofence: clamp the position, remove outward motion
  bool p_limited = false;
  {
    const Vec3 dev = p_a - in.p_d_W_m;
    const double r = dev.norm();
    if (r > offset_lim) {
      const Vec3 n = dev / r;
      p_a = in.p_d_W_m + n * offset_lim;
      const double v_out = (v_a - in.v_d_W_mps).dot(n);
      if (v_out > 0.0) v_a -= v_out * n;
      const double a_out = (a_a - in.a_d_W_mps2).dot(n);
      if (a_out > 0.0) a_a -= a_out * n;
      p_limited = true;
    }
    for (int k = 0; k < 3; ++k) {
      if (p_a[k] < box_lo[k]) {
        p_a[k] = box_lo[k];
        v_a[k] = std::max(v_a[k], 0.0);
        a_a[k] = std::max(a_a[k], 0.0);
        p_limited = true;
      } else if (p_a[k] > box_hi[k]) {
        p_a[k] = box_hi[k];
        v_a[k] = std::min(v_a[k], 0.0);
        a_a[k] = std::min(a_a[k], 0.0);
        p_limited = true;
      }
    }
  }
  // 6. reported acceleration
  bool a_limited = false;
  if (a_a.norm() > a_lim) {
    a_a *= a_lim / a_a.norm();
    a_limited = true;
  }

  o.limited = o.limited || v_limited || p_limited || a_limited;
  o.p_a_W_m = p_a;
  o.v_a_W_mps = v_a;
  o.a_a_W_mps2 = a_a;
  // the state follows the (limited) reference
  e_W_m_ = p_a - in.p_d_W_m;
  de_W_mps_ = v_a - in.v_d_W_mps;
  out_ = o;
  return out_;
}

}  // namespace phui

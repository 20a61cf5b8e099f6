#include "engine/imu.hpp"

#include <cmath>
#include <stdexcept>

#include "vehicles/prefetch.hpp"

namespace phui {

namespace {

constexpr double kTimeEps_s = 1e-9;  // see motion_capture.cpp

bool finite_nonnegative(double x) { return std::isfinite(x) && x >= 0.0; }
std::string got(double x) { return " (got " + std::to_string(x) + ")"; }

Vec3 normal3(Rng& rng) {
  Vec3 n;
  for (int k = 0; k < 3; ++k) n[k] = rng.normal();
  return n;
}

}  // namespace

std::string validate_imu_params(const ImuParams& p) {
  if (!std::isfinite(p.rate_Hz) || p.rate_Hz <= 0.0) return "imu.rate_Hz: must be > 0" + got(p.rate_Hz);
  if (!std::isfinite(p.start_time_s)) return "imu.start_time_s: must be finite";
  if (!std::isfinite(p.gravity_mps2) || p.gravity_mps2 <= 0.0) {
    return "imu.gravity_mps2: must be > 0" + got(p.gravity_mps2);
  }
  const struct {
    const char* name;
    double value;
  } sigmas[] = {
      {"imu.gyro_noise_density_radps_per_sqrtHz", p.gyro_noise_density_radps_per_sqrtHz},
      {"imu.gyro_bias_random_walk_radps2_per_sqrtHz", p.gyro_bias_random_walk_radps2_per_sqrtHz},
      {"imu.gyro_initial_bias_sigma_radps", p.gyro_initial_bias_sigma_radps},
      {"imu.accel_noise_density_mps2_per_sqrtHz", p.accel_noise_density_mps2_per_sqrtHz},
      {"imu.accel_bias_random_walk_mps3_per_sqrtHz", p.accel_bias_random_walk_mps3_per_sqrtHz},
      {"imu.accel_initial_bias_sigma_mps2", p.accel_initial_bias_sigma_mps2},
  };
  for (const auto& s : sigmas) {
    if (!finite_nonnegative(s.value)) return std::string(s.name) + ": must be >= 0" + got(s.value);
  }
  if (p.bias_update_every_samples < 1) {
    return "imu.bias_update_every_samples: must be >= 1 (got " + std::to_string(p.bias_update_every_samples) + ")";
  }
  return "";
}

Imu::Imu(const ImuParams& params, uint64_t seed) : rng_(seed), params_(params) {
  if (const std::string err = validate_imu_params(params_); !err.empty()) {
    throw std::invalid_argument(err);
  }
  start_time_s_ = params_.start_time_s;
  gravity_mps2_ = params_.gravity_mps2;
  noise_enabled_ = params_.noise_enabled;
  average_ = params_.average_physics_steps;
  period_s_ = 1.0 / params_.rate_Hz;
  bias_every_ = params_.bias_update_every_samples;
  samples_to_bias_step_ = bias_every_;
  // continuous densities → discrete σ (white, per sample: σ/√Δt; random walk, per update
  // every K samples: σ·√(KΔt))
  const double bias_period_s = static_cast<double>(bias_every_) * period_s_;
  sigma_g_d_ = params_.gyro_noise_density_radps_per_sqrtHz / std::sqrt(period_s_);
  sigma_a_d_ = params_.accel_noise_density_mps2_per_sqrtHz / std::sqrt(period_s_);
  sigma_bg_d_ = params_.gyro_bias_random_walk_radps2_per_sqrtHz * std::sqrt(bias_period_s);
  sigma_ba_d_ = params_.accel_bias_random_walk_mps3_per_sqrtHz * std::sqrt(bias_period_s);
  if (params_.noise_enabled) {
    b_g_ = params_.gyro_initial_bias_sigma_radps * normal3(rng_);
    b_a_ = params_.accel_initial_bias_sigma_mps2 * normal3(rng_);
  }
}

bool Imu::step(double t_s, const Vec3& omega_B_radps, const Vec3& a_W_mps2, const Mat3& R_WB,
               ImuSample& out) {
  if (!std::isfinite(t_s) || t_s < last_t_s_ || !all_finite(omega_B_radps) || !all_finite(a_W_mps2) ||
      !all_finite(R_WB)) {
    ++n_rejected_;
    return false;
  }
  last_t_s_ = t_s;
  const double t_slot = start_time_s_ + static_cast<double>(next_slot_) * period_s_;
  const bool due = t_s + kTimeEps_s >= t_slot;
  if (!average_ && !due) return false;  // without averaging a window is its sample's step
  // truth: body rates and specific force f_B = R_WBᵀ (a_W + g e3), summed over the window
  // (its first step is assigned, not added to zeros, and a one-step mean is multiplied by
  // 1.0: that step bit for bit, signed zeros included)
  const Vec3 f_B = R_WB.transpose() * (a_W_mps2 + gravity_mps2_ * Vec3::UnitZ());
  if (n_sum_++ == 0) {
    sum_t_s_ = t_s;
    sum_omega_B_radps_ = omega_B_radps;
    sum_f_B_mps2_ = f_B;
  } else {
    sum_t_s_ += t_s;
    sum_omega_B_radps_ += omega_B_radps;
    sum_f_B_mps2_ += f_B;
  }
  if (!due) return false;
  const double inv_n = 1.0 / static_cast<double>(n_sum_);
  ImuSample s;
  s.t_s = sum_t_s_ * inv_n;
  s.gyro_B_radps = sum_omega_B_radps_ * inv_n;
  s.accel_B_mps2 = sum_f_B_mps2_ * inv_n;
  n_sum_ = 0;
  // the slot after t: ⌊(t + ε − start) / period⌋ + 1, where the quotient is ≥ 0 (t + ε ≥ t_slot
  // ≥ start), so truncation is the floor, without a call of libm's floor per sample (the
  // x86-64 baseline has no rounding instruction)
  const double slots = (t_s + kTimeEps_s - start_time_s_) / period_s_;
  next_slot_ = (slots >= 0.0 ? static_cast<int64_t>(slots) : static_cast<int64_t>(std::floor(slots))) + 1;

  if (noise_enabled_) {
    // fixed draw order: gyro white, accel white; after every K-th sample gyro bias step,
    // accel bias step (K = 1: the same 12 draws per sample, in the same order, as before K)
    double n[6];
    rng_.fill_normal(n, 6);
    s.gyro_B_radps += b_g_ + sigma_g_d_ * Vec3(n[0], n[1], n[2]);
    s.accel_B_mps2 += b_a_ + sigma_a_d_ * Vec3(n[3], n[4], n[5]);
    if (--samples_to_bias_step_ == 0) {
      samples_to_bias_step_ = bias_every_;
      rng_.fill_normal(n, 6);
      b_g_ += sigma_bg_d_ * Vec3(n[0], n[1], n[2]);
      b_a_ += sigma_ba_d_ * Vec3(n[3], n[4], n[5]);
    }
  }
  out = s;
  ++n_samples_;
  return true;
}

void Imu::prefetch_state() const { prefetch_range(this, &params_); }

}  // namespace phui

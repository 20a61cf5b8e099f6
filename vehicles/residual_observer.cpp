#include "vehicles/residual_observer.hpp"

#include <cmath>

namespace phui {

namespace {

bool finite_input(const ObserverInput& in) {
  return all_finite(in.v_W_mps) && all_finite(in.R_WB) && all_finite(in.omega_B_radps) &&
         std::isfinite(in.thrust_N) && all_finite(in.torque_B_Nm);
}

}  // namespace

void ResidualObserver::anchor(const VehicleParams& p, const ObserverInput& in) {
  const Vec3 I_B = p.inertia_diag_kgm2;
  Q_t_W_prev_ = p.mass_kg * in.v_W_mps;
  Q_r_B_prev_ = I_B.cwiseProduct(in.omega_B_radps);
  z_B_W_prev_ = in.R_WB.col(2);
  gyro_B_prev_ = in.omega_B_radps.cross(Q_r_B_prev_);
  R_WH_ = R_WH_of(in.R_WB);
  initialised_ = true;
}

void ResidualObserver::reset(const VehicleParams& p, const ObserverInput& in) {
  r_t_W_.setZero();
  r_r_B_.setZero();
  if (finite_input(in)) {
    anchor(p, in);
  } else {
    initialised_ = false;  // the next reset()/reanchor() with finite data starts it
  }
}

void ResidualObserver::reanchor(const VehicleParams& p, const ObserverInput& in) {
  if (finite_input(in)) anchor(p, in);
}

bool ResidualObserver::step(const VehicleParams& p, const ObserverInput& in, double dt_s) {
  if (!initialised_ || !(dt_s > 0.0) || !std::isfinite(dt_s) || !finite_input(in)) return false;
  const double m = p.mass_kg;
  const Vec3 I_B = p.inertia_diag_kgm2;
  const Vec3 e3 = Vec3::UnitZ();

  // generalised momenta Q = M ζ (eq. 16), translational part in W
  const Vec3 Q_t_W = m * in.v_W_mps;
  const Vec3 Q_r_B = I_B.cwiseProduct(in.omega_B_radps);
  const Vec3 z_B_W = in.R_WB.col(2);
  const Vec3 gyro_B = in.omega_B_radps.cross(Q_r_B);  // ω × I ω  (= −Cᵀζ, eq. 17)

  // ∫u over the step, trapezoidal in the state-dependent parts (eq. 19 without Λ_ext)
  const Vec3 U_t_W = dt_s * (in.thrust_N * 0.5 * (z_B_W_prev_ + z_B_W) - m * p.gravity_mps2 * e3);
  const Vec3 U_r_B = dt_s * (in.torque_B_Nm - 0.5 * (gyro_B_prev_ + gyro_B));

  // mean external wrench over the step from the momentum balance
  const Vec3 F_mean_W = (Q_t_W - Q_t_W_prev_ - U_t_W) / dt_s;
  const Vec3 tau_mean_B = (Q_r_B - Q_r_B_prev_ - U_r_B) / dt_s;

  // exact step of ṙ = K_I (Λ_ext − r)   (eq. 21), Λ_ext held at its mean
  if (beta_dt_ != dt_s || beta_K_ != p.observer.K_I) {
    for (int k = 0; k < 6; ++k) beta_[k] = std::exp(-p.observer.K_I[k] * dt_s);
    beta_dt_ = dt_s;
    beta_K_ = p.observer.K_I;
  }
  for (int k = 0; k < 3; ++k) {
    r_t_W_[k] = beta_[k] * r_t_W_[k] + (1.0 - beta_[k]) * F_mean_W[k];
    r_r_B_[k] = beta_[k + 3] * r_r_B_[k] + (1.0 - beta_[k + 3]) * tau_mean_B[k];
  }

  Q_t_W_prev_ = Q_t_W;
  Q_r_B_prev_ = Q_r_B;
  z_B_W_prev_ = z_B_W;
  gyro_B_prev_ = gyro_B;
  R_WH_ = R_WH_of(in.R_WB);
  return true;
}

Vec6 ResidualObserver::estimate() const {
  Vec6 r;
  r.head<3>() = R_WH_.transpose() * r_t_W_;  // F̂_ext^H = R_z(ψ)ᵀ r_t
  r.tail<3>() = r_r_B_;
  return r;
}

}  // namespace phui

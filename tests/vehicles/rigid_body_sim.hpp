#pragma once
// RigidBodySim: an ideal quadrotor rigid body for tests (no Bullet), paper eq. 5-6
//   m p̈ = −m g e3 + ρ R e3 + F_ext^W,   I ω̇ = −ω × Iω + τ + τ_ext,   Ṙ = R [ω]×
// integrated with classical RK4 (R re-orthonormalised after each step), optionally with
// first-order motor lag ω̇_i = (ω_cmd,i − ω_i)/τ_m so that tests can close the loop
// through the mixer. Rotor forces are computed here from the rotor positions and spins
// (k_f ω² along z_B at p_i, drag torque −s_i k_m ω²) independently of vehicles/mixer.
// Inputs are held constant over a step (zero-order hold, as a control loop applies them).
// Header-only, for tests.
#include <array>
#include <cmath>
#include <vector>

#include <Eigen/SVD>

#include "vehicles/linalg.hpp"
#include "vehicles/measurement.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui::test {

struct PointForce {
  Vec3 p_B_m = Vec3::Zero();  // application point in B (from the CoM)
  Vec3 F_W_N = Vec3::Zero();  // force in W
};

class RigidBodySim {
 public:
  enum class Drive { Rotors, Wrench };  // rotor speed commands, or (ρ, τ) directly

  explicit RigidBodySim(const VehicleParams& p, bool motor_lag = true)
      : params_(p), motor_lag_(motor_lag) {}

  // ---- state (read/write) ----
  Vec3 p_W = Vec3::Zero();
  Vec3 v_W = Vec3::Zero();
  Mat3 R_WB = Mat3::Identity();
  Vec3 omega_B = Vec3::Zero();
  std::array<double, kNumRotors> rotor_speed{};  // actual rotor speeds (rad/s)
  double t = 0.0;

  // ---- inputs (held over each step) ----
  Drive drive = Drive::Rotors;
  std::array<double, kNumRotors> rotor_cmd{};  // Drive::Rotors
  double thrust_N = 0.0;                       // Drive::Wrench
  Vec3 torque_B_Nm = Vec3::Zero();             // Drive::Wrench
  Vec3 F_ext_W = Vec3::Zero();     // external force at the CoM, constant in W
  Vec3 F_ext_H = Vec3::Zero();     // external force at the CoM, constant in H (turns with yaw)
  Vec3 tau_ext_B = Vec3::Zero();   // external torque, constant in B
  std::vector<PointForce> point_forces;  // forces at body points (force and its moment)

  // Rotor speeds that hover the body: ω = sqrt(m g / (4 k_f)).
  double hover_rotor_speed() const {
    return std::sqrt(params_.mass_kg * params_.gravity_mps2 / (4.0 * params_.k_f_N_per_radps2));
  }
  void set_hover_rotors() {
    rotor_speed.fill(hover_rotor_speed());
    rotor_cmd = rotor_speed;
  }

  // (ρ, τ) the rotors produce at the given speeds.
  void rotor_wrench(const std::array<double, kNumRotors>& w, double& rho, Vec3& tau) const {
    rho = 0.0;
    tau.setZero();
    for (int i = 0; i < kNumRotors; ++i) {
      const double f = params_.k_f_N_per_radps2 * w[i] * w[i];
      rho += f;
      tau += params_.rotors[i].position_B_m.cross(Vec3(0.0, 0.0, f));
      tau.z() -= (params_.rotors[i].spin >= 0 ? 1.0 : -1.0) * params_.k_m_Nm_per_radps2 * w[i] * w[i];
    }
  }
  // wrench actually applied by the propulsion right now
  void applied_wrench(double& rho, Vec3& tau) const {
    if (drive == Drive::Wrench) {
      rho = thrust_N;
      tau = torque_B_Nm;
    } else {
      rotor_wrench(rotor_speed, rho, tau);
    }
  }

  // Total external wrench now: force in W, torque in B (including point-force moments).
  void external_wrench(const Mat3& R, Vec3& F_W, Vec3& tau_B) const {
    F_W = F_ext_W + R_WH_of(R) * F_ext_H;
    tau_B = tau_ext_B;
    for (const PointForce& pf : point_forces) {
      F_W += pf.F_W_N;
      tau_B += pf.p_B_m.cross(R.transpose() * pf.F_W_N);
    }
  }

  void step(double dt) {
    X x = pack();
    const X k1 = deriv(x);
    const X k2 = deriv(x + 0.5 * dt * k1);
    const X k3 = deriv(x + 0.5 * dt * k2);
    const X k4 = deriv(x + dt * k3);
    x += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    unpack(x);
    // re-orthonormalise R (nearest rotation)
    Eigen::JacobiSVD<Mat3> svd(R_WB, Eigen::ComputeFullU | Eigen::ComputeFullV);
    R_WB = svd.matrixU() * svd.matrixV().transpose();
    if (!motor_lag_ && drive == Drive::Rotors) rotor_speed = rotor_cmd;
    t += dt;
  }

  // What an ideal backend delivers (true state, no noise), with the applied wrench.
  Measurement measurement() const {
    Measurement m;
    m.t_s = t;
    m.p_W_m = p_W;
    m.v_W_mps = v_W;
    m.R_WB = R_WB;
    m.omega_B_radps = omega_B;
    m.pose_valid = true;
    m.n_sensors = static_cast<int>(params_.ring.sensors.size());
    m.applied.valid = true;
    applied_wrench(m.applied.thrust_N, m.applied.torque_B_Nm);
    return m;
  }

 private:
  using X = Eigen::Matrix<double, 22, 1>;  // p, v, R (col-major), ω, rotor speeds

  X pack() const {
    X x;
    x.segment<3>(0) = p_W;
    x.segment<3>(3) = v_W;
    x.segment<9>(6) = Eigen::Map<const Eigen::Matrix<double, 9, 1>>(R_WB.data());
    x.segment<3>(15) = omega_B;
    for (int i = 0; i < kNumRotors; ++i) x[18 + i] = rotor_speed[i];
    return x;
  }
  void unpack(const X& x) {
    p_W = x.segment<3>(0);
    v_W = x.segment<3>(3);
    Eigen::Map<Eigen::Matrix<double, 9, 1>>(R_WB.data()) = x.segment<9>(6);
    omega_B = x.segment<3>(15);
    for (int i = 0; i < kNumRotors; ++i) rotor_speed[i] = x[18 + i];
  }

  X deriv(const X& x) const {
    const Vec3 v = x.segment<3>(3);
    Mat3 R;
    Eigen::Map<Eigen::Matrix<double, 9, 1>>(R.data()) = x.segment<9>(6);
    const Vec3 w = x.segment<3>(15);
    std::array<double, kNumRotors> rs{};
    for (int i = 0; i < kNumRotors; ++i) rs[i] = x[18 + i];

    double rho;
    Vec3 tau;
    if (drive == Drive::Wrench) {
      rho = thrust_N;
      tau = torque_B_Nm;
    } else {
      rotor_wrench(motor_lag_ ? rs : rotor_cmd, rho, tau);
    }
    Vec3 F_e, tau_e;
    external_wrench(R, F_e, tau_e);

    const double m = params_.mass_kg;
    const Vec3 I = params_.inertia_diag_kgm2;
    X d = X::Zero();
    d.segment<3>(0) = v;
    d.segment<3>(3) = (-m * params_.gravity_mps2 * Vec3::UnitZ() + rho * R.col(2) + F_e) / m;  // eq. 5
    const Mat3 Rdot = R * skew(w);
    d.segment<9>(6) = Eigen::Map<const Eigen::Matrix<double, 9, 1>>(Rdot.data());
    d.segment<3>(15) = (-w.cross(I.cwiseProduct(w)) + tau + tau_e).cwiseQuotient(I);  // eq. 6
    if (motor_lag_ && drive == Drive::Rotors) {
      for (int i = 0; i < kNumRotors; ++i) d[18 + i] = (rotor_cmd[i] - rs[i]) / params_.motor_tau_s;
    }
    return d;
  }

  VehicleParams params_;
  bool motor_lag_;
};

}  // namespace phui::test

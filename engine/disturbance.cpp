#include "engine/disturbance.hpp"

#include <cmath>

namespace phui {

namespace {

std::string got(double x) { return " (got " + std::to_string(x) + ")"; }

// an interval [a, b) with a finite start and b > a (b may be +inf)
std::string check_interval(const char* what, double a, double b) {
  if (!std::isfinite(a) || std::isnan(b) || b <= a) {
    return std::string(what) + ": need a finite start before the end (got " + std::to_string(a) + ", " +
           std::to_string(b) + ")";
  }
  return "";
}

// fills the resultant about the CoM in the paper's frames (force in H, torque in B)
void finish(DisturbanceWrench& w, const Mat3& R_WB) {
  w.F_H_N = R_WH_of(R_WB).transpose() * w.F_W_N;
  w.torque_about_com_B_Nm = w.point_B_m.cross(R_WB.transpose() * w.F_W_N) + w.tau_B_Nm;
}

}  // namespace

HangingWeight pulley_weight(double mass_kg, double azimuth_rad, const Vec3& attachment_B_m, double add_s,
                            double remove_s) {
  HangingWeight w;
  w.mass_kg = mass_kg;
  w.attachment_B_m = attachment_B_m;
  w.pull_direction_W = Vec3(std::cos(azimuth_rad), std::sin(azimuth_rad), 0.0);
  w.add_s = add_s;
  w.remove_s = remove_s;
  return w;
}

double mass_for_force(double force_N, double gravity_mps2) { return force_N / gravity_mps2; }

std::string validate_disturbance(const Disturbance& d) {
  if (const auto* c = std::get_if<ConstantWrench>(&d)) {
    if (!all_finite(c->F_N)) return "constant_wrench.F_N: must be finite";
    if (!all_finite(c->tau_B_Nm)) return "constant_wrench.tau_B_Nm: must be finite";
    return check_interval("constant_wrench.start_s/end_s", c->start_s, c->end_s);
  }
  const auto& w = std::get<HangingWeight>(d);
  if (!std::isfinite(w.mass_kg) || w.mass_kg < 0.0) return "hanging_weight.mass_kg: must be >= 0" + got(w.mass_kg);
  if (!all_finite(w.attachment_B_m)) return "hanging_weight.attachment_B_m: must be finite";
  if (!all_finite(w.pull_direction_W) || std::abs(w.pull_direction_W.norm() - 1.0) > 1e-6) {
    return "hanging_weight.pull_direction_W: must be a unit vector (norm " +
           std::to_string(w.pull_direction_W.norm()) + ")";
  }
  if (!std::isfinite(w.gravity_mps2) || w.gravity_mps2 <= 0.0) {
    return "hanging_weight.gravity_mps2: must be > 0" + got(w.gravity_mps2);
  }
  return check_interval("hanging_weight.add_s/remove_s", w.add_s, w.remove_s);
}

// (constant wrench, t, R_WB) => force at the CoM (H or W → W), free torque in B
DisturbanceWrench disturbance_wrench(const ConstantWrench& d, double t_s, const Mat3& R_WB) {
  DisturbanceWrench w;
  if (!(t_s >= d.start_s && t_s < d.end_s)) return w;
  w.active = true;
  w.F_W_N = d.frame == ForceFrame::H ? Vec3(R_WH_of(R_WB) * d.F_N) : d.F_N;  // F_W = R_z(ψ) F_H
  w.tau_B_Nm = d.tau_B_Nm;
  finish(w, R_WB);
  return w;
}

// (hanging weight, t, R_WB) => rope tension m_w g along the rope, at the attachment
DisturbanceWrench disturbance_wrench(const HangingWeight& d, double t_s, const Mat3& R_WB) {
  DisturbanceWrench w;
  if (!(t_s >= d.add_s && t_s < d.remove_s)) return w;
  w.active = true;
  w.F_W_N = d.mass_kg * d.gravity_mps2 * d.pull_direction_W;
  w.point_B_m = d.attachment_B_m;
  finish(w, R_WB);
  return w;
}

DisturbanceWrench disturbance_wrench(const Disturbance& d, double t_s, const Mat3& R_WB) {
  return std::visit([&](const auto& def) { return disturbance_wrench(def, t_s, R_WB); }, d);
}

}  // namespace phui

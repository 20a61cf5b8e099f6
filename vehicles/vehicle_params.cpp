#include "vehicles/vehicle_params.hpp"

namespace phui {

RingParams paper_ring(double radius_m, double activation_N) {
  RingParams ring;
  ring.radius_m = radius_m;
  for (int i = 0; i < 8; ++i) {
    // p_si = R_z(π(i-1)/4)·L·e1,  N_i = -R_z(π(i-1)/4)·e1   (paper §4, 1-based i)
    const double a = kPi * i / 4.0;
    SensorParams s;
    s.position_B_m = Vec3(std::cos(a), std::sin(a), 0.0) * radius_m;
    s.normal_B = -Vec3(std::cos(a), std::sin(a), 0.0);
    // exact zeros instead of ±1e-17 so that signs of zero components are unambiguous
    for (int k = 0; k < 3; ++k) {
      if (std::abs(s.position_B_m[k]) < 1e-12) s.position_B_m[k] = 0.0;
      if (std::abs(s.normal_B[k]) < 1e-12) s.normal_B[k] = 0.0;
    }
    s.activation_N = activation_N;
    ring.sensors.push_back(s);
  }
  return ring;
}

std::array<RotorParams, kNumRotors> rotor_layout(RotorLayout layout, double arm_length_m) {
  std::array<RotorParams, kNumRotors> rotors{};
  const double offset = layout == RotorLayout::X ? kPi / 4.0 : 0.0;
  for (int i = 0; i < kNumRotors; ++i) {
    const double a = offset + kPi / 2.0 * i;
    rotors[i].position_B_m = Vec3(std::cos(a), std::sin(a), 0.0) * arm_length_m;
    // opposite rotors turn the same way; neighbours alternate (rotor 0 counter-clockwise)
    rotors[i].spin = (i % 2 == 0) ? 1 : -1;
  }
  return rotors;
}

VehicleParams default_vehicle_params() {
  VehicleParams p;
  p.rotors = rotor_layout(p.layout, p.arm_length_m);
  return p;
}

}  // namespace phui

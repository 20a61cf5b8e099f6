// Mixer: allocation (ρ, τ) ↔ rotor speeds for X and Plus layouts, and prioritised
// saturation (thrust, then roll/pitch, then yaw).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "tests/vehicles/rigid_body_sim.hpp"
#include "vehicles/mixer.hpp"

namespace phui {
namespace {

VehicleParams params_for(RotorLayout layout) {
  VehicleParams p = default_vehicle_params();
  p.layout = layout;
  p.rotors = rotor_layout(layout, p.arm_length_m);
  return p;
}

// (ρ, τ) computed from rotor forces at their positions (the test sim's independent physics)
Vec4 physical_wrench(const VehicleParams& p, const std::array<double, kNumRotors>& w) {
  test::RigidBodySim sim(p);
  double rho;
  Vec3 tau;
  sim.rotor_wrench(w, rho, tau);
  return Vec4(rho, tau.x(), tau.y(), tau.z());
}

void expect_within_limits(const VehicleParams& p, const MixerOutput& o) {
  for (double w : o.rotor_speed_radps) {
    ASSERT_TRUE(std::isfinite(w));
    ASSERT_GE(w, p.omega_min_radps * (1 - 1e-12));
    ASSERT_LE(w, p.omega_max_radps * (1 + 1e-12));
  }
  ASSERT_TRUE(std::isfinite(o.thrust_N) && o.torque_B_Nm.allFinite());
}

class MixerLayout : public ::testing::TestWithParam<RotorLayout> {};

// In the unsaturated range the allocation is inverted exactly: (ρ, τ) → ω → (ρ, τ), and
// the speeds produce that wrench by the rotor physics (independent of A).
TEST_P(MixerLayout, RoundTripIsExactWhenUnsaturated) {
  const VehicleParams p = params_for(GetParam());
  const MixerModel model = make_mixer_model(p);
  ASSERT_TRUE(model.invertible);
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> rho_d(10.0, 30.0), rp_d(-0.3, 0.3), y_d(-0.05, 0.05);
  int n_checked = 0;
  for (int i = 0; i < 2000; ++i) {
    const double rho = rho_d(rng);
    const Vec3 tau(rp_d(rng), rp_d(rng), y_d(rng));
    const MixerOutput o = mix(model, rho, tau);
    expect_within_limits(p, o);
    const Vec4 u = model.A_inv * Vec4(rho, tau.x(), tau.y(), tau.z());
    if (u.minCoeff() < model.u_min || u.maxCoeff() > model.u_max) {
      EXPECT_TRUE(o.saturated);
      continue;
    }
    ++n_checked;
    EXPECT_FALSE(o.saturated);
    EXPECT_NEAR(o.thrust_N, rho, 1e-9 * rho);
    EXPECT_NEAR((o.torque_B_Nm - tau).norm(), 0.0, 1e-11);
    const Vec4 phys = physical_wrench(p, o.rotor_speed_radps);
    EXPECT_NEAR(phys[0], rho, 1e-9 * rho);
    EXPECT_NEAR((phys.tail<3>() - tau).norm(), 0.0, 1e-11);
  }
  EXPECT_GT(n_checked, 1500);  // the sampled box is mostly feasible
}

// Yaw gives way first: a huge yaw request at hover thrust with some roll/pitch keeps
// thrust and roll/pitch exactly and delivers as much yaw (same sign) as fits.
TEST_P(MixerLayout, YawIsSacrificedBeforeRollPitchAndThrust) {
  const VehicleParams p = params_for(GetParam());
  const MixerModel model = make_mixer_model(p);
  const double rho = p.mass_kg * p.gravity_mps2;
  const Vec3 tau(0.2, -0.15, 5.0);
  const MixerOutput o = mix(model, rho, tau);
  expect_within_limits(p, o);
  EXPECT_TRUE(o.saturated);
  EXPECT_NEAR(o.thrust_N, rho, 1e-9);
  EXPECT_NEAR(o.torque_B_Nm.x(), tau.x(), 1e-12);
  EXPECT_NEAR(o.torque_B_Nm.y(), tau.y(), 1e-12);
  EXPECT_GT(o.torque_B_Nm.z(), 0.0);
  EXPECT_LT(o.torque_B_Nm.z(), tau.z());
  EXPECT_DOUBLE_EQ(o.roll_pitch_scale, 1.0);
  EXPECT_LT(o.yaw_scale, 1.0);
  // the yaw delivered is the most that fits: some rotor sits at a limit
  double at_limit = 1e9;
  for (double w : o.rotor_speed_radps)
    at_limit = std::min({at_limit, std::abs(w - p.omega_min_radps), std::abs(w - p.omega_max_radps)});
  EXPECT_LT(at_limit, 1e-6);
}

// Roll/pitch gives way before thrust: direction kept, thrust exact, yaw dropped.
TEST_P(MixerLayout, RollPitchScaledKeepingThrustAndDirection) {
  const VehicleParams p = params_for(GetParam());
  const MixerModel model = make_mixer_model(p);
  const double rho = p.mass_kg * p.gravity_mps2;
  const Vec3 tau(30.0, -20.0, 0.05);
  const MixerOutput o = mix(model, rho, tau);
  expect_within_limits(p, o);
  EXPECT_TRUE(o.saturated);
  EXPECT_NEAR(o.thrust_N, rho, 1e-9);
  EXPECT_LT(o.roll_pitch_scale, 1.0);
  EXPECT_GT(o.roll_pitch_scale, 0.0);
  const Eigen::Vector2d req(tau.x(), tau.y()), got(o.torque_B_Nm.x(), o.torque_B_Nm.y());
  EXPECT_NEAR(got.normalized().dot(req.normalized()), 1.0, 1e-12);
  EXPECT_NEAR(got.norm(), o.roll_pitch_scale * req.norm(), 1e-9);
}

// Thrust outside what four rotors give is clamped to the nearest achievable value.
TEST_P(MixerLayout, ThrustClampedToRotorRange) {
  const VehicleParams p = params_for(GetParam());
  const MixerModel model = make_mixer_model(p);
  const double rho_max = 4 * p.k_f_N_per_radps2 * p.omega_max_radps * p.omega_max_radps;
  const double rho_min = 4 * p.k_f_N_per_radps2 * p.omega_min_radps * p.omega_min_radps;
  MixerOutput o = mix(model, 1e3, Vec3::Zero());
  EXPECT_TRUE(o.thrust_clamped && o.saturated);
  EXPECT_NEAR(o.thrust_N, rho_max, 1e-9 * rho_max);
  o = mix(model, -5.0, Vec3(0.1, 0, 0));
  EXPECT_TRUE(o.thrust_clamped);
  EXPECT_NEAR(o.thrust_N, rho_min, 1e-9);
  EXPECT_NEAR(o.torque_B_Nm.norm(), 0.0, 1e-12) << "no room for torque at minimum thrust";
}

// Whatever is asked (absurd, infinite, NaN), the speeds stay within [ω_min, ω_max].
TEST_P(MixerLayout, LimitsAlwaysRespected) {
  const VehicleParams p = params_for(GetParam());
  const MixerModel model = make_mixer_model(p);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double inf = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 5000; ++i) {
    const double scale = std::pow(10.0, 4.0 * (u(rng) + 1.0) - 2.0);  // 1e-2 .. 1e6
    const MixerOutput o = mix(model, 15.0 + scale * u(rng), scale * Vec3(u(rng), u(rng), u(rng)));
    expect_within_limits(p, o);
    const Vec4 phys = physical_wrench(p, o.rotor_speed_radps);
    EXPECT_NEAR(phys[0], o.thrust_N, 1e-9 * std::max(1.0, o.thrust_N));
    EXPECT_NEAR((phys.tail<3>() - o.torque_B_Nm).norm(), 0.0, 1e-9);
  }
  for (const double bad : {inf, -inf, std::nan("")}) {
    MixerOutput o = mix(model, bad, Vec3(0.1, 0, 0));
    expect_within_limits(p, o);
    EXPECT_TRUE(o.saturated);
    o = mix(model, 15.0, Vec3(bad, 0.1, bad));
    expect_within_limits(p, o);
    EXPECT_TRUE(o.saturated);
  }
}

INSTANTIATE_TEST_SUITE_P(Layouts, MixerLayout, ::testing::Values(RotorLayout::X, RotorLayout::Plus),
                         [](const ::testing::TestParamInfo<RotorLayout>& layout) {
                           return layout.param == RotorLayout::X ? std::string("X") : std::string("Plus");
                         });

// Sign conventions on the X layout (NWU body: x forward, y left): rotor 0 (front-left,
// +x +y) alone gives +ρ, lifts the left side (τ_x > 0), lifts the nose (τ_y < 0), and as a
// counter-clockwise rotor yaws the body clockwise (τ_z < 0).
TEST(Mixer, AllocationSignsMatchRotorPhysics) {
  const VehicleParams p = default_vehicle_params();
  const MixerModel model = make_mixer_model(p);
  const Vec4 col0 = model.A.col(0);
  EXPECT_GT(col0[0], 0.0);
  EXPECT_GT(col0[1], 0.0);
  EXPECT_LT(col0[2], 0.0);
  EXPECT_LT(col0[3], 0.0);
  EXPECT_NEAR((model.A * model.A_inv - Mat4::Identity()).norm(), 0.0, 1e-12);
}

}  // namespace
}  // namespace phui

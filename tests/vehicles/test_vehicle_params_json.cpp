// VehicleParams and its JSON loader: the paper's defaults (§4 ring, §5 K_I and w, §6.1
// admittance, §9 gains), the shipped configs, an exact round trip, and one exact message
// per malformed input.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "vehicles/vehicle_params_json.hpp"

namespace phui {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kSourceDir = PHUI_SOURCE_DIR;
const fs::path kVehicleConfigs = kSourceDir / "configs" / "vehicles";

// A scratch folder of one test (tests may run in parallel under ctest -j).
fs::path scratch_dir(const std::string& test) {
  const fs::path dir = fs::path(PHUI_BINARY_DIR) / "test-scratch" / "vehicle_params_json" / test;
  fs::create_directories(dir);
  return dir;
}

std::string write_file(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
  return path.string();
}

// Equality of two parameter sets: the JSON carries every field but the rotors, which are
// derived (EveryKeyIsReadAndWritten proves the JSON complete).
void expect_same_params(const VehicleParams& a, const VehicleParams& b) {
  EXPECT_EQ(vehicle_params_to_json(a), vehicle_params_to_json(b));
  for (int i = 0; i < kNumRotors; ++i) {
    EXPECT_EQ(a.rotors[i].position_B_m, b.rotors[i].position_B_m) << "rotor " << i;
    EXPECT_EQ(a.rotors[i].spin, b.rotors[i].spin) << "rotor " << i;
  }
}

VehicleParams load_ok(const fs::path& path) {
  const Result<VehicleParams> r = load_vehicle_params(path.string());
  EXPECT_TRUE(r.ok()) << r.error();
  return r.ok() ? r.value() : default_vehicle_params();
}

// ---- defaults: the paper ----------------------------------------------------------------

TEST(VehicleParamsDefaults, RingIsThePapersEightButtonsAt45Degrees) {
  // §4: p_si = R_z(π(i−1)/4)·L·e1, n_i = −R_z(π(i−1)/4)·e1, L = 0.34 m, coplanar with the CoM
  const VehicleParams p = default_vehicle_params();
  ASSERT_EQ(p.ring.sensors.size(), 8u);
  EXPECT_EQ(p.ring.radius_m, 0.34);
  for (int i = 1; i <= 8; ++i) {
    const SensorParams& s = p.ring.sensors[i - 1];
    const Mat3 R = Rz(kPi * (i - 1) / 4.0);
    EXPECT_LT((s.position_B_m - R * Vec3(0.34, 0.0, 0.0)).norm(), 1e-15) << "s" << i;
    EXPECT_LT((s.normal_B - (-R * Vec3::UnitX())).norm(), 1e-15) << "s" << i;
    EXPECT_NEAR(s.normal_B.dot(s.position_B_m), -0.34, 1e-15) << "s" << i << " points inward";
    EXPECT_EQ(s.kind, SensorKind::PushButton);
    EXPECT_EQ(s.activation_N, 0.5);  // F_sa (chosen)
    // neighbours 45° apart
    const Vec3& next = p.ring.sensors[i % 8].position_B_m;
    EXPECT_NEAR(std::acos(s.position_B_m.dot(next) / (0.34 * 0.34)), kPi / 4.0, 1e-12);
  }
  // s3 on +Y pushing along −Y, s7 on −Y pushing along +Y (exact zeros: the signs matter)
  EXPECT_EQ(p.ring.sensors[2].position_B_m, Vec3(0.0, 0.34, 0.0));
  EXPECT_EQ(p.ring.sensors[2].normal_B, Vec3(0.0, -1.0, 0.0));
  EXPECT_EQ(p.ring.sensors[6].position_B_m, Vec3(0.0, -0.34, 0.0));
  EXPECT_EQ(p.ring.sensors[6].normal_B, Vec3(0.0, 1.0, 0.0));
}

TEST(VehicleParamsDefaults, EstimatorAndControllerAreThePapers) {
  const VehicleParams p = default_vehicle_params();
  EXPECT_EQ(p.observer.K_I, Vec6::Constant(5.0));     // Remark 1: K_I = 5·I6
  EXPECT_EQ(p.splitter.w, 50.0);                      // §5.2, eq. 29
  EXPECT_EQ(p.splitter.solver, SplitSolver::Fast);
  EXPECT_EQ(p.splitter.formulation, SplitFormulation::Reduced);
  EXPECT_EQ(p.admittance.t_f_s, 0.35);                // §6.1
  EXPECT_EQ(p.admittance.delta_Nspm, Vec3::Constant(1.0));  // eq. 40, δ = 1
  EXPECT_EQ(p.admittance.sigma_Npm, Vec3::Zero());          // σ = 0 (§9.1)
  EXPECT_EQ(p.tracker.K_d, Vec3::Constant(5.0));      // §9
  EXPECT_EQ(p.tracker.K_p, Vec3::Constant(25.0));
  EXPECT_EQ(p.tracker.K_i, Vec3::Constant(2.0));
  EXPECT_EQ(p.tracker.K_w, Vec3::Constant(0.5));
  EXPECT_EQ(p.tracker.K_r, Vec3::Constant(1.2));
  EXPECT_EQ(p.tracker.K_ir, Vec3::Constant(0.2));
  EXPECT_EQ(p.layout, RotorLayout::X);
  EXPECT_EQ(validate_vehicle_params(p), "");
}

TEST(VehicleParamsDefaults, ChosenRotorsHoverMidRangeAndHoldAltitudeAtTheTiltLimit) {
  const VehicleParams p = default_vehicle_params();
  const double weight_N = p.mass_kg * p.gravity_mps2;
  // hover: 4·k_f·ω² = m·g  →  ω ≈ 511 rad/s, inside the motor range with room both ways
  const double omega_hover = std::sqrt(weight_N / (4.0 * p.k_f_N_per_radps2));
  EXPECT_GT(omega_hover, 2.0 * p.omega_min_radps);
  EXPECT_LT(omega_hover, 0.75 * p.omega_max_radps);
  // at the tracker's tilt limit the vertical share of full thrust must still carry the weight
  const double thrust_max_N = 4.0 * p.k_f_N_per_radps2 * p.omega_max_radps * p.omega_max_radps;
  EXPECT_GT(thrust_max_N * std::cos(p.tracker.max_tilt_rad), weight_N);
  // a push of the admittance's acceleration limit tilts the vehicle by less than the limit
  EXPECT_LT(std::atan(p.admittance.max_accel_mps2 / p.gravity_mps2), p.tracker.max_tilt_rad);
}

// Routh–Hurwitz for a monic quartic s⁴ + a3 s³ + a2 s² + a1 s + a0.
bool hurwitz4(double a3, double a2, double a1, double a0) {
  return a3 > 0 && a2 > 0 && a1 > 0 && a0 > 0 && a3 * a2 > a1 && a3 * a2 * a1 > a1 * a1 + a3 * a3 * a0;
}

TEST(VehicleParamsDefaults, PaperGainsAreStableWithThisMassAndInertiaOnlyWithDesiredRateFeedforward) {
  // Lateral axis linearised at hover: m ẍ = m g θ, I θ̈ = −K_r (θ − θ_d) − K_ω (θ̇ − ω_d),
  // θ_d = −(K_p x + K_d ẋ)/(m g). docs/vehicle-params.md gives the poles.
  const VehicleParams p = default_vehicle_params();
  const double m = p.mass_kg, I = p.inertia_diag_kgm2.x();
  const double Kp = p.tracker.K_p.x(), Kd = p.tracker.K_d.x(), Kr = p.tracker.K_r.x(), Kw = p.tracker.K_w.x();
  // with ω_d = θ̇_d (eq. 45): m I s⁴ + m K_ω s³ + (m K_r + K_ω K_d) s² + (K_ω K_p + K_r K_d) s + K_r K_p
  const double mI = m * I;
  EXPECT_TRUE(hurwitz4(m * Kw / mI, (m * Kr + Kw * Kd) / mI, (Kw * Kp + Kr * Kd) / mI, Kr * Kp / mI));
  // with ω_d = 0: m I s⁴ + m K_ω s³ + m K_r s² + K_r K_d s + K_r K_p, unstable whatever m and I
  // are, because K_r K_d = 6 < K_ω K_p = 12.5
  EXPECT_FALSE(hurwitz4(m * Kw / mI, m * Kr / mI, Kr * Kd / mI, Kr * Kp / mI));
  EXPECT_LT(Kr * Kd, Kw * Kp);
}

// ---- the shipped configs -----------------------------------------------------------------

TEST(ShippedConfigs, EveryVehicleConfigLoadsAndValidates) {
  int n = 0;
  for (const auto& entry : fs::directory_iterator(kVehicleConfigs)) {
    if (entry.path().extension() != ".json") continue;
    ++n;
    SCOPED_TRACE(entry.path().string());
    const VehicleParams p = load_ok(entry.path());
    EXPECT_EQ(validate_vehicle_params(p), "");
    EXPECT_EQ(p.name, entry.path().stem().string()) << "the name matches the file";
  }
  EXPECT_GE(n, 4);
}

TEST(ShippedConfigs, MkQuadroIsTheDefaultVehicle) {
  expect_same_params(load_ok(kVehicleConfigs / "mk-quadro.json"), default_vehicle_params());
}

TEST(ShippedConfigs, PlusLayoutPutsTheRotorsOnTheBodyAxes) {
  const VehicleParams plus = load_ok(kVehicleConfigs / "mk-quadro-plus.json");
  const VehicleParams x = default_vehicle_params();
  EXPECT_EQ(plus.layout, RotorLayout::Plus);
  int spin_sum = 0;
  for (int i = 0; i < kNumRotors; ++i) {
    // plus: rotor i at 90°·i; x: at 45° + 90°·i; both at the arm length, in the CoM plane
    const Vec3 e_plus = Rz(kPi / 2.0 * i) * Vec3::UnitX();
    const Vec3 e_x = Rz(kPi / 4.0 + kPi / 2.0 * i) * Vec3::UnitX();
    EXPECT_LT((plus.rotors[i].position_B_m - plus.arm_length_m * e_plus).norm(), 1e-15) << i;
    EXPECT_LT((x.rotors[i].position_B_m - x.arm_length_m * e_x).norm(), 1e-15) << i;
    EXPECT_EQ(plus.rotors[i].spin, x.rotors[i].spin);
    EXPECT_EQ(plus.rotors[i].spin, -plus.rotors[(i + 1) % kNumRotors].spin) << "neighbours turn opposite";
    spin_sum += plus.rotors[i].spin;
  }
  EXPECT_EQ(spin_sum, 0) << "reaction torques cancel at equal speeds";
  // everything but the layout (and the name) is the reference vehicle
  VehicleParams expected = x;
  expected.name = plus.name;
  expected.layout = RotorLayout::Plus;
  expected.rotors = rotor_layout(RotorLayout::Plus, x.arm_length_m);
  expect_same_params(plus, expected);
}

TEST(ShippedConfigs, ForceRingHasEightFourBitSensorsWhereThePapersButtonsAre) {
  const VehicleParams p = load_ok(kVehicleConfigs / "force-ring-4bit.json");
  const RingParams paper = paper_ring();
  ASSERT_EQ(p.ring.sensors.size(), 8u);
  for (std::size_t i = 0; i < 8; ++i) {
    const SensorParams& s = p.ring.sensors[i];
    EXPECT_EQ(s.kind, SensorKind::ForceSensor) << i;
    EXPECT_EQ(s.bits, 4) << i;
    EXPECT_EQ(s.quantum_N, 0.25) << i;
    // the file gives 10 decimals: positions within 1e-10 m, normals unit after loading
    EXPECT_LT((s.position_B_m - paper.sensors[i].position_B_m).norm(), 1e-10) << i;
    EXPECT_LT((s.normal_B - paper.sensors[i].normal_B).norm(), 1e-10) << i;
    EXPECT_NEAR(s.normal_B.norm(), 1.0, 1e-15) << i;
  }
  // 4 bits of 0.25 N: 16 levels, the top one (saturated) starting at 15·0.25 = 3.75 N,
  // above the 2 N pushes of §7 — those are resolved, not clipped
  const SensorParams& s = p.ring.sensors[0];
  EXPECT_GT(((1 << s.bits) - 1) * s.quantum_N, 2.0);
  EXPECT_EQ(p.mass_kg, default_vehicle_params().mass_kg) << "same vehicle";
}

TEST(ShippedConfigs, SixteenButtonRingIsSpacedBy22AndAHalfDegrees) {
  const VehicleParams p = load_ok(kVehicleConfigs / "mk-quadro-16.json");
  ASSERT_EQ(p.ring.sensors.size(), static_cast<std::size_t>(kMaxSensors)) << "uses the full capacity";
  const RingParams paper = paper_ring();
  for (std::size_t i = 0; i < p.ring.sensors.size(); ++i) {
    const SensorParams& s = p.ring.sensors[i];
    const Vec3& next = p.ring.sensors[(i + 1) % 16].position_B_m;
    EXPECT_NEAR(s.position_B_m.norm(), 0.34, 1e-10) << i;
    EXPECT_EQ(s.position_B_m.z(), 0.0) << i;
    EXPECT_NEAR(std::atan2(s.position_B_m.cross(next).z(), s.position_B_m.dot(next)), kPi / 8.0, 1e-9) << i;
    EXPECT_LT((s.normal_B + s.position_B_m.normalized()).norm(), 1e-9) << i << " points at the CoM";
    EXPECT_EQ(s.kind, SensorKind::PushButton);
    EXPECT_EQ(s.activation_N, 0.5);
    if (i % 2 == 0) {  // every second button is one of the paper's
      EXPECT_LT((s.position_B_m - paper.sensors[i / 2].position_B_m).norm(), 1e-10) << i;
    }
  }
}

// ---- round trip ------------------------------------------------------------------------

TEST(VehicleParamsJson, RoundTripIsExactForDefaultsAndShippedConfigs) {
  std::vector<VehicleParams> sets{default_vehicle_params()};
  for (const auto& entry : fs::directory_iterator(kVehicleConfigs))
    if (entry.path().extension() == ".json") sets.push_back(load_ok(entry.path()));
  for (const VehicleParams& p : sets) {
    SCOPED_TRACE(p.name);
    // through text, as a file would carry it
    const std::string text = vehicle_params_to_json(p).dump(2);
    const Result<json> j = parse_json_text(text, "round-trip");
    ASSERT_TRUE(j.ok()) << j.error();
    const Result<VehicleParams> back = vehicle_params_from_json(j.value(), "round-trip");
    ASSERT_TRUE(back.ok()) << back.error();
    expect_same_params(back.value(), p);
    // bit-exact doubles, spot-checked where rounding would show first
    for (std::size_t i = 0; i < p.ring.sensors.size(); ++i) {
      EXPECT_EQ(back->ring.sensors[i].normal_B, p.ring.sensors[i].normal_B);
      EXPECT_EQ(back->ring.sensors[i].position_B_m, p.ring.sensors[i].position_B_m);
    }
    EXPECT_EQ(back->k_m_Nm_per_radps2, p.k_m_Nm_per_radps2);
    // and over a base that differs everywhere (the reader must not lean on the base)
    VehicleParams other = load_ok(kVehicleConfigs / "force-ring-4bit.json");
    other.mass_kg = 2.0;
    other.tracker.K_p = Vec3(1.0, 2.0, 3.0);
    const Result<VehicleParams> over = vehicle_params_from_json(j.value(), "round-trip", other);
    ASSERT_TRUE(over.ok()) << over.error();
    expect_same_params(over.value(), p);
  }
}

// Every key of the schema with a value different from its default.
constexpr const char* kEveryKey = R"({
  "name": "every-key",
  "mass_kg": 2.25,
  "inertia_diag_kgm2": [0.041, 0.043, 0.071],
  "gravity_mps2": 9.80665,
  "rotors": {"layout": "plus", "arm_length_m": 0.2, "k_f_N_per_radps2": 2e-05,
             "k_m_Nm_per_radps2": 3e-07, "motor_tau_s": 0.05, "omega_min_radps": 150.0,
             "omega_max_radps": 1000.0},
  "ring": {"radius_m": 0.3, "tube_radius_m": 0.02, "mass_kg": 0.2, "readout_rate_Hz": 250.0,
           "sensors": [
             {"position_B_m": [0.3, 0.0, 0.01], "normal_B": [-1.0, 0.0, 0.0], "activation_N": 0.7,
              "kind": "push_button", "bits": 1, "quantum_N": 0.3, "hysteresis_N": 0.1, "debounce_s": 0.02},
             {"position_B_m": [0.0, 0.3, -0.01], "normal_B": [0.0, -0.6, 0.8], "activation_N": 0.4,
              "kind": "force_sensor", "bits": 6, "quantum_N": 0.125, "hysteresis_N": 0.05, "debounce_s": 0.0}]},
  "observer": {"K_I": [4.0, 4.5, 5.5, 6.0, 6.5, 7.0], "use_measured_wrench": true},
  "splitter": {"w": 80.0, "solver": "cgal", "formulation": "paper", "max_abs_residual": 500.0},
  "admittance": {"mu_kg": [1.5, 2.0, 2.5], "delta_Nspm": [2.0, 3.0, 4.0], "sigma_Npm": [0.1, 0.5, 0.0],
                 "t_f_s": 0.2, "max_speed_mps": 0.8, "max_accel_mps2": 1.5, "max_offset_m": 2.0,
                 "geofence": {"min_W_m": [-3.0, -2.0, 0.5], "max_W_m": [3.0, 2.0, 3.5]}},
  "tracker": {"K_p": [20.0, 21.0, 22.0], "K_d": [4.0, 4.5, 6.0], "K_i": [1.0, 1.5, 0.0],
              "K_r": [1.0, 1.1, 0.9], "K_w": [0.4, 0.45, 0.3], "K_ir": [0.1, 0.0, 0.15],
              "max_position_error_m": 0.5, "max_integral_m_s": 2.0, "max_integral_R_s": 0.25,
              "max_tilt_rad": 0.4, "feedforward_force": false, "feedforward_torque": false},
  "control_rate_Hz": 250.0
})";

TEST(VehicleParamsJson, EveryKeyIsReadIntoItsFieldAndWrittenBack) {
  const json in = json::parse(kEveryKey);
  const Result<VehicleParams> r = vehicle_params_from_json(in, "every-key");
  ASSERT_TRUE(r.ok()) << r.error();
  const VehicleParams& p = r.value();
  // written back unchanged: no key ignored by the reader or left out by the writer
  EXPECT_EQ(vehicle_params_to_json(p), in) << vehicle_params_to_json(p).dump(2);
  // and each key lands in its own field (a swap consistent in both directions shows here)
  EXPECT_EQ(p.mass_kg, 2.25);
  EXPECT_EQ(p.inertia_diag_kgm2, Vec3(0.041, 0.043, 0.071));
  EXPECT_EQ(p.k_f_N_per_radps2, 2e-5);
  EXPECT_EQ(p.k_m_Nm_per_radps2, 3e-7);
  EXPECT_EQ(p.omega_min_radps, 150.0);
  EXPECT_EQ(p.omega_max_radps, 1000.0);
  EXPECT_EQ(p.ring.radius_m, 0.3);
  EXPECT_EQ(p.ring.tube_radius_m, 0.02);
  EXPECT_EQ(p.ring.sensors[1].kind, SensorKind::ForceSensor);
  EXPECT_EQ(p.ring.sensors[1].bits, 6);
  EXPECT_EQ(p.ring.sensors[0].hysteresis_N, 0.1);
  EXPECT_EQ(p.ring.sensors[0].debounce_s, 0.02);
  EXPECT_EQ(p.observer.K_I[5], 7.0);
  EXPECT_EQ(p.splitter.formulation, SplitFormulation::Paper);
  EXPECT_EQ(p.admittance.mu_kg, Vec3(1.5, 2.0, 2.5));
  EXPECT_EQ(p.admittance.delta_Nspm, Vec3(2.0, 3.0, 4.0));
  EXPECT_EQ(p.admittance.sigma_Npm, Vec3(0.1, 0.5, 0.0));
  EXPECT_EQ(p.admittance.geofence.min_W_m, Vec3(-3.0, -2.0, 0.5));
  EXPECT_EQ(p.tracker.K_p, Vec3(20.0, 21.0, 22.0));
  EXPECT_EQ(p.tracker.K_d, Vec3(4.0, 4.5, 6.0));
  EXPECT_EQ(p.tracker.K_i, Vec3(1.0, 1.5, 0.0));
  EXPECT_EQ(p.tracker.K_r, Vec3(1.0, 1.1, 0.9));
  EXPECT_EQ(p.tracker.K_w, Vec3(0.4, 0.45, 0.3));
  EXPECT_EQ(p.tracker.K_ir, Vec3(0.1, 0.0, 0.15));
  EXPECT_EQ(p.tracker.max_integral_m_s, 2.0);
  EXPECT_EQ(p.tracker.max_integral_R_s, 0.25);
  EXPECT_FALSE(p.tracker.feedforward_force);
  // derived: the plus layout at the new arm length
  EXPECT_EQ(p.rotors[1].position_B_m, rotor_layout(RotorLayout::Plus, 0.2)[1].position_B_m);
}

// ---- partial configs over a base ---------------------------------------------------------

Result<VehicleParams> from_text(const std::string& text, const VehicleParams& base = default_vehicle_params()) {
  return vehicle_params_from_json(json::parse(text), "t.json", base);
}

TEST(VehicleParamsJson, PartialConfigsOverrideOnlyTheirKeys) {
  const VehicleParams base = default_vehicle_params();
  {  // a number for a per-axis key means the same value on every axis
    const auto r = from_text(R"({"observer": {"K_I": 7}, "tracker": {"K_p": [1, 2, 3]}})");
    ASSERT_TRUE(r.ok()) << r.error();
    EXPECT_EQ(r->observer.K_I, Vec6::Constant(7.0));
    EXPECT_EQ(r->tracker.K_p, Vec3(1.0, 2.0, 3.0));
    VehicleParams expected = base;
    expected.observer.K_I = r->observer.K_I;
    expected.tracker.K_p = r->tracker.K_p;
    expect_same_params(r.value(), expected);
  }
  {  // ring.activation_N alone: every sensor of the base, positions kept
    const auto r = from_text(R"({"ring": {"activation_N": 1.25}})");
    ASSERT_TRUE(r.ok()) << r.error();
    ASSERT_EQ(r->ring.sensors.size(), 8u);
    for (std::size_t i = 0; i < 8; ++i) {
      EXPECT_EQ(r->ring.sensors[i].activation_N, 1.25);
      EXPECT_EQ(r->ring.sensors[i].position_B_m, base.ring.sensors[i].position_B_m);
    }
  }
  {  // the paper preset on another radius moves the buttons with it
    const auto r = from_text(R"({"ring": {"preset": "paper", "radius_m": 0.5, "activation_N": 0.8}})");
    ASSERT_TRUE(r.ok()) << r.error();
    const RingParams expected = paper_ring(0.5, 0.8);
    ASSERT_EQ(r->ring.sensors.size(), 8u);
    for (std::size_t i = 0; i < 8; ++i) {
      EXPECT_EQ(r->ring.sensors[i].position_B_m, expected.sensors[i].position_B_m);
      EXPECT_EQ(r->ring.sensors[i].activation_N, 0.8);
    }
    EXPECT_EQ(r->ring.radius_m, 0.5);
  }
  {  // explicit sensors: ring.activation_N is the default of those that give none
    const auto r = from_text(R"({"ring": {"activation_N": 0.9, "sensors": [
        {"position_B_m": [0.34, 0, 0], "normal_B": [-1, 0, 0]},
        {"position_B_m": [-0.34, 0, 0], "normal_B": [1, 0, 0], "activation_N": 0.3}]}})");
    ASSERT_TRUE(r.ok()) << r.error();
    ASSERT_EQ(r->ring.sensors.size(), 2u);
    EXPECT_EQ(r->ring.sensors[0].activation_N, 0.9);
    EXPECT_EQ(r->ring.sensors[1].activation_N, 0.3);
  }
  {  // over a non-default base: the force ring stays a force ring
    const VehicleParams force = load_ok(kVehicleConfigs / "force-ring-4bit.json");
    const auto r = from_text(R"({"mass_kg": 1.8})", force);
    ASSERT_TRUE(r.ok()) << r.error();
    VehicleParams expected = force;
    expected.mass_kg = 1.8;
    expect_same_params(r.value(), expected);
  }
  {  // the rotors follow a new layout and arm length
    const auto r = from_text(R"({"rotors": {"layout": "plus", "arm_length_m": 0.2}})");
    ASSERT_TRUE(r.ok()) << r.error();
    EXPECT_EQ(r->rotors[0].position_B_m, Vec3(0.2, 0.0, 0.0));
  }
}

TEST(VehicleParamsJson, NormalsAreNormalised) {
  const auto r = from_text(R"({"ring": {"sensors": [
      {"position_B_m": [0, 0.34, 0], "normal_B": [0, -2, 0]},
      {"position_B_m": [0.2, 0.2, 0], "normal_B": [-3, -4, 0]},
      {"position_B_m": [0, 0, 0.1], "normal_B": [1e-3, 0, -1e-3]}]}})");
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->ring.sensors[0].normal_B, Vec3(0.0, -1.0, 0.0));
  EXPECT_LT((r->ring.sensors[1].normal_B - Vec3(-0.6, -0.8, 0.0)).norm(), 1e-15);
  EXPECT_LT((r->ring.sensors[2].normal_B - Vec3(1.0, 0.0, -1.0) / std::sqrt(2.0)).norm(), 1e-15);
  for (const SensorParams& s : r->ring.sensors) EXPECT_NEAR(s.normal_B.norm(), 1.0, 1e-15);
}

// ---- malformed input: one exact message each -----------------------------------------------

struct Malformed {
  const char* label;
  std::string text;      // file content
  std::string expected;  // "$F" stands for the file's path
};

std::string replace_all(std::string s, const std::string& from, const std::string& to) {
  for (std::size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size()))
    s.replace(at, from.size(), to);
  return s;
}

// A ring of n evenly spaced buttons; sensor `k` gets `extra` (JSON members) instead of
// its normal_B.
std::string ring_with(int n, int k = -1, const std::string& extra = "") {
  std::string s = R"({"ring": {"sensors": [)";
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * kPi * i / n;
    char buf[160];
    std::snprintf(buf, sizeof buf, R"(%s{"position_B_m": [%.6f, %.6f, 0], )", i ? ", " : "",
                  0.34 * std::cos(a), 0.34 * std::sin(a));
    s += buf;
    std::snprintf(buf, sizeof buf, R"("normal_B": [%.6f, %.6f, 0])", -std::cos(a), -std::sin(a));
    s += i == k ? extra : std::string(buf);
    s += "}";
  }
  return s + "]}}";
}

std::vector<Malformed> malformed_cases() {
  const std::string sensor = R"({"position_B_m": [0.34, 0, 0], "normal_B": [-1, 0, 0])";
  return {
      // types
      {"wrong type", R"({"mass_kg": "heavy"})", R"($F: mass_kg: expected a number, got "heavy")"},
      {"null", R"({"gravity_mps2": null})", "$F: gravity_mps2: expected a number, got null"},
      {"wrong vector length", ring_with(4, 3, R"("normal_B": [1, 0])"),
       "$F: ring.sensors[3].normal_B: expected 3 numbers, got an array of 2"},
      {"element of a vector", R"({"inertia_diag_kgm2": [0.03, "x", 0.05]})",
       R"($F: inertia_diag_kgm2[1]: expected a number, got "x")"},
      {"number or vector", R"({"observer": {"K_I": [5, 5, 5]}})",
       "$F: observer.K_I: expected a number or 6 numbers, got an array of 3"},
      {"string for a gain", R"({"tracker": {"K_p": "25"}})",
       R"($F: tracker.K_p: expected a number or 3 numbers, got "25")"},
      {"bool", R"({"observer": {"use_measured_wrench": 1}})",
       "$F: observer.use_measured_wrench: expected true or false, got 1"},
      {"integer", R"({"ring": {"sensors": [)" + sensor + R"(, "kind": "force_sensor", "bits": 4.5}]}})",
       "$F: ring.sensors[0].bits: expected an integer, got 4.5"},
      {"section not an object", R"({"ring": 3})", "$F: ring: expected an object, got 3"},
      {"empty name", R"({"name": ""})", R"($F: name: expected a non-empty string, got "")"},
      {"top level array", "[1, 2]", "$F: expected an object, got an array of 2"},
      // enums
      {"bad layout", R"({"rotors": {"layout": "hex"}})", R"($F: rotors.layout: expected "x" or "plus", got "hex")"},
      {"enum as number", R"({"splitter": {"solver": 1}})", R"($F: splitter.solver: expected "fast" or "cgal", got 1)"},
      {"bad sensor kind", R"({"ring": {"sensors": [)" + sensor + R"(, "kind": "button"}]}})",
       R"($F: ring.sensors[0].kind: expected "push_button" or "force_sensor", got "button")"},
      {"bad preset", R"({"ring": {"preset": "paperr"}})", R"($F: ring.preset: expected "paper", got "paperr")"},
      // unknown keys
      {"unknown key", R"({"mas_kg": 1.6})", R"($F: mas_kg: unknown key (did you mean "mass_kg"?))"},
      {"nested unknown key", R"({"admittance": {"geofence": {"mn_W_m": [0, 0, 0]}}})",
       R"($F: admittance.geofence.mn_W_m: unknown key (did you mean "min_W_m"?))"},
      {"wrong case", R"({"tracker": {"k_p": 25}})", R"($F: tracker.k_p: unknown key (did you mean "K_p"?))"},
      {"unknown key, nothing close", R"({"rotors": {"colour": "red"}})",
       "$F: rotors.colour: unknown key (expected one of: layout, arm_length_m, k_f_N_per_radps2, "
       "k_m_Nm_per_radps2, motor_tau_s, omega_min_radps, omega_max_radps)"},
      {"unknown key in a sensor", ring_with(3, 1, R"("normal_B": [0, 1, 0], "normal": [0, 0, 1])"),
       R"($F: ring.sensors[1].normal: unknown key (did you mean "normal_B"?))"},
      // ranges
      {"negative mass", R"({"mass_kg": -1.5})", "$F: mass_kg: expected > 0, got -1.5"},
      {"zero mass", R"({"mass_kg": 0})", "$F: mass_kg: expected > 0, got 0"},
      {"absurd magnitude", R"({"mass_kg": 1e300})", "$F: mass_kg: expected <= 1e+06, got 1e+300"},
      {"zero normal", R"({"ring": {"sensors": [{"position_B_m": [0.34, 0, 0], "normal_B": [0, 0, 0]}]}})",
       "$F: ring.sensors[0].normal_B: expected a non-zero vector, got [0, 0, 0]"},
      {"missing normal", R"({"ring": {"sensors": [{"position_B_m": [0.34, 0, 0]}]}})",
       R"($F: ring.sensors[0]: missing required key "normal_B")"},
      {"required key misspelt", R"({"ring": {"sensors": [{"position_B_m": [0.34, 0, 0], "normal_b": [-1, 0, 0]}]}})",
       R"($F: ring.sensors[0]: missing required key "normal_B" ("normal_b" is there: a typo?))"},
      {"too many sensors", ring_with(17), "$F: ring.sensors: expected 1 to 16 sensors, got 17"},
      {"no sensors", R"({"ring": {"sensors": []}})", "$F: ring.sensors: expected 1 to 16 sensors, got 0"},
      {"sensors not a list", R"({"ring": {"sensors": {"s1": 1}}})",
       "$F: ring.sensors: expected an array of sensors, got an object"},
      {"too many bits", R"({"ring": {"sensors": [)" + sensor + R"(, "kind": "force_sensor", "bits": 17}]}})",
       "$F: ring.sensors[0].bits: expected <= 16, got 17"},
      {"bits on a push button", R"({"ring": {"sensors": [)" + sensor + R"(, "bits": 4}]}})",
       "$F: ring.sensors[0].bits: expected 1 for a push_button, got 4"},
      {"hysteresis above activation", R"({"ring": {"sensors": [)" + sensor + R"(, "hysteresis_N": 0.5}]}})",
       "$F: ring.sensors[0].hysteresis_N: expected < activation_N (0.5, the release threshold is their "
       "difference), got 0.5"},
      {"K_I element", R"({"observer": {"K_I": [5, 5, 5, 5, 5, -1]}})", "$F: observer.K_I[5]: expected > 0, got -1"},
      {"zero K_I", R"({"observer": {"K_I": 0}})", "$F: observer.K_I: expected > 0, got 0"},
      {"negative damping", R"({"admittance": {"delta_Nspm": [1, -1, 1]}})",
       "$F: admittance.delta_Nspm[1]: expected >= 0, got -1"},
      {"zero filter time", R"({"admittance": {"t_f_s": 0}})", "$F: admittance.t_f_s: expected > 0, got 0"},
      {"tilt beyond 90 degrees", R"({"tracker": {"max_tilt_rad": 2}})",
       "$F: tracker.max_tilt_rad: expected < 1.5708, got 2"},
      {"control rate too low", R"({"control_rate_Hz": 5})", "$F: control_rate_Hz: expected >= 10, got 5"},
      {"control rate too high", R"({"control_rate_Hz": 2e4})", "$F: control_rate_Hz: expected <= 10000, got 20000"},
      // consistency
      {"geofence inverted", R"({"admittance": {"geofence": {"min_W_m": [-5, -5, 0], "max_W_m": [-6, 5, 4]}}})",
       "$F: admittance.geofence.max_W_m[0]: expected > min_W_m[0] (-5), got -6"},
      {"motor speeds inverted", R"({"rotors": {"omega_min_radps": 900, "omega_max_radps": 100}})",
       "$F: rotors.omega_max_radps: expected > omega_min_radps (900), got 100"},
      {"cannot lift itself", R"({"rotors": {"k_f_N_per_radps2": 1e-6}})",
       "$F: rotors.omega_max_radps: expected a full thrust 4*k_f*omega_max^2 above the weight m*g = 15.696 N, "
       "got 3.24 N"},
      {"cannot descend", R"({"rotors": {"omega_min_radps": 600}})",
       "$F: rotors.omega_min_radps: expected an idle thrust 4*k_f*omega_min^2 below the weight m*g = 15.696 N, "
       "got 21.6 N"},
      {"not an inertia", R"({"inertia_diag_kgm2": [0.01, 0.01, 0.05]})",
       "$F: inertia_diag_kgm2: expected principal moments of a rigid body (each <= the sum of the other two), "
       "got [0.01, 0.01, 0.05]"},
      {"tube thicker than the ring", R"({"ring": {"tube_radius_m": 0.5}})",
       "$F: ring.tube_radius_m: expected < radius_m (0.34), got 0.5"},
      {"paper form with the fast solver", R"({"splitter": {"formulation": "paper"}})",
       R"($F: splitter.formulation: expected "reduced" with solver "fast" (only "cgal" solves the paper's form), got "paper")"},
      {"preset and sensors", R"({"ring": {"preset": "paper", "sensors": [)" + sensor + "}]}}",
       R"($F: ring.preset: expected either "preset" or "sensors", not both)"},
      {"radius without sensors", R"({"ring": {"radius_m": 0.5}})",
       R"($F: ring.radius_m: expected together with "preset" or "sensors" (a new radius moves the sensors), got 0.5)"},
      // JSON text
      {"invalid JSON", "{\n  \"mass_kg\": 1.6,\n  \"ring\" {}\n}",
       "$F:3:10: invalid JSON: syntax error while parsing object separator - unexpected '{'; expected ':'"},
      {"trailing comma", "{\"mass_kg\": 1.6,}",
       "$F:1:17: invalid JSON: syntax error while parsing object key - unexpected '}'; expected string literal"},
      {"empty file", "",
       "$F:1:1: invalid JSON: syntax error while parsing value - unexpected end of input; expected '[', '{', or a "
       "literal"},
      {"number overflow", "{\n\"mass_kg\": 1e999}", "$F:2:12: invalid JSON: number overflow parsing '1e999'"},
      {"duplicate key", R"({"ring": {"radius_m": 0.34, "radius_m": 0.5}})", "$F: ring.radius_m: duplicate key"},
      {"duplicate key in a list", ring_with(3, 1, R"("normal_B": [0, 1, 0], "kind": "push_button", "kind": "force_sensor")"),
       "$F: ring.sensors[1].kind: duplicate key"},
  };
}

TEST(VehicleParamsJson, MalformedConfigsGiveOneExactMessage) {
  const fs::path dir = scratch_dir("malformed");
  const std::vector<Malformed> cases = malformed_cases();
  EXPECT_GE(cases.size(), 20u);
  for (const Malformed& c : cases) {
    SCOPED_TRACE(c.label);
    const std::string path = write_file(dir / "x.json", c.text);
    const Result<VehicleParams> r = load_vehicle_params(path);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error(), replace_all(c.expected, "$F", path));
  }
}

TEST(VehicleParamsJson, FileErrorsNameTheFile) {
  const fs::path dir = scratch_dir("file-errors");
  const std::string missing = (dir / "no-such-vehicle.json").string();
  fs::remove(missing);
  EXPECT_EQ(load_vehicle_params(missing).error(), missing + ": cannot open: No such file or directory");
  EXPECT_EQ(load_vehicle_params(dir.string()).error(), dir.string() + ": cannot read: is a directory");
}

TEST(VehicleParamsJson, ValuesJsonTextCannotCarryAreRejectedToo) {
  // in-memory JSON (scenario overrides, the server's set_params) can hold NaN and infinity
  json j;
  j["mass_kg"] = std::nan("");
  EXPECT_EQ(vehicle_params_from_json(j, "set_params").error(), "set_params: mass_kg: expected a finite number, got nan");
  j = json::object();
  j["tracker"]["K_d"] = json::array({5.0, HUGE_VAL, 5.0});
  EXPECT_EQ(vehicle_params_from_json(j, "set_params").error(),
            "set_params: tracker.K_d[1]: expected a finite number, got inf");
}

TEST(VehicleParamsJson, ValidateChecksACompleteStruct) {
  const VehicleParams good = default_vehicle_params();
  EXPECT_EQ(validate_vehicle_params(good), "");
  {
    VehicleParams p = good;
    p.mass_kg = std::nan("");
    EXPECT_EQ(validate_vehicle_params(p), "mass_kg: expected a finite number, got nan");
  }
  {
    VehicleParams p = good;
    p.ring.sensors[4].normal_B = Vec3(2.0, 0.0, 0.0);  // the struct is not normalised for you
    EXPECT_EQ(validate_vehicle_params(p), "ring.sensors[4].normal_B: expected a unit vector, got [2, 0, 0]");
  }
  {
    VehicleParams p = good;
    p.arm_length_m = 0.3;  // rotors not re-derived
    EXPECT_EQ(validate_vehicle_params(p),
              "rotors: expected the rotors of rotors.layout and rotors.arm_length_m (rotor_layout()), got rotor 0 "
              "at [0.1767766952966369, 0.17677669529663687, 0]");
    p.rotors = rotor_layout(p.layout, p.arm_length_m);
    EXPECT_EQ(validate_vehicle_params(p), "");
  }
  {
    VehicleParams p = good;
    p.ring.sensors.resize(kMaxSensors + 1, p.ring.sensors[0]);
    EXPECT_EQ(validate_vehicle_params(p), "ring.sensors: expected 1 to 16 sensors, got 17");
    p.ring.sensors.clear();
    EXPECT_EQ(validate_vehicle_params(p), "ring.sensors: expected 1 to 16 sensors, got 0");
  }
  {
    VehicleParams p = good;
    p.splitter.solver = static_cast<SplitSolver>(7);
    EXPECT_EQ(validate_vehicle_params(p), R"(splitter.solver: expected "fast" or "cgal", got value 7)");
  }
}

}  // namespace
}  // namespace phui

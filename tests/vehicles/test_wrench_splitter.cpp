// WrenchSplitter (paper §5.2, PAPER-NOTES §2-4): the split of Λ̂_ext into disturbance and
// per-sensor interaction. The fast solver is checked against CGAL's exact solver (reduced
// and paper forms), against its own KKT conditions, and against the §7 experiments whose
// answers follow in closed form from the objective w‖Λ_dis‖² + Σ(f_i² + t_i²).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "engine/rng.hpp"
#include "tests/case_stride.hpp"
#include "vehicles/split_cgal_solver.hpp"
#include "vehicles/split_fast_solver.hpp"
#include "vehicles/wrench_splitter.hpp"

namespace phui {
namespace {

using test::case_stride;

constexpr double kDeg = kPi / 180.0;
constexpr double kW = 50.0;  // paper's weight (eq. 29)
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// ---- helpers ----

Vec6 wrench(const Vec3& F_H, const Vec3& tau_B) {
  Vec6 r;
  r << F_H, tau_B;
  return r;
}

SplitInput make_input(const Mat3& R_HB, const Vec6& r, const std::vector<int>& active,
                      const std::vector<int>& levels = {}) {
  SplitInput in;
  in.R_HB = R_HB;
  in.r = r;
  in.n_active = static_cast<int>(active.size());
  for (size_t i = 0; i < active.size(); ++i) {
    in.active[i] = active[i];
    in.level[i] = static_cast<uint8_t>(i < levels.size() ? levels[i] : 0);
  }
  return in;
}

SplitterParams params_for(SplitSolver solver, SplitFormulation formulation = SplitFormulation::Reduced) {
  SplitterParams p;
  p.w = kW;
  p.solver = solver;
  p.formulation = formulation;
  return p;
}

// R_B^H of a random attitude: roll/pitch with a tilt of at most max_tilt, any yaw, taken
// through R_B^W = R_z(ψ)R_y(θ)R_x(φ) and R_HB_of like the stack does.
Mat3 random_R_HB(Rng& rng, double max_tilt_rad) {
  while (true) {
    const double roll = rng.uniform(-max_tilt_rad, max_tilt_rad);
    const double pitch = rng.uniform(-max_tilt_rad, max_tilt_rad);
    const double yaw = rng.uniform(-kPi, kPi);
    const Mat3 R_WB = R_from_rpy(roll, pitch, yaw);
    if (std::acos(std::clamp(R_WB(2, 2), -1.0, 1.0)) <= max_tilt_rad) return R_HB_of(R_WB);
  }
}

// Random subset of n of the ring's sensors, ascending.
std::vector<int> random_subset(Rng& rng, int ring_size, int n) {
  std::vector<int> idx(ring_size);
  for (int i = 0; i < ring_size; ++i) idx[i] = i;
  for (int i = 0; i < n; ++i) std::swap(idx[i], idx[i + rng.next_u64() % (ring_size - i)]);
  idx.resize(n);
  std::sort(idx.begin(), idx.end());
  return idx;
}

// The paper ring with every sensor randomly a push button (random threshold) or an m-bit
// force sensor (random bits and quantum); levels for the active ones drawn at random.
struct RandomCase {
  RingParams ring;
  SplitInput input;
};

RandomCase random_paper_ring_case(Rng& rng, int n_active) {
  RandomCase c;
  c.ring = paper_ring();
  for (auto& s : c.ring.sensors) {
    if (rng.bernoulli(0.5)) {
      s.kind = SensorKind::PushButton;
      s.activation_N = rng.uniform(0.0, 1.5);
    } else {
      s.kind = SensorKind::ForceSensor;
      s.bits = 1 + static_cast<int>(rng.next_u64() % 4);
      s.quantum_N = rng.uniform(0.2, 1.0);
    }
  }
  const std::vector<int> active = random_subset(rng, 8, n_active);
  std::vector<int> levels;
  for (int idx : active) {
    const auto& s = c.ring.sensors[idx];
    levels.push_back(s.kind == SensorKind::ForceSensor ? static_cast<int>(rng.next_u64() % (1u << s.bits)) : 0);
  }
  const Vec3 F(rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-3, 3));
  const Vec3 tau(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
  c.input = make_input(random_R_HB(rng, 40.0 * kDeg), wrench(F, tau), active, levels);
  return c;
}

// A ring of n sensors placed anywhere in 3D with arbitrary unit normals (PAPER-NOTES §9):
// the p_i × N_i torque rows of G are then non-zero, unlike the planar radial paper ring.
RingParams random_3d_ring(Rng& rng, int n) {
  RingParams ring;
  for (int i = 0; i < n; ++i) {
    SensorParams s;
    s.position_B_m = Vec3(rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4), rng.uniform(-0.15, 0.15));
    s.normal_B = Vec3(rng.normal(), rng.normal(), rng.normal()).normalized();
    if (rng.bernoulli(0.5)) {
      s.activation_N = rng.uniform(0.0, 1.0);
    } else {
      s.kind = SensorKind::ForceSensor;
      s.bits = 1 + static_cast<int>(rng.next_u64() % 3);
      s.quantum_N = rng.uniform(0.2, 1.0);
    }
    ring.sensors.push_back(s);
  }
  return ring;
}

SplitInput random_input_for(Rng& rng, const RingParams& ring, int n_active) {
  const std::vector<int> active = random_subset(rng, static_cast<int>(ring.sensors.size()), n_active);
  std::vector<int> levels;
  for (int idx : active) {
    const auto& s = ring.sensors[idx];
    levels.push_back(s.kind == SensorKind::ForceSensor ? static_cast<int>(rng.next_u64() % (1u << s.bits)) : 0);
  }
  const Vec3 F(rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-3, 3));
  const Vec3 tau(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
  return make_input(random_R_HB(rng, 40.0 * kDeg), wrench(F, tau), active, levels);
}

SplitProblem build_ok(const RingParams& ring, const SplitterParams& params, const SplitInput& in) {
  SplitProblem problem;
  const SplitCheck check = build_split_problem(ring, params, in, problem);
  EXPECT_EQ(check.status, SplitStatus::Ok) << check.reason;
  return problem;
}

// |a − b| within 1e-8 relative to the larger, with an absolute floor of 1e-8 (N, N·m or
// objective units): the solvers are exact to ~1e-15, so this only forgives rounding.
::testing::AssertionResult close_rel(double a, double b, double rel = 1e-8, double floor = 1.0) {
  const double tol = rel * std::max({std::abs(a), std::abs(b), floor});
  if (std::abs(a - b) <= tol) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << a << " vs " << b << " (|diff| " << std::abs(a - b) << " > " << tol << ")";
}

// ∂(½·objective)/∂x_j = x_j − w g_jᵀ(r − Gx)
std::array<double, kMaxSplitVars> half_gradient(const SplitProblem& p, const std::array<double, kMaxSplitVars>& x) {
  Vec6 residual = p.r;
  for (int j = 0; j < p.n_vars(); ++j) residual -= p.G.col(j) * x[j];
  std::array<double, kMaxSplitVars> g{};
  for (int j = 0; j < p.n_vars(); ++j) g[j] = x[j] - p.w * p.G.col(j).dot(residual);
  return g;
}

bool result_is_finite(const SplitResult& r) {
  bool ok = r.F_dis_B.allFinite() && r.tau_dis_B.allFinite() && r.F_int_H.allFinite() &&
            r.tau_int_B.allFinite() && std::isfinite(r.objective);
  for (int i = 0; i < kMaxSensors; ++i) ok = ok && r.F_int_B[i].allFinite() && std::isfinite(r.tau_int_z_B[i]);
  return ok;
}

// ---- (a) fast == CGAL (reduced form) ----

TEST(WrenchSplitter, FastEqualsCgalReducedOnTenThousandRandomCases) {
  Rng rng(20170101);
  const SplitterParams params = params_for(SplitSolver::Fast);
  int cases_with_lower_active = 0, cases_with_upper_active = 0, cases_all_interior = 0;
  int max_iterations = 0;
  for (int c = 0; c < 10000; c += case_stride()) {
    const int n = 1 + static_cast<int>(rng.next_u64() % 8);
    const RandomCase rc = random_paper_ring_case(rng, n);
    const SplitProblem p = build_ok(rc.ring, params, rc.input);
    const SplitSolution fast = solve_split_fast(p);
    const SplitSolution cgal = solve_split_cgal_reduced(p);
    ASSERT_EQ(fast.status, SplitStatus::Ok) << "case " << c;
    ASSERT_EQ(cgal.status, SplitStatus::Ok) << "case " << c;
    ASSERT_TRUE(close_rel(fast.objective, cgal.objective)) << "objective, case " << c;
    bool lower = false, upper = false;
    for (int j = 0; j < p.n_vars(); ++j) {
      ASSERT_TRUE(close_rel(fast.x[j], cgal.x[j])) << "x[" << j << "], case " << c << ", N = " << n;
      lower = lower || cgal.x[j] == p.lower[j];
      upper = upper || cgal.x[j] == p.upper[j];
    }
    cases_with_lower_active += lower;
    cases_with_upper_active += upper;
    cases_all_interior += !lower && !upper;
    max_iterations = std::max(max_iterations, fast.iterations);
  }
  // the random set really exercises both kinds of bounds and the interior
  EXPECT_GT(cases_with_lower_active, 2000 / case_stride());
  EXPECT_GT(cases_with_upper_active, 1000 / case_stride());
  EXPECT_GT(cases_all_interior, 250 / case_stride());  // all f_i inside their bounds: rarer with many sensors
  EXPECT_LT(max_iterations, kFastSplitMaxIterations);
}

TEST(WrenchSplitter, FastEqualsCgalReducedOnSixteenSensorsIn3D) {
  // kMaxSensors active sensors with non-radial normals: 32 variables, coupled torque rows
  Rng rng(42);
  const SplitterParams params = params_for(SplitSolver::Fast);
  for (int c = 0; c < 200; c += case_stride()) {
    const RingParams ring = random_3d_ring(rng, kMaxSensors);
    const int n = c < 50 ? kMaxSensors : 1 + static_cast<int>(rng.next_u64() % kMaxSensors);
    const SplitInput in = random_input_for(rng, ring, n);
    const SplitProblem p = build_ok(ring, params, in);
    const SplitSolution fast = solve_split_fast(p);
    const SplitSolution cgal = solve_split_cgal_reduced(p);
    ASSERT_EQ(fast.status, SplitStatus::Ok);
    ASSERT_EQ(cgal.status, SplitStatus::Ok);
    ASSERT_TRUE(close_rel(fast.objective, cgal.objective)) << "case " << c;
    for (int j = 0; j < p.n_vars(); ++j) ASSERT_TRUE(close_rel(fast.x[j], cgal.x[j])) << "x[" << j << "], case " << c;
  }
}

// ---- (b) reduced form == paper form (eq. 36-37 with the corrected constraints) ----

TEST(WrenchSplitter, PaperFormReachesTheReducedOptimum) {
  Rng rng(1234);
  const SplitterParams params = params_for(SplitSolver::Cgal);
  const int kCases = 300;
  for (int c = 0; c < kCases; c += case_stride()) {
    // mostly small N (the paper form takes ~1 ms at N = 1 and ~100 ms at N = 8)
    const int n = c < 200 ? 1 + c % 2 : c < 280 ? 3 + c % 2 : c < 294 ? 5 + c % 3 : 8;
    const RandomCase rc = random_paper_ring_case(rng, n);
    const SplitProblem p = build_ok(rc.ring, params, rc.input);
    const SplitSolution reduced = solve_split_cgal_reduced(p);
    const PaperSplitSolution paper = solve_split_cgal_paper(p);
    ASSERT_EQ(reduced.status, SplitStatus::Ok);
    ASSERT_EQ(paper.status, SplitStatus::Ok) << "case " << c;
    ASSERT_TRUE(close_rel(paper.objective, reduced.objective)) << "objective, case " << c << ", N = " << n;

    // the paper solution has the structure of constraints 1-4 ...
    Vec3 F_H = p.R_HB * paper.lambda_dis_B.head<3>();
    Vec3 tau_B = paper.lambda_dis_B.tail<3>();
    double objective = kW * paper.lambda_dis_B.squaredNorm();
    for (int i = 0; i < n; ++i) {
      const Vec3 F_i = paper.lambda_int_B[i].head<3>();
      const Vec3 tau_i = paper.lambda_int_B[i].tail<3>();
      EXPECT_LE(p.N_B[i].cross(F_i).norm(), 1e-12 * (1.0 + F_i.norm())) << "F_int not along N, case " << c;
      EXPECT_LE(std::abs(tau_i.x()) + std::abs(tau_i.y()), 1e-15) << "case " << c;
      EXPECT_GE(p.N_B[i].dot(F_i), p.lower[2 * i] - 1e-12) << "case " << c;
      EXPECT_LE(p.N_B[i].dot(F_i), p.upper[2 * i] + 1e-12) << "case " << c;
      F_H += p.R_HB * F_i;
      tau_B += p.p_B_m[i].cross(F_i) + tau_i;
      objective += paper.lambda_int_B[i].squaredNorm();
    }
    EXPECT_LE((wrench(F_H, tau_B) - p.r).cwiseAbs().maxCoeff(), 1e-12 * (1.0 + p.r.norm())) << "A1 λ ≠ r";
    EXPECT_TRUE(close_rel(objective, paper.objective, 1e-12));
    // ... and the same (f_i, t_i) as the reduced form
    const SplitSolution as_x = solve_split_cgal(p, SplitFormulation::Paper);
    ASSERT_EQ(as_x.status, SplitStatus::Ok);
    for (int j = 0; j < p.n_vars(); ++j) {
      ASSERT_TRUE(close_rel(as_x.x[j], reduced.x[j])) << "x[" << j << "], case " << c << ", N = " << n;
    }
  }
}

// ---- (c) the §7 experiments, for every solver ----

struct SolverChoice {
  const char* name;
  SplitSolver solver;
  SplitFormulation formulation;
};

class WrenchSplitterSolvers : public ::testing::TestWithParam<SolverChoice> {
 protected:
  SplitterParams params() const { return params_for(GetParam().solver, GetParam().formulation); }
  SplitResult split(const SplitInput& in, const RingParams& ring = paper_ring()) const {
    return split_wrench(ring, params(), in);
  }
};

// Expectations in closed form. For one active sensor with G = [g, e6] (|g| = 1, and
// g ⊥ e6 on the planar radial ring) the objective w‖r − f g − t e6‖² + f² + t² separates:
//   f = clamp(w·(gᵀr)/(w + 1), bounds),   t = w·r6/(w + 1).

TEST_P(WrenchSplitterSolvers, HoverS3ExplainsTheHumanPushAsInteraction) {
  // §7: F_ext = (2, −2, 0) N in H, s3 (on +Y, pushing along −Y) active
  const SplitResult res = split(make_input(Mat3::Identity(), wrench(Vec3(2, -2, 0), Vec3::Zero()), {2}));
  ASSERT_EQ(res.status, SplitStatus::Ok);
  ASSERT_EQ(res.n_active, 1);
  EXPECT_EQ(res.sensor[0], 2);
  const double f = kW * 2.0 / (kW + 1.0);  // N_3·F = 2: 1.9608 N, the w weighting keeps 2/51
  EXPECT_LE((res.F_int_H - Vec3(0, -f, 0)).norm(), 1e-9);
  EXPECT_LE((res.F_int_B[0] - Vec3(0, -f, 0)).norm(), 1e-9);
  EXPECT_LE((res.F_dis_B - Vec3(2, -2 + f, 0)).norm(), 1e-9);  // ≈ (2, −0.039, 0)
  EXPECT_LE(res.tau_dis_B.norm(), 1e-9);
  EXPECT_LE(std::abs(res.tau_int_z_B[0]), 1e-9);
  EXPECT_LE(res.tau_int_B.norm(), 1e-9);
  const double objective = kW * (4.0 + (2.0 - f) * (2.0 - f)) + f * f;
  EXPECT_TRUE(close_rel(res.objective, objective, 1e-9));
}

TEST_P(WrenchSplitterSolvers, HoverS7AgainstTheForceHoldsTheActivationBound) {
  // §7 at 79 s: s7 (on −Y, pushing along +Y) pressed against F_ext = (2, −2, 0): the
  // unconstrained f = −1.96 N is below F_sa, so f = F_sa and the rest is disturbance
  const RingParams ring = paper_ring();
  const double F_sa = ring.sensors[6].activation_N;
  const SplitResult res = split(make_input(Mat3::Identity(), wrench(Vec3(2, -2, 0), Vec3::Zero()), {6}), ring);
  ASSERT_EQ(res.status, SplitStatus::Ok);
  EXPECT_EQ(res.F_int_B[0], F_sa * ring.sensors[6].normal_B);  // bound active: exact
  EXPECT_LE((res.F_int_H - Vec3(0, F_sa, 0)).norm(), 1e-12);
  EXPECT_LE((res.F_dis_B - Vec3(2, -2 - F_sa, 0)).norm(), 1e-9);
  EXPECT_LE(res.tau_dis_B.norm(), 1e-9);
}

TEST_P(WrenchSplitterSolvers, TwoNewtonPushAlongTheNormalOfS1S2S3UsesTheCorrectedConstraint) {
  // PAPER-NOTES §3: the literal eq. 34 caps f at F_sa for these normals (|F̂_int| = 0.10 N);
  // f_i ≥ F_sa gives 2·w/(w + 1) = 1.96 N of interaction, 2/(w + 1) = 0.04 N disturbance.
  const RingParams ring = paper_ring();
  const double f = 2.0 * kW / (kW + 1.0);
  for (int s : {0, 1, 2}) {
    for (const Mat3& R_HB : {Mat3(Mat3::Identity()), Mat3(Ry(0.3) * Rx(-0.2))}) {
      const Vec3 N = ring.sensors[s].normal_B;
      // a push along N at the sensor: torque p × N = 0 on the radial ring
      const SplitResult res = split(make_input(R_HB, wrench(R_HB * (2.0 * N), Vec3::Zero()), {s}), ring);
      ASSERT_EQ(res.status, SplitStatus::Ok);
      EXPECT_NEAR(res.F_int_B[0].norm(), f, 1e-9) << "s" << s + 1;
      EXPECT_NEAR(res.F_int_H.norm(), f, 1e-9) << "s" << s + 1;
      EXPECT_LE((res.F_int_B[0] - f * N).norm(), 1e-9);
      EXPECT_LE((res.F_dis_B - (2.0 - f) * N).norm(), 1e-9) << "s" << s + 1;
    }
  }
}

TEST_P(WrenchSplitterSolvers, NothingActiveIsAllDisturbance) {
  const Mat3 R_HB = Ry(0.2) * Rx(0.1);
  const Vec6 r = wrench(Vec3(2, -2, 0.5), Vec3(0.1, -0.2, 0.05));
  const SplitResult res = split(make_input(R_HB, r, {}));
  EXPECT_EQ(res.status, SplitStatus::NoneActive);
  EXPECT_EQ(res.n_active, 0);
  EXPECT_LE((R_HB * res.F_dis_B - r.head<3>()).norm(), 1e-12);  // F_dis^H = R_B^H F_dis^B (eq. 10)
  EXPECT_EQ(res.tau_dis_B, r.tail<3>());
  EXPECT_EQ(res.F_int_H, Vec3::Zero());
  EXPECT_NEAR(res.objective, kW * r.squaredNorm(), 1e-9);
}

TEST_P(WrenchSplitterSolvers, DegenerateInputIsAllDisturbanceFlaggedAndFinite) {
  const Mat3 R_HB = Ry(0.2) * Rx(0.1);
  const Vec6 r = wrench(Vec3(2, -2, 0.5), Vec3(0.1, -0.2, 0.05));
  const RingParams ring = paper_ring();

  // NaN in r: nothing can be trusted, zero wrench
  {
    Vec6 bad = r;
    bad[1] = kNaN;
    const SplitResult res = split(make_input(R_HB, bad, {2}));
    EXPECT_EQ(res.status, SplitStatus::Degenerate);
    EXPECT_TRUE(result_is_finite(res));
    EXPECT_EQ(res.F_dis_B, Vec3::Zero());
    EXPECT_EQ(res.tau_dis_B, Vec3::Zero());
  }
  // inf in R: the torque is still τ, the force cannot be rotated into B
  {
    Mat3 bad = R_HB;
    bad(0, 2) = kInf;
    const SplitResult res = split(make_input(bad, r, {2}));
    EXPECT_EQ(res.status, SplitStatus::Degenerate);
    EXPECT_TRUE(result_is_finite(res));
    EXPECT_EQ(res.tau_dis_B, r.tail<3>());
    EXPECT_EQ(res.F_dis_B, Vec3::Zero());
  }
  // absurd magnitude, and a matrix that is not a rotation
  {
    Vec6 huge = r;
    huge[0] = 1e12;
    const SplitResult res = split(make_input(R_HB, huge, {2}));
    EXPECT_EQ(res.status, SplitStatus::Degenerate);
    EXPECT_TRUE(result_is_finite(res));
    EXPECT_LE((R_HB * res.F_dis_B - huge.head<3>()).norm(), 1e-3);  // all disturbance
    EXPECT_EQ(res.F_int_H, Vec3::Zero());
    const SplitResult sheared = split(make_input(Mat3(R_HB * 1.1), r, {2}));
    EXPECT_EQ(sheared.status, SplitStatus::Degenerate);
    EXPECT_TRUE(result_is_finite(sheared));
  }
  // bad sensor sets: out of range, negative, duplicate, unsorted, too many
  for (const std::vector<int>& active :
       std::vector<std::vector<int>>{{8}, {-1}, {2, 2}, {3, 1}, {0, 1, 2, 3, 4, 5, 6, 7, 7}}) {
    const SplitResult res = split(make_input(R_HB, r, active));
    EXPECT_EQ(res.status, SplitStatus::Degenerate) << "active[0] = " << active[0];
    EXPECT_TRUE(result_is_finite(res));
    EXPECT_EQ(res.n_active, 0);
    EXPECT_EQ(res.tau_dis_B, r.tail<3>());
    EXPECT_LE((R_HB * res.F_dis_B - r.head<3>()).norm(), 1e-12);
  }
  {
    SplitInput in = make_input(R_HB, r, {2});
    in.n_active = -1;
    EXPECT_EQ(split(in).status, SplitStatus::Degenerate);
  }
  // bad ring data: a zero normal, a NaN threshold, a level above 2^bits − 1
  {
    RingParams bad_ring = ring;
    bad_ring.sensors[2].normal_B = Vec3::Zero();
    EXPECT_EQ(split(make_input(R_HB, r, {2}), bad_ring).status, SplitStatus::Degenerate);
    bad_ring = ring;
    bad_ring.sensors[2].activation_N = kNaN;
    EXPECT_EQ(split(make_input(R_HB, r, {2}), bad_ring).status, SplitStatus::Degenerate);
    bad_ring = ring;
    bad_ring.sensors[2].kind = SensorKind::ForceSensor;
    bad_ring.sensors[2].bits = 2;
    EXPECT_EQ(split(make_input(R_HB, r, {2}, {4}), bad_ring).status, SplitStatus::Degenerate);
    // a sensor that is not active may be broken: it is never looked at
    bad_ring = ring;
    bad_ring.sensors[5].normal_B = Vec3(kNaN, 0, 0);
    EXPECT_EQ(split(make_input(R_HB, r, {2}), bad_ring).status, SplitStatus::Ok);
  }
  // bad weight
  for (double w : {0.0, -1.0, kNaN, kInf}) {
    SplitterParams p = params();
    p.w = w;
    const SplitResult res = split_wrench(ring, p, make_input(R_HB, r, {2}));
    EXPECT_EQ(res.status, SplitStatus::Degenerate) << "w = " << w;
    EXPECT_TRUE(result_is_finite(res));
  }
}

TEST_P(WrenchSplitterSolvers, ForceSensorLevelsBoundTheInteraction) {
  // s3 as a 3-bit force sensor with Δ = 0.5 N; a 2 N push along its normal would give
  // f = 1.96 N unconstrained (see above). The reading's box decides:
  RingParams ring = paper_ring();
  ring.sensors[2].kind = SensorKind::ForceSensor;
  ring.sensors[2].bits = 3;
  ring.sensors[2].quantum_N = 0.5;
  const Vec3 N = ring.sensors[2].normal_B;
  const Vec6 r = wrench(2.0 * N, Vec3::Zero());
  const double f_free = 2.0 * kW / (kW + 1.0);
  struct Expect {
    int level;
    double f;
  };
  for (const Expect e : {Expect{0, 0.5},       // [0, Δ]: upper bound active
                         Expect{1, 1.0},       // [Δ, 2Δ]: upper bound active
                         Expect{3, f_free},    // [1.5, 2.0]: interior
                         Expect{5, 2.5},       // [2.5, 3.0]: lower bound active
                         Expect{7, 3.5}}) {    // top level (saturated): [3.5, ∞)
    const SplitResult res = split(make_input(Mat3::Identity(), r, {2}, {e.level}), ring);
    ASSERT_EQ(res.status, SplitStatus::Ok);
    EXPECT_NEAR(res.F_int_B[0].dot(N), e.f, 1e-9) << "level " << e.level;
    EXPECT_LE((res.F_dis_B - (2.0 - e.f) * N).norm(), 1e-9) << "level " << e.level;
  }
}

// ---- (d) a push between two buttons presses both (PAPER-NOTES §7) ----

TEST_P(WrenchSplitterSolvers, PushBetweenTwoButtonsReproducesTheResultant) {
  // 2 N toward the CoM at 22.5° (between s1 and s2), radial so no torque. By symmetry
  // f1 = f2 = f, and the normal equation ((1 + w) + w·c) f = w·(N_i·F) with c = N1·N2
  // = cos 45° and N_i·F = 2 cos 22.5° gives a resultant along the push of magnitude
  //   2 f cos 22.5° = 2w(1 + c) / (1 + w(1 + c)) = 1.977 N.
  const RingParams ring = paper_ring();
  const double c = std::cos(45.0 * kDeg);
  const Vec3 u = -Vec3(std::cos(22.5 * kDeg), std::sin(22.5 * kDeg), 0.0);
  const SplitResult res = split(make_input(Mat3::Identity(), wrench(2.0 * u, Vec3::Zero()), {0, 1}), ring);
  ASSERT_EQ(res.status, SplitStatus::Ok);
  const double f = kW * 2.0 * std::cos(22.5 * kDeg) / (1.0 + kW * (1.0 + c));
  EXPECT_NEAR(res.F_int_B[0].dot(ring.sensors[0].normal_B), f, 1e-9);
  EXPECT_NEAR(res.F_int_B[1].dot(ring.sensors[1].normal_B), f, 1e-9);
  const double magnitude = 2.0 * kW * (1.0 + c) / (1.0 + kW * (1.0 + c));
  EXPECT_LE((res.F_int_H - magnitude * u).norm(), 1e-9);
  EXPECT_LE((res.F_dis_B - (2.0 - magnitude) * u).norm(), 1e-9);
  EXPECT_LE(res.tau_dis_B.norm(), 1e-9);

  // Pushed at 10° from s1 and s2 demanding 1.5 N: s2's bound is active (f2 = 1.5) and
  // f1 = w N1·(F − f2 N2)/(w + 1) follows from s1's normal equation alone.
  RingParams stiff = ring;
  stiff.sensors[1].activation_N = 1.5;
  const Vec3 v = -Vec3(std::cos(10.0 * kDeg), std::sin(10.0 * kDeg), 0.0);
  const Vec3 F = 2.0 * v;
  const Vec3 N1 = ring.sensors[0].normal_B, N2 = ring.sensors[1].normal_B;
  const double f2 = 1.5;
  const double f1 = kW * N1.dot(F - f2 * N2) / (kW + 1.0);
  // the closed form is the optimum only if the bound really holds s2 (KKT sign):
  ASSERT_GT(f2 - kW * N2.dot(F - f1 * N1 - f2 * N2), 0.0);
  const SplitResult held = split(make_input(Mat3::Identity(), wrench(F, Vec3::Zero()), {0, 1}), stiff);
  ASSERT_EQ(held.status, SplitStatus::Ok);
  EXPECT_NEAR(held.F_int_B[0].dot(N1), f1, 1e-9);
  EXPECT_EQ(held.F_int_B[1], f2 * N2);
  EXPECT_LE((held.F_int_H - (f1 * N1 + f2 * N2)).norm(), 1e-9);
}

TEST_P(WrenchSplitterSolvers, DisturbanceAndInteractionAddUpToTheResidual) {
  // eq. 13: Λ_ext = J_dis Λ_dis + Σ J_i Λ_int_i, for any split the solver returns
  Rng rng(7);
  const SplitterParams p = params();
  const int cases = GetParam().formulation == SplitFormulation::Paper ? 30 : 300;
  for (int c = 0; c < cases; ++c) {
    const int n = 1 + static_cast<int>(rng.next_u64() % (GetParam().formulation == SplitFormulation::Paper ? 3 : 8));
    const RandomCase rc = random_paper_ring_case(rng, n);
    const SplitResult res = split_wrench(rc.ring, p, rc.input);
    ASSERT_EQ(res.status, SplitStatus::Ok);
    const Mat3& R = rc.input.R_HB;
    EXPECT_LE((R * res.F_dis_B + res.F_int_H - rc.input.r.head<3>()).norm(), 1e-12);
    EXPECT_LE((res.tau_dis_B + res.tau_int_B - rc.input.r.tail<3>()).norm(), 1e-12);
    for (int i = 0; i < n; ++i) {
      const Vec3 N = rc.ring.sensors[res.sensor[i]].normal_B;
      EXPECT_LE(res.F_int_B[i].cross(N).norm(), 1e-15 * (1.0 + res.F_int_B[i].norm()));
    }
  }
}

INSTANTIATE_TEST_SUITE_P(AllSolvers, WrenchSplitterSolvers,
                         ::testing::Values(SolverChoice{"Fast", SplitSolver::Fast, SplitFormulation::Reduced},
                                           SolverChoice{"CgalReduced", SplitSolver::Cgal, SplitFormulation::Reduced},
                                           SolverChoice{"CgalPaper", SplitSolver::Cgal, SplitFormulation::Paper}),
                         [](const ::testing::TestParamInfo<SolverChoice>& choice) { return std::string(choice.param.name); });

// ---- (e) the fast solver's optimality, independent of CGAL ----

TEST(WrenchSplitter, FastSolutionSatisfiesKktConditions) {
  // convex problem: feasibility + stationarity on free variables + the right gradient sign
  // at active bounds is necessary and sufficient for the (unique) optimum
  Rng rng(99);
  const SplitterParams params = params_for(SplitSolver::Fast);
  int at_bound = 0, interior = 0;
  for (int c = 0; c < 20000; ++c) {
    RingParams ring;
    SplitInput in;
    if (c % 2 == 0) {
      RandomCase rc = random_paper_ring_case(rng, 1 + static_cast<int>(rng.next_u64() % 8));
      ring = std::move(rc.ring);
      in = rc.input;
    } else {
      ring = random_3d_ring(rng, kMaxSensors);
      in = random_input_for(rng, ring, 1 + static_cast<int>(rng.next_u64() % kMaxSensors));
    }
    const SplitProblem p = build_ok(ring, params, in);
    const SplitSolution s = solve_split_fast(p);
    ASSERT_EQ(s.status, SplitStatus::Ok);
    const auto g = half_gradient(p, s.x);
    for (int j = 0; j < p.n_vars(); ++j) {
      ASSERT_GE(s.x[j], p.lower[j]);
      ASSERT_LE(s.x[j], p.upper[j]);
      // gradient scale: |x_j| + w|g_j||r − Gx|, a few N here
      const double tol = 1e-10 * (1.0 + std::abs(s.x[j]) + p.w * p.r.norm());
      if (s.x[j] == p.lower[j] && s.x[j] == p.upper[j]) continue;
      if (s.x[j] == p.lower[j]) {
        ASSERT_GE(g[j], -tol) << "case " << c << " x[" << j << "] at lower bound";
        ++at_bound;
      } else if (s.x[j] == p.upper[j]) {
        ASSERT_LE(g[j], tol) << "case " << c << " x[" << j << "] at upper bound";
        ++at_bound;
      } else {
        ASSERT_LE(std::abs(g[j]), tol) << "case " << c << " x[" << j << "] free";
        ++interior;
      }
    }
    EXPECT_TRUE(close_rel(s.objective, split_objective(p, s.x), 1e-14));
  }
  EXPECT_GT(at_bound, 10000);
  EXPECT_GT(interior, 10000);
}

TEST(WrenchSplitter, FastSolverIsDeterministic) {
  // the same input gives bit-identical output (no hidden state between calls)
  Rng rng(5);
  const SplitterParams params = params_for(SplitSolver::Fast);
  const RandomCase rc = random_paper_ring_case(rng, 8);
  const SplitResult a = split_wrench(rc.ring, params, rc.input);
  for (int k = 0; k < 50; ++k) split_wrench(rc.ring, params, random_paper_ring_case(rng, 5).input);
  const SplitResult b = split_wrench(rc.ring, params, rc.input);
  EXPECT_EQ(a.F_dis_B, b.F_dis_B);
  EXPECT_EQ(a.tau_dis_B, b.tau_dis_B);
  EXPECT_EQ(a.objective, b.objective);
  for (int i = 0; i < a.n_active; ++i) EXPECT_EQ(a.F_int_B[i], b.F_int_B[i]);
}

// assign_split_result writes only the entries below max(n_active) of both sides; over a
// sequence of splits with n_active going up and down (and failures) the kept result
// equals a whole copy in every entry, including the zeros beyond n_active.
TEST(WrenchSplitter, AssignSplitResultEqualsAWholeCopy) {
  Rng rng(42);
  const RingParams ring = random_3d_ring(rng, 8);
  const SplitterParams params = params_for(SplitSolver::Fast);
  SplitResult kept;
  for (int k = 0; k < 400; ++k) {
    const int n_active = static_cast<int>(rng.next_u64() % 9);
    SplitInput in = random_input_for(rng, ring, n_active);
    if (k % 37 == 0) in.r[0] = std::nan("");  // degenerate: all disturbance
    const SplitResult fresh = split_wrench(ring, params, in);
    assign_split_result(kept, fresh);
    ASSERT_EQ(kept.status, fresh.status);
    ASSERT_EQ(kept.n_active, fresh.n_active);
    ASSERT_EQ(kept.F_dis_B, fresh.F_dis_B);
    ASSERT_EQ(kept.tau_dis_B, fresh.tau_dis_B);
    ASSERT_EQ(kept.F_int_H, fresh.F_int_H);
    ASSERT_EQ(kept.tau_int_B, fresh.tau_int_B);
    ASSERT_EQ(kept.objective, fresh.objective);
    ASSERT_EQ(kept.iterations, fresh.iterations);
    for (int i = 0; i < kMaxSensors; ++i) {
      ASSERT_EQ(kept.sensor[i], fresh.sensor[i]) << "k " << k << " entry " << i;
      ASSERT_EQ(kept.F_int_B[i], fresh.F_int_B[i]) << "k " << k << " entry " << i;
      ASSERT_EQ(kept.tau_int_z_B[i], fresh.tau_int_z_B[i]) << "k " << k << " entry " << i;
    }
  }
}

}  // namespace
}  // namespace phui

#pragma once
// TrajectoryGenerator: the desired trajectory p_d(t), ṗ_d(t), p̈_d(t), ψ_d(t) of paper §3
// (the input of the admittance, eq. 39).
// (TrajectorySpec, start state, t) => desired state
//
// Every new trajectory starts from the current desired state (position, velocity and
// acceleration at the switching time), so p_d, ṗ_d and p̈_d stay continuous when a
// trajectory is replaced mid-flight. Building blocks: quintic (minimum-jerk) segments
// between two full states, and a circle whose angular speed is ramped up smoothly.
//   Hover      move to position_W_m along a quintic whose peak speed is speed_mps, hold.
//   Takeoff    quintic over duration_s from the start to (x_0, y_0, position_W_m.z), hold.
//   Land       quintic down to (x_0, y_0, 0) over max(duration_s, 1.875·z_0/speed_mps)
//              (peak descent speed <= speed_mps), then done.
//   Circle     centre position_W_m, diameter_m, tangential speed_mps, clockwise seen from
//              above or not. The circle is entered at the point nearest the current
//              position (a quintic brings the reference there at rest), then the angular
//              speed ramps from 0 to speed/radius with a smoothstep profile over
//              T_ramp = 1.5·speed / nominal_accel, so p̈_d is continuous and bounded by
//              the centripetal speed²/radius plus 1.5·speed/T_ramp tangentially.
//   Waypoints  rest-to-rest quintics through the points in order; a segment of length d
//              lasts 1.875·d/speed_mps (its peak speed is the cruise speed), and never
//              less than sqrt(5.78·d/nominal_accel) (its peak acceleration) or
//              min_segment_s.
// Transfers (Hover, Circle entry, Land, the first waypoint segment) start from a possibly
// moving state; their duration is the shortest (in steps of 10 %) for which the speed
// stays <= max(speed_mps, |ṗ_0|) and the acceleration <= max(nominal_accel, |p̈_0|)
// (checked on 65 samples). Takeoff uses duration_s as given.
// Yaw: ψ_d moves from the current desired yaw to yaw_rad (shortest way) along a quintic
// whose peak rate is max_yaw_rate, then holds.
// evaluate() is a pure function of t (const, allocation-free); set() allocates the plan.
#include <array>
#include <string>
#include <vector>

#include "vehicles/linalg.hpp"
#include "vehicles/trajectory_spec.hpp"

namespace phui {

struct DesiredState {
  Vec3 p_W_m = Vec3::Zero();
  Vec3 v_W_mps = Vec3::Zero();
  Vec3 a_W_mps2 = Vec3::Zero();
  double yaw_rad = 0.0;
  double yaw_rate_radps = 0.0;
  bool done = false;  // the trajectory has reached its end (Land: on the ground)
};

struct TrajectoryGeneratorParams {
  double nominal_accel_mps2 = 0.5;  // bounds the acceleration of transfers and ramps
  double min_segment_s = 0.5;       // shortest quintic segment
  double max_yaw_rate_radps = 0.5;  // peak yaw rate of a yaw change
};

inline constexpr int kMaxWaypoints = 1024;

// "" when the spec is usable, otherwise what is wrong with it ("circle: diameter_m must
// be > 0 (got -1)"). set() rejects what this rejects.
std::string validate_trajectory_spec(const TrajectorySpec& spec);

class TrajectoryGenerator {
 public:
  explicit TrajectoryGenerator(TrajectoryGeneratorParams params = {});

  // Hover at `state` (velocity and acceleration zeroed) from now on.
  void reset(const Vec3& p_W_m, double yaw_rad);

  // New trajectory from the current desired state at t_now_s. Returns "" or the error
  // (the current trajectory is then kept).
  std::string set(const TrajectorySpec& spec, double t_now_s);

  // Same, but starting from an explicit state (e.g. the measured position on the ground).
  std::string set_from(const TrajectorySpec& spec, double t_now_s, const DesiredState& start);

  DesiredState evaluate(double t_s) const;

  TrajectoryKind kind() const { return kind_; }

 private:
  struct Quintic {  // p(τ) = Σ c_k τ^k per axis, τ = t − t0 ∈ [0, T]
    double t0 = 0.0, T = 0.0;
    Eigen::Matrix<double, 3, 6> c = Eigen::Matrix<double, 3, 6>::Zero();
  };
  struct Circle {
    double t0 = 0.0;
    Vec3 centre = Vec3::Zero();
    double radius = 1.0, phase0 = 0.0, direction = 1.0, omega = 0.0, T_ramp = 1.0;
  };
  struct Yaw {
    double t0 = 0.0, T = 0.0;
    std::array<double, 6> c{};
  };

  static Quintic make_quintic(double t0, double T, const DesiredState& from, const Vec3& p1);
  double transfer_duration(const DesiredState& from, const Vec3& p1, double speed) const;

  TrajectoryGeneratorParams params_;
  TrajectoryKind kind_ = TrajectoryKind::Hover;
  std::vector<Quintic> segments_;  // consecutive, t0 ascending
  bool has_circle_ = false;        // the circle follows the last segment
  Circle circle_;
  bool ends_done_ = false;         // done once the last segment has ended (Land)
  Vec3 hold_p_W_m_ = Vec3::Zero(); // where the reference rests when no segment applies
  double t_start_ = 0.0;
  Yaw yaw_;
  double yaw_hold_ = 0.0;
};

}  // namespace phui

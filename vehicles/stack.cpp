// Stack: the paper's per-vehicle pipeline, one control tick (see stack.hpp).
// (Measurement, dt) => (Command, StackTelemetry)
//   1. ResidualObserver   (v, R, ω, wrench of the last interval)  => Λ̂_ext      §5.1
//   2. split_wrench       (Λ̂_ext, R_B^H, active sensors)          => Λ̂_dis, Λ̂_int_i §5.2
//   3. TrajectoryGenerator (t)                                    => p_d, ṗ_d, p̈_d, ψ_d
//   4. Admittance         (Σ R_B^W F̂_int_i^B, p_d…)               => p_a, ṗ_a, p̈_a  §6.1
//   5. GeometricTracker   (state, p_a…, R_B^W F̂_dis^B, τ̂_dis)     => ρ, τ          §6.2
//   6. mix                (ρ, τ)                                  => rotor speeds, achievable ρ, τ
//
// Modes:
// - Bad measurement (non-finite t/R/ω, non-finite p/v while pose_valid, R not a rotation,
//   n_sensors out of range, non-finite applied wrench) or dt <= 0: the last command is
//   held, kFlagBadMeasurement raised, no state is updated; the observer re-anchors its
//   momentum on the next good sample (it cannot integrate across the gap).
// - pose_valid false: p and v are not trusted (attitude and rates, from the IMU, are):
//   the observer is frozen (re-anchored when the pose returns), the reference is held at
//   rest, the tracker holds attitude and thrust with e_p = e_v = 0 (kFlagPoseInvalid).
// - Disarmed: zero rotor speeds, motors_enabled false, kFlagDisarmed. The observer keeps
//   running (subtracting the zero wrench the stopped rotors give), the reference follows
//   the measured position at rest and the tracker integrators stay at zero, so arming
//   starts from where the vehicle is.
// The observer subtracts the achievable (ρ, τ) of the previous command (held over the
// interval), or with ObserverParams::use_measured_wrench the mean of the previous and the
// current Measurement::applied when the backend provides it.
// split_solve_time_us is wall-clock time (std::chrono::steady_clock) around the splitter
// call only (0 when no sensor is active: nothing is solved): it is the one
// non-deterministic output and must stay out of any hash.
// Profiling (set_stage_times): with an accumulator set, each stage's steady_clock time is
// added to it; nothing else changes (off by default; read only by profilers, never hashed).
// No heap allocation in step().
#include "vehicles/stack.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "vehicles/admittance.hpp"
#include "vehicles/geometric_tracker.hpp"
#include "vehicles/mixer.hpp"
#include "vehicles/prefetch.hpp"
#include "vehicles/residual_observer.hpp"
#include "vehicles/trajectory_generator.hpp"
#include "vehicles/wrench_splitter.hpp"

namespace phui {

namespace {

bool measurement_ok(const Measurement& m) {
  if (!std::isfinite(m.t_s) || !all_finite(m.R_WB) || !all_finite(m.omega_B_radps)) return false;
  if (m.pose_valid && (!all_finite(m.p_W_m) || !all_finite(m.v_W_mps))) return false;
  if (orthonormality_error(m.R_WB) > 1e-3) return false;
  if (m.R_WB.determinant() < 0.5) return false;
  if (m.n_sensors < 0 || m.n_sensors > kMaxSensors) return false;
  if (m.applied.valid && (!std::isfinite(m.applied.thrust_N) || !all_finite(m.applied.torque_B_Nm)))
    return false;
  return true;
}

// Adds the time since the last mark to a stage of StackStageTimes (nothing when off).
class StageClock {
 public:
  explicit StageClock(StackStageTimes* out) : out_(out) {
    if (out_) last_ = std::chrono::steady_clock::now();
  }
  void mark(StackStageTimes::Stage stage) {
    if (!out_) return;
    const auto now = std::chrono::steady_clock::now();
    out_->ns[stage] += std::chrono::duration_cast<std::chrono::nanoseconds>(now - last_).count();
    last_ = now;
  }
  void tick() {
    if (out_) ++out_->ticks;
  }

 private:
  StackStageTimes* out_;
  std::chrono::steady_clock::time_point last_{};
};

AdmittanceInput desired_input(const DesiredState& d, const Vec3& F_int_W) {
  AdmittanceInput in;
  in.F_int_W_N = F_int_W;
  in.p_d_W_m = d.p_W_m;
  in.v_d_W_mps = d.v_W_mps;
  in.a_d_W_mps2 = d.a_W_mps2;
  return in;
}

}  // namespace

struct alignas(64) Stack::Impl {
  std::shared_ptr<const VehicleModel> model;  // params and mixer, shared by identical vehicles
  ResidualObserver observer;
  TrajectoryGenerator trajectory;
  Admittance admittance;
  GeometricTracker tracker;
  Command command;
  bool armed = false;
  bool initialised = false;           // reset() has seen a usable measurement
  bool observer_needs_anchor = false;  // a gap: take the next sample as momentum reference
  double thrust_achievable_N = 0.0;    // (ρ, τ) the current command produces (mixer output)
  Vec3 torque_achievable_B_Nm = Vec3::Zero();
  AppliedWrench applied_prev;
  bool have_pose = false;              // last_p/last_R hold a measured pose
  Vec3 last_p_W_m = Vec3::Zero();
  Mat3 last_R_WB = Mat3::Identity();   // its yaw is taken when needed (set_trajectory)
  StackStageTimes* stage_times = nullptr;  // profiling hook (set_stage_times)
  StackTelemetry own_telemetry;  // last: step(m, dt)'s; not touched by step(m, dt, out)

  explicit Impl(std::shared_ptr<const VehicleModel> m) : model(std::move(m)) {}

  const VehicleParams& params() const { return model->params; }

  ObserverInput observer_input(const Measurement& m) const {
    ObserverInput in;
    in.v_W_mps = m.pose_valid ? m.v_W_mps : Vec3::Zero();
    in.R_WB = m.R_WB;
    in.omega_B_radps = m.omega_B_radps;
    if (params().observer.use_measured_wrench && m.applied.valid) {
      const AppliedWrench& prev = applied_prev.valid ? applied_prev : m.applied;
      in.thrust_N = 0.5 * (prev.thrust_N + m.applied.thrust_N);
      in.torque_B_Nm = 0.5 * (prev.torque_B_Nm + m.applied.torque_B_Nm);
    } else {
      in.thrust_N = thrust_achievable_N;
      in.torque_B_Nm = torque_achievable_B_Nm;
    }
    return in;
  }

  void reset(const Measurement& m) {
    if (!measurement_ok(m) || !m.pose_valid) {
      initialised = false;
      return;
    }
    // the wrench acting now: what the backend measures, else the current command's
    if (m.applied.valid) {
      thrust_achievable_N = m.applied.thrust_N;
      torque_achievable_B_Nm = m.applied.torque_B_Nm;
    }
    applied_prev = m.applied;
    observer.reset(params(), observer_input(m));  // r = 0, Q(0) = momentum now (eq. 20)
    trajectory.reset(m.p_W_m, yaw_of(m.R_WB));
    admittance.reset(m.p_W_m, Vec3::Zero(), desired_input(trajectory.evaluate(m.t_s), Vec3::Zero()));
    tracker.reset();
    observer_needs_anchor = false;
    initialised = true;
    have_pose = true;
    last_p_W_m = m.p_W_m;
    last_R_WB = m.R_WB;
  }

  const Command& step(const Measurement& m, double dt_s, StackTelemetry& tel) {
    const bool good = measurement_ok(m) && dt_s > 0.0 && std::isfinite(dt_s);
    if (good && !initialised) reset(m);
    if (!good || !initialised) {
      // hold the last safe command; nothing else changes
      tel.t_s = std::isfinite(m.t_s) ? m.t_s : tel.t_s;
      tel.flags = (good ? kFlagPoseInvalid : kFlagBadMeasurement) | (armed ? 0u : kFlagDisarmed);
      observer_needs_anchor = true;
      return command;
    }
    StageClock clock(stage_times);
    clock.tick();
    uint32_t flags = 0;
    tel.t_s = m.t_s;
    const Mat3 R_HB = R_HB_of(m.R_WB);  // R_B^H = R_z(ψ)ᵀ R_B^W

    // 1. residual observer (§5.1)
    const ObserverInput obs_in = observer_input(m);
    if (m.pose_valid) {
      if (observer_needs_anchor) {
        observer.reanchor(params(), obs_in);
        observer_needs_anchor = false;
      } else {
        observer.step(params(), obs_in, dt_s);
      }
      have_pose = true;
      last_p_W_m = m.p_W_m;
      last_R_WB = m.R_WB;
    } else {
      flags |= kFlagPoseInvalid;
      observer_needs_anchor = true;
    }
    applied_prev = m.applied;
    tel.residual = observer.estimate();
    clock.mark(StackStageTimes::kObserver);

    // 2. wrench split (§5.2)
    SplitInput split_in;
    split_in.r = tel.residual;
    split_in.R_HB = R_HB;
    const int n_ring = std::min<int>(std::min<int>(m.n_sensors, static_cast<int>(params().ring.sensors.size())),
                                     kMaxSensors);
    for (int i = 0; i < n_ring; ++i) {
      if (!m.ring[i].active) continue;
      split_in.active[split_in.n_active] = i;
      split_in.level[split_in.n_active] = m.ring[i].level;
      ++split_in.n_active;
    }
    const bool timed = split_in.n_active > 0;  // nothing pressed: nothing solved, nothing to time
    const auto t0 = timed ? std::chrono::steady_clock::now() : std::chrono::steady_clock::time_point{};
    assign_split_result(tel.split, split_wrench(params().ring, params().splitter, split_in));
    tel.split_solve_time_us =
        timed ? std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() : 0.0;
    if (tel.split.status == SplitStatus::Degenerate || tel.split.status == SplitStatus::SolverFailure)
      flags |= kFlagSplitFallback;
    Vec3 F_int_B = Vec3::Zero();
    for (int i = 0; i < tel.split.n_active && i < kMaxSensors; ++i) F_int_B += tel.split.F_int_B[i];
    tel.F_int_W = m.R_WB * F_int_B;                // Σ R_B^W F̂_int_i^B (eq. 38)
    tel.F_dis_W = m.R_WB * tel.split.F_dis_B;      // R_z(ψ) R_B^H F̂_dis^B = R_B^W F̂_dis^B
    clock.mark(StackStageTimes::kSplit);

    // 3. desired trajectory
    const DesiredState desired = trajectory.evaluate(m.t_s);
    tel.p_d_W = desired.p_W_m;
    tel.v_d_W = desired.v_W_mps;
    tel.a_d_W = desired.a_W_mps2;
    tel.yaw_d_rad = desired.yaw_rad;
    tel.trajectory_done = desired.done;
    clock.mark(StackStageTimes::kTrajectory);

    // 4. admittance (§6.1)
    const AdmittanceInput adm_in = desired_input(desired, tel.F_int_W);
    const AdmittanceOutput* adm;
    if (!armed) {
      adm = m.pose_valid ? &admittance.follow(m.p_W_m, adm_in) : &admittance.hold(adm_in);
    } else if (!m.pose_valid) {
      adm = &admittance.hold(adm_in);
    } else {
      adm = &admittance.step(params().admittance, adm_in, dt_s);
      if (adm->limited) flags |= kFlagReferenceLimited;
    }
    tel.F_a_W = adm->F_a_W_N;
    tel.p_a_W = adm->p_a_W_m;
    tel.v_a_W = adm->v_a_W_mps;
    tel.a_a_W = adm->a_a_W_mps2;
    clock.mark(StackStageTimes::kAdmittance);

    // 5. geometric tracker (§6.2)
    if (!armed) tracker.reset();
    TrackerInput trk_in;
    trk_in.p_W_m = m.p_W_m;
    trk_in.v_W_mps = m.v_W_mps;
    trk_in.R_WB = m.R_WB;
    trk_in.omega_B_radps = m.omega_B_radps;
    trk_in.p_a_W_m = adm->p_a_W_m;
    trk_in.v_a_W_mps = adm->v_a_W_mps;
    trk_in.a_a_W_mps2 = adm->a_a_W_mps2;
    trk_in.yaw_d_rad = desired.yaw_rad;
    trk_in.F_dis_W_N = tel.F_dis_W;
    trk_in.tau_dis_B_Nm = tel.split.tau_dis_B;
    trk_in.position_valid = m.pose_valid;
    trk_in.integrate = armed;
    const TrackerOutput trk = tracker.step(params(), trk_in, dt_s);
    if (trk.tilt_limited) flags |= kFlagTiltLimited;
    if (trk.integrator_clamped) flags |= kFlagIntegratorClamped;
    tel.e_p_W = trk.e_p_W_m;
    tel.e_v_W = trk.e_v_W_mps;
    tel.e_R = trk.e_R;
    tel.e_omega = trk.e_omega_radps;
    tel.f_d_W = trk.f_d_W_N;
    tel.R_WB_desired = trk.R_WB_desired;
    tel.thrust_cmd_N = trk.thrust_N;
    tel.torque_cmd_B_Nm = trk.torque_B_Nm;
    clock.mark(StackStageTimes::kTracker);

    // 6. mixer
    if (armed) {
      const MixerOutput mixed = mix(model->mixer, trk.thrust_N, trk.torque_B_Nm);
      if (mixed.saturated) flags |= kFlagMixerSaturated;
      command.rotor_speed_radps = mixed.rotor_speed_radps;
      command.thrust_N = mixed.thrust_N;
      command.torque_B_Nm = mixed.torque_B_Nm;
      command.motors_enabled = true;
    } else {
      flags |= kFlagDisarmed;
      command.rotor_speed_radps.fill(0.0);
      command.thrust_N = 0.0;
      command.torque_B_Nm.setZero();
      command.motors_enabled = false;
    }
    command.R_WB_desired = trk.R_WB_desired;
    command.omega_B_desired_radps = trk.omega_B_desired_radps;
    thrust_achievable_N = command.thrust_N;
    torque_achievable_B_Nm = command.torque_B_Nm;

    tel.rotor_speed_radps = command.rotor_speed_radps;
    tel.thrust_mixed_N = command.thrust_N;
    tel.torque_mixed_B_Nm = command.torque_B_Nm;
    tel.flags = flags;
    clock.mark(StackStageTimes::kMixer);
    return command;
  }
};

Stack::Stack(const VehicleParams& params) : Stack(std::make_shared<const VehicleModel>(params)) {}
Stack::Stack(std::shared_ptr<const VehicleModel> model) {
  if (!model) throw std::invalid_argument("Stack: null VehicleModel");
  impl_ = std::make_unique<Impl>(std::move(model));
}
Stack::~Stack() = default;
Stack::Stack(Stack&&) noexcept = default;
Stack& Stack::operator=(Stack&&) noexcept = default;

void Stack::reset(const Measurement& m) { impl_->reset(m); }

const Command& Stack::step(const Measurement& m, double dt_s) { return impl_->step(m, dt_s, impl_->own_telemetry); }
const Command& Stack::step(const Measurement& m, double dt_s, StackTelemetry& out) { return impl_->step(m, dt_s, out); }

void Stack::set_trajectory(const TrajectorySpec& spec, double t_now_s) {
  Impl& s = *impl_;
  if (!s.armed && s.have_pose) {
    // on the ground / disarmed: start from where the vehicle is, at rest
    DesiredState start;
    start.p_W_m = s.last_p_W_m;
    start.yaw_rad = yaw_of(s.last_R_WB);
    s.trajectory.set_from(spec, t_now_s, start);
  } else {
    s.trajectory.set(spec, t_now_s);
  }
  // an invalid spec is ignored (the current trajectory is kept): callers validate it
  // first with validate_trajectory_spec(). The reference stays where it is: a new
  // trajectory starts at the current desired state (continuous), and when disarmed the
  // desired state may jump to the measured pose, so the deviation is re-expressed.
  s.admittance.rebase(desired_input(s.trajectory.evaluate(t_now_s), Vec3::Zero()));
}

void Stack::set_params(const VehicleParams& params) { impl_->model = std::make_shared<const VehicleModel>(params); }

void Stack::set_model(std::shared_ptr<const VehicleModel> model) {
  if (model) impl_->model = std::move(model);
}

void Stack::set_stage_times(StackStageTimes* times) { impl_->stage_times = times; }

void Stack::set_armed(bool armed) {
  if (armed && !impl_->armed) impl_->tracker.reset();
  impl_->armed = armed;
}

bool Stack::armed() const { return impl_->armed; }
const VehicleParams& Stack::params() const { return impl_->model->params; }
const std::shared_ptr<const VehicleModel>& Stack::model() const { return impl_->model; }
const StackTelemetry& Stack::telemetry() const { return impl_->own_telemetry; }
std::span<const std::byte> Stack::state_memory() const {
  return {reinterpret_cast<const std::byte*>(impl_.get()), sizeof(Impl)};
}

void Stack::prefetch() const {
  const Impl* impl = impl_.get();
  prefetch_range(impl, &impl->own_telemetry);  // the World's ticks write their telemetry elsewhere
}
const Command& Stack::command() const { return impl_->command; }

}  // namespace phui

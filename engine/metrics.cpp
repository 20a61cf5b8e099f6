// RunMetrics: streaming accumulation of the run's scores (definitions in metrics.hpp).
#include "engine/metrics.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <utility>

#include "engine/telemetry_signals.hpp"

namespace phui {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// estimate − truth pairs scored by RMSE, in this order (3 axes each)
enum RmseQuantity { kFext = 0, kTauExt, kFint, kFdis, kTauDis, kNumRmse };
constexpr const char* kRmseNames[kNumRmse] = {"F_ext_H", "tau_ext_B", "F_int_H", "F_dis_H", "tau_dis_B"};
constexpr const char* kAxisNames[3] = {"x", "y", "z"};

struct FlagName {
  uint32_t bit;
  const char* name;
};
constexpr FlagName kFlagNames[] = {
    {kFlagBadMeasurement, "bad_measurement"}, {kFlagSplitFallback, "split_fallback"},
    {kFlagReferenceLimited, "reference_limited"}, {kFlagMixerSaturated, "mixer_saturated"},
    {kFlagTiltLimited, "tilt_limited"}, {kFlagIntegratorClamped, "integrator_clamped"},
    {kFlagDisarmed, "disarmed"}, {kFlagPoseInvalid, "pose_invalid"}};
constexpr int kNumFlags = static_cast<int>(std::size(kFlagNames));
constexpr int kNumStatus = 4;  // SplitStatus values

// distance of p outside the box (0 inside)
double outside_distance(const Box3& box, const Vec3& p) {
  const Vec3 below = (box.min_W_m - p).cwiseMax(0.0);
  const Vec3 above = (p - box.max_W_m).cwiseMax(0.0);
  return (below + above).norm();
}

double tilt_deg(const Mat3& R_WB) {
  return std::acos(std::clamp(R_WB(2, 2), -1.0, 1.0)) * 180.0 / kPi;
}

// the stack's F̂_dis in H (R_z(ψ)ᵀ R_B^W F̂_dis^B, with the attitude the stack measured)
Vec3 F_dis_H_of(const VehicleSnapshot& s) { return R_WH_of(s.measurement.R_WB).transpose() * s.telemetry.F_dis_W; }

bool stack_outputs_finite(const VehicleSnapshot& s) {
  const StackTelemetry& t = s.telemetry;
  bool ok = all_finite(t.residual) && all_finite(t.split.F_int_H) && all_finite(t.split.F_dis_B) &&
            all_finite(t.split.tau_dis_B) && all_finite(t.F_a_W) && all_finite(t.p_a_W) && all_finite(t.v_a_W) &&
            all_finite(t.a_a_W) && all_finite(t.f_d_W) && all_finite(t.torque_cmd_B_Nm) &&
            std::isfinite(t.thrust_cmd_N) && all_finite(s.p_W_m) && all_finite(s.v_W_mps);
  for (double w : s.command.rotor_speed_radps) ok = ok && std::isfinite(w);
  return ok;
}

}  // namespace

// ---- per vehicle ----------------------------------------------------------------------------

struct RunMetrics::VehicleMetrics {
  std::string name;
  VehicleId id;
  int n_sensors = 0;
  std::array<double, kMaxSensors> activation_N{};
  Box3 geofence;
  std::vector<TelemetrySignal> signals;

  // RMSE
  std::array<std::array<double, 3>, kNumRmse> sq_err{};
  int64_t rmse_ticks = 0;

  // tracking
  double max_err_p_a = 0.0, sq_err_p_a = 0.0;
  double max_err_p_d = 0.0, sq_err_p_d = 0.0;
  int64_t ticks = 0;

  // solver and flags
  std::array<int64_t, kNumStatus> status_count{};
  int64_t active_ticks = 0, iterations_sum = 0;
  int max_iterations = 0;
  std::vector<float> solve_time_us;
  std::array<int64_t, kNumFlags> flag_count{};
  int64_t nonfinite_ticks = 0;

  // state
  int64_t geofence_exit_ticks = 0;
  double geofence_max_exit_m = 0.0;
  double min_z_m = kInf, max_tilt_deg = 0.0, max_speed_mps = 0.0;

  // vehicle–vehicle bumps: episodes of another vehicle touching the ring hard enough to
  // press a button (gaps < contact_merge_gap_s bridged), and whether the split saw them
  int64_t bumps = 0, bumps_detected = 0;
  bool bump_detected = false;   // the current (last) bump was reported by the split
  double last_bump_t = -kInf;

  // contacts (truth side every step, stack side at control ticks)
  std::vector<ContactRecord> contacts;
  bool open = false;               // a contact is in progress (possibly in a short gap)
  double last_raw_t = -kInf;       // last step where the contact criterion held
  Vec3 direction_sum = Vec3::Zero();
  Vec3 p_start = Vec3::Zero();     // p − p_d when the current contact started
  uint64_t avatar_slots_seen = 0;  // avatars already named in the current contact
  // samples of a gap inside an open contact: merged into "during" if it resumes, else "after"
  double gap_max_dev = 0.0, gap_last_above_t = kNaN;
  bool gap_now_above = false;
  // after window of the last closed contact
  bool after_open = false;
  double after_last_above_t = kNaN;  // last control tick above the recovery threshold
  bool after_now_above = false;      // the latest control tick was above it
  bool displacement_open = false;
  double displacement_until_t = 0.0;
  // ring buffer of (t, |p − p_d|) at control ticks, for final offsets
  std::vector<std::pair<double, double>> dev_history;
  size_t dev_head = 0, dev_size = 0;

  ContactRecord* current() { return contacts.empty() ? nullptr : &contacts.back(); }

  // closes the after window of the current contact at time t
  void close_after_window(double t, double final_window_s) {
    ContactRecord& r = *current();
    r.after_window_s = t - r.t_end_s;
    r.recovery_s = after_now_above ? kInf : std::isnan(after_last_above_t) ? 0.0 : after_last_above_t - r.t_end_s;
    r.final_offset_m = mean_dev(r.t_end_s, t, final_window_s);
    after_open = false;
  }

  void push_dev(double t, double dev) {
    if (dev_history.empty()) return;
    const size_t cap = dev_history.size();
    dev_history[(dev_head + dev_size) % cap] = {t, dev};
    if (dev_size < cap) ++dev_size; else dev_head = (dev_head + 1) % cap;
  }
  // mean |p − p_d| over [max(from, to − window), to]
  double mean_dev(double from, double to, double window) const {
    double sum = 0.0;
    int n = 0;
    const double lo = std::max(from, to - window);
    for (size_t k = 0; k < dev_size; ++k) {
      const auto& [t, d] = dev_history[(dev_head + k) % dev_history.size()];
      if (t >= lo - 1e-12 && t <= to + 1e-12) sum += d, ++n;
    }
    return n ? sum / n : kNaN;
  }
};

struct RunMetrics::Window {
  int vehicle = -1;
  const TelemetrySignal* signal = nullptr;  // into the vehicle's table
  WindowStat stat = WindowStat::Mean;
  double from_s = 0.0, to_s = kInf;
  int64_t n = 0;
  double sum = 0.0, sum_sq = 0.0, min = kInf, max = -kInf, max_abs = 0.0;
};

RunMetrics::RunMetrics(const MetricsParams& params) : params_(params) {}
RunMetrics::~RunMetrics() = default;
RunMetrics::RunMetrics(RunMetrics&&) noexcept = default;
RunMetrics& RunMetrics::operator=(RunMetrics&&) noexcept = default;

void RunMetrics::add_vehicle(const World& world, VehicleId id) {
  const VehicleSnapshot& s = world.vehicle(id);
  const VehicleDef& def = world.vehicle_def(id);
  auto v = std::make_unique<VehicleMetrics>();
  v->name = s.name;
  v->id = id;
  v->n_sensors = static_cast<int>(def.nominal.ring.sensors.size());
  for (int i = 0; i < v->n_sensors && i < kMaxSensors; ++i) v->activation_N[i] = def.nominal.ring.sensors[i].activation_N;
  v->geofence = def.nominal.admittance.geofence;
  v->signals = telemetry_signals(v->n_sensors);
  const double rate = def.nominal.control_rate_Hz;
  v->dev_history.resize(static_cast<size_t>(std::ceil(params_.final_offset_window_s * rate)) + 4);
  vehicles_.push_back(std::move(v));
}

Result<WindowId> RunMetrics::add_window(const std::string& vehicle, const std::string& signal, WindowStat stat,
                                        double from_s, double to_s) {
  for (size_t i = 0; i < vehicles_.size(); ++i) {
    if (vehicles_[i]->name != vehicle) continue;
    const TelemetrySignal* sig = find_telemetry_signal(vehicles_[i]->signals, signal);
    if (!sig) return Result<WindowId>::failure("unknown signal \"" + signal + "\" for vehicle \"" + vehicle + "\"");
    auto w = std::make_unique<Window>();
    w->vehicle = static_cast<int>(i);
    w->signal = sig;
    w->stat = stat;
    w->from_s = from_s;
    w->to_s = to_s;
    windows_.push_back(std::move(w));
    return WindowId{static_cast<int>(windows_.size()) - 1};
  }
  return Result<WindowId>::failure("unknown vehicle \"" + vehicle + "\"");
}

void RunMetrics::on_step(const World& world) {
  const double merge_gap = params_.contact_merge_gap_s;
  for (size_t vi = 0; vi < vehicles_.size(); ++vi) {
    VehicleMetrics& v = *vehicles_[vi];
    const VehicleSnapshot* sp = world.find_vehicle(v.id);
    if (!sp) continue;  // removed
    const VehicleSnapshot& s = *sp;
    const double t = s.t_s;

    // ---- truth side, every physics step: contact episodes ----
    bool avatar_touch = false, vehicle_touch = false;
    uint64_t avatar_slots = 0;  // bit k: avatar slot k touches
    for (int c = 0; c < s.n_contacts && c < kMaxContactsPerVehicle; ++c) {
      const VehicleContact& vc = s.contacts[c];
      if (vc.partner.kind == ContactPartnerKind::Avatar && (vc.on_ring || vc.grip)) {
        avatar_touch = true;
        if (vc.partner.avatar.index >= 0 && vc.partner.avatar.index < 64) avatar_slots |= 1ull << vc.partner.avatar.index;
      }
      if (vc.partner.kind == ContactPartnerKind::Vehicle && vc.on_ring) vehicle_touch = true;
    }
    uint32_t pressed = 0;
    for (int i = 0; i < v.n_sensors && i < kMaxSensors; ++i)
      if (s.ring_force_N[i] > v.activation_N[i]) pressed |= 1u << i;
    const bool raw = avatar_touch && pressed != 0;

    if (vehicle_touch && pressed != 0) {
      if (t - v.last_bump_t > merge_gap) {
        ++v.bumps;
        v.bump_detected = false;
      }
      v.last_bump_t = t;
    }

    if (raw) {
      if (!v.open) {
        // a new contact: the previous one's after window ends here
        if (v.after_open) v.close_after_window(t, params_.final_offset_window_s);
        v.displacement_open = false;  // frozen at its last sample
        ContactRecord r;
        r.t_start_s = t;
        r.t_end_s = t;
        v.contacts.push_back(std::move(r));
        v.open = true;
        v.direction_sum.setZero();
        v.p_start = s.p_W_m - s.telemetry.p_d_W;  // deviation from p_d (the stack's last tick)
        v.avatar_slots_seen = 0;
        v.gap_max_dev = 0.0;
        v.gap_last_above_t = kNaN;
        v.gap_now_above = false;
      } else if (t - v.last_raw_t > world.dt_s() * 1.5) {
        // resumed after a short gap: the gap belongs to the contact
        ContactRecord& r = *v.current();
        r.max_dev_during_m = std::max(r.max_dev_during_m, v.gap_max_dev);
        v.gap_max_dev = 0.0;
        v.gap_last_above_t = kNaN;
        v.gap_now_above = false;
      }
      ContactRecord& r = *v.current();
      v.last_raw_t = t;
      r.t_end_s = t;
      r.pressed_mask |= pressed;
      r.peak_force_N = std::max(r.peak_force_N, s.int_true.F_W_N.norm());
      v.direction_sum += s.int_true.F_W_N;
      const double dn = v.direction_sum.norm();
      r.direction_W = dn > 0.0 ? Vec3(v.direction_sum / dn) : Vec3::Zero();
      if (const uint64_t new_slots = avatar_slots & ~v.avatar_slots_seen) {  // name newcomers
        v.avatar_slots_seen |= new_slots;
        for (const AvatarId aid : world.avatar_ids())
          if (aid.index >= 0 && aid.index < 64 && (new_slots >> aid.index & 1u))
            r.avatars += (r.avatars.empty() ? "" : "+") + world.avatar(aid).name;
      }
    } else if (v.open && t - v.last_raw_t > merge_gap) {
      // the contact ended at its last step; the gap samples start its after window
      ContactRecord& r = *v.current();
      v.open = false;
      r.push = r.t_end_s - r.t_start_s >= params_.push_min_duration_s;
      v.after_open = true;
      r.max_dev_after_m = v.gap_max_dev;
      v.after_last_above_t = v.gap_last_above_t;
      v.after_now_above = v.gap_now_above;
      v.displacement_open = true;
      v.displacement_until_t = r.t_end_s + params_.displacement_window_s;
    }

    if (!s.control_tick) continue;

    // ---- stack side, at control ticks ----
    const StackTelemetry& tel = s.telemetry;
    ++v.ticks;
    const double dev_d = (s.p_W_m - tel.p_d_W).norm();
    const double dev_a = (s.p_W_m - tel.p_a_W).norm();
    if (std::isfinite(dev_d)) {
      v.max_err_p_d = std::max(v.max_err_p_d, dev_d);
      v.sq_err_p_d += dev_d * dev_d;
    }
    if (std::isfinite(dev_a)) {
      v.max_err_p_a = std::max(v.max_err_p_a, dev_a);
      v.sq_err_p_a += dev_a * dev_a;
    }
    v.push_dev(t, dev_d);

    if (t >= params_.rmse_from_s) {
      const Vec3 err[kNumRmse] = {
          Vec3(tel.residual.head<3>() - s.ext_true.F_H_N), Vec3(tel.residual.tail<3>() - s.ext_true.tau_B_Nm),
          Vec3(tel.split.F_int_H - s.int_true.F_H_N), Vec3(F_dis_H_of(s) - s.dis_true.F_H_N),
          Vec3(tel.split.tau_dis_B - s.dis_true.tau_B_Nm)};
      for (int q = 0; q < kNumRmse; ++q)
        for (int k = 0; k < 3; ++k) v.sq_err[q][k] += err[q][k] * err[q][k];
      ++v.rmse_ticks;
    }

    const int status = static_cast<int>(tel.split.status);
    if (status >= 0 && status < kNumStatus) ++v.status_count[status];
    if (tel.split.n_active > 0) {
      ++v.active_ticks;
      v.iterations_sum += tel.split.iterations;
      v.max_iterations = std::max(v.max_iterations, tel.split.iterations);
      v.solve_time_us.push_back(static_cast<float>(tel.split_solve_time_us));
    }
    for (int f = 0; f < kNumFlags; ++f)
      if (tel.flags & kFlagNames[f].bit) ++v.flag_count[f];
    if (!stack_outputs_finite(s)) ++v.nonfinite_ticks;

    const double exit_m = outside_distance(v.geofence, s.p_W_m);
    if (exit_m > 0.0) ++v.geofence_exit_ticks;
    v.geofence_max_exit_m = std::max(v.geofence_max_exit_m, exit_m);
    v.min_z_m = std::min(v.min_z_m, s.p_W_m.z());
    v.max_tilt_deg = std::max(v.max_tilt_deg, tilt_deg(s.R_WB));
    v.max_speed_mps = std::max(v.max_speed_mps, s.v_W_mps.norm());

    // contacts: detection, reported sensors, deviations, recovery, displacement
    const bool split_reports = tel.split.n_active > 0 && tel.split.F_int_H.norm() > 0.0;
    if (v.bumps > 0 && !v.bump_detected && split_reports && t <= v.last_bump_t + params_.detection_timeout_s) {
      v.bump_detected = true;
      ++v.bumps_detected;
    }
    if (ContactRecord* r = v.current()) {
      const bool in_timeout = t <= r->t_end_s + params_.detection_timeout_s;
      if ((v.open || in_timeout) && t >= r->t_start_s) {
        for (int j = 0; j < tel.split.n_active && j < kMaxSensors; ++j) r->reported_mask |= 1u << tel.split.sensor[j];
        if (!r->detected && split_reports) {
          r->detected = true;
          r->t_detect_s = t;
          r->latency_s = t - r->t_start_s;
        }
      }
      const bool above = dev_d > params_.recovery_threshold_m;
      if (v.open) {
        if (t - v.last_raw_t <= world.dt_s() * 0.5) {  // in contact now
          r->max_dev_during_m = std::max(r->max_dev_during_m, dev_d);
        } else {  // in a gap: undecided
          v.gap_max_dev = std::max(v.gap_max_dev, dev_d);
          if (above) v.gap_last_above_t = t;
          v.gap_now_above = above;
        }
      } else if (v.after_open) {
        r->max_dev_after_m = std::max(r->max_dev_after_m, dev_d);
        if (above) v.after_last_above_t = t;
        v.after_now_above = above;
      }
      if ((v.open || v.displacement_open) && r->direction_W.squaredNorm() > 0.0) {
        r->displacement_along_push_m = (s.p_W_m - tel.p_d_W - v.p_start).dot(r->direction_W);
        if (v.displacement_open && t >= v.displacement_until_t) v.displacement_open = false;
      }
    }

    // windows of this vehicle
    for (const auto& wp : windows_) {
      Window& w = *wp;
      if (w.vehicle != static_cast<int>(vi) || t < w.from_s - 1e-9 || t >= w.to_s - 1e-9) continue;  // [from, to)
      const double x = (*w.signal)(s);
      ++w.n;
      w.sum += x;
      w.sum_sq += x * x;
      w.min = std::min(w.min, x);
      w.max = std::max(w.max, x);
      w.max_abs = std::max(w.max_abs, std::abs(x));
    }
  }
}

void RunMetrics::finish(double t_end_s) {
  for (auto& vp : vehicles_) {
    VehicleMetrics& v = *vp;
    ContactRecord* r = v.current();
    if (!r) continue;
    if (v.open) {  // still in contact at the end (or in a gap): no after window
      v.open = false;
      r->push = r->t_end_s - r->t_start_s >= params_.push_min_duration_s;
      r->max_dev_during_m = std::max(r->max_dev_during_m, v.gap_max_dev);
      r->recovery_s = kInf;
      r->after_window_s = 0.0;
      r->final_offset_m = v.mean_dev(r->t_start_s, t_end_s, params_.final_offset_window_s);
    } else if (v.after_open) {
      v.close_after_window(t_end_s, params_.final_offset_window_s);
    }
    v.displacement_open = false;
  }
}

// ---- results ----------------------------------------------------------------------------------

std::vector<std::string> RunMetrics::vehicles() const {
  std::vector<std::string> names;
  for (const auto& v : vehicles_) names.push_back(v->name);
  return names;
}

RunMetrics::VehicleMetrics* RunMetrics::find(const std::string& vehicle) {
  for (auto& v : vehicles_)
    if (v->name == vehicle) return v.get();
  return nullptr;
}
const RunMetrics::VehicleMetrics* RunMetrics::find(const std::string& vehicle) const {
  for (const auto& v : vehicles_)
    if (v->name == vehicle) return v.get();
  return nullptr;
}

// The summary metrics by name: one table, used by value(), to_json() and the name list.
namespace {
template <class V>
std::vector<std::pair<std::string, std::function<double(const V&)>>> metric_table() {
  std::vector<std::pair<std::string, std::function<double(const V&)>>> t;
  for (int q = 0; q < kNumRmse; ++q)
    for (int k = 0; k < 3; ++k)
      t.emplace_back(std::string("rmse.") + kRmseNames[q] + "." + kAxisNames[k], [q, k](const V& v) {
        return v.rmse_ticks ? std::sqrt(v.sq_err[q][k] / static_cast<double>(v.rmse_ticks)) : kNaN;
      });
  const auto per_tick = [](double sum_sq, const V& v) { return v.ticks ? std::sqrt(sum_sq / v.ticks) : kNaN; };
  t.emplace_back("tracking.max_err_p_a_m", [](const V& v) { return v.max_err_p_a; });
  t.emplace_back("tracking.rms_err_p_a_m", [per_tick](const V& v) { return per_tick(v.sq_err_p_a, v); });
  t.emplace_back("tracking.max_err_p_d_m", [](const V& v) { return v.max_err_p_d; });
  t.emplace_back("tracking.rms_err_p_d_m", [per_tick](const V& v) { return per_tick(v.sq_err_p_d, v); });

  const auto over_contacts = [](const V& v, auto&& f, double init, auto&& combine) {
    double x = init;
    for (const ContactRecord& c : v.contacts) x = combine(x, f(c));
    return v.contacts.empty() ? kNaN : x;
  };
  const auto over_pushes = [](const V& v, auto&& f, double init, auto&& combine) {
    double x = init;
    int n = 0;
    for (const ContactRecord& c : v.contacts)
      if (c.push) x = combine(x, f(c)), ++n;
    return n ? x : kNaN;
  };
  const auto mx = [](double a, double b) { return std::max(a, b); };
  const auto mn = [](double a, double b) { return std::min(a, b); };
  t.emplace_back("contacts.count", [](const V& v) { return static_cast<double>(v.contacts.size()); });
  t.emplace_back("contacts.detected", [](const V& v) {
    return static_cast<double>(std::count_if(v.contacts.begin(), v.contacts.end(), [](const auto& c) { return c.detected; }));
  });
  t.emplace_back("contacts.undetected", [](const V& v) {
    return static_cast<double>(std::count_if(v.contacts.begin(), v.contacts.end(), [](const auto& c) { return !c.detected; }));
  });
  t.emplace_back("contacts.max_latency_s", [=](const V& v) {
    return over_contacts(v, [](const ContactRecord& c) { return c.detected ? c.latency_s : kInf; }, 0.0, mx);
  });
  t.emplace_back("contacts.mean_latency_s", [](const V& v) {
    double sum = 0.0;
    int n = 0;
    for (const ContactRecord& c : v.contacts)
      if (c.detected) sum += c.latency_s, ++n;
    return n ? sum / n : kNaN;
  });
  t.emplace_back("contacts.impacts", [](const V& v) {
    return static_cast<double>(std::count_if(v.contacts.begin(), v.contacts.end(), [](const auto& c) { return !c.push; }));
  });
  t.emplace_back("contacts.max_peak_force_N", [=](const V& v) {
    return over_contacts(v, [](const ContactRecord& c) { return c.peak_force_N; }, 0.0, mx);
  });
  t.emplace_back("pushes.max_deviation_during_m", [=](const V& v) {
    return over_pushes(v, [](const ContactRecord& c) { return c.max_dev_during_m; }, 0.0, mx);
  });
  t.emplace_back("pushes.max_deviation_after_m", [=](const V& v) {
    return over_pushes(v, [](const ContactRecord& c) { return c.max_dev_after_m; }, 0.0, mx);
  });
  t.emplace_back("pushes.max_recovery_s", [=](const V& v) {
    return over_pushes(v, [](const ContactRecord& c) { return c.recovery_s; }, 0.0, mx);
  });
  t.emplace_back("pushes.min_recovery_s", [=](const V& v) {
    return over_pushes(v, [](const ContactRecord& c) { return c.recovery_s; }, kInf, mn);
  });
  t.emplace_back("pushes.count", [](const V& v) {
    return static_cast<double>(std::count_if(v.contacts.begin(), v.contacts.end(), [](const auto& c) { return c.push; }));
  });
  t.emplace_back("pushes.min_displacement_m", [=](const V& v) {
    return over_pushes(v, [](const ContactRecord& c) { return c.displacement_along_push_m; }, kInf, mn);
  });
  t.emplace_back("pushes.unrecovered", [](const V& v) {
    return static_cast<double>(std::count_if(v.contacts.begin(), v.contacts.end(),
                                             [](const auto& c) { return c.push && std::isinf(c.recovery_s); }));
  });
  t.emplace_back("pushes.min_final_offset_m", [=](const V& v) {
    return over_pushes(v, [](const ContactRecord& c) { return c.final_offset_m; }, kInf, mn);
  });
  t.emplace_back("pushes.max_final_offset_m", [=](const V& v) {
    return over_pushes(v, [](const ContactRecord& c) { return c.final_offset_m; }, 0.0, mx);
  });
  t.emplace_back("bumps.count", [](const V& v) { return static_cast<double>(v.bumps); });
  t.emplace_back("bumps.undetected", [](const V& v) { return static_cast<double>(v.bumps - v.bumps_detected); });

  static constexpr const char* kStatusNames[kNumStatus] = {"ok", "none_active", "degenerate", "solver_failure"};
  for (int k = 0; k < kNumStatus; ++k)
    t.emplace_back(std::string("solver.") + kStatusNames[k], [k](const V& v) { return static_cast<double>(v.status_count[k]); });
  t.emplace_back("solver.fallbacks", [](const V& v) { return static_cast<double>(v.status_count[2] + v.status_count[3]); });
  t.emplace_back("solver.mean_iterations", [](const V& v) {
    return v.active_ticks ? static_cast<double>(v.iterations_sum) / v.active_ticks : kNaN;
  });
  t.emplace_back("solver.max_iterations", [](const V& v) { return static_cast<double>(v.max_iterations); });
  for (int f = 0; f < kNumFlags; ++f)
    t.emplace_back(std::string("flags.") + kFlagNames[f].name, [f](const V& v) { return static_cast<double>(v.flag_count[f]); });
  t.emplace_back("nonfinite_ticks", [](const V& v) { return static_cast<double>(v.nonfinite_ticks); });
  t.emplace_back("geofence.exit_ticks", [](const V& v) { return static_cast<double>(v.geofence_exit_ticks); });
  t.emplace_back("geofence.max_exit_m", [](const V& v) { return v.geofence_max_exit_m; });
  t.emplace_back("state.min_z_m", [](const V& v) { return v.ticks ? v.min_z_m : kNaN; });
  t.emplace_back("state.max_tilt_deg", [](const V& v) { return v.max_tilt_deg; });
  t.emplace_back("state.max_speed_mps", [](const V& v) { return v.max_speed_mps; });
  t.emplace_back("ticks", [](const V& v) { return static_cast<double>(v.ticks); });
  return t;
}
}  // namespace

const std::vector<std::string>& RunMetrics::summary_metric_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& [name, f] : metric_table<VehicleMetrics>()) n.push_back(name);
    return n;
  }();
  return names;
}

std::optional<double> RunMetrics::value(const std::string& vehicle, const std::string& metric) const {
  const VehicleMetrics* v = find(vehicle);
  if (!v) return std::nullopt;
  static const auto table = metric_table<VehicleMetrics>();
  for (const auto& [name, f] : table)
    if (name == metric) return f(*v);
  return std::nullopt;
}

double RunMetrics::window_value(WindowId id) const {
  if (id.index < 0 || id.index >= static_cast<int>(windows_.size())) return kNaN;
  const Window& w = *windows_[id.index];
  if (w.n == 0) return kNaN;
  switch (w.stat) {
    case WindowStat::Mean: return w.sum / static_cast<double>(w.n);
    case WindowStat::Min: return w.min;
    case WindowStat::Max: return w.max;
    case WindowStat::Rms: return std::sqrt(w.sum_sq / static_cast<double>(w.n));
    case WindowStat::MaxAbs: return w.max_abs;
  }
  return kNaN;
}

int RunMetrics::window_samples(WindowId id) const {
  if (id.index < 0 || id.index >= static_cast<int>(windows_.size())) return 0;
  return static_cast<int>(windows_[id.index]->n);
}

const std::vector<ContactRecord>& RunMetrics::contacts(const std::string& vehicle) const {
  static const std::vector<ContactRecord> kNone;
  const VehicleMetrics* v = find(vehicle);
  return v ? v->contacts : kNone;
}

namespace {

// JSON has no NaN/inf: null for "no value", the strings "inf"/"-inf" for infinities
nlohmann::json number(double x) {
  if (std::isnan(x)) return nullptr;
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  return x;
}

std::vector<int> sensors_of(uint32_t mask) {
  std::vector<int> s;
  for (int i = 0; i < 32; ++i)
    if (mask >> i & 1u) s.push_back(i + 1);
  return s;
}

// p-th percentile (nearest rank) of a copy
double percentile(std::vector<float> x, double p) {
  if (x.empty()) return kNaN;
  const size_t k = std::min(x.size() - 1, static_cast<size_t>(std::ceil(p / 100.0 * x.size())) - (p > 0 ? 1 : 0));
  std::nth_element(x.begin(), x.begin() + static_cast<long>(k), x.end());
  return x[k];
}

}  // namespace

nlohmann::json RunMetrics::to_json() const {
  nlohmann::json out = nlohmann::json::object();
  static const auto table = metric_table<VehicleMetrics>();
  for (const auto& vp : vehicles_) {
    const VehicleMetrics& v = *vp;
    nlohmann::json j = nlohmann::json::object();
    nlohmann::json metrics = nlohmann::json::object();
    for (const auto& [name, f] : table) metrics[name] = number(f(v));
    j["metrics"] = std::move(metrics);
    // wall clock, informative only (never expected, never hashed)
    double mean_us = 0.0;
    for (float x : v.solve_time_us) mean_us += x;
    j["solve_time_us"] = {{"mean", number(v.solve_time_us.empty() ? kNaN : mean_us / v.solve_time_us.size())},
                          {"p99", number(percentile(v.solve_time_us, 99.0))},
                          {"samples", v.solve_time_us.size()}};
    nlohmann::json contacts = nlohmann::json::array();
    for (const ContactRecord& c : v.contacts) {
      contacts.push_back({{"avatars", c.avatars},
                          {"t_start_s", c.t_start_s},
                          {"t_end_s", c.t_end_s},
                          {"peak_force_N", c.peak_force_N},
                          {"direction_W", {c.direction_W.x(), c.direction_W.y(), c.direction_W.z()}},
                          {"pressed_sensors", sensors_of(c.pressed_mask)},
                          {"reported_sensors", sensors_of(c.reported_mask)},
                          {"detected", c.detected},
                          {"latency_s", number(c.latency_s)},
                          {"displacement_along_push_m", c.displacement_along_push_m},
                          {"max_deviation_during_m", c.max_dev_during_m},
                          {"max_deviation_after_m", c.max_dev_after_m},
                          {"recovery_s", number(c.recovery_s)},
                          {"final_offset_m", number(c.final_offset_m)},
                          {"after_window_s", c.after_window_s},
                          {"push", c.push}});
    }
    j["contacts"] = std::move(contacts);
    out[v.name] = std::move(j);
  }
  return out;
}

}  // namespace phui

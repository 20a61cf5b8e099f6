#pragma once
// Metrics: what a run is scored on, accumulated per vehicle while the world steps.
// (World after each physics step) => (RMSE of every estimate against the ground truth,
//   contacts with their detection latency, pushes with deviation and recovery, tracking
//   errors, solver statistics, windowed statistics of telemetry signals)
//
// Sampling. The truth side of a contact (when an avatar's force on the ring first exceeds
// a button's activation threshold) is tracked every physics step, so a short impact is
// never missed; everything the stack produces is sampled at the stack's control ticks
// (VehicleSnapshot::control_tick), where its telemetry is fresh. Latencies are therefore
// resolved to one physics step on the truth side and one control period on the stack's.
//
// Definitions (docs/scenarios.md, "Metrics"):
//  - rmse.<q>.<axis>: sqrt(mean((estimate − truth)²)) over the control ticks with
//    t >= rmse_from_s, for q = F_ext_H, tau_ext_B (residual vs Λ_ext_true), F_int_H,
//    F_dis_H, tau_dis_B (split vs Λ_int_true / Λ_dis_true).
//  - contact: an interval during which an avatar touches the ring and some button's true
//    pressing force exceeds its activation threshold; gaps shorter than
//    contact_merge_gap_s are bridged. Detected at the first control tick from its start
//    on where the split reports an active sensor with F̂_int != 0; latency = that tick − the
//    start; not detected within detection_timeout_s after its end: undetected.
//  - push (a contact lasting >= push_min_duration_s; shorter ones are impacts): max
//    |p − p_d| during it and after it (until the next contact
//    starts or the run ends: the "after window"); recovery time = from the contact's end
//    until |p − p_d| stays below recovery_threshold_m for the rest of the after window
//    (inf when it never does); final offset = mean |p − p_d| over the last
//    final_offset_window_s of the after window; displacement along the push = change of
//    p − p_d from its start to displacement_window_s after its end (or the next contact),
//    along the mean force direction (p_d subtracted: a vehicle on a trajectory moves anyway).
//  - bump: the same for another vehicle touching the ring (bumps.count, bumps.undetected).
//  - tracking: max and RMS of |p − p_a| and |p − p_d| (true p) over all control ticks.
//  - solver: split status counts, mean/max iterations over the ticks with an active
//    sensor, solve time mean/p99 (wall clock: reported, never hashed or expected).
// Not thread-safe; allocation happens in add_vehicle/add_window and when a contact starts.
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/expectation.hpp"
#include "engine/world.hpp"

namespace phui {

struct MetricsParams {
  double recovery_threshold_m = 0.1;    // |p − p_d| below this: back on the trajectory
  double contact_merge_gap_s = 0.1;     // shorter gaps in a contact do not split it
  double detection_timeout_s = 0.5;     // detection later than this after the end: missed
  double displacement_window_s = 1.0;   // displacement along a push: until end + this
  double final_offset_window_s = 1.0;   // final offset: mean over the last ... of the after window
  double rmse_from_s = 0.0;             // RMSEs accumulate from this time on
  double push_min_duration_s = 0.5;     // a contact this long is a (continuous) push
};

// One contact of an avatar with a vehicle's ring (and its aftermath: a "push").
struct ContactRecord {
  std::string avatars;                  // names of the avatars touching, "+"-joined
  double t_start_s = 0.0;
  double t_end_s = 0.0;
  double peak_force_N = 0.0;            // max |F_int_true|
  Vec3 direction_W = Vec3::Zero();      // unit mean direction of F_int_true_W (on the vehicle)
  uint32_t pressed_mask = 0;            // buttons truly pressed above threshold (bit i: s_{i+1})
  uint32_t reported_mask = 0;           // buttons the split reported active meanwhile
  bool detected = false;
  double t_detect_s = std::numeric_limits<double>::quiet_NaN();
  double latency_s = std::numeric_limits<double>::quiet_NaN();
  double displacement_along_push_m = 0.0;  // Δ(p − p_d) along direction_W
  double max_dev_during_m = 0.0;        // max |p − p_d| during the contact
  double max_dev_after_m = 0.0;         // ... after it, within the after window
  double recovery_s = 0.0;              // inf: not recovered within the after window
  double final_offset_m = 0.0;
  double after_window_s = 0.0;          // length of the after window
  bool push = false;                    // lasted >= push_min_duration_s (else: an impact)
};

// Handle of a windowed statistic (add_window).
struct WindowId {
  int index = -1;
};

class RunMetrics {
 public:
  explicit RunMetrics(const MetricsParams& params = {});
  ~RunMetrics();
  RunMetrics(RunMetrics&&) noexcept;
  RunMetrics& operator=(RunMetrics&&) noexcept;

  // Tracks a vehicle of `world` (by id; its name and nominal params are read now).
  void add_vehicle(const World& world, VehicleId id);

  // A statistic of a telemetry signal of a tracked vehicle over [from_s, to_s), sampled at
  // its control ticks. Returns the handle, or an error ("unknown signal ...").
  Result<WindowId> add_window(const std::string& vehicle, const std::string& signal, WindowStat stat,
                              double from_s, double to_s);

  // After every World::step().
  void on_step(const World& world);

  // Closes open contacts and after windows at the end of the run (call once).
  void finish(double t_end_s);

  // ---- results ----
  std::vector<std::string> vehicles() const;
  // A summary metric by name ("rmse.F_ext_H.x", "contacts.undetected", ...); nullopt when
  // the name is unknown or the vehicle untracked. Values may be NaN (no samples) or inf.
  std::optional<double> value(const std::string& vehicle, const std::string& metric) const;
  // A window's statistic (NaN when the window saw no tick).
  double window_value(WindowId id) const;
  int window_samples(WindowId id) const;
  const std::vector<ContactRecord>& contacts(const std::string& vehicle) const;

  // Every summary metric and contact of every vehicle, for summary.json.
  nlohmann::json to_json() const;

  // The names value() understands (for validation and docs).
  static const std::vector<std::string>& summary_metric_names();

 private:
  struct VehicleMetrics;
  struct Window;
  VehicleMetrics* find(const std::string& vehicle);
  const VehicleMetrics* find(const std::string& vehicle) const;

  MetricsParams params_;
  std::vector<std::unique_ptr<VehicleMetrics>> vehicles_;
  std::vector<std::unique_ptr<Window>> windows_;
};

}  // namespace phui

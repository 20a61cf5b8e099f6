#pragma once
// Link health monitor and failsafe state machine of the hardware link.
//   assess_health   (LinkStatus, Measurement, params) => LinkHealth (the switch precondition)
//   LinkFailsafe    (t, LinkStatus, Measurement, |F̂_ext|) => state, button mask, events
//
// Rules (docs/hardware.md "Safety model"):
//   link silent > link_silent_s (0.5 s)           → Hold: hover where the vehicle is, the
//                                                   admittance gets no interaction input
//                                                   (reference frozen)
//   still silent hold_to_land_s after entering Hold → Land
//   pose stream lost (> pose_lost_s)               → Land (the autopilot is told to land:
//                                                   without a pose the stack cannot fly)
//   vehicle outside the geofence by > margin, tilt > max_tilt, non-finite state → Land
//   a button active for > stuck_button_s while |F̂_ext| < its F_sa (nothing in the
//     residual explains the press)                → that button is masked (reads inactive)
//                                                   and reported; unmasked when it releases
//   kill (operator)                                → Killed (terminal until reset())
// Hold and Land are latched: a returning link does not resume by itself; the operator
// resumes (resume(), only with a healthy link) or lands/kills. Land and Killed are never
// left except by reset() (a new switch to hardware). The admittance limits and the
// geofence of the reference are the Stack's own and always apply.
// Pure logic: no I/O, no clock (time is an argument). Not thread-safe.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "server/mavlink/link_event.hpp"
#include "vehicles/backend.hpp"
#include "vehicles/measurement.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui::mavlink {

struct LinkFailsafeParams {
  double link_silent_s = 0.5;
  double hold_to_land_s = 2.0;
  double pose_lost_s = 0.2;
  double heartbeat_timeout_s = 3.0;
  double geofence_margin_m = 0.5;     // beyond VehicleParams::admittance.geofence
  double max_tilt_rad = 1.0;          // ~57°: the tracker limits the desired tilt to 0.6
  double stuck_button_s = 2.0;
  double stuck_force_fraction = 1.0;  // "explained" when |F̂_ext| >= fraction · F_sa
};

std::string validate_link_failsafe_params(const LinkFailsafeParams& p);

struct LinkHealth {
  bool link_ok = false;       // frames within link_silent_s
  bool heartbeat_ok = false;  // HEARTBEAT within heartbeat_timeout_s
  bool pose_ok = false;       // pose stream within pose_lost_s and pose_valid
  bool state_sane = false;    // finite, inside geofence + margin, tilt < max
  std::string reason;         // first failing check, "" when healthy
  bool healthy() const { return link_ok && heartbeat_ok && pose_ok && state_sane; }
};

// The tilt angle of R_WB (angle between z_B and z_W), radians.
double tilt_of(const Mat3& R_WB);

LinkHealth assess_health(const LinkFailsafeParams& p, const VehicleParams& vehicle, const LinkStatus& s,
                         const Measurement& m);

enum class FailsafeState : uint8_t { Nominal, Hold, Land, Killed };
const char* to_string(FailsafeState s);

class LinkFailsafe {
 public:
  LinkFailsafe(const LinkFailsafeParams& params, const VehicleParams& vehicle);

  // Back to Nominal, nothing masked (called when a vehicle is switched to hardware).
  void reset(double t_s);

  // One tick: (link status, raw measurement, |F̂_ext| of the last stack step) => state.
  void update(double t_s, const LinkStatus& s, const Measurement& m, double F_ext_norm_N);

  // operator requests
  void land(double t_s, const std::string& why = "operator");
  void kill(double t_s);
  // Leaves Hold (only there) when the link is healthy; false otherwise.
  bool resume(double t_s, const LinkHealth& health);

  FailsafeState state() const { return state_; }
  bool pose_lost() const { return pose_lost_; }
  // bit i set: sensor i+1 is masked (reads inactive)
  uint32_t button_mask() const { return mask_; }
  // the measurement the stack should see: masked buttons inactive; in Hold/Land/Killed
  // every button is ignored (no admittance motion)
  void apply_mask(Measurement& m) const;

  void drain_events(std::vector<LinkEvent>& out);

 private:
  void enter(double t_s, FailsafeState s, const std::string& why);
  void emit(double t_s, LinkEventKind k, std::string detail = {}, int sensor = 0);

  LinkFailsafeParams p_;
  VehicleParams vehicle_;
  FailsafeState state_ = FailsafeState::Nominal;
  double hold_since_s_ = 0.0;
  bool pose_lost_ = false;
  bool link_lost_reported_ = false;
  uint32_t mask_ = 0;
  std::array<double, kMaxSensors> unexplained_since_{};
  std::array<bool, kMaxSensors> timing_{};
  std::vector<LinkEvent> events_;
};

}  // namespace phui::mavlink

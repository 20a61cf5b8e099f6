// Link health monitor and failsafe state machine (see link_failsafe.hpp).
#include "server/mavlink/link_failsafe.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace phui::mavlink {

namespace {
std::string num(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", x);
  return b;
}
}  // namespace

std::string validate_link_failsafe_params(const LinkFailsafeParams& p) {
  const std::pair<const char*, double> positive[] = {
      {"link_silent_s", p.link_silent_s},   {"hold_to_land_s", p.hold_to_land_s},
      {"pose_lost_s", p.pose_lost_s},       {"heartbeat_timeout_s", p.heartbeat_timeout_s},
      {"max_tilt_rad", p.max_tilt_rad},     {"stuck_button_s", p.stuck_button_s},
      {"stuck_force_fraction", p.stuck_force_fraction}};
  for (const auto& [k, v] : positive)
    if (!(v > 0.0) || !std::isfinite(v)) return std::string("failsafe.") + k + ": must be > 0 (got " + num(v) + ")";
  if (!(p.geofence_margin_m >= 0.0)) return "failsafe.geofence_margin_m: must be >= 0 (got " + num(p.geofence_margin_m) + ")";
  return "";
}

double tilt_of(const Mat3& R_WB) { return std::acos(std::clamp(R_WB(2, 2), -1.0, 1.0)); }

LinkHealth assess_health(const LinkFailsafeParams& p, const VehicleParams& vehicle, const LinkStatus& s,
                         const Measurement& m) {
  LinkHealth h;
  h.link_ok = s.link_age_s <= p.link_silent_s;
  h.heartbeat_ok = s.heartbeat_age_s <= p.heartbeat_timeout_s;
  h.pose_ok = m.pose_valid && s.pose_age_s <= p.pose_lost_s;
  const bool finite = m.p_W_m.allFinite() && m.v_W_mps.allFinite() && m.R_WB.allFinite() && m.omega_B_radps.allFinite();
  const Box3& g = vehicle.admittance.geofence;
  const Vec3 lo = g.min_W_m - Vec3::Constant(p.geofence_margin_m);
  const Vec3 hi = g.max_W_m + Vec3::Constant(p.geofence_margin_m);
  const bool inside = finite && (m.p_W_m.array() >= lo.array()).all() && (m.p_W_m.array() <= hi.array()).all();
  const bool level = finite && tilt_of(m.R_WB) < p.max_tilt_rad;
  h.state_sane = finite && inside && level;
  if (!h.link_ok) h.reason = "link silent for " + num(s.link_age_s) + " s";
  else if (!h.heartbeat_ok) h.reason = "no HEARTBEAT for " + num(s.heartbeat_age_s) + " s";
  else if (!h.pose_ok) h.reason = m.pose_valid ? "pose stream silent for " + num(s.pose_age_s) + " s" : "pose not valid";
  else if (!finite) h.reason = "state not finite";
  else if (!inside) h.reason = "vehicle outside the geofence";
  else if (!level) h.reason = "tilt " + num(tilt_of(m.R_WB)) + " rad above the limit";
  return h;
}

const char* to_string(FailsafeState s) {
  switch (s) {
    case FailsafeState::Nominal: return "nominal";
    case FailsafeState::Hold: return "hold";
    case FailsafeState::Land: return "land";
    case FailsafeState::Killed: return "killed";
  }
  return "unknown";
}

LinkFailsafe::LinkFailsafe(const LinkFailsafeParams& params, const VehicleParams& vehicle)
    : p_(params), vehicle_(vehicle) {
  events_.reserve(32);
}

void LinkFailsafe::reset(double) {
  state_ = FailsafeState::Nominal;
  pose_lost_ = false;
  link_lost_reported_ = false;
  mask_ = 0;
  timing_.fill(false);
}

void LinkFailsafe::emit(double t_s, LinkEventKind k, std::string detail, int sensor) {
  LinkEvent e;
  e.t_s = t_s;
  e.kind = k;
  e.detail = std::move(detail);
  e.sensor = sensor;
  events_.push_back(std::move(e));
}

void LinkFailsafe::drain_events(std::vector<LinkEvent>& out) {
  out.insert(out.end(), events_.begin(), events_.end());
  events_.clear();
}

void LinkFailsafe::enter(double t_s, FailsafeState s, const std::string& why) {
  if (state_ == FailsafeState::Killed) return;
  if (s == FailsafeState::Hold && state_ != FailsafeState::Nominal) return;  // Land outranks Hold
  if (s == FailsafeState::Land && state_ == FailsafeState::Land) return;
  state_ = s;
  if (s == FailsafeState::Hold) {
    hold_since_s_ = t_s;
    emit(t_s, LinkEventKind::HoldEntered, why);
  } else if (s == FailsafeState::Land) {
    emit(t_s, LinkEventKind::LandEntered, why);
  } else if (s == FailsafeState::Killed) {
    emit(t_s, LinkEventKind::Killed, why);
  }
}

void LinkFailsafe::update(double t_s, const LinkStatus& s, const Measurement& m, double F_ext_norm_N) {
  if (state_ == FailsafeState::Killed) return;
  const LinkHealth h = assess_health(p_, vehicle_, s, m);

  // link silent → hold, then land
  if (!h.link_ok) {
    enter(t_s, FailsafeState::Hold, "link silent for " + num(s.link_age_s) + " s");
    if (state_ == FailsafeState::Hold && t_s - hold_since_s_ >= p_.hold_to_land_s)
      enter(t_s, FailsafeState::Land, "link still silent " + num(p_.hold_to_land_s) + " s after hold");
  }
  // pose lost → land
  const bool pose_ok = m.pose_valid && s.pose_age_s <= p_.pose_lost_s;
  if (!pose_ok && !pose_lost_) {
    pose_lost_ = true;
    enter(t_s, FailsafeState::Land, "pose stream lost");
  } else if (pose_ok) {
    pose_lost_ = false;
  }
  // insane state → land (reported once per entry)
  if (pose_ok && !h.state_sane && state_ != FailsafeState::Land) {
    const bool finite = m.p_W_m.allFinite() && m.R_WB.allFinite();
    const LinkEventKind k = !finite                               ? LinkEventKind::StateInvalid
                            : tilt_of(m.R_WB) >= p_.max_tilt_rad ? LinkEventKind::TiltExceeded
                                                                  : LinkEventKind::GeofenceViolation;
    emit(t_s, k, h.reason);
    enter(t_s, FailsafeState::Land, h.reason);
  }

  // stuck buttons: active with nothing in the residual to explain them
  for (int i = 0; i < m.n_sensors && i < kMaxSensors; ++i) {
    const uint32_t bit = 1u << i;
    const double F_sa = i < static_cast<int>(vehicle_.ring.sensors.size()) ? vehicle_.ring.sensors[i].activation_N : 0.5;
    if (!m.ring[i].active) {
      timing_[i] = false;
      if (mask_ & bit) {
        mask_ &= ~bit;
        emit(t_s, LinkEventKind::ButtonUnmasked, "released", i + 1);
      }
      continue;
    }
    if (mask_ & bit) continue;
    if (F_ext_norm_N >= p_.stuck_force_fraction * F_sa) {
      timing_[i] = false;  // the residual explains the press
      continue;
    }
    if (!timing_[i]) {
      timing_[i] = true;
      unexplained_since_[i] = t_s;
    } else if (t_s - unexplained_since_[i] >= p_.stuck_button_s) {
      mask_ |= bit;
      timing_[i] = false;
      emit(t_s, LinkEventKind::ButtonMasked,
           "active " + num(t_s - unexplained_since_[i]) + " s with |F_ext| = " + num(F_ext_norm_N) + " N < F_sa = " +
               num(F_sa) + " N",
           i + 1);
    }
  }
}

void LinkFailsafe::land(double t_s, const std::string& why) { enter(t_s, FailsafeState::Land, why); }

void LinkFailsafe::kill(double t_s) { enter(t_s, FailsafeState::Killed, "operator"); }

bool LinkFailsafe::resume(double t_s, const LinkHealth& health) {
  if (state_ != FailsafeState::Hold || !health.healthy()) return false;
  state_ = FailsafeState::Nominal;
  emit(t_s, LinkEventKind::Resumed, "operator");
  return true;
}

void LinkFailsafe::apply_mask(Measurement& m) const {
  const bool ignore_all = state_ != FailsafeState::Nominal;
  for (int i = 0; i < kMaxSensors; ++i)
    if (ignore_all || (mask_ >> i) & 1u) m.ring[i] = SensorReading{};
}

}  // namespace phui::mavlink

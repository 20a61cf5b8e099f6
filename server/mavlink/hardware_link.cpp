// HardwareLink (see hardware_link.hpp).
#include "server/mavlink/hardware_link.hpp"

#include <algorithm>
#include <cstdio>
#include <stdexcept>

namespace phui::mavlink {

namespace {
VehicleParams hardware_params(const VehicleParams& p, const HardwareLinkConfig& c) {
  VehicleParams q = p;
  if (c.observer_uses_measured_wrench) q.observer.use_measured_wrench = true;
  return q;
}
}  // namespace

const char* to_string(HardwareOp op) {
  switch (op) {
    case HardwareOp::SwitchToHardware: return "backend hardware";
    case HardwareOp::SwitchToSim: return "backend sim";
    case HardwareOp::Arm: return "arm";
    case HardwareOp::Disarm: return "disarm";
    case HardwareOp::Land: return "land";
    case HardwareOp::Kill: return "kill";
  }
  return "unknown";
}

std::optional<HardwareOp> parse_hardware_op(std::string_view op, std::string_view arg) {
  if (op == "backend") {
    if (arg == "hardware" || arg == "mavlink") return HardwareOp::SwitchToHardware;
    if (arg == "sim") return HardwareOp::SwitchToSim;
    return std::nullopt;
  }
  if (op == "arm") return HardwareOp::Arm;
  if (op == "disarm") return HardwareOp::Disarm;
  if (op == "land") return HardwareOp::Land;
  if (op == "kill") return HardwareOp::Kill;
  return std::nullopt;
}

HardwareLink::HardwareLink(const HardwareLinkConfig& config, const VehicleParams& nominal,
                           std::unique_ptr<MavlinkBackend> backend)
    : config_(config),
      nominal_(hardware_params(nominal, config)),
      backend_(std::move(backend)),
      stack_(nominal_),
      failsafe_([&] {
        if (std::string e = validate_link_failsafe_params(config.failsafe); !e.empty()) throw std::invalid_argument(e);
        return config.failsafe;
      }(), nominal_) {
  if (!backend_) throw std::invalid_argument("HardwareLink: no backend");
  if (!(config.offboard_warmup_s >= 0.0) || !(config.offboard_warmup_s <= 10.0))
    throw std::invalid_argument("HardwareLink: offboard_warmup_s must be in [0, 10] (got " +
                                std::to_string(config.offboard_warmup_s) + ")");
  stack_.set_armed(false);
  events_.reserve(64);
  scratch_.reserve(64);
}

void HardwareLink::emit(double t_s, LinkEventKind k, std::string detail) {
  LinkEvent e;
  e.t_s = t_s;
  e.kind = k;
  e.detail = std::move(detail);
  events_.push_back(std::move(e));
}

void HardwareLink::drain_events(std::vector<LinkEvent>& out) {
  out.insert(out.end(), events_.begin(), events_.end());
  events_.clear();
}

LinkHealth HardwareLink::health(double t_s) const {
  auto& b = const_cast<MavlinkBackend&>(*backend_);  // measurement() only refreshes a cache
  return assess_health(config_.failsafe, nominal_, backend_->status(t_s), b.measurement(t_s));
}

void HardwareLink::set_trajectory(const TrajectorySpec& spec, double t_s) { stack_.set_trajectory(spec, t_s); }

void HardwareLink::collect_backend_events(double t_s) {
  scratch_.clear();
  backend_->drain_events(scratch_);
  for (LinkEvent& e : scratch_) {
    if (e.command == mav::kCmdDoSetMode && arm_after_offboard_) {
      if (e.kind == LinkEventKind::CommandAccepted) {
        events_.push_back(e);
        arm_after_offboard_ = false;
        if (!on_hardware_) {
          emit(t_s, LinkEventKind::RequestRefused, "arm: switched back to sim before offboard was accepted, arming not sent");
        } else if (failsafe_.state() != FailsafeState::Nominal) {
          emit(t_s, LinkEventKind::RequestRefused,
               std::string("arm: in failsafe ") + to_string(failsafe_.state()) + " when offboard was accepted, arming not sent");
        } else {
          backend_->arm(t_s);
        }
        continue;
      }
      if (e.kind == LinkEventKind::CommandRejected || e.kind == LinkEventKind::CommandTimedOut) {
        arm_after_offboard_ = false;
        events_.push_back(e);
        emit(t_s, LinkEventKind::RequestRefused, "arm: the switch to offboard failed, arming not sent");
        continue;
      }
    }
    events_.push_back(std::move(e));
  }
  // the arm command sent just above reports itself on the next drain
  scratch_.clear();
  backend_->drain_events(scratch_);
  for (LinkEvent& e : scratch_) events_.push_back(std::move(e));
}

void HardwareLink::on_failsafe_transition(FailsafeState, FailsafeState to, double t_s) {
  const Vec3 p = m_.p_W_m;
  const double yaw = yaw_of(m_.R_WB);
  if (to == FailsafeState::Hold) {
    TrajectorySpec hold;
    hold.kind = TrajectoryKind::Hover;
    hold.position_W_m = p;
    hold.yaw_rad = yaw;
    stack_.set_trajectory(hold, t_s);
  } else if (to == FailsafeState::Land) {
    if (failsafe_.pose_lost() || !m_.pose_valid) {
      backend_->land(t_s);  // the stack cannot fly without a pose: the autopilot lands
    } else {
      TrajectorySpec land;
      land.kind = TrajectoryKind::Land;
      land.position_W_m = Vec3(p.x(), p.y(), 0.0);
      land.yaw_rad = yaw;
      land.speed_mps = config_.land_speed_mps;
      stack_.set_trajectory(land, t_s);
    }
  } else if (to == FailsafeState::Killed) {
    backend_->kill(t_s);
  }
}

double HardwareLink::stream_warmup_left_s(const LinkStatus& status) const {
  return std::max(0.0, config_.offboard_warmup_s - status.connected_for_s);
}

void HardwareLink::continue_deferred_arm(const LinkStatus& status, double t_s) {
  // (arm waiting for the setpoint stream, this tick's state) => offboard requested once the
  // stream is warm; the arm cancelled (and said so) when it can no longer go ahead
  const char* why = nullptr;
  if (!on_hardware_) why = "arm: switched back to sim during the setpoint warm-up, arming not sent";
  else if (failsafe_.state() != FailsafeState::Nominal) why = "arm: failsafe during the setpoint warm-up, arming not sent";
  else if (!status.connected) why = "arm: link lost during the setpoint warm-up, arming not sent";
  if (why) {
    arm_waiting_for_stream_ = false;
    emit(t_s, LinkEventKind::RequestRefused, why);
    return;
  }
  if (stream_warmup_left_s(status) > 0.0) return;
  arm_waiting_for_stream_ = false;
  if (status.armed) return;  // armed meanwhile (by the pilot's radio): nothing to do
  arm_after_offboard_ = true;
  backend_->set_offboard(t_s);
  collect_backend_events(t_s);
}

void HardwareLink::tick(double t_s) {
  const double dt = have_tick_ ? t_s - last_tick_s_ : 1.0 / nominal_.control_rate_Hz;
  backend_->poll(t_s);
  collect_backend_events(t_s);  // link edges first: they explain the failsafe's reaction
  const LinkStatus status = backend_->status(t_s);
  const Measurement& raw = backend_->measurement(t_s);
  m_ = raw;

  if (on_hardware_) {
    const FailsafeState before = failsafe_.state();
    const double F_ext = stack_.telemetry().residual.head<3>().norm();
    failsafe_.update(t_s, status, raw, F_ext);
    if (failsafe_.state() != before) on_failsafe_transition(before, failsafe_.state(), t_s);
  }
  failsafe_.apply_mask(m_);

  // the stack is armed exactly while the vehicle is (and flies on hardware, not killed)
  const bool want_armed = on_hardware_ && status.armed && failsafe_.state() != FailsafeState::Killed;
  if (want_armed != stack_armed_) {
    stack_armed_ = want_armed;
    if (want_armed) {
      stack_.reset(m_);
      stack_.set_armed(true);
      TrajectorySpec spec;
      const Vec3 p = m_.p_W_m;
      spec.yaw_rad = yaw_of(m_.R_WB);
      if (p.z() > config_.airborne_height_m) {
        spec.kind = TrajectoryKind::Hover;
        spec.position_W_m = p;
      } else {
        spec.kind = TrajectoryKind::Takeoff;
        spec.position_W_m = p + Vec3(0.0, 0.0, config_.takeoff_altitude_m);
        spec.duration_s = config_.takeoff_duration_s;
      }
      stack_.set_trajectory(spec, t_s);
    } else {
      stack_.set_armed(false);
    }
  }

  if (arm_waiting_for_stream_) continue_deferred_arm(status, t_s);

  const Command& cmd = stack_.step(m_, dt > 0.0 ? dt : 1.0 / nominal_.control_rate_Hz);
  Command out = cmd;
  if (!on_hardware_ || failsafe_.state() == FailsafeState::Killed || !stack_armed_) {
    out.motors_enabled = false;  // stream zero thrust: PX4 wants the stream before offboard
  }
  backend_->apply(out, t_s);
  have_tick_ = true;
  last_tick_s_ = t_s;

  failsafe_.drain_events(events_);
  collect_backend_events(t_s);
}

OpResult HardwareLink::request(std::string_view op, std::string_view arg, double t_s) {
  const auto parsed = parse_hardware_op(op, arg);
  if (!parsed) {
    if (op == "backend")
      return OpResult::refused("bad_request", "backend: expected 'hardware' or 'sim' (got '" + std::string(arg) + "')");
    return OpResult::refused("bad_request", "unknown hardware op '" + std::string(op) + "'");
  }
  return request(*parsed, t_s);
}

OpResult HardwareLink::request(HardwareOp op, double t_s) {
  const auto refuse = [&](const std::string& code, const std::string& msg) {
    emit(t_s, LinkEventKind::RequestRefused, std::string(to_string(op)) + ": " + msg);
    return OpResult::refused(code, msg);
  };
  const LinkStatus status = backend_->status(t_s);
  switch (op) {
    case HardwareOp::SwitchToHardware: {
      const LinkHealth h = health(t_s);
      if (on_hardware_) {
        if (failsafe_.state() == FailsafeState::Hold) {
          if (!failsafe_.resume(t_s, h)) return refuse("link_unhealthy", "cannot resume from hold: " + h.reason);
          failsafe_.drain_events(events_);
          return OpResult::accepted("resumed from hold");
        }
        return OpResult::accepted("already on hardware");
      }
      if (!h.healthy()) return refuse("link_unhealthy", "link not healthy: " + h.reason);
      on_hardware_ = true;
      failsafe_.reset(t_s);
      const Measurement& m = backend_->measurement(t_s);
      stack_.reset(m);
      TrajectorySpec hover;
      hover.kind = TrajectoryKind::Hover;
      hover.position_W_m = m.p_W_m;
      hover.yaw_rad = yaw_of(m.R_WB);
      stack_.set_trajectory(hover, t_s);
      emit(t_s, LinkEventKind::BackendSwitched, "sim -> hardware");
      return OpResult::accepted();
    }
    case HardwareOp::SwitchToSim:
      if (!on_hardware_) return OpResult::accepted("already on sim");
      if (status.armed && failsafe_.state() != FailsafeState::Killed)
        return refuse("armed", "the vehicle is armed: land and disarm (or kill) first");
      on_hardware_ = false;
      emit(t_s, LinkEventKind::BackendSwitched, "hardware -> sim");
      return OpResult::accepted();
    case HardwareOp::Arm: {
      if (!on_hardware_) return refuse("not_on_hardware", "switch the vehicle to hardware first");
      if (failsafe_.state() == FailsafeState::Killed) return refuse("killed", "killed: switch to sim and back to reset");
      if (failsafe_.state() != FailsafeState::Nominal)
        return refuse("link_unhealthy", std::string("in failsafe ") + to_string(failsafe_.state()));
      const LinkHealth h = health(t_s);
      if (!h.healthy()) return refuse("link_unhealthy", "link not healthy: " + h.reason);
      if (status.armed) return OpResult::accepted("already armed");
      // Always (re)request offboard and arm on its ACK: the offboard flag of the last
      // HEARTBEAT (1 Hz) may be stale — after a disarm or kill the autopilot has left
      // offboard up to a second before the link hears of it, and arming then would leave
      // the vehicle armed in standby. Requesting a mode the vehicle is in is acknowledged.
      if (const double wait = stream_warmup_left_s(status); wait > 0.0) {
        arm_waiting_for_stream_ = true;
        char msg[128];
        std::snprintf(msg, sizeof msg, "offboard + arm requested (in %.2f s: the setpoint stream warms up first)", wait);
        return OpResult::accepted(msg);
      }
      arm_after_offboard_ = true;
      backend_->set_offboard(t_s);
      collect_backend_events(t_s);
      return OpResult::accepted("offboard + arm requested");
    }
    case HardwareOp::Disarm:
      if (!status.connected) return refuse("link_unhealthy", "link not connected");
      arm_after_offboard_ = false;
      arm_waiting_for_stream_ = false;
      backend_->disarm(t_s);
      collect_backend_events(t_s);
      return OpResult::accepted("disarm requested (the autopilot refuses in flight: use land or kill)");
    case HardwareOp::Land:
      if (!on_hardware_) return refuse("not_on_hardware", "the vehicle is not on hardware");
      if (failsafe_.state() == FailsafeState::Killed) return refuse("killed", "killed");
      {
        const FailsafeState before = failsafe_.state();
        failsafe_.land(t_s, "operator");
        if (failsafe_.state() != before) on_failsafe_transition(before, failsafe_.state(), t_s);
        failsafe_.drain_events(events_);
        collect_backend_events(t_s);
      }
      return OpResult::accepted();
    case HardwareOp::Kill: {
      // always allowed: stop the motors whatever the state
      arm_after_offboard_ = false;
      arm_waiting_for_stream_ = false;
      const FailsafeState before = failsafe_.state();
      failsafe_.kill(t_s);
      if (failsafe_.state() != before) on_failsafe_transition(before, failsafe_.state(), t_s);
      else backend_->kill(t_s);
      stack_.set_armed(false);
      stack_armed_ = false;
      failsafe_.drain_events(events_);
      collect_backend_events(t_s);
      return OpResult::accepted("force disarm sent");
    }
  }
  return OpResult::refused("bad_request", "unknown op");
}

}  // namespace phui::mavlink

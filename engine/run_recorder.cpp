#include "engine/run_recorder.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <system_error>

#include "engine/telemetry_signals.hpp"

namespace phui {
namespace {

namespace fs = std::filesystem;

void append_number(std::string& out, double x) {
  if (std::isnan(x)) {
    out += "nan";
    return;
  }
  if (std::isinf(x)) {
    out += x > 0 ? "inf" : "-inf";
    return;
  }
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, x, std::chars_format::general, 7);
  out.append(buf, r.ptr);
}

std::string name_of(const World& world, VehicleId id) {
  const VehicleSnapshot* s = world.find_vehicle(id);
  return s ? s->name : std::string();
}
std::string name_of(const World& world, AvatarId id) {
  const AvatarSnapshot* a = world.find_avatar(id);
  return a ? a->name : std::string();
}

}  // namespace

struct RunRecorder::VehicleFile {
  VehicleId id;
  std::string name;
  std::FILE* f = nullptr;
  std::vector<TelemetrySignal> signals;
  int64_t k = 0;          // next telemetry instant k / rate
  double next_s = 0.0;
};

RunRecorder::RunRecorder() = default;
RunRecorder::~RunRecorder() { close(); }

std::string RunRecorder::telemetry_file_name(const std::string& vehicle) {
  std::string safe;
  for (const char c : vehicle)
    safe += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.') ? c : '_';
  if (safe.empty() || safe.front() == '.') safe = "_" + safe;
  return "telemetry_" + safe + ".csv";
}

void RunRecorder::set_error(const std::string& e) {
  if (error_.empty()) error_ = e;
}

std::string RunRecorder::open(const std::string& dir, const World& world, const nlohmann::json& description,
                              double telemetry_rate_Hz) {
  close();
  error_.clear();
  rows_ = 0;
  if (!(telemetry_rate_Hz > 0.0) || !std::isfinite(telemetry_rate_Hz))
    return error_ = "telemetry_rate_Hz: expected > 0, got " + std::to_string(telemetry_rate_Hz);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir, ec)) return error_ = dir + ": cannot create the run directory: " + ec.message();
  dir_ = dir;
  period_s_ = 1.0 / telemetry_rate_Hz;
  open_ = true;
  if (!description.is_null()) {
    if (std::string e = write_json("scenario.json", description); !e.empty()) {
      open_ = false;
      return e;
    }
  }
  const fs::path base(dir_);
  events_ = std::fopen((base / "events.jsonl").string().c_str(), "wb");
  avatars_ = std::fopen((base / "avatars.csv").string().c_str(), "wb");
  if (!events_ || !avatars_) {
    const std::string e = dir_ + ": cannot create files: " + std::strerror(errno);
    close();
    return error_ = e;
  }
  std::fputs("t_s,avatar,hand_x,hand_y,hand_z,target_x,target_y,target_z,phase,in_contact,F_x,F_y,F_z,action\n",
             avatars_);
  avatars_k_ = static_cast<int64_t>(std::floor(world.time_s() / period_s_));
  avatars_next_s_ = world.time_s();
  for (const VehicleId id : world.vehicle_ids()) file_for(world, world.vehicle(id));
  return error_;
}

RunRecorder::VehicleFile* RunRecorder::file_for(const World& world, const VehicleSnapshot& s) {
  for (auto& v : vehicles_)
    if (v->id == s.id) return v.get();
  auto v = std::make_unique<VehicleFile>();
  v->id = s.id;
  v->name = s.name;
  v->signals = telemetry_signals(s.n_sensors);
  v->k = static_cast<int64_t>(std::floor(world.time_s() / period_s_));
  v->next_s = world.time_s();
  const fs::path path = fs::path(dir_) / telemetry_file_name(s.name);
  v->f = std::fopen(path.string().c_str(), "wb");
  if (!v->f) {
    set_error(path.string() + ": cannot create: " + std::strerror(errno));
    return nullptr;
  }
  std::string header;
  for (size_t i = 0; i < v->signals.size(); ++i) header += (i ? "," : "") + v->signals[i].name;
  header += '\n';
  std::fwrite(header.data(), 1, header.size(), v->f);
  vehicles_.push_back(std::move(v));
  return vehicles_.back().get();
}

void RunRecorder::on_tick(const World& world) {
  if (!open_ || !error_.empty()) return;
  const double t = world.time_s();
  const double eps = 1e-9;
  // nothing due (the common case): no work
  double next_due = avatars_ ? avatars_next_s_ : 1e300;
  for (const auto& v : vehicles_) next_due = std::min(next_due, v->next_s);
  if (t < next_due - eps && world.vehicle_count() == static_cast<int>(vehicles_.size())) return;
  for (const VehicleId id : world.vehicle_ids()) {
    const VehicleSnapshot& s = world.vehicle(id);
    VehicleFile* v = file_for(world, s);
    if (!v || !v->f) continue;
    const bool fresh = s.control_tick || s.control == VehicleControl::Manual;
    if (!fresh || t < v->next_s - eps) continue;
    line_.clear();
    for_each_telemetry_value(v->signals, s, [this](double x) {
      append_number(line_, x);
      line_ += ',';
    });
    if (line_.empty()) line_ += '\n';
    else line_.back() = '\n';  // the last separator ends the row
    if (std::fwrite(line_.data(), 1, line_.size(), v->f) != line_.size()) set_error(v->name + ": write failed");
    ++rows_;
    // next instant strictly after now (k / rate, no accumulated rounding)
    while (v->next_s <= t + eps) v->next_s = static_cast<double>(++v->k) * period_s_;
  }
  if (avatars_ && t >= avatars_next_s_ - eps) {
    for (const AvatarId id : world.avatar_ids()) {
      const AvatarSnapshot& a = world.avatar(id);
      line_.clear();
      append_number(line_, t);
      line_ += ',' + a.name;
      for (const Vec3* v : {&a.hand_p_W_m, &a.target_W_m})
        for (int k = 0; k < 3; ++k) line_ += ',', append_number(line_, (*v)[k]);
      line_ += ',';
      line_ += to_string(a.phase);
      line_ += a.in_contact ? ",1" : ",0";
      for (int k = 0; k < 3; ++k) line_ += ',', append_number(line_, a.contact_force_W_N[k]);
      line_ += ',';
      line_ += a.has_action ? to_string(a.action.kind) : "none";
      line_ += '\n';
      std::fwrite(line_.data(), 1, line_.size(), avatars_);
    }
    while (avatars_next_s_ <= t + eps) avatars_next_s_ = static_cast<double>(++avatars_k_) * period_s_;
  }
}

void RunRecorder::on_events(const World& world, const std::vector<WorldEvent>& events) {
  if (!open_ || !events_ || !error_.empty()) return;
  for (const WorldEvent& e : events) {
    nlohmann::json j = {{"t_s", e.t_s}, {"step", e.step}, {"kind", to_string(e.kind)}};
    if (e.vehicle.valid()) j["vehicle"] = name_of(world, e.vehicle);
    switch (e.kind) {
      case WorldEventKind::ButtonChanged:
        j["sensor"] = e.sensor;
        j["active"] = e.active;
        j["level"] = e.level;
        break;
      case WorldEventKind::ContactBegan:
      case WorldEventKind::ContactEnded:
        j["partner"] = to_string(e.partner.kind);
        if (e.partner.kind == ContactPartnerKind::Vehicle) j["partner_name"] = name_of(world, e.partner.vehicle);
        if (e.partner.kind == ContactPartnerKind::Avatar) j["partner_name"] = name_of(world, e.partner.avatar);
        break;
      default:
        if (e.avatar.valid()) j["avatar"] = name_of(world, e.avatar);
        j["action"] = to_string(e.action);
        break;
    }
    const std::string line = j.dump() + "\n";
    std::fwrite(line.data(), 1, line.size(), events_);
  }
}

std::string RunRecorder::write_json(const std::string& name, const nlohmann::json& j) {
  if (dir_.empty()) return "write_json: the recorder was never opened";
  const fs::path path = fs::path(dir_) / name;
  std::ofstream out(path, std::ios::binary);
  out << j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
  if (!out) {
    set_error(path.string() + ": cannot write");
    return error_;
  }
  return "";
}

void RunRecorder::close() {
  for (auto& v : vehicles_)
    if (v->f) {
      if (std::fclose(v->f) != 0) set_error(v->name + ": close failed");
      v->f = nullptr;
    }
  vehicles_.clear();
  for (std::FILE** f : {&avatars_, &events_})
    if (*f) {
      std::fclose(*f);
      *f = nullptr;
    }
  open_ = false;
}

}  // namespace phui

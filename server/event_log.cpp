#include "server/event_log.hpp"

#include <algorithm>

#include "server/json_writer.hpp"

namespace phui::server {

EventLog::EventLog(std::size_t capacity) : ring_(std::max<std::size_t>(capacity, 1)) {}

uint64_t EventLog::publish(double t_s, const std::string& type, const nlohmann::json& fields,
                           uint64_t session) {
  // encode outside the lock
  auto ev = std::make_shared<Event>();
  ev->t_s = t_s;
  ev->session = session;
  JsonWriter w(ev->json);
  w.begin_object().field("type", type).field("t_s", t_s);
  if (fields.is_object()) {
    for (auto it = fields.begin(); it != fields.end(); ++it) {
      if (it.key() == "type" || it.key() == "t_s") continue;
      w.key(it.key()).raw(it->dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
    }
  }
  w.end_object();

  std::lock_guard lock(mu_);
  ev->seq = next_++;
  ring_[ev->seq % ring_.size()] = std::move(ev);
  return next_ - 1;
}

EventLog::ReadResult EventLog::read(uint64_t from, std::size_t max_events,
                                    std::vector<std::shared_ptr<const Event>>& out) const {
  std::lock_guard lock(mu_);
  ReadResult r;
  const uint64_t oldest = next_ > ring_.size() ? next_ - ring_.size() : 1;
  if (from < oldest) {
    r.dropped = oldest - from;
    from = oldest;
  }
  uint64_t seq = from;
  for (std::size_t n = 0; seq < next_ && n < max_events; ++seq, ++n)
    out.push_back(ring_[seq % ring_.size()]);
  r.next = seq;
  return r;
}

uint64_t EventLog::next_seq() const {
  std::lock_guard lock(mu_);
  return next_;
}

}  // namespace phui::server

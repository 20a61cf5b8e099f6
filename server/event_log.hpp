#pragma once
// EventLog: a bounded, shared log of world events (button changes, contacts, failsafes,
// errors, command failures) that every client reads with its own cursor — one event
// queue per client without copying events per client. Publishing never blocks on
// readers: when a reader falls more than `capacity` events behind, the oldest events are
// overwritten and the reader is told how many it missed.
// Thread-safe (one mutex; events are rare compared to telemetry).
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace phui::server {

struct Event {
  uint64_t seq = 0;      // assigned by the log, consecutive
  double t_s = 0.0;      // sim time
  uint64_t session = 0;  // 0: for every subscriber; else only for that session
  std::string json;      // the encoded event object: {"type": ..., "t_s": ..., ...}
};

class EventLog {
 public:
  explicit EventLog(std::size_t capacity = 4096);

  // Appends {"type": type, "t_s": t_s, ...fields} (fields must be an object or null).
  // Returns the event's seq.
  uint64_t publish(double t_s, const std::string& type, const nlohmann::json& fields,
                   uint64_t session = 0);

  struct ReadResult {
    uint64_t next = 0;     // cursor to pass next time
    uint64_t dropped = 0;  // events overwritten before this reader saw them
  };
  // Appends the events with seq >= from (at most max_events) to `out`.
  ReadResult read(uint64_t from, std::size_t max_events,
                  std::vector<std::shared_ptr<const Event>>& out) const;

  // The cursor of a reader that wants only events published from now on.
  uint64_t next_seq() const;
  std::size_t capacity() const { return ring_.size(); }

 private:
  mutable std::mutex mu_;
  std::vector<std::shared_ptr<const Event>> ring_;
  uint64_t next_ = 1;  // seq of the next event
};

}  // namespace phui::server

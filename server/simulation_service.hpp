#pragma once
// SimulationService: everything the websocket server needs from the running world, and
// nothing more. The server's network thread only calls these methods; it never touches
// the world. Implementations: WorldRunner (server/world_runner.hpp, the real Bullet world
// on its own thread) and the fake of tests/server.
//
// Threading contract (every method below):
//   describe(), submit(), latest(), events() are thread-safe and never block on the
//   world's step (at most on a short mutex). The notifier is called on the world thread
//   after each published snapshot or event; it must be cheap and must not call back into
//   the service.
#include <functional>
#include <memory>
#include <mutex>
#include <string>

#include <nlohmann/json.hpp>

#include "server/commands.hpp"
#include "server/event_log.hpp"
#include "server/protocol_error.hpp"
#include "server/snapshot.hpp"
#include "server/world_description.hpp"

namespace phui::server {

// The synchronous answer to submit(): queued (ok, with optional result fields for the
// reply) or refused (code + message).
struct SubmitResult {
  bool ok = true;
  ErrorCode code = ErrorCode::InternalError;
  std::string message;
  nlohmann::json result = nlohmann::json::object();  // merged into the ok reply

  static SubmitResult accepted(nlohmann::json fields = nlohmann::json::object()) {
    SubmitResult r;
    r.result = std::move(fields);
    return r;
  }
  static SubmitResult refused(ErrorCode code, std::string message) {
    SubmitResult r;
    r.ok = false;
    r.code = code;
    r.message = std::move(message);
    return r;
  }
};

class SimulationService {
 public:
  virtual ~SimulationService() = default;

  // The current description (never null). Replaced, never mutated.
  virtual std::shared_ptr<const WorldDescription> describe() const = 0;

  // Queues a command that parse_command() built and validated against describe().
  // Applied by the world thread at the next step boundary (also while paused). May refuse
  // with Busy (queue full), NotAvailable, ... Failures discovered when applying are
  // published as a `command_failed` event addressed to cmd.session.
  virtual SubmitResult submit(CommandEnvelope cmd) = 0;

  // The latest published snapshot (never null).
  virtual std::shared_ptr<const Snapshot> latest() const = 0;

  // World events (button changes, contacts, failsafes, errors, command failures).
  virtual const EventLog& events() const = 0;

  // Called on the world thread after each publication (snapshot or event); nullptr clears.
  void set_notifier(std::function<void()> fn) {
    std::lock_guard lock(notifier_mu_);
    notifier_ = std::move(fn);
  }

 protected:
  // For implementations: tell the server something new is there.
  void notify() {
    std::lock_guard lock(notifier_mu_);
    if (notifier_) notifier_();
  }

 private:
  std::mutex notifier_mu_;
  std::function<void()> notifier_;
};

}  // namespace phui::server

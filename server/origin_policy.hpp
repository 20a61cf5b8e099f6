#pragma once
// OriginPolicy: which browser pages may open a websocket to the server (the Origin header
// of the handshake; non-browser clients send none and are allowed). By default: pages
// served over http(s) from the bind host or a loopback name (localhost, 127.0.0.1,
// [::1]) on any port; more with --allow-origin (exact origins, or "*" for any).
// Thread-safe (immutable).
#include <string>
#include <string_view>
#include <vector>

namespace phui::server {

class OriginPolicy {
 public:
  OriginPolicy(const std::string& bind_host, const std::vector<std::string>& extra_origins);

  // origin "" (no header) => allowed
  bool allowed(std::string_view origin) const;

  // The host of an origin ("http://Example.org:8080" => "example.org"; "[::1]" keeps its
  // brackets); "" if it is not an http(s) origin.
  static std::string host_of(std::string_view origin);

 private:
  std::vector<std::string> hosts_;    // lower case
  std::vector<std::string> origins_;  // lower case, no trailing slash
  bool any_ = false;
};

}  // namespace phui::server

#include "server/origin_policy.hpp"

#include <algorithm>
#include <cctype>

namespace phui::server {

namespace {

std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return std::tolower(c); });
  return out;
}

std::string normalise(std::string_view origin) {
  std::string o = lower(origin);
  while (!o.empty() && o.back() == '/') o.pop_back();
  return o;
}

}  // namespace

std::string OriginPolicy::host_of(std::string_view origin) {
  const std::string o = lower(origin);
  std::string_view rest;
  if (o.rfind("http://", 0) == 0) {
    rest = std::string_view(o).substr(7);
  } else if (o.rfind("https://", 0) == 0) {
    rest = std::string_view(o).substr(8);
  } else {
    return "";
  }
  rest = rest.substr(0, rest.find('/'));
  if (!rest.empty() && rest.front() == '[') {
    const std::size_t close = rest.find(']');
    if (close == std::string_view::npos) return "";
    return std::string(rest.substr(0, close + 1));
  }
  return std::string(rest.substr(0, rest.find(':')));
}

OriginPolicy::OriginPolicy(const std::string& bind_host, const std::vector<std::string>& extra_origins) {
  hosts_ = {"localhost", "127.0.0.1", "[::1]"};
  std::string b = lower(bind_host);
  if (b.find(':') != std::string::npos && b.front() != '[') b = "[" + b + "]";  // IPv6 literal
  if (!b.empty() && b != "0.0.0.0" && b != "[::]") hosts_.push_back(b);
  for (const auto& e : extra_origins) {
    if (e == "*") any_ = true;
    else origins_.push_back(normalise(e));
  }
}

bool OriginPolicy::allowed(std::string_view origin) const {
  if (origin.empty() || any_) return true;
  const std::string o = normalise(origin);
  if (std::find(origins_.begin(), origins_.end(), o) != origins_.end()) return true;
  const std::string host = host_of(o);
  if (host.empty()) return false;
  return std::find(hosts_.begin(), hosts_.end(), host) != hosts_.end();
}

}  // namespace phui::server

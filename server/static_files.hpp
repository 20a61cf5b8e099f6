#pragma once
// StaticFiles: the plain-HTTP side of the server's port — the web client's files from
// one directory. (method, request target) => (status, content type, body).
// Safe path resolution: percent-decoded, `..`/hidden segments, NUL and backslashes
// rejected, symlinks resolved and required to stay inside the root; only GET and HEAD;
// unknown paths are 404 (outside-the-root paths too, so nothing is revealed).
// Thread-safe (no mutable state).
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

namespace phui::server {

struct HttpResponse {
  int status = 404;
  std::string content_type = "text/plain; charset=utf-8";
  std::string body;
  bool head_only = false;  // HEAD: send the headers of `body` but no body
};

class StaticFiles {
 public:
  // `root` = "" disables file serving (every request answers 404).
  explicit StaticFiles(std::string root = "");

  bool enabled() const { return !root_.empty(); }
  const std::filesystem::path& root() const { return root_; }

  HttpResponse serve(std::string_view method, std::string_view target) const;

  // The file a request target maps to (nullopt: invalid, outside the root, or missing).
  std::optional<std::filesystem::path> resolve(std::string_view target) const;

  static constexpr std::uintmax_t kMaxFileBytes = 64u << 20;

 private:
  std::filesystem::path root_;  // canonical
};

// MIME type of a file name's extension ("application/octet-stream" if unknown).
const char* mime_type(const std::filesystem::path& file);

// Percent-decoding of a URL path; nullopt for malformed escapes or a decoded NUL.
std::optional<std::string> percent_decode(std::string_view s);

}  // namespace phui::server

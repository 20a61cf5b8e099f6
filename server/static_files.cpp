#include "server/static_files.hpp"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <iterator>
#include <vector>

namespace phui::server {

namespace {

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// true when `p` is `root` or inside it (both canonical)
bool is_within(const std::filesystem::path& root, const std::filesystem::path& p) {
  auto r = root.begin(), q = p.begin();
  for (; r != root.end(); ++r, ++q) {
    if (q == p.end() || *r != *q) return false;
  }
  return true;
}

HttpResponse text(int status, std::string body) {
  HttpResponse r;
  r.status = status;
  r.body = std::move(body);
  return r;
}

}  // namespace

std::optional<std::string> percent_decode(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    char c = s[i];
    if (c == '%') {
      if (i + 2 >= s.size()) return std::nullopt;  // needs two hex digits
      const int hi = hex_value(s[i + 1]), lo = hex_value(s[i + 2]);
      if (hi < 0 || lo < 0) return std::nullopt;
      c = static_cast<char>(hi * 16 + lo);
      i += 2;
    }
    if (c == '\0') return std::nullopt;
    out += c;
  }
  return out;
}

const char* mime_type(const std::filesystem::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  static const std::pair<const char*, const char*> table[] = {
      {".html", "text/html; charset=utf-8"},   {".htm", "text/html; charset=utf-8"},
      {".js", "text/javascript; charset=utf-8"}, {".mjs", "text/javascript; charset=utf-8"},
      {".css", "text/css; charset=utf-8"},     {".json", "application/json"},
      {".map", "application/json"},            {".txt", "text/plain; charset=utf-8"},
      {".md", "text/markdown; charset=utf-8"}, {".svg", "image/svg+xml"},
      {".png", "image/png"},                   {".jpg", "image/jpeg"},
      {".jpeg", "image/jpeg"},                 {".gif", "image/gif"},
      {".webp", "image/webp"},                 {".ico", "image/x-icon"},
      {".wasm", "application/wasm"},           {".woff", "font/woff"},
      {".woff2", "font/woff2"},                {".ttf", "font/ttf"},
      {".glb", "model/gltf-binary"},           {".gltf", "model/gltf+json"},
      {".csv", "text/csv; charset=utf-8"},
  };
  for (const auto& [e, m] : table)
    if (ext == e) return m;
  return "application/octet-stream";
}

StaticFiles::StaticFiles(std::string root) {
  if (root.empty()) return;
  std::error_code ec;
  root_ = std::filesystem::canonical(root, ec);
  if (ec || !std::filesystem::is_directory(root_)) root_.clear();
}

std::optional<std::filesystem::path> StaticFiles::resolve(std::string_view target) const {
  if (root_.empty()) return std::nullopt;
  // path part of the request target (no query, no fragment)
  const std::size_t end = target.find_first_of("?#");
  std::string_view raw = target.substr(0, end);
  if (raw.empty() || raw.front() != '/') return std::nullopt;
  const auto decoded = percent_decode(raw);
  if (!decoded || decoded->find('\\') != std::string::npos) return std::nullopt;

  std::filesystem::path p = root_;
  std::size_t pos = 1;
  const std::string& d = *decoded;
  while (pos <= d.size()) {
    const std::size_t slash = d.find('/', pos);
    const std::string seg = d.substr(pos, slash == std::string::npos ? std::string::npos : slash - pos);
    pos = slash == std::string::npos ? d.size() + 1 : slash + 1;
    if (seg.empty() || seg == ".") continue;
    if (seg.front() == '.') return std::nullopt;  // "..", hidden files (.git, .env)
    p /= seg;
  }
  std::error_code ec;
  if (std::filesystem::is_directory(p, ec)) p /= "index.html";
  const std::filesystem::path canon = std::filesystem::canonical(p, ec);
  if (ec || !is_within(root_, canon)) return std::nullopt;  // missing, or a symlink out
  if (!std::filesystem::is_regular_file(canon, ec)) return std::nullopt;
  return canon;
}

HttpResponse StaticFiles::serve(std::string_view method, std::string_view target) const {
  if (method != "GET" && method != "HEAD") return text(405, "method not allowed\n");
  const bool head = method == "HEAD";
  if (root_.empty()) {
    auto r = text(404, "not found (this server has no web client; start it with --web DIR)\n");
    r.head_only = head;
    return r;
  }
  const auto file = resolve(target);
  if (!file) {
    auto r = text(404, "not found\n");
    r.head_only = head;
    return r;
  }
  std::error_code ec;
  const auto size = std::filesystem::file_size(*file, ec);
  if (ec) return text(404, "not found\n");
  if (size > kMaxFileBytes) return text(500, "file too large\n");
  std::ifstream in(*file, std::ios::binary);
  if (!in) return text(404, "not found\n");
  HttpResponse r;
  r.status = 200;
  r.content_type = mime_type(*file);
  r.body.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  r.head_only = head;
  return r;
}

}  // namespace phui::server

#include "tools/phui/progress_line.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>

namespace phui::cli {

std::string fmt_duration(double s) {
  if (!std::isfinite(s)) return "?";
  char buf[32];
  if (s < 60.0) std::snprintf(buf, sizeof buf, "%.1f s", s);
  else std::snprintf(buf, sizeof buf, "%d min %02d s", static_cast<int>(s / 60.0), static_cast<int>(std::fmod(s, 60.0)));
  return buf;
}

ProgressLine::ProgressLine(bool enabled, const char* rtf_format)
    : enabled_(enabled), tty_(isatty(STDERR_FILENO) == 1), rtf_format_(rtf_format) {}

void ProgressLine::update(double t_s, double duration_s, double wall_s) {
  if (!enabled_) return;
  const double fraction = duration_s > 0 ? t_s / duration_s : 1.0;
  const double rtf = wall_s > 0 ? t_s / wall_s : 0.0;
  const double eta = rtf > 0 ? (duration_s - t_s) / rtf : NAN;
  char rtf_text[32];
  std::snprintf(rtf_text, sizeof rtf_text, rtf_format_, rtf);
  char line[160];
  std::snprintf(line, sizeof line, "t = %7.2f / %.2f s (%3.0f %%)  %sx real time  ETA %s", t_s, duration_s,
                100.0 * fraction, rtf_text, fmt_duration(eta).c_str());
  if (tty_) {
    std::fprintf(stderr, "\r%-78s", line);
    if (fraction >= 1.0) std::fputc('\n', stderr);
    std::fflush(stderr);
  } else if (fraction >= next_decile_ - 1e-9) {
    std::fprintf(stderr, "%s\n", line);
    while (next_decile_ <= fraction + 1e-9) next_decile_ += 0.1;
  }
}

}  // namespace phui::cli

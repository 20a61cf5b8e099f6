#pragma once
// ProgressLine: the progress output of the long-running commands (`phui run`, `phui stress`):
// sim time, real-time factor and ETA as one updating line on a terminal, a line every 10 %
// otherwise (CI logs). (sim time, duration, wall time) => a line on stderr.
#include <string>

namespace phui::cli {

// "12.3 s" below a minute, "4 min 05 s" above; "?" when not finite.
std::string fmt_duration(double s);

class ProgressLine {
 public:
  // `rtf_format`: printf format of the real-time factor (e.g. "%7.1f" for large ones).
  explicit ProgressLine(bool enabled, const char* rtf_format = "%7.1f");

  void update(double t_s, double duration_s, double wall_s);

 private:
  bool enabled_;
  bool tty_;
  const char* rtf_format_;
  double next_decile_ = 0.1;
};

}  // namespace phui::cli

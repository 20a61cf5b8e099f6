#pragma once
// AlternatingRounds: the cost of A against B from timed rounds of each in turn, as
//   (steps per round, step of A, step of B, a clock) => per round: one untimed step of A
//   (it brings A's memory back into the caches), `steps` timed steps of A, the same for B;
//   the totals of each side and the median, min and max of the rounds' ratios A / B.
// Why rounds in turn: a change of the machine's speed (this VM's drifts by up to 1.7x over
// minutes) then hits both sides of a round instead of one whole measurement, and the median
// drops the rounds it hit unevenly. Used by bench_world's BM_OursVsBare and by
// StressRunner::compare_bare (the World against bare Bullet stepping the same bodies).
// Allocation-free in round() after reserve(); not thread-safe.
#include <algorithm>
#include <vector>

namespace phui {

class AlternatingRounds {
 public:
  void reserve(int rounds) { ratios_.reserve(static_cast<size_t>(std::max(rounds, 0))); }

  // Steps per side and round for a world of n vehicles: ~50 000 vehicle-steps, at least 100
  // steps (long enough for the CPU clock's resolution, short next to the VM's drifts).
  static int steps_per_round(int n_vehicles) { return std::max(100, 50000 / std::max(n_vehicles, 1)); }

  // One round of each side; now_s: a clock in seconds (e.g. the thread's or the process's
  // CPU time).
  template <class StepA, class StepB, class Clock>
  void round(int steps, StepA&& step_a, StepB&& step_b, Clock&& now_s) {
    const double a = timed(steps, step_a, now_s);
    const double b = timed(steps, step_b, now_s);
    a_s_ += a;
    b_s_ += b;
    if (b > 0.0) ratios_.push_back(a / b);
  }

  int rounds() const { return static_cast<int>(ratios_.size()); }
  double a_s() const { return a_s_; }  // timed seconds of A over all rounds
  double b_s() const { return b_s_; }
  // of the rounds' ratios A / B (0 before any round); sorts them
  double median() { return sorted() ? ratios_[ratios_.size() / 2] : 0.0; }
  double min() { return sorted() ? ratios_.front() : 0.0; }
  double max() { return sorted() ? ratios_.back() : 0.0; }

 private:
  template <class Step, class Clock>
  static double timed(int steps, Step& step, Clock& now_s) {
    step();  // untimed: back into the caches
    const double t0 = now_s();
    for (int k = 0; k < steps; ++k) step();
    return now_s() - t0;
  }
  bool sorted() {
    std::sort(ratios_.begin(), ratios_.end());
    return !ratios_.empty();
  }

  std::vector<double> ratios_;
  double a_s_ = 0.0, b_s_ = 0.0;
};

}  // namespace phui

#include "vehicles/split_result.hpp"

#include <algorithm>

namespace phui {

const char* to_string(SplitStatus s) {
  switch (s) {
    case SplitStatus::Ok: return "ok";
    case SplitStatus::NoneActive: return "none_active";
    case SplitStatus::Degenerate: return "degenerate";
    case SplitStatus::SolverFailure: return "solver_failure";
  }
  return "unknown";
}

void assign_split_result(SplitResult& out, const SplitResult& in) {
  const int n = std::clamp(std::max(out.n_active, in.n_active), 0, kMaxSensors);
  out.status = in.status;
  out.F_dis_B = in.F_dis_B;
  out.tau_dis_B = in.tau_dis_B;
  out.n_active = in.n_active;
  std::copy_n(in.sensor.begin(), n, out.sensor.begin());
  std::copy_n(in.F_int_B.begin(), n, out.F_int_B.begin());
  std::copy_n(in.tau_int_z_B.begin(), n, out.tau_int_z_B.begin());
  out.F_int_H = in.F_int_H;
  out.tau_int_B = in.tau_int_B;
  out.objective = in.objective;
  out.iterations = in.iterations;
}

}  // namespace phui

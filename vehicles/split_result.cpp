#include "vehicles/split_result.hpp"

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

}  // namespace phui

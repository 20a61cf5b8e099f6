#pragma once
// TrajectorySpec: what the desired trajectory p_d(t) should be (the input of the
// trajectory generator). Plain data, so scenarios and the server can build it.
#include <vector>

#include "vehicles/linalg.hpp"

namespace phui {

enum class TrajectoryKind { Hover, Takeoff, Land, Circle, Waypoints };

struct TrajectorySpec {
  TrajectoryKind kind = TrajectoryKind::Hover;
  Vec3 position_W_m = Vec3(0.0, 0.0, 1.0);  // Hover: the point; Takeoff: target above start
                                            // Circle: centre
  double yaw_rad = 0.0;                     // desired yaw ψ_d
  double duration_s = 3.0;                  // Takeoff / Land duration
  double diameter_m = 3.0;                  // Circle (paper §9.2: 3 m)
  double speed_mps = 0.3;                   // Circle tangential speed (§9.2: 0.3 m/s),
                                            // Waypoints cruise speed, Land descent speed
  bool clockwise = false;                   // Circle direction seen from above
  std::vector<Vec3> waypoints_W_m;          // Waypoints (visited in order)
};

}  // namespace phui

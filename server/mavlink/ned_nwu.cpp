#include "server/mavlink/ned_nwu.hpp"

#include <cmath>
#include <string>

namespace phui::mavlink {

namespace {

// T = diag(1, -1, -1): the flip between NWU and NED, and between FLU and FRD
Vec3 flip(const Vec3& v) { return Vec3(v.x(), -v.y(), -v.z()); }

// T R T: rows 1, 2 and columns 1, 2 change sign (entries (0,1),(0,2),(1,0),(2,0) flip)
Mat3 flip(const Mat3& R) {
  Mat3 out = R;
  out(0, 1) = -R(0, 1);
  out(0, 2) = -R(0, 2);
  out(1, 0) = -R(1, 0);
  out(2, 0) = -R(2, 0);
  return out;
}

// conjugation by the π rotation about x: vector part (x, y, z) -> (x, -y, -z)
Eigen::Quaterniond flip(const Eigen::Quaterniond& q) { return Eigen::Quaterniond(q.w(), q.x(), -q.y(), -q.z()); }

std::array<float, 21> flip_cov(const std::array<float, 21>& c) {
  constexpr std::array<float, 6> s = {1.0f, -1.0f, -1.0f, 1.0f, -1.0f, -1.0f};
  std::array<float, 21> out{};
  int k = 0;
  for (int i = 0; i < 6; ++i)
    for (int j = i; j < 6; ++j, ++k) out[k] = s[i] * s[j] * c[k];
  return out;
}

}  // namespace

Vec3 ned_from_nwu(const Vec3& v_NWU) { return flip(v_NWU); }
Vec3 nwu_from_ned(const Vec3& v_NED) { return flip(v_NED); }
Vec3 frd_from_flu(const Vec3& v_FLU) { return flip(v_FLU); }
Vec3 flu_from_frd(const Vec3& v_FRD) { return flip(v_FRD); }

Mat3 R_NED_FRD_from_R_NWU_FLU(const Mat3& R_NWU_FLU) { return flip(R_NWU_FLU); }
Mat3 R_NWU_FLU_from_R_NED_FRD(const Mat3& R_NED_FRD) { return flip(R_NED_FRD); }

Eigen::Quaterniond q_NED_FRD_from_q_NWU_FLU(const Eigen::Quaterniond& q_NWU_FLU) { return flip(q_NWU_FLU); }
Eigen::Quaterniond q_NWU_FLU_from_q_NED_FRD(const Eigen::Quaterniond& q_NED_FRD) { return flip(q_NED_FRD); }

std::array<float, 4> mavlink_q_from_R_WB(const Mat3& R_WB) {
  Eigen::Quaterniond q(R_NED_FRD_from_R_NWU_FLU(R_WB));
  q.normalize();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // same rotation, canonical sign
  return {static_cast<float>(q.w()), static_cast<float>(q.x()), static_cast<float>(q.y()),
          static_cast<float>(q.z())};
}

Result<Mat3> R_WB_from_mavlink_q(const std::array<float, 4>& q_NED_FRD) {
  const Eigen::Quaterniond q(q_NED_FRD[0], q_NED_FRD[1], q_NED_FRD[2], q_NED_FRD[3]);
  if (!q.coeffs().allFinite()) return Result<Mat3>::failure("MAVLink quaternion is not finite");
  const double norm = q.norm();
  if (std::abs(norm - 1.0) > 0.1) {
    return Result<Mat3>::failure("MAVLink quaternion is not a rotation: norm " + std::to_string(norm));
  }
  return R_NWU_FLU_from_R_NED_FRD(q.normalized().toRotationMatrix());
}

std::array<float, 21> cov_upper_ned_from_nwu(const std::array<float, 21>& cov_NWU) { return flip_cov(cov_NWU); }
std::array<float, 21> cov_upper_nwu_from_ned(const std::array<float, 21>& cov_NED) { return flip_cov(cov_NED); }

}  // namespace phui::mavlink

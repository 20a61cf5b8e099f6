#include "engine/ring_contact_model.hpp"

#include <algorithm>
#include <cmath>

namespace phui {

namespace {

// z component of a × b for in-plane vectors
inline double cross_z(const Vec3& a, const Vec3& b) { return a.x() * b.y() - a.y() * b.x(); }

// an in-plane normal shorter than this carries nothing
constexpr double kMinInPlaneNormal = 1e-6;

}  // namespace

RingContactModel::RingContactModel(const RingParams& ring) {
  n_plane_.fill(Vec3::Zero());  // Eigen does not zero-initialise
  n_ = static_cast<int>(std::min<size_t>(ring.sensors.size(), kMaxSensors));
  for (int i = 0; i < n_; ++i) {
    Vec3 n = ring.sensors[i].normal_B;
    n.z() = 0.0;
    const double len = n.norm();
    if (std::isfinite(len) && len > kMinInPlaneNormal) {
      n_plane_[i] = n / len;
      order_[n_usable_++] = i;
    } else {
      n_plane_[i] = Vec3::Zero();
    }
  }
  // sort usable sensors by the angle of their normal (ties: by index, deterministic)
  std::sort(order_.begin(), order_.begin() + n_usable_, [this](int a, int b) {
    const double aa = std::atan2(n_plane_[a].y(), n_plane_[a].x());
    const double ab = std::atan2(n_plane_[b].y(), n_plane_[b].x());
    return aa < ab || (aa == ab && a < b);
  });
  for (int k = 0; k < n_usable_; ++k) {
    angle_[k] = std::atan2(n_plane_[order_[k]].y(), n_plane_[order_[k]].x());
  }
}

void RingContactModel::add_contact(const Vec3& F_B_N, RingLoad& load) const {
  // (F_B) => f_i += bracketing-pair solution of Σ f_i N_i = F_inplane
  if (!all_finite(F_B_N)) return;
  const Vec3 F(F_B_N.x(), F_B_N.y(), 0.0);
  load.to_mounts_B_N.z() += F_B_N.z();
  const double Fn = F.norm();
  if (Fn == 0.0) return;

  // adjacent pairs (a, b) in angular order, b counter-clockwise of a by less than π
  if (n_usable_ >= 2) {
    for (int k = 0; k < n_usable_; ++k) {
      const int a = order_[k];
      const int b = order_[(k + 1) % n_usable_];
      const Vec3& Na = n_plane_[a];
      const Vec3& Nb = n_plane_[b];
      const double s = cross_z(Na, Nb);  // sin of the cone's opening angle
      if (s <= 1e-12) continue;          // opening >= π (or parallel): not a cone
      const double ca = cross_z(F, Nb);  // >= 0 when F is clockwise of N_b
      const double cb = cross_z(Na, F);  // >= 0 when F is counter-clockwise of N_a
      // inside the cone (inclusive); tolerance relative to |F| for directions exactly
      // along a normal, where rounding may give -1e-17
      const double tol = 1e-12 * Fn;
      if (ca >= -tol && cb >= -tol && Na.dot(F) + Nb.dot(F) > -tol) {
        load.f_N[a] += std::max(0.0, ca / s);
        load.f_N[b] += std::max(0.0, cb / s);
        return;
      }
    }
  }
  nnls_fallback(F, load);
}

void RingContactModel::nnls_fallback(const Vec3& F, RingLoad& load) const {
  // (F_inplane) => min ‖F − Σ f_i N_i‖ over f >= 0, by enumeration (a 2-D NNLS optimum
  // uses at most two columns). Ties keep the first candidate (deterministic).
  double best_res = F.squaredNorm();
  int best_a = -1, best_b = -1;
  double best_fa = 0.0, best_fb = 0.0;
  for (int i = 0; i < n_; ++i) {
    const Vec3& Ni = n_plane_[i];
    const double fi = Ni.dot(F);
    if (fi <= 0.0) continue;
    const double res = (F - fi * Ni).squaredNorm();
    if (res < best_res - 1e-15 * F.squaredNorm()) {
      best_res = res; best_a = i; best_b = -1; best_fa = fi; best_fb = 0.0;
    }
  }
  for (int i = 0; i < n_; ++i) {
    for (int j = i + 1; j < n_; ++j) {
      const Vec3& Ni = n_plane_[i];
      const Vec3& Nj = n_plane_[j];
      const double s = cross_z(Ni, Nj);
      if (std::abs(s) <= 1e-12) continue;
      const double fi = cross_z(F, Nj) / s;
      const double fj = cross_z(Ni, F) / s;
      if (fi < 0.0 || fj < 0.0) continue;
      // exact solution (residual 0): prefer it over any inexact one
      if (best_res > 1e-24 * F.squaredNorm()) {
        best_res = 0.0; best_a = i; best_b = j; best_fa = fi; best_fb = fj;
      }
    }
  }
  Vec3 carried = Vec3::Zero();
  if (best_a >= 0) {
    load.f_N[best_a] += best_fa;
    carried += best_fa * n_plane_[best_a];
  }
  if (best_b >= 0) {
    load.f_N[best_b] += best_fb;
    carried += best_fb * n_plane_[best_b];
  }
  const Vec3 rest = F - carried;
  load.unsupported_B_N += rest;
  load.to_mounts_B_N += rest;
}

}  // namespace phui

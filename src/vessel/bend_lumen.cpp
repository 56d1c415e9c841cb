#include "angioforce/vessel/bend_lumen.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace af {

BendLumen::BendLumen(const BendParams& p, double end_extension) {
  if (!std::isfinite(end_extension) || end_extension < 0.0)
    throw std::invalid_argument("bend: end_extension = " + std::to_string(end_extension) +
                                " m must be finite and >= 0");
  Phantom ph = make_bend(p);  // validates p
  tree_ = std::move(ph.tree);
  access_ = ph.access;
  l_in_ = p.inlet_length;
  r_b_ = p.bend_radius;
  theta_ = p.bend_angle;
  l_out_ = p.outlet_length;
  r_ = p.radius;
  w_ = p.wall_thickness;
  ext_ = end_extension;
  flow_ = p.flow_rate * tree_.branches[0].flow_direction;
  centre_ = Vec3(l_in_, r_b_, 0.0);
  exit_ = Vec3(l_in_ + r_b_ * std::sin(theta_), r_b_ * (1.0 - std::cos(theta_)), 0.0);
  t_out_ = Vec3(std::cos(theta_), std::sin(theta_), 0.0);

  // bounds: the axis (inlet from its extension, the arc sampled at 0.5 deg with its sagitta,
  // the outlet to its extension) grown by the radius
  const Vec3 r3 = Vec3::Constant(r_);
  lo_ = Vec3(-ext_, 0.0, 0.0) - r3;
  hi_ = Vec3(-ext_, 0.0, 0.0) + r3;
  auto grow = [&](const Vec3& q, double r) {
    lo_ = lo_.cwiseMin(q - Vec3::Constant(r));
    hi_ = hi_.cwiseMax(q + Vec3::Constant(r));
  };
  const double step = 0.5 * kPi / 180.0;
  const int n = std::max(1, static_cast<int>(std::ceil(theta_ / step)));
  const double sag = r_b_ * (1.0 - std::cos(0.5 * theta_ / n));
  for (int i = 0; i <= n; ++i) {
    const double th = theta_ * i / n;
    grow(centre_ + r_b_ * Vec3(std::sin(th), -std::cos(th), 0.0), r_ + sag);
  }
  grow(exit_ + t_out_ * (l_out_ + ext_), r_);
}

void BendLumen::query_one(const Vec3& p, LumenSample& s) const noexcept {
  // inlet: the segment (0,0,0) -> (l_in,0,0), open backwards by ext
  const double u_in = std::clamp(p.x(), -ext_, l_in_);
  const Vec3 c_in(u_in, 0.0, 0.0);
  const double d_in = (p - c_in).norm();

  // arc: the closest point of the circle about centre_ in the x-y plane at the in-plane angle
  // of p (measured from -y toward +x), clamped to [0, theta]; on the circle's axis every angle
  // is as close, and 0 is taken
  const double qx = p.x() - centre_.x(), qy = p.y() - centre_.y();
  double psi = (qx == 0.0 && qy == 0.0) ? 0.0 : std::atan2(qx, -qy);
  psi = std::clamp(psi, 0.0, theta_);
  const Vec3 c_arc = centre_ + r_b_ * Vec3(std::sin(psi), -std::cos(psi), 0.0);
  const double d_arc = (p - c_arc).norm();

  // outlet: exit_ + u t_out, open forwards by ext
  const double u_out = std::clamp((p - exit_).dot(t_out_), 0.0, l_out_ + ext_);
  const Vec3 c_out = exit_ + u_out * t_out_;
  const double d_out = (p - c_out).norm();

  // one radius: the largest clearance is the smallest distance (ties: the first piece)
  Vec3 c, tangent;
  double d = 0.0;
  if (d_in <= d_arc && d_in <= d_out) {
    c = c_in;
    d = d_in;
    tangent = Vec3::UnitX();
    s.arc_length = u_in;
  } else if (d_arc <= d_out) {
    c = c_arc;
    d = d_arc;
    tangent = Vec3(std::cos(psi), std::sin(psi), 0.0);
    s.arc_length = l_in_ + r_b_ * psi;
  } else {
    c = c_out;
    d = d_out;
    tangent = t_out_;
    s.arc_length = l_in_ + r_b_ * theta_ + u_out;
  }
  s.clearance = r_ - d;
  s.n_wall = d < 1e-12 ? any_orthogonal(tangent) : Vec3((c - p) / d);
  s.branch_index = 0;
  s.tangent = tangent;
  s.radius = r_;
  s.wall_thickness = w_;
  s.flow_along_tangent = flow_;
}

void BendLumen::query_batch(std::span<const Vec3> points, std::span<LumenSample> out,
                            std::span<std::int32_t> /*hints*/) const noexcept {
  const std::size_t n = std::min(points.size(), out.size());
  for (std::size_t i = 0; i < n; ++i) query_one(points[i], out[i]);
}

const CenterlineTree& BendLumen::centerline() const noexcept { return tree_; }

void BendLumen::bounds(Vec3& lo, Vec3& hi) const noexcept {
  lo = lo_;
  hi = hi_;
}

}  // namespace af

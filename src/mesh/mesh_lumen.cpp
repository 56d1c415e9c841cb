// MeshLumen: clearance from the SurfaceField, centerline place from a uniform grid of
// candidate segment lists (every segment that can be the nearest one for some point of a cell).
#include "angioforce/mesh/mesh_lumen.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace af {

struct MeshLumen::Index {
  struct Seg {
    Vec3 a, d;        // start, a + d = end
    double inv_len2;  // 1 / |d|^2
    double len;
    double arc0;  // [m] arc length at a
    double r0, r1, w0, w1;
    Vec3 tangent;
    double flow;  // flow_rate * flow_direction
    int branch;
  };
  std::vector<Seg> segs;
  Vec3 origin = Vec3::Zero();
  double cell = 1.0;
  int n[3] = {1, 1, 1};
  std::vector<std::uint32_t> start;  // per cell, into `cand`; size cells + 1
  std::vector<std::uint32_t> cand;

  static double seg_dist(const Seg& s, const Vec3& p, double& t) noexcept {
    t = std::clamp((p - s.a).dot(s.d) * s.inv_len2, 0.0, 1.0);
    return (s.a + t * s.d - p).norm();
  }

  std::size_t cell_of(const Vec3& p) const noexcept {
    int c[3];
    for (int k = 0; k < 3; ++k) {
      const double u = (p[k] - origin[k]) / cell;
      c[k] = u <= 0 ? 0 : (u >= n[k] - 1 ? n[k] - 1 : static_cast<int>(u));
    }
    return (std::size_t(c[2]) * n[1] + c[1]) * n[0] + c[0];
  }
};

MeshLumen::MeshLumen(std::shared_ptr<const SurfaceField> field, CenterlineTree tree)
    : field_(std::move(field)), tree_(std::move(tree)), index_(std::make_unique<Index>()) {
  validate(tree_);
  Index& ix = *index_;
  for (std::size_t b = 0; b < tree_.branches.size(); ++b) {
    const Branch& br = tree_.branches[b];
    double arc = 0;
    for (std::size_t i = 0; i + 1 < br.points.size(); ++i) {
      Index::Seg s;
      s.a = br.points[i];
      s.d = br.points[i + 1] - br.points[i];
      s.len = s.d.norm();
      s.inv_len2 = 1.0 / (s.len * s.len);
      s.arc0 = arc;
      s.r0 = br.radius[i];
      s.r1 = br.radius[i + 1];
      s.w0 = br.wall_thickness[i];
      s.w1 = br.wall_thickness[i + 1];
      s.tangent = s.d / s.len;
      s.flow = br.flow_rate * br.flow_direction;
      s.branch = static_cast<int>(b);
      ix.segs.push_back(s);
      arc += s.len;
    }
  }
  // grid over the lumen's bounds and the centerline, cells of 2 mm or more, at most ~2^16 of them
  Vec3 lo, hi;
  field_->bounds(lo, hi);
  for (const auto& s : ix.segs) {
    lo = lo.cwiseMin(s.a).cwiseMin(s.a + s.d);
    hi = hi.cwiseMax(s.a).cwiseMax(s.a + s.d);
  }
  const double margin = 5e-3;
  lo -= Vec3::Constant(margin);
  hi += Vec3::Constant(margin);
  const Vec3 ext = hi - lo;
  ix.cell = std::max(2e-3, std::cbrt(ext.x() * ext.y() * ext.z() / 65536.0));
  for (int k = 0; k < 3; ++k) ix.n[k] = std::max(1, static_cast<int>(std::ceil(ext[k] / ix.cell)));
  ix.origin = lo;
  const std::size_t n_cells = std::size_t(ix.n[0]) * ix.n[1] * ix.n[2];
  ix.start.assign(n_cells + 1, 0);
  const double half_diag = 0.5 * std::sqrt(3.0) * ix.cell;
  std::vector<double> dc(ix.segs.size());
  for (std::size_t c = 0; c < n_cells; ++c) {
    const int i = static_cast<int>(c % ix.n[0]);
    const int j = static_cast<int>((c / ix.n[0]) % ix.n[1]);
    const int k = static_cast<int>(c / (std::size_t(ix.n[0]) * ix.n[1]));
    const Vec3 center = ix.origin + ix.cell * Vec3(i + 0.5, j + 0.5, k + 0.5);
    // U: the largest distance from the cell to the segment nearest its centre (reached at a
    // corner: distance to a segment is convex) bounds every point's nearest distance; a segment
    // is a candidate when its distance to the centre minus the half diagonal does not exceed U
    std::size_t s_near = 0;
    double d_near = 1e300;
    for (std::size_t s = 0; s < ix.segs.size(); ++s) {
      double t;
      dc[s] = Index::seg_dist(ix.segs[s], center, t);
      if (dc[s] < d_near) {
        d_near = dc[s];
        s_near = s;
      }
    }
    double u_max = 0;
    for (int q = 0; q < 8; ++q) {
      double t;
      const Vec3 corner =
          center + 0.5 * ix.cell * Vec3((q & 1) ? 1 : -1, (q & 2) ? 1 : -1, (q & 4) ? 1 : -1);
      u_max = std::max(u_max, Index::seg_dist(ix.segs[s_near], corner, t));
    }
    for (std::size_t s = 0; s < ix.segs.size(); ++s) {
      if (dc[s] - half_diag <= u_max) ix.cand.push_back(static_cast<std::uint32_t>(s));
    }
    ix.start[c + 1] = static_cast<std::uint32_t>(ix.cand.size());
  }
}

MeshLumen::~MeshLumen() = default;

void MeshLumen::query_batch(std::span<const Vec3> points, std::span<LumenSample> out,
                            std::span<std::int32_t> hints) const noexcept {
  const Index& ix = *index_;
  const std::size_t n = std::min(points.size(), std::min(out.size(), hints.size()));
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& p = points[i];
    LumenSample& s = out[i];
    Vec3 g;
    s.clearance = field_->sample(p, g);
    if (!all_finite(p)) {
      s.n_wall = Vec3::UnitX();
      hints[i] = -1;
      continue;
    }
    // nearest centerline segment among the cell's candidates
    const std::size_t c = ix.cell_of(p);
    double best = std::numeric_limits<double>::infinity(), bt = 0;
    std::uint32_t bs = ix.cand.empty() ? 0 : ix.cand[ix.start[c]];
    for (std::uint32_t k = ix.start[c]; k < ix.start[c + 1]; ++k) {
      double t;
      const double d = Index::seg_dist(ix.segs[ix.cand[k]], p, t);
      if (d < best) {
        best = d;
        bs = ix.cand[k];
        bt = t;
      }
    }
    const Index::Seg& sg = ix.segs[bs];
    s.branch_index = sg.branch;
    s.arc_length = sg.arc0 + bt * sg.len;
    s.tangent = sg.tangent;
    s.radius = sg.r0 + bt * (sg.r1 - sg.r0);
    s.wall_thickness = sg.w0 + bt * (sg.w1 - sg.w0);
    s.flow_along_tangent = sg.flow;
    // wall normal: the distance gradient; on a ridge where it vanishes, towards the centerline
    if (g.squaredNorm() > 0.25) {
      s.n_wall = g;
    } else {
      Vec3 to_axis = (sg.a + bt * sg.d) - p;
      to_axis -= to_axis.dot(sg.tangent) * sg.tangent;
      const double l = to_axis.norm();
      s.n_wall = l > 1e-12 ? Vec3(to_axis / l) : any_orthogonal(sg.tangent);
    }
    hints[i] = static_cast<std::int32_t>(bs);
  }
}

const CenterlineTree& MeshLumen::centerline() const noexcept { return tree_; }

void MeshLumen::bounds(Vec3& lo, Vec3& hi) const noexcept { field_->bounds(lo, hi); }

void MeshLumen::set_display_surface(const TriangleMesh& mesh) {
  display_xyz_.clear();
  display_xyz_.reserve(3 * mesh.vertices.size());
  for (const Vec3& v : mesh.vertices) {
    display_xyz_.push_back(static_cast<float>(v.x()));
    display_xyz_.push_back(static_cast<float>(v.y()));
    display_xyz_.push_back(static_cast<float>(v.z()));
  }
  display_triangles_.clear();
  display_triangles_.reserve(3 * mesh.triangles.size());
  for (const auto& t : mesh.triangles) {
    for (const int i : t) display_triangles_.push_back(static_cast<std::uint32_t>(i));
  }
}

void MeshLumen::display_surface(std::vector<float>& xyz,
                                std::vector<std::uint32_t>& triangles) const {
  xyz = display_xyz_;
  triangles = display_triangles_;
}

std::size_t MeshLumen::centerline_index_bytes() const noexcept {
  return index_->segs.capacity() * sizeof(Index::Seg) +
         index_->start.capacity() * sizeof(std::uint32_t) +
         index_->cand.capacity() * sizeof(std::uint32_t);
}

}  // namespace af

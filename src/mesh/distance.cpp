// Nearest-triangle queries with a median-split BVH and signed distance from pseudo-normals.
#include "distance.hpp"

#include <algorithm>
#include <cstdint>
#include <unordered_map>

namespace af::mesh_detail {

Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c,
                         int& feature) noexcept {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) {
    feature = 4;
    return a;
  }
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) {
    feature = 5;
    return b;
  }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    feature = 1;
    return a + v * ab;
  }
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) {
    feature = 6;
    return c;
  }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    feature = 3;
    return a + w * ac;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    feature = 2;
    return b + w * (c - b);
  }
  const double denom = va + vb + vc;
  if (!(std::abs(denom) > 0)) {  // zero-area triangle: fall back to its longest edge
    feature = 1;
    return a;
  }
  const double v = vb / denom, w = vc / denom;
  feature = 0;
  return a + ab * v + ac * w;
}

SignedDistance::SignedDistance(const TriangleMesh& mesh) : v_(mesh.vertices), t_(mesh.triangles) {
  const std::size_t nt = t_.size();
  face_n_.resize(nt);
  edge_n_.resize(nt);
  vert_n_.assign(v_.size(), Vec3::Zero());
  centroid_.resize(nt);
  // face normals and angle-weighted vertex normals
  for (std::size_t i = 0; i < nt; ++i) {
    const auto& t = t_[i];
    Vec3 n = (v_[t[1]] - v_[t[0]]).cross(v_[t[2]] - v_[t[0]]);
    const double len = n.norm();
    face_n_[i] = len > 0 ? Vec3(n / len) : Vec3::Zero();
    centroid_[i] = (v_[t[0]] + v_[t[1]] + v_[t[2]]) / 3.0;
    for (int k = 0; k < 3; ++k) {
      const Vec3 e1 = v_[t[(k + 1) % 3]] - v_[t[k]];
      const Vec3 e2 = v_[t[(k + 2) % 3]] - v_[t[k]];
      const double l = e1.norm() * e2.norm();
      if (l > 0) {
        const double ang = std::acos(std::clamp(e1.dot(e2) / l, -1.0, 1.0));
        vert_n_[t[k]] += ang * face_n_[i];
      }
    }
  }
  // edge pseudo-normals: sum of the (up to two) adjacent face normals
  std::unordered_map<std::uint64_t, Vec3> edge_sum;
  edge_sum.reserve(nt * 2);
  auto key = [](int a, int b) {
    return (std::uint64_t(std::min(a, b)) << 32) | std::uint32_t(std::max(a, b));
  };
  for (std::size_t i = 0; i < nt; ++i) {
    for (int k = 0; k < 3; ++k) {
      auto [it, ins] = edge_sum.try_emplace(key(t_[i][k], t_[i][(k + 1) % 3]), Vec3::Zero());
      it->second += face_n_[i];
    }
  }
  for (std::size_t i = 0; i < nt; ++i) {
    for (int k = 0; k < 3; ++k) edge_n_[i][k] = edge_sum[key(t_[i][k], t_[i][(k + 1) % 3])];
  }
  order_.resize(nt);
  for (std::size_t i = 0; i < nt; ++i) order_[i] = static_cast<int>(i);
  nodes_.reserve(2 * nt / 4 + 2);
  build(0, static_cast<int>(nt), 0);
}

int SignedDistance::build(int first, int count, int depth) {
  const int idx = static_cast<int>(nodes_.size());
  nodes_.emplace_back();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = Eigen::Vector3d::Constant(-1e300);
  Eigen::Vector3d clo = lo, chi = hi;
  for (int i = first; i < first + count; ++i) {
    const auto& t = t_[order_[i]];
    for (int k = 0; k < 3; ++k) {
      lo = lo.cwiseMin(v_[t[k]]);
      hi = hi.cwiseMax(v_[t[k]]);
    }
    clo = clo.cwiseMin(centroid_[order_[i]]);
    chi = chi.cwiseMax(centroid_[order_[i]]);
  }
  // float boxes, widened by one ulp-ish margin so they still contain the double geometry
  const Eigen::Vector3d pad = (hi - lo).cwiseAbs() * 1e-6 + Eigen::Vector3d::Constant(1e-9);
  nodes_[idx].lo = (lo - pad).cast<float>();
  nodes_[idx].hi = (hi + pad).cast<float>();
  if (count <= 4 || depth > 60) {
    nodes_[idx].first = first;
    nodes_[idx].count = count;
    return idx;
  }
  int axis = 0;
  const Eigen::Vector3d ext = chi - clo;
  if (ext.y() > ext[axis]) axis = 1;
  if (ext.z() > ext[axis]) axis = 2;
  const int mid = first + count / 2;
  std::nth_element(order_.begin() + first, order_.begin() + mid, order_.begin() + first + count,
                   [&](int a, int b) { return centroid_[a][axis] < centroid_[b][axis]; });
  const int l = build(first, mid - first, depth + 1);
  const int r = build(mid, first + count - mid, depth + 1);
  nodes_[idx].left = l;
  nodes_[idx].right = r;
  return idx;
}

double SignedDistance::box_dist2(const Node& n, const Vec3& p) const noexcept {
  double d2 = 0;
  for (int k = 0; k < 3; ++k) {
    const double lo = n.lo[k], hi = n.hi[k];
    const double d = p[k] < lo ? lo - p[k] : (p[k] > hi ? p[k] - hi : 0.0);
    d2 += d * d;
  }
  return d2;
}

double SignedDistance::unsigned_distance(const Vec3& p, int hint, int& best_tri,
                                         double max_distance) const {
  double best = max_distance * max_distance;
  best_tri = -1;
  int feature = 0;
  if (hint >= 0 && hint < static_cast<int>(t_.size())) {
    const auto& t = t_[hint];
    const double d2 =
        (closest_on_triangle(p, v_[t[0]], v_[t[1]], v_[t[2]], feature) - p).squaredNorm();
    if (d2 < best) best = d2, best_tri = hint;
  }
  int stack[128];
  int sp = 0;
  stack[sp++] = 0;
  while (sp > 0) {
    const Node& n = nodes_[stack[--sp]];
    if (box_dist2(n, p) >= best) continue;
    if (n.left < 0) {
      for (int i = n.first; i < n.first + n.count; ++i) {
        const auto& t = t_[order_[i]];
        const double d2 =
            (closest_on_triangle(p, v_[t[0]], v_[t[1]], v_[t[2]], feature) - p).squaredNorm();
        if (d2 < best) {
          best = d2;
          best_tri = order_[i];
        }
      }
      continue;
    }
    // visit the nearer child first
    const double dl = box_dist2(nodes_[n.left], p), dr = box_dist2(nodes_[n.right], p);
    if (sp + 2 > 128) continue;  // cannot happen for depth <= 60
    if (dl < dr) {
      stack[sp++] = n.right;
      stack[sp++] = n.left;
    } else {
      stack[sp++] = n.left;
      stack[sp++] = n.right;
    }
  }
  return std::sqrt(best);
}

SignedDistance::Result SignedDistance::query(const Vec3& p, int hint) const {
  return query_within(p, hint, 1e150);
}

SignedDistance::Result SignedDistance::query_within(const Vec3& p, int hint,
                                                    double max_distance) const {
  int triangle = -1;
  const double d = unsigned_distance(p, hint, triangle, max_distance);
  if (triangle < 0) return Result{};
  return signed_result(p, triangle, d);
}

SignedDistance::Result SignedDistance::signed_result(const Vec3& p, int triangle, double d) const {
  Result r;
  r.triangle = triangle;
  const auto& t = t_[r.triangle];
  int feature = 0;
  r.closest = closest_on_triangle(p, v_[t[0]], v_[t[1]], v_[t[2]], feature);
  Vec3 pn;
  if (feature == 0) {
    pn = face_n_[r.triangle];
  } else if (feature <= 3) {
    pn = edge_n_[r.triangle][feature - 1];
  } else {
    pn = vert_n_[t[feature - 4]];
  }
  const double side = (p - r.closest).dot(pn);
  r.distance = side >= 0 ? d : -d;
  return r;
}

void SignedDistance::gather_leaves(const Vec3& lo, const Vec3& hi, double reach,
                                   LocalLeaves& out) const {
  const double r2 = reach * reach;
  auto gap2 = [&](const Node& n) {
    double d2 = 0;
    for (int k = 0; k < 3; ++k) {
      const double d = std::max({0.0, double(n.lo[k]) - hi[k], lo[k] - double(n.hi[k])});
      d2 += d * d;
    }
    return d2;
  };
  out.centre = 0.5 * (lo + hi);
  std::vector<std::pair<double, int>> found;  // (distance from the centre, node)
  int stack[128];
  int sp = 0;
  stack[sp++] = 0;
  while (sp > 0) {
    const int ni = stack[--sp];
    const Node& n = nodes_[ni];
    if (gap2(n) >= r2) continue;
    if (n.left < 0) {
      found.emplace_back(std::sqrt(box_dist2(n, out.centre)), ni);
      continue;
    }
    if (sp + 2 > 128) continue;  // cannot happen for depth <= 60
    stack[sp++] = n.right;
    stack[sp++] = n.left;
  }
  std::sort(found.begin(), found.end());
  for (int k = 0; k < 3; ++k) {
    out.lo[k].resize(found.size());
    out.hi[k].resize(found.size());
  }
  out.first.resize(found.size());
  out.count.resize(found.size());
  out.gap.resize(found.size());
  for (std::size_t i = 0; i < found.size(); ++i) {
    const Node& n = nodes_[found[i].second];
    for (int k = 0; k < 3; ++k) {
      out.lo[k][i] = n.lo[k];
      out.hi[k][i] = n.hi[k];
    }
    out.first[i] = n.first;
    out.count[i] = n.count;
    out.gap[i] = found[i].first;
  }
}

void SignedDistance::gather_leaves(const LocalLeaves& from, const Vec3& lo, const Vec3& hi,
                                   double reach, LocalLeaves& out) {
  const double r2 = reach * reach;
  out.centre = 0.5 * (lo + hi);
  std::vector<std::pair<double, std::size_t>> found;  // (distance from the centre, index)
  for (std::size_t i = 0; i < from.first.size(); ++i) {
    double gap2 = 0, c2 = 0;
    for (int k = 0; k < 3; ++k) {
      const double g = std::max({0.0, from.lo[k][i] - hi[k], lo[k] - from.hi[k][i]});
      const double c =
          std::max({0.0, from.lo[k][i] - out.centre[k], out.centre[k] - from.hi[k][i]});
      gap2 += g * g;
      c2 += c * c;
    }
    if (gap2 < r2) found.emplace_back(std::sqrt(c2), i);
  }
  std::sort(found.begin(), found.end());
  for (int k = 0; k < 3; ++k) {
    out.lo[k].resize(found.size());
    out.hi[k].resize(found.size());
  }
  out.first.resize(found.size());
  out.count.resize(found.size());
  out.gap.resize(found.size());
  for (std::size_t j = 0; j < found.size(); ++j) {
    const std::size_t i = found[j].second;
    for (int k = 0; k < 3; ++k) {
      out.lo[k][j] = from.lo[k][i];
      out.hi[k][j] = from.hi[k][i];
    }
    out.first[j] = from.first[i];
    out.count[j] = from.count[i];
    out.gap[j] = found[j].first;
  }
}

SignedDistance::Result SignedDistance::query_local(const Vec3& p, int hint, double max_distance,
                                                   const LocalLeaves& leaves) const {
  double best = max_distance * max_distance;
  int best_tri = -1, feature = 0;
  if (hint >= 0 && hint < static_cast<int>(t_.size())) {
    const auto& t = t_[hint];
    const double d2 =
        (closest_on_triangle(p, v_[t[0]], v_[t[1]], v_[t[2]], feature) - p).squaredNorm();
    if (d2 < best) best = d2, best_tri = hint;
  }
  // leaves by ascending distance from the centre: a leaf's box is at least its distance from
  // the centre minus |p - centre| from p, so the scan stops once that exceeds the best so far;
  // a triangle is skipped when its plane is already farther than the best
  const double off = (p - leaves.centre).norm();
  double best_d = std::sqrt(best);
  const std::size_t n = leaves.first.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (leaves.gap[i] - off >= best_d) break;
    const double dx = std::max(0.0, std::max(leaves.lo[0][i] - p.x(), p.x() - leaves.hi[0][i]));
    const double dy = std::max(0.0, std::max(leaves.lo[1][i] - p.y(), p.y() - leaves.hi[1][i]));
    const double dz = std::max(0.0, std::max(leaves.lo[2][i] - p.z(), p.z() - leaves.hi[2][i]));
    if (dx * dx + dy * dy + dz * dz >= best) continue;
    for (int j = leaves.first[i]; j < leaves.first[i] + leaves.count[i]; ++j) {
      const int tri = order_[j];
      const auto& t = t_[tri];
      const double plane = (p - v_[t[0]]).dot(face_n_[tri]);
      if (plane * plane >= best) continue;
      const double e2 =
          (closest_on_triangle(p, v_[t[0]], v_[t[1]], v_[t[2]], feature) - p).squaredNorm();
      if (e2 < best) {
        best = e2;
        best_tri = tri;
        best_d = std::sqrt(best);
      }
    }
  }
  if (best_tri < 0) return Result{};
  return signed_result(p, best_tri, std::sqrt(best));
}

std::size_t SignedDistance::memory_bytes() const {
  return v_.capacity() * sizeof(Vec3) + t_.capacity() * sizeof(t_[0]) +
         face_n_.capacity() * sizeof(Vec3) + edge_n_.capacity() * sizeof(edge_n_[0]) +
         vert_n_.capacity() * sizeof(Vec3) + nodes_.capacity() * sizeof(Node) +
         order_.capacity() * sizeof(int) + centroid_.capacity() * sizeof(Vec3);
}

}  // namespace af::mesh_detail

// Centerlines of CT surfaces: computed (maximal-clearance paths on a voxel grid, pulled onto the
// distance ridge) or supplied (VMTK .vtp / CSV, clipped to the open ends), merged into a
// CenterlineTree with Murray's-law flow split.
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <queue>
#include <sstream>

#include "angioforce/mesh/mesh_lumen.hpp"
#include "parallel.hpp"

namespace af {
namespace {

std::string mm(const Vec3& p) {
  std::ostringstream os;
  os.precision(5);
  os << "(" << p.x() * 1e3 << ", " << p.y() * 1e3 << ", " << p.z() * 1e3 << ") mm";
  return os.str();
}

using mesh_detail::parallel_ranges;

double clearance(const SurfaceField& f, const Vec3& p, Vec3* g = nullptr) {
  Vec3 grad;
  const double c = f.sample(p, grad);
  if (g) *g = grad;
  return c;
}

// closest point of p on polyline `pts`: returns distance, segment index and parameter
double nearest_on_polyline(const std::vector<Vec3>& pts, const Vec3& p, int& seg, double& t) {
  double best = 1e300;
  seg = 0;
  t = 0;
  for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
    const Vec3 d = pts[i + 1] - pts[i];
    const double l2 = d.squaredNorm();
    double u = l2 > 0 ? (p - pts[i]).dot(d) / l2 : 0.0;
    u = std::clamp(u, 0.0, 1.0);
    const double dist = (pts[i] + u * d - p).norm();
    if (dist < best) {
      best = dist;
      seg = static_cast<int>(i);
      t = u;
    }
  }
  if (pts.size() == 1) best = (pts[0] - p).norm();
  return best;
}

// resample a polyline (and a per-point value) at uniform arc-length spacing, keeping both ends
void resample(std::vector<Vec3>& pts, std::vector<double>* val, double spacing) {
  if (pts.size() < 2) return;
  std::vector<double> s(pts.size(), 0.0);
  for (std::size_t i = 1; i < pts.size(); ++i) s[i] = s[i - 1] + (pts[i] - pts[i - 1]).norm();
  const double total = s.back();
  if (!(total > 0)) return;
  const int n = std::max(1, static_cast<int>(std::round(total / spacing)));
  std::vector<Vec3> out;
  std::vector<double> vout;
  std::size_t j = 0;
  for (int k = 0; k <= n; ++k) {
    const double sk = total * k / n;
    while (j + 2 < pts.size() && s[j + 1] < sk) ++j;
    const double seg = s[j + 1] - s[j];
    const double u = seg > 0 ? std::clamp((sk - s[j]) / seg, 0.0, 1.0) : 0.0;
    out.push_back(pts[j] + u * (pts[j + 1] - pts[j]));
    if (val) vout.push_back((*val)[j] + u * ((*val)[j + 1] - (*val)[j]));
  }
  pts.swap(out);
  if (val) val->swap(vout);
}

// moves interior points uphill in clearance within the plane normal to the local tangent; each
// point is independent of the others (tangents come from the input), so the points are split
// between `threads` threads. With `exact`, the clearance is the BVH distance, whose gradient
// comes from the closest wall point in the same search (one query per trial point, where
// central differences took seven), and each thread reuses the last closest triangle as a hint.
void pull_to_ridge(const SurfaceField& f, std::vector<Vec3>& pts, double step0, int iters,
                   bool exact, int threads) {
  const std::vector<Vec3> orig = pts;
  auto pull_range = [&](std::size_t first, std::size_t last) {
    int hint = -1;
    auto cl = [&](const Vec3& p, Vec3* g) {
      return exact ? f.exact_clearance(p, *g, hint) : clearance(f, p, g);
    };
    for (std::size_t i = first; i < last; ++i) {
      const std::size_t a = i >= 3 ? i - 3 : 0, b = std::min(pts.size() - 1, i + 3);
      Vec3 t = orig[b] - orig[a];
      if (!(t.norm() > 0)) continue;
      t.normalize();
      Vec3 p = pts[i];
      Vec3 g;
      double c = cl(p, &g);
      for (int it = 0; it < iters; ++it) {
        Vec3 gp = g - g.dot(t) * t;
        if (!(gp.norm() > 1e-9)) break;
        gp.normalize();
        bool moved = false;
        for (double step = step0; step > step0 / 64; step *= 0.5) {
          const Vec3 q = p + step * gp;
          Vec3 gq;
          const double cq = cl(q, &gq);
          if (cq > c) {
            p = q;
            c = cq;
            g = gq;
            moved = true;
            break;
          }
        }
        if (!moved) break;
      }
      pts[i] = p;
    }
  };
  const std::size_t n = pts.size() >= 2 ? pts.size() - 1 : 0;  // interior points [1, n)
  parallel_ranges(1, n, threads, pull_range);
}

void smooth(std::vector<Vec3>& pts, int iters) {
  for (int it = 0; it < iters; ++it) {
    const std::vector<Vec3> o = pts;
    for (std::size_t i = 1; i + 1 < pts.size(); ++i)
      pts[i] = 0.25 * o[i - 1] + 0.5 * o[i] + 0.25 * o[i + 1];
  }
}

void drop_duplicates(std::vector<Vec3>& pts, std::vector<double>& r) {
  std::vector<Vec3> p2;
  std::vector<double> r2;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (!p2.empty() && (pts[i] - p2.back()).norm() < 1e-9) continue;
    p2.push_back(pts[i]);
    r2.push_back(r[i]);
  }
  pts.swap(p2);
  r.swap(r2);
}

}  // namespace

CenterlinePaths compute_centerline_paths(const SurfaceField& f, int access_end,
                                         const CenterlineOptions& opt) {
  const auto& ends = f.open_ends();
  if (ends.size() < 2) {
    throw MeshError("the surface has " + std::to_string(ends.size()) +
                    " open ends; a centerline needs at least 2 (or supply one)");
  }
  if (access_end < 0 || access_end >= static_cast<int>(ends.size())) {
    throw MeshError("access open end " + std::to_string(access_end) + " does not exist");
  }
  // voxel grid over the surface's bounding box
  double r_min = 1e300;
  for (const auto& e : ends) r_min = std::min(r_min, e.radius);
  double g = opt.voxel > 0 ? opt.voxel : r_min / 6.0;
  Vec3 lo, hi;
  f.bounds(lo, hi);
  lo -= Vec3::Constant(2 * g);
  hi += Vec3::Constant(2 * g);
  int n[3];
  auto dims = [&] {
    std::size_t tot = 1;
    for (int k = 0; k < 3; ++k) {
      n[k] = static_cast<int>(std::ceil((hi[k] - lo[k]) / g)) + 1;
      tot *= n[k];
    }
    return tot;
  };
  std::size_t total = dims();
  while (total > opt.max_voxels) {
    g *= std::cbrt(double(total) / opt.max_voxels) * 1.01;
    total = dims();
  }
  auto pos = [&](std::size_t idx) {
    const int i = static_cast<int>(idx % n[0]);
    const int j = static_cast<int>((idx / n[0]) % n[1]);
    const int k = static_cast<int>(idx / (std::size_t(n[0]) * n[1]));
    return Vec3(lo + g * Vec3(i, j, k));
  };
  std::vector<float> c(total);
  parallel_ranges(0, total, opt.threads, [&](std::size_t a, std::size_t b) {
    for (std::size_t idx = a; idx < b; ++idx) c[idx] = static_cast<float>(clearance(f, pos(idx)));
  });

  // the voxel of largest clearance near an end's centre (just inside it)
  auto end_voxel = [&](const OpenEnd& e) -> std::size_t {
    const Vec3 p = e.center - e.normal * (2 * g);
    const int ci = static_cast<int>(std::round((p.x() - lo.x()) / g));
    const int cj = static_cast<int>(std::round((p.y() - lo.y()) / g));
    const int ck = static_cast<int>(std::round((p.z() - lo.z()) / g));
    std::size_t best = total;
    double bc = 0;
    const int w = 2;
    for (int dk = -w; dk <= w; ++dk) {
      for (int dj = -w; dj <= w; ++dj) {
        for (int di = -w; di <= w; ++di) {
          const int i = ci + di, j = cj + dj, k = ck + dk;
          if (i < 0 || j < 0 || k < 0 || i >= n[0] || j >= n[1] || k >= n[2]) continue;
          const std::size_t idx = (std::size_t(k) * n[1] + j) * n[0] + i;
          const double score = c[idx] - 0.5 * (pos(idx) - p).norm();
          if (c[idx] > 0 && (best == total || score > bc)) {
            best = idx;
            bc = score;
          }
        }
      }
    }
    if (best == total) {
      throw MeshError("no voxel inside the lumen near open end at " + mm(e.center));
    }
    return best;
  };

  // Dijkstra from the access end, cost per length 1 / clearance^p (26-neighbourhood)
  const std::size_t src = end_voxel(ends[access_end]);
  std::vector<std::size_t> targets;
  for (std::size_t e = 0; e < ends.size(); ++e) {
    if (static_cast<int>(e) != access_end) targets.push_back(end_voxel(ends[e]));
  }
  const double c_floor = 0.05 * g;
  auto weight = [&](std::size_t idx) {
    return std::pow(std::max<double>(c[idx], c_floor), -opt.power);
  };
  std::vector<double> dist(total, std::numeric_limits<double>::infinity());
  std::vector<std::int64_t> parent(total, -1);
  using Item = std::pair<double, std::size_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> pq;
  dist[src] = 0;
  pq.push({0.0, src});
  std::size_t remaining = targets.size();
  std::vector<char> is_target(total, 0), done(total, 0);
  for (std::size_t t : targets) is_target[t] = 1;
  while (!pq.empty() && remaining > 0) {
    const auto [d, u] = pq.top();
    pq.pop();
    if (done[u]) continue;
    done[u] = 1;
    if (is_target[u]) {
      --remaining;
      is_target[u] = 0;
    }
    const int i = static_cast<int>(u % n[0]);
    const int j = static_cast<int>((u / n[0]) % n[1]);
    const int k = static_cast<int>(u / (std::size_t(n[0]) * n[1]));
    const double wu = weight(u);
    for (int dk = -1; dk <= 1; ++dk) {
      for (int dj = -1; dj <= 1; ++dj) {
        for (int di = -1; di <= 1; ++di) {
          if (!di && !dj && !dk) continue;
          const int ii = i + di, jj = j + dj, kk = k + dk;
          if (ii < 0 || jj < 0 || kk < 0 || ii >= n[0] || jj >= n[1] || kk >= n[2]) continue;
          const std::size_t v = (std::size_t(kk) * n[1] + jj) * n[0] + ii;
          if (c[v] <= 0 || done[v]) continue;
          const double len = g * std::sqrt(double(di * di + dj * dj + dk * dk));
          const double nd = d + len * 0.5 * (wu + weight(v));
          if (nd < dist[v]) {
            dist[v] = nd;
            parent[v] = static_cast<std::int64_t>(u);
            pq.push({nd, v});
          }
        }
      }
    }
  }

  CenterlinePaths out;
  int ti = 0;
  for (std::size_t e = 0; e < ends.size(); ++e) {
    if (static_cast<int>(e) == access_end) continue;
    const std::size_t t = targets[ti++];
    if (parent[t] < 0) {
      throw MeshError("open end " + std::to_string(e) + " at " + mm(ends[e].center) +
                      " cannot be reached from the access end through the lumen");
    }
    std::vector<Vec3> path;
    for (std::int64_t v = static_cast<std::int64_t>(t); v >= 0; v = parent[v])
      path.push_back(pos(v));
    std::reverse(path.begin(), path.end());
    path.front() = ends[access_end].center;
    path.push_back(ends[e].center);
    // onto the ridge of the distance field, smooth, resample, once more onto the ridge
    pull_to_ridge(f, path, 0.5 * g, 12, false, opt.threads);
    resample(path, nullptr, opt.spacing);
    smooth(path, 6);
    pull_to_ridge(f, path, 0.25 * g, 8, true, opt.threads);
    smooth(path, 3);
    resample(path, nullptr, opt.spacing);
    std::vector<double> r(path.size());
    parallel_ranges(0, path.size(), opt.threads, [&](std::size_t a, std::size_t b) {
      int hint = -1;
      Vec3 unused;
      for (std::size_t i = a; i < b; ++i)
        r[i] = std::max(f.exact_clearance(path[i], unused, hint), 1e-6);
    });
    out.paths.push_back(std::move(path));
    out.radius.push_back(std::move(r));
    out.end_index.push_back(static_cast<int>(e));
  }
  out.access_end = access_end;
  return out;
}

CenterlinePaths centerline_paths_from_lines(const SurfaceField& f,
                                            std::vector<std::vector<Vec3>> lines,
                                            std::vector<std::vector<double>> radius, int access_end,
                                            const std::string& name) {
  const auto& ends = f.open_ends();
  if (access_end < 0 || access_end >= static_cast<int>(ends.size())) {
    throw MeshError(name + ": access open end " + std::to_string(access_end) + " does not exist");
  }
  const bool has_r = !radius.empty();
  if (!has_r) radius.resize(lines.size());
  for (std::size_t l = 0; l < lines.size(); ++l) {
    if (!has_r) radius[l].assign(lines[l].size(), 0.0);
  }
  // clip both ends of each line where it leaves through an open end (VMTK lines overrun them)
  auto nearest_end = [&](const Vec3& p, double& d) {
    int best = -1;
    d = 1e300;
    for (std::size_t e = 0; e < ends.size(); ++e) {
      const double de = (p - ends[e].center).norm();
      if (de < d) {
        d = de;
        best = static_cast<int>(e);
      }
    }
    return best;
  };
  auto clip_tail = [&](std::vector<Vec3>& pts, std::vector<double>& r) {
    // the crossing nearest the tail of an open end's disc, outward: cut there, however far the
    // line runs on past the end (the disc: the end's plane within 1.5 of its largest radius)
    for (std::size_t i = pts.size() - 1; i >= 1; --i) {
      const Vec3 a = pts[i - 1], b = pts[i];
      for (const OpenEnd& oe : ends) {
        const double sa = (a - oe.center).dot(oe.normal), sb = (b - oe.center).dot(oe.normal);
        if (!(sa <= 0 && sb > 0)) continue;
        const double u = sa / (sa - sb);
        const Vec3 x = a + u * (b - a);
        if ((x - oe.center).norm() > 1.5 * std::max(oe.max_radius, oe.radius)) continue;
        const double rx = r[i - 1] + u * (r[i] - r[i - 1]);
        pts.resize(i + 1);
        r.resize(i + 1);
        pts[i] = x;
        r[i] = rx;
        return;
      }
    }
    // no crossing: a tail that stops short of a nearby end's plane (e.g. a VMTK source point) is
    // extended onto that plane
    double d;
    const int e = nearest_end(pts.back(), d);
    if (e < 0 || d > 3 * ends[e].radius) return;
    const OpenEnd& oe = ends[e];
    const double gap = -(pts.back() - oe.center).dot(oe.normal);
    if (gap > 1e-6 && gap < 2 * oe.radius) {
      pts.push_back(pts.back() + gap * oe.normal);
      r.push_back(r.back());
    }
  };
  std::vector<std::array<int, 2>> line_ends;
  for (std::size_t l = 0; l < lines.size(); ++l) {
    auto& pts = lines[l];
    auto& r = radius[l];
    if (pts.size() < 2) throw MeshError(name + ": line " + std::to_string(l) + " has < 2 points");
    clip_tail(pts, r);
    std::reverse(pts.begin(), pts.end());
    std::reverse(r.begin(), r.end());
    clip_tail(pts, r);
    std::reverse(pts.begin(), pts.end());
    std::reverse(r.begin(), r.end());
    drop_duplicates(pts, r);
    if (pts.size() < 2)
      throw MeshError(name + ": line " + std::to_string(l) +
                      " vanished when clipped to the open ends");
    // every point must lie inside the lumen
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const double cl = clearance(f, pts[i]);
      if (!(cl > 0)) {
        std::ostringstream os;
        os.precision(3);
        os << name << ": centerline point " << i << " of line " << l << " at " << mm(pts[i])
           << " lies outside the surface (clearance " << cl * 1e3 << " mm)";
        throw MeshError(os.str());
      }
      if (!has_r || !(r[i] > 0)) r[i] = cl;
    }
    std::array<int, 2> le{-1, -1};
    for (int side = 0; side < 2; ++side) {
      double d;
      const Vec3& p = side == 0 ? pts.front() : pts.back();
      const int e = nearest_end(p, d);
      if (e >= 0 && d <= std::max(2e-3, ends[e].radius)) le[side] = e;
    }
    line_ends.push_back(le);
  }

  CenterlinePaths out;
  out.access_end = access_end;
  // lines that already start or end at the access end become paths from it
  std::vector<int> at_access;
  for (std::size_t l = 0; l < lines.size(); ++l) {
    if (line_ends[l][0] == access_end || line_ends[l][1] == access_end) at_access.push_back(int(l));
  }
  if (at_access.empty()) {
    throw MeshError(name + ": no centerline line reaches the access open end " +
                    std::to_string(access_end) + " at " + mm(ends[access_end].center));
  }
  auto orient_from = [&](std::size_t l, bool start_at_access) {
    const bool starts = line_ends[l][0] == access_end;
    if (starts != start_at_access) {
      std::reverse(lines[l].begin(), lines[l].end());
      std::reverse(radius[l].begin(), radius[l].end());
      std::swap(line_ends[l][0], line_ends[l][1]);
    }
  };
  if (at_access.size() == lines.size()) {
    for (std::size_t l = 0; l < lines.size(); ++l) {
      orient_from(l, true);
      out.paths.push_back(lines[l]);
      out.radius.push_back(radius[l]);
      out.end_index.push_back(line_ends[l][1]);
    }
    return out;
  }
  // lines share another source: orient every line away from the common start point, then
  // re-root at the access end: access -> source along La, and access -> divergence -> end
  const int la = at_access.front();
  orient_from(la, false);  // la: source ... access
  const Vec3 source = lines[la].front();
  for (std::size_t l = 0; l < lines.size(); ++l) {
    if (static_cast<int>(l) == la) continue;
    const double tol = std::max(1e-3, 0.5 * radius[l].front());
    if ((lines[l].back() - source).norm() < (lines[l].front() - source).norm()) {
      std::reverse(lines[l].begin(), lines[l].end());
      std::reverse(radius[l].begin(), radius[l].end());
      std::swap(line_ends[l][0], line_ends[l][1]);
    }
    if ((lines[l].front() - source).norm() > std::max(tol, 3e-3)) {
      throw MeshError(name +
                      ": centerline lines do not share a common end; give lines that all "
                      "start at the access end or at one common source");
    }
  }
  {
    std::vector<Vec3> p(lines[la].rbegin(), lines[la].rend());
    std::vector<double> r(radius[la].rbegin(), radius[la].rend());
    out.paths.push_back(p);
    out.radius.push_back(r);
    out.end_index.push_back(line_ends[la][0]);
  }
  for (std::size_t l = 0; l < lines.size(); ++l) {
    if (static_cast<int>(l) == la) continue;
    const auto& L = lines[l];
    std::size_t dj = L.size();
    int seg = 0;
    double t = 0;
    for (std::size_t i = 0; i < L.size(); ++i) {
      int s2;
      double t2;
      const double d = nearest_on_polyline(lines[la], L[i], s2, t2);
      if (d > 0.25 * std::max(radius[l][i], 1e-4)) {
        dj = i;
        break;
      }
      seg = s2;
      t = t2;
    }
    if (dj == L.size()) continue;  // lies along La entirely
    std::vector<Vec3> p;
    std::vector<double> r;
    const auto& A = lines[la];
    const auto& RA = radius[la];
    for (std::size_t i = A.size() - 1; i > static_cast<std::size_t>(seg); --i) {
      p.push_back(A[i]);
      r.push_back(RA[i]);
    }
    p.push_back(A[seg] + t * (A[seg + 1] - A[seg]));
    r.push_back(RA[seg] + t * (RA[seg + 1] - RA[seg]));
    for (std::size_t i = dj; i < L.size(); ++i) {
      p.push_back(L[i]);
      r.push_back(radius[l][i]);
    }
    drop_duplicates(p, r);
    out.paths.push_back(std::move(p));
    out.radius.push_back(std::move(r));
    out.end_index.push_back(line_ends[l][1]);
  }
  return out;
}

CenterlineTree build_centerline_tree(const CenterlinePaths& paths, const TreeOptions& opt,
                                     const std::vector<OpenEnd>& ends) {
  struct B {
    std::vector<Vec3> p;
    std::vector<double> r;
    int parent = -1;
    int end = -1;
  };
  std::vector<B> br;
  if (paths.paths.empty()) throw MeshError("no centerline paths to build a tree from");
  br.push_back({paths.paths[0], paths.radius[0], -1, paths.end_index[0]});
  for (std::size_t k = 1; k < paths.paths.size(); ++k) {
    const auto& P = paths.paths[k];
    const auto& R = paths.radius[k];
    // walk along P while it stays within merge_tolerance * R of the tree
    std::size_t idiv = P.size();
    int jb = 0, js = 0;
    double jt = 0;
    for (std::size_t i = 0; i < P.size(); ++i) {
      double best = 1e300;
      int bb = 0, bs = 0;
      double bt = 0;
      for (std::size_t b = 0; b < br.size(); ++b) {
        int s;
        double t;
        const double d = nearest_on_polyline(br[b].p, P[i], s, t);
        if (d < best) {
          best = d;
          bb = static_cast<int>(b);
          bs = s;
          bt = t;
        }
      }
      if (best > opt.merge_tolerance * std::max(R[i], 1e-4)) {
        idiv = i;
        break;
      }
      jb = bb;
      js = bs;
      jt = bt;
    }
    if (idiv == P.size()) continue;  // contained in the tree
    // split branch jb at the junction (unless it is at its end)
    B& b = br[jb];
    const Vec3 q = b.p[js] + jt * (b.p[js + 1] - b.p[js]);
    const double rq = b.r[js] + jt * (b.r[js + 1] - b.r[js]);
    int parent = jb;
    const bool at_end = (js + 2 == static_cast<int>(b.p.size()) && jt > 1.0 - 1e-9) ||
                        (q - b.p.back()).norm() < 1e-9;
    const bool at_start = js == 0 && jt < 1e-9;
    if (!at_end && !(at_start && b.parent >= 0)) {
      B tail;
      tail.p.push_back(q);
      tail.r.push_back(rq);
      for (std::size_t i = js + 1; i < b.p.size(); ++i) {
        tail.p.push_back(b.p[i]);
        tail.r.push_back(b.r[i]);
      }
      b.p.resize(js + 1);
      b.r.resize(js + 1);
      b.p.push_back(q);
      b.r.push_back(rq);
      drop_duplicates(b.p, b.r);
      drop_duplicates(tail.p, tail.r);
      tail.parent = jb;
      tail.end = b.end;
      b.end = -1;
      const int ti = static_cast<int>(br.size());
      for (auto& o : br) {
        if (o.parent == jb) o.parent = ti;
      }
      br.push_back(std::move(tail));
      parent = jb;
    } else if (at_start && br[jb].parent >= 0) {
      parent = br[jb].parent;
    }
    B nb;
    nb.p.push_back(q);
    nb.r.push_back(rq);
    for (std::size_t i = idiv; i < P.size(); ++i) {
      nb.p.push_back(P[i]);
      nb.r.push_back(R[i]);
    }
    drop_duplicates(nb.p, nb.r);
    nb.parent = parent;
    nb.end = paths.end_index[k];
    if (nb.p.size() >= 2) br.push_back(std::move(nb));
  }

  CenterlineTree tree;
  for (std::size_t i = 0; i < br.size(); ++i) {
    Branch b;
    b.points = br[i].p;
    b.radius = br[i].r;
    b.wall_thickness.assign(b.points.size(), opt.wall_thickness);
    b.parent_index = br[i].parent;
    if (b.parent_index >= 0) {
      int s;
      double t;
      const auto& pp = br[b.parent_index].p;
      nearest_on_polyline(pp, b.points.front(), s, t);
      double arc = 0;
      for (int j = 0; j < s; ++j) arc += (pp[j + 1] - pp[j]).norm();
      b.parent_arc_length = arc + t * (pp[s + 1] - pp[s]).norm();
    }
    if (br[i].end >= 0) {
      b.name = "to-end-" + std::to_string(br[i].end);
    } else if (i == 0) {
      b.name = "from-end-" + std::to_string(paths.access_end);
    } else {
      b.name = "segment-" + std::to_string(i);
    }
    tree.branches.push_back(std::move(b));
  }

  // flow: enters at the inlet end, splits by r^3 at every junction (Murray's law)
  const int nbr = static_cast<int>(br.size());
  std::vector<std::vector<int>> children(nbr);
  for (int i = 1; i < nbr; ++i) {
    if (br[i].parent >= 0) children[br[i].parent].push_back(i);
  }
  auto rep_radius = [&](int i) {
    std::vector<double> r = br[i].r;
    std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
    return r[r.size() / 2];
  };
  // downstream split of q entering branch i at its start
  std::function<void(int, double)> down = [&](int i, double q) {
    tree.branches[i].flow_rate = q;
    tree.branches[i].flow_direction = +1;
    double sum = 0;
    for (int c : children[i]) sum += std::pow(rep_radius(c), 3);
    for (int c : children[i]) down(c, sum > 0 ? q * std::pow(rep_radius(c), 3) / sum : 0.0);
  };
  if (opt.inlet_flow > 0) {
    int leaf = -1;
    for (int i = 0; i < nbr; ++i) {
      if (br[i].end == opt.inlet_end && children[i].empty()) leaf = i;
    }
    if (opt.inlet_end == paths.access_end || leaf < 0) {
      down(0, opt.inlet_flow);
    } else {
      // up the tree from the inlet leaf to the root, splitting off the siblings at every junction
      double q = opt.inlet_flow;
      int cur = leaf;
      tree.branches[cur].flow_rate = q;
      tree.branches[cur].flow_direction = -1;
      while (tree.branches[cur].parent_index >= 0) {
        const int par = tree.branches[cur].parent_index;
        double sum = std::pow(rep_radius(par), 3);
        for (int c : children[par]) {
          if (c != cur) sum += std::pow(rep_radius(c), 3);
        }
        for (int c : children[par]) {
          if (c != cur) down(c, q * std::pow(rep_radius(c), 3) / sum);
        }
        q *= std::pow(rep_radius(par), 3) / sum;
        tree.branches[par].flow_rate = q;
        tree.branches[par].flow_direction = -1;
        cur = par;
      }
    }
  }
  (void)ends;
  validate(tree);
  return tree;
}

}  // namespace af

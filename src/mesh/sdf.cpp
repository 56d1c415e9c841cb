// Sparse two-level signed distance field of the capped surface: bricks of 8^3 cells (9^3 nodes,
// float) where the wall is near, a coarse grid (one node per brick corner) everywhere else.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>

#include "angioforce/mesh/mesh_lumen.hpp"
#include "distance.hpp"
#include "parallel.hpp"

namespace af {

namespace {
constexpr int kB = 8;       // cells per brick edge
constexpr int kN = kB + 1;  // nodes per brick edge
constexpr int kBrickNodes = kN * kN * kN;

// the triangles that share a vertex with each triangle, for a walk over the surface to the
// triangle closest to a point (a local minimum of the distance, see `descend`)
class TriangleWalk {
 public:
  explicit TriangleWalk(const TriangleMesh& m) : m_(m) {
    const std::size_t nt = m.triangles.size(), nv = m.vertices.size();
    std::vector<int> vstart(nv + 1, 0), vtri(3 * nt);
    for (const auto& t : m.triangles) {
      for (int v : t) ++vstart[v + 1];
    }
    for (std::size_t v = 0; v < nv; ++v) vstart[v + 1] += vstart[v];
    std::vector<int> fill(vstart.begin(), vstart.end() - 1);
    for (std::size_t i = 0; i < nt; ++i) {
      for (int v : m.triangles[i]) vtri[fill[v]++] = static_cast<int>(i);
    }
    normal_.resize(nt);
    for (std::size_t i = 0; i < nt; ++i) {
      const auto& t = m.triangles[i];
      const Vec3 n =
          (m.vertices[t[1]] - m.vertices[t[0]]).cross(m.vertices[t[2]] - m.vertices[t[0]]);
      const double len = n.norm();
      normal_[i] = len > 0 ? Vec3(n / len) : Vec3::Zero();
    }
    start_.assign(nt + 1, 0);
    ring_.reserve(14 * nt);
    std::vector<int> r;
    for (std::size_t i = 0; i < nt; ++i) {
      r.clear();
      for (int v : m.triangles[i])
        r.insert(r.end(), vtri.begin() + vstart[v], vtri.begin() + vstart[v + 1]);
      std::sort(r.begin(), r.end());
      r.erase(std::unique(r.begin(), r.end()), r.end());
      for (int u : r) {
        if (u != static_cast<int>(i)) ring_.push_back(u);
      }
      start_[i + 1] = static_cast<int>(ring_.size());
    }
  }

  /// [m^2] squared distance from p to triangle t.
  double dist2(const Vec3& p, int t) const noexcept {
    const auto& tr = m_.triangles[t];
    int feature = 0;
    return (mesh_detail::closest_on_triangle(p, m_.vertices[tr[0]], m_.vertices[tr[1]],
                                             m_.vertices[tr[2]], feature) -
            p)
        .squaredNorm();
  }

  /// Moves from triangle t (at squared distance d2 from p) to the closest triangle sharing a
  /// vertex with it while that one is closer: ends at a triangle no neighbour of which is
  /// closer, a local minimum of the distance over the surface. Whether it is the global one
  /// depends on the start; see the fine bricks in SurfaceField's constructor.
  void descend(const Vec3& p, int& t, double& d2) const noexcept {
    for (int step = 0; step < 4096; ++step) {
      int next = -1;
      for (int k = start_[t]; k < start_[t + 1]; ++k) {
        const int u = ring_[k];
        // the plane's distance is a lower bound of the triangle's
        const double plane = (p - m_.vertices[m_.triangles[u][0]]).dot(normal_[u]);
        if (plane * plane >= d2) continue;
        const double d = dist2(p, u);
        if (d < d2) d2 = d, next = u;
      }
      if (next < 0) return;
      t = next;
    }
  }

  /// Whether triangles t and u share a vertex (or are the same).
  bool adjacent(int t, int u) const noexcept {
    if (t == u) return true;
    for (int k = start_[t]; k < start_[t + 1]; ++k) {
      if (ring_[k] == u) return true;
    }
    return false;
  }

 private:
  const TriangleMesh& m_;
  std::vector<Vec3> normal_;       // unit face normals (zero for zero area)
  std::vector<int> start_, ring_;  // CSR: ring_[start_[t] .. start_[t + 1]) of triangle t
};
}  // namespace

struct SurfaceField::Impl {
  mesh_detail::SignedDistance sd;
  Vec3 origin = Vec3::Zero();
  double h = 0.0;
  double inv_h = 0.0;
  int nb[3] = {0, 0, 0};
  std::vector<float> coarse;        // (nb+1)^3, spacing 8h
  std::vector<std::int32_t> index;  // nb^3, -1 = coarse only
  std::vector<float> bricks;        // n_active * 9^3
  Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();
  // open-end tube extensions
  struct End {
    Vec3 c, n;
    double r, depth, length;
  };
  std::vector<End> ends;

  explicit Impl(const TriangleMesh& capped) : sd(capped) {}

  std::size_t cidx(int i, int j, int k) const {
    return (std::size_t(k) * (nb[1] + 1) + j) * (nb[0] + 1) + i;
  }

  double grid(const Vec3& p, Vec3& g) const noexcept {
    const double ux = (p.x() - origin.x()) * inv_h;
    const double uy = (p.y() - origin.y()) * inv_h;
    const double uz = (p.z() - origin.z()) * inv_h;
    const double mx = kB * nb[0], my = kB * nb[1], mz = kB * nb[2];
    const double cx = std::clamp(ux, 0.0, mx), cy = std::clamp(uy, 0.0, my),
                 cz = std::clamp(uz, 0.0, mz);
    const int bx = std::min(static_cast<int>(cx) / kB, nb[0] - 1);
    const int by = std::min(static_cast<int>(cy) / kB, nb[1] - 1);
    const int bz = std::min(static_cast<int>(cz) / kB, nb[2] - 1);
    const std::int32_t id = index[(std::size_t(bz) * nb[1] + by) * nb[0] + bx];
    double v;
    double gx, gy, gz;
    auto trilinear = [&](auto at, double fx, double fy, double fz, double inv_sp) {
      const double c000 = at(0, 0, 0), c100 = at(1, 0, 0), c010 = at(0, 1, 0), c110 = at(1, 1, 0);
      const double c001 = at(0, 0, 1), c101 = at(1, 0, 1), c011 = at(0, 1, 1), c111 = at(1, 1, 1);
      const double c00 = c000 + (c100 - c000) * fx, c10 = c010 + (c110 - c010) * fx;
      const double c01 = c001 + (c101 - c001) * fx, c11 = c011 + (c111 - c011) * fx;
      const double c0 = c00 + (c10 - c00) * fy, c1 = c01 + (c11 - c01) * fy;
      v = c0 + (c1 - c0) * fz;
      const double dx0 = (c100 - c000) + ((c110 - c010) - (c100 - c000)) * fy;
      const double dx1 = (c101 - c001) + ((c111 - c011) - (c101 - c001)) * fy;
      gx = (dx0 + (dx1 - dx0) * fz) * inv_sp;
      const double dy0 = (c10 - c00), dy1 = (c11 - c01);
      gy = (dy0 + (dy1 - dy0) * fz) * inv_sp;
      gz = (c1 - c0) * inv_sp;
    };
    if (id >= 0) {
      const float* b = bricks.data() + std::size_t(id) * kBrickNodes;
      const double lx = cx - kB * bx, ly = cy - kB * by, lz = cz - kB * bz;
      const int ix = std::min(static_cast<int>(lx), kB - 1);
      const int iy = std::min(static_cast<int>(ly), kB - 1);
      const int iz = std::min(static_cast<int>(lz), kB - 1);
      const float* base = b + (iz * kN + iy) * kN + ix;
      trilinear([&](int dx, int dy, int dz) { return double(base[(dz * kN + dy) * kN + dx]); },
                lx - ix, ly - iy, lz - iz, inv_h);
    } else {
      const double lx = cx / kB, ly = cy / kB, lz = cz / kB;
      const int ix = std::min(static_cast<int>(lx), nb[0] - 1);
      const int iy = std::min(static_cast<int>(ly), nb[1] - 1);
      const int iz = std::min(static_cast<int>(lz), nb[2] - 1);
      trilinear(
          [&](int dx, int dy, int dz) { return double(coarse[cidx(ix + dx, iy + dy, iz + dz)]); },
          lx - ix, ly - iy, lz - iz, inv_h / kB);
    }
    g = Vec3(gx, gy, gz);
    // outside the grid: distance to the grid box added, gradient towards the box
    const Vec3 out((ux - cx) * h, (uy - cy) * h, (uz - cz) * h);
    const double extra = out.norm();
    if (extra > 0) {
      v -= extra;
      g = -out / extra;
    }
    return v;
  }
};

SurfaceField::SurfaceField(const PreparedSurface& surface, const SdfOptions& opt)
    : ends_(surface.open_ends), h_(opt.resolution), band_(opt.band) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!(opt.resolution > 0) || !std::isfinite(opt.resolution)) {
    throw MeshError("sdf resolution must be > 0");
  }
  if (!(opt.band > 0)) throw MeshError("sdf band must be > 0");
  impl_ = std::make_unique<Impl>(surface.capped);
  Impl& m = *impl_;
  m.h = opt.resolution;
  m.inv_h = 1.0 / m.h;
  m.lo = surface.report.lo;
  m.hi = surface.report.hi;
  Vec3 clo = surface.capped.vertices[0], chi = clo;
  for (const Vec3& v : surface.capped.vertices) {
    clo = clo.cwiseMin(v);
    chi = chi.cwiseMax(v);
  }
  const double brick = kB * m.h;
  const double margin = opt.band + brick;
  m.origin = clo - Vec3::Constant(margin);
  std::size_t total = 1;
  for (int k = 0; k < 3; ++k) {
    const double ext = chi[k] - clo[k] + 2 * margin;
    const double nbk = std::ceil(ext / brick);
    if (!(nbk < 1e6)) throw MeshError("sdf resolution too fine for the surface's size");
    m.nb[k] = std::max(1, static_cast<int>(nbk));
    total *= static_cast<std::size_t>(m.nb[k]);
    stats_.bricks[k] = m.nb[k];
  }
  if (total > (std::size_t(1) << 31)) throw MeshError("sdf resolution too fine: too many bricks");

  const int n_threads = std::max(1, opt.threads);
  auto parallel = [&](std::size_t n, auto&& fn, std::size_t grain = 0) {
    mesh_detail::parallel_ranges(0, n, n_threads, fn, grain);
  };

  // coarse grid: signed distance at every brick corner, exact except outside the surface where
  // the node is certainly farther than `far_out` (see the fine bricks below for "certainly"):
  // there only the sign matters, and the node keeps a true lower bound of |d| (between far_out
  // and the distance). `coarse_lower` keeps that bound, or |d|, for the fine bricks.
  const double half_diag = 0.5 * std::sqrt(3.0) * brick;
  const double far_out = opt.band + half_diag + brick;
  const int cx = m.nb[0] + 1, cy = m.nb[1] + 1, cz = m.nb[2] + 1;
  m.coarse.assign(std::size_t(cx) * cy * cz, 0.0f);
  std::vector<float> coarse_lower(m.coarse.size(), 0.0f);
  std::vector<std::int32_t> coarse_tri(m.coarse.size(), -1);  // closest triangle, -1 = unknown
  parallel(std::size_t(cy) * cz, [&](std::size_t a, std::size_t b) {
    int hint = -1;
    for (std::size_t row = a; row < b; ++row) {
      const int j = static_cast<int>(row % cy), k = static_cast<int>(row / cy);
      for (int i = 0; i < cx; ++i) {
        const Vec3 p = m.origin + brick * Vec3(i, j, k);
        const std::size_t c = m.cidx(i, j, k);
        // lower bound from the nodes filled before: x-1 in this row, y-1 and z-1 when their
        // rows are this thread's
        double lb = 0.0;
        bool outside = false;
        auto from = [&](std::size_t q) {
          if (coarse_lower[q] - brick > lb) lb = coarse_lower[q] - brick, outside = m.coarse[q] < 0;
        };
        if (i > 0) from(m.cidx(i - 1, j, k));
        if (j > 0 && row - 1 >= a) from(m.cidx(i, j - 1, k));
        if (k > 0 && row >= a + static_cast<std::size_t>(cy)) from(m.cidx(i, j, k - 1));
        if (outside && lb > far_out) {
          m.coarse[c] = static_cast<float>(-lb);
          coarse_lower[c] = static_cast<float>(lb);
          continue;
        }
        const auto r = m.sd.query(p, hint);
        hint = r.triangle;
        m.coarse[c] = static_cast<float>(r.distance);
        coarse_lower[c] = static_cast<float>(std::abs(r.distance));
        coarse_tri[c] = r.triangle;
      }
    }
  });
  stats_.coarse_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  // a brick is fine-sampled when the wall may come within `band` of it
  m.index.assign(total, -1);
  std::vector<std::size_t> active;
  for (int k = 0; k < m.nb[2]; ++k) {
    for (int j = 0; j < m.nb[1]; ++j) {
      for (int i = 0; i < m.nb[0]; ++i) {
        double min_abs = 1e300;
        bool pos = false, neg = false;
        for (int c = 0; c < 8; ++c) {
          const double d = m.coarse[m.cidx(i + (c & 1), j + ((c >> 1) & 1), k + (c >> 2))];
          min_abs = std::min(min_abs, std::abs(d));
          (d >= 0 ? pos : neg) = true;
        }
        if ((pos && neg) || min_abs <= opt.band + half_diag) {
          const std::size_t bi = (std::size_t(k) * m.nb[1] + j) * m.nb[0] + i;
          m.index[bi] = static_cast<std::int32_t>(active.size());
          active.push_back(bi);
        }
      }
    }
  }
  stats_.n_bricks_active = active.size();
  m.bricks.assign(active.size() * kBrickNodes, 0.0f);
  // closest triangle of each fine node (-1 = unknown), for the deep nodes' walks
  std::vector<std::int32_t> brick_tri(m.bricks.size(), -1);
  const TriangleWalk walk(surface.capped);

  // fine bricks: exact signed distance at every node within `far` of the wall, from a search
  // of the BVH leaves near the brick (gathered once per brick octant, nearest first, cut off
  // at `far`); a face shared with an earlier brick of the same range is copied from it.
  // A node farther than `far` OUTSIDE takes the coarse grid's value, as it would outside an
  // active brick. A node farther than `far` INSIDE (the computed centerline follows the
  // field's maximum there) takes the distance to the triangle that a walk over the surface
  // reaches from its neighbours' closest triangles, swept three times through the brick: an
  // upper bound of |d|, equal to it unless every start lies in the basin of another local
  // minimum (measured within 8 um of the exact search on the shared aorta, docs/ct-anatomy.md).
  // Either costs a few triangles, where an exact search visits every triangle within the
  // node's distance. "Farther" is certain: either the cut-off search found no triangle, or the
  // true distance is 1-Lipschitz, |d(p)| >= |d(q)| - |p - q| for the coarse corners q and the
  // nodes filled before p, with the lower bounds they keep; the sign cannot change before |d|
  // reaches 0, so a node beyond `far` is on the side of its neighbour at h.
  const double far = opt.band + 2.0 * m.h;  // a cell's nodes lie within sqrt(3) h of its points
  const double deep = far;
  std::atomic<std::size_t> n_far{0}, n_deep{0};
  parallel(
      active.size(),
      [&](std::size_t a, std::size_t b) {
        int hint = -1;
        std::size_t far_here = 0, deep_here = 0;
        float lower[kBrickNodes];  // [m] lower bound of |d| of each node; 0 = none known (copied)
        float sign[kBrickNodes];   // its sign where lower > 0
        bool walked[kBrickNodes];  // took its value from a walk
        // leaves of the BVH within `deep` of the brick, and of each of its eight octants
        mesh_detail::SignedDistance::LocalLeaves leaves, octant_leaves[8];
        for (std::size_t n = a; n < b; ++n) {
          const std::size_t bi = active[n];
          const int i = static_cast<int>(bi % m.nb[0]);
          const int j = static_cast<int>((bi / m.nb[0]) % m.nb[1]);
          const int k = static_cast<int>(bi / (std::size_t(m.nb[0]) * m.nb[1]));
          float* dst = m.bricks.data() + n * kBrickNodes;
          std::int32_t* tri = brick_tri.data() + n * kBrickNodes;
          auto neighbour = [&](int di, int dj, int dk) -> const float* {
            const int ii = i - di, jj = j - dj, kk = k - dk;
            if (ii < 0 || jj < 0 || kk < 0) return nullptr;
            const std::int32_t id = m.index[(std::size_t(kk) * m.nb[1] + jj) * m.nb[0] + ii];
            if (id < 0 || std::size_t(id) < a || std::size_t(id) >= n) return nullptr;
            return m.bricks.data() + std::size_t(id) * kBrickNodes;
          };
          const float* nx = neighbour(1, 0, 0);
          const float* ny = neighbour(0, 1, 0);
          const float* nz = neighbour(0, 0, 1);
          const Vec3 base = m.origin + brick * Vec3(i, j, k);
          bool gathered = false,
               octant_gathered[8] = {false, false, false, false, false, false, false, false};
          double corner[8], corner_lower[8];
          std::int32_t corner_tri[8];
          for (int c = 0; c < 8; ++c) {
            const std::size_t q = m.cidx(i + (c & 1), j + ((c >> 1) & 1), k + (c >> 2));
            corner[c] = m.coarse[q];
            corner_lower[c] = coarse_lower[q];
            corner_tri[c] = coarse_tri[q];
          }
          auto tri_of = [&](const float* nb, int ln) {
            return brick_tri[static_cast<std::size_t>(nb - m.bricks.data()) + ln];
          };
          for (int z = 0; z < kN; ++z) {
            for (int y = 0; y < kN; ++y) {
              for (int x = 0; x < kN; ++x) {
                const int l = (z * kN + y) * kN + x;
                lower[l] = 0.0f;
                walked[l] = false;
                if (x == 0 && nx) {
                  dst[l] = nx[(z * kN + y) * kN + kB];
                  tri[l] = tri_of(nx, (z * kN + y) * kN + kB);
                  continue;
                }
                if (y == 0 && ny) {
                  dst[l] = ny[(z * kN + kB) * kN + x];
                  tri[l] = tri_of(ny, (z * kN + kB) * kN + x);
                  continue;
                }
                if (z == 0 && nz) {
                  dst[l] = nz[(kB * kN + y) * kN + x];
                  tri[l] = tri_of(nz, (kB * kN + y) * kN + x);
                  continue;
                }
                // the best lower bound of |d| from the corners and the nodes filled before
                double lb = 0.0, sg = 1.0;
                for (int c = 0; c < 8; ++c) {
                  const double dx = ((c & 1) ? kB - x : x) * m.h,
                               dy = (((c >> 1) & 1) ? kB - y : y) * m.h,
                               dz = ((c >> 2) ? kB - z : z) * m.h;
                  const double bound = corner_lower[c] - std::sqrt(dx * dx + dy * dy + dz * dz);
                  if (bound > lb) lb = bound, sg = corner[c] > 0 ? 1.0 : -1.0;
                }
                auto from = [&](int ln) {
                  const double bound = lower[ln] - m.h;
                  if (lower[ln] > 0 && bound > lb) lb = bound, sg = sign[ln];
                };
                if (x > 0) from(l - 1);
                if (y > 0) from(l - kN);
                if (z > 0) from(l - kN * kN);
                // certainly far outside: the coarse trilinear value, kept on the certain side
                auto far_outside = [&] {
                  const double fx = double(x) / kB, fy = double(y) / kB, fz = double(z) / kB;
                  double v = 0.0;
                  for (int c = 0; c < 8; ++c) {
                    v += corner[c] * ((c & 1) ? fx : 1 - fx) * (((c >> 1) & 1) ? fy : 1 - fy) *
                         ((c >> 2) ? fz : 1 - fz);
                  }
                  dst[l] = static_cast<float>(-std::max(lb, -v));
                  lower[l] = static_cast<float>(lb);
                  sign[l] = -1.0f;
                  ++far_here;
                };
                const Vec3 p = base + m.h * Vec3(x, y, z);
                // certainly deep inside: the distance to the closest triangle that a walk over the
                // surface finds from the nearest of the triangles closest to the brick's corners
                // and to the node's filled neighbours
                auto deep_inside = [&] {
                  int t = -1;
                  double d2 = 1e300;
                  auto start = [&](std::int32_t c) {
                    if (c < 0 || c == t) return;
                    const double dc = walk.dist2(p, c);
                    if (dc < d2) d2 = dc, t = c;
                  };
                  start(hint);
                  for (int c = 0; c < 8; ++c) start(corner_tri[c]);
                  if (x > 0) start(tri[l - 1]);
                  if (y > 0) start(tri[l - kN]);
                  if (z > 0) start(tri[l - kN * kN]);
                  if (t < 0) return false;
                  walk.descend(p, t, d2);
                  hint = t;
                  tri[l] = t;
                  dst[l] = static_cast<float>(std::max(lb, std::sqrt(d2)));
                  lower[l] = static_cast<float>(lb);
                  sign[l] = 1.0f;
                  walked[l] = true;
                  ++deep_here;
                  return true;
                };
                if (lb > far && sg < 0) {
                  far_outside();
                  continue;
                }
                if (opt.walk_deep && lb > deep && sg > 0 && deep_inside()) continue;
                // an exact search, cut off at `deep`: beyond it the node is certainly deep or far,
                // on the side of its neighbours (at h < deep, so the wall is not between them)
                if (!gathered) {
                  m.sd.gather_leaves(base, base + Vec3::Constant(brick), deep, leaves);
                  gathered = true;
                }
                const int o = (x > kB / 2) | ((y > kB / 2) << 1) | ((z > kB / 2) << 2);
                if (!octant_gathered[o]) {
                  const Vec3 olo = base + 0.5 * brick * Vec3(o & 1, (o >> 1) & 1, o >> 2);
                  mesh_detail::SignedDistance::gather_leaves(
                      leaves, olo, olo + Vec3::Constant(0.5 * brick), deep, octant_leaves[o]);
                  octant_gathered[o] = true;
                }
                const auto r = m.sd.query_local(p, hint, deep, octant_leaves[o]);
                if (r.triangle < 0) {
                  lb = deep;
                  const double side = x > 0   ? dst[l - 1]
                                      : y > 0 ? dst[l - kN]
                                      : z > 0 ? dst[l - kN * kN]
                                              : corner[0];
                  if (side < 0) {
                    far_outside();
                    continue;
                  }
                  if (opt.walk_deep && deep_inside()) continue;
                  // no start triangle known (or no walk wanted): the full search
                  const auto e = m.sd.query(p, hint);
                  hint = e.triangle;
                  tri[l] = e.triangle;
                  dst[l] = static_cast<float>(e.distance);
                  lower[l] = static_cast<float>(std::abs(e.distance));
                  sign[l] = e.distance > 0 ? 1.0f : -1.0f;
                  continue;
                }
                hint = r.triangle;
                tri[l] = r.triangle;
                dst[l] = static_cast<float>(r.distance);
                lower[l] = static_cast<float>(std::abs(r.distance));
                sign[l] = r.distance > 0 ? 1.0f : -1.0f;
              }
            }
          }
          // two more sweeps over the walked nodes, backwards then forwards: a walk from the closest
          // triangles of the six neighbours, kept when nearer. Where the closest wall point jumps
          // across the lumen's ridge (two local minima of nearly equal distance), one sweep carries
          // the far side's triangle over the ridge; the others bring the near side's back.
          auto resweep = [&](int l) {
            if (!walked[l]) return;
            const int x = l % kN, y = (l / kN) % kN, z = l / (kN * kN);
            const Vec3 p = base + m.h * Vec3(x, y, z);
            double best = double(dst[l]) * dst[l];
            int bt = tri[l];
            auto from = [&](int ln) {
              const std::int32_t c = tri[ln];
              // a walk from a triangle next to the minimum found so far nearly always ends there
              if (c < 0 || walk.adjacent(bt, c)) return;
              int t = c;
              double d2 = walk.dist2(p, t);
              walk.descend(p, t, d2);
              if (d2 < best) best = d2, bt = t;
            };
            if (x < kB) from(l + 1);
            if (y < kB) from(l + kN);
            if (z < kB) from(l + kN * kN);
            if (x > 0) from(l - 1);
            if (y > 0) from(l - kN);
            if (z > 0) from(l - kN * kN);
            if (bt != tri[l]) {
              tri[l] = bt;
              dst[l] = static_cast<float>(std::max(double(lower[l]), std::sqrt(best)));
            }
          };
          for (int l = kBrickNodes - 1; l >= 0; --l) resweep(l);
          for (int l = 0; l < kBrickNodes; ++l) resweep(l);
        }
        n_far += far_here;
        n_deep += deep_here;
      },
      64);
  stats_.n_far_nodes = n_far;
  stats_.n_deep_nodes = n_deep;

  // open ends: tube extensions, radius = the end's mean radius
  if (opt.end_extension > 0) {
    for (const OpenEnd& e : ends_) {
      m.ends.push_back({e.center, e.normal, e.radius, opt.end_depth * e.radius, opt.end_extension});
    }
  }
  stats_.bytes_grid = m.coarse.capacity() * sizeof(float) +
                      m.index.capacity() * sizeof(std::int32_t) +
                      m.bricks.capacity() * sizeof(float);
  stats_.bytes_bvh = m.sd.memory_bytes();
  stats_.build_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

SurfaceField::~SurfaceField() = default;

double SurfaceField::sample_surface(const Vec3& p, Vec3& gradient) const noexcept {
  if (!all_finite(p)) {
    gradient.setZero();
    return std::numeric_limits<double>::quiet_NaN();
  }
  return impl_->grid(p, gradient);
}

namespace {
// union with the open ends' tube extensions (largest clearance wins)
template <class Ends>
double with_ends(const Ends& ends, const Vec3& p, double best, Vec3& gradient) noexcept {
  for (const auto& e : ends) {
    const Vec3 d = p - e.c;
    const double s = d.dot(e.n);
    const Vec3 radial = d - s * e.n;
    const double rho = radial.norm();
    const double cyl = e.r - rho;
    const double bottom = s + e.depth;
    const double top = e.length - s;
    const double v = std::min(cyl, std::min(bottom, top));
    if (v > best) {
      best = v;
      if (v == cyl) {
        gradient = rho > 1e-12 ? Vec3(-radial / rho) : Vec3::Zero();
      } else if (v == bottom) {
        gradient = e.n;
      } else {
        gradient = -e.n;
      }
    }
  }
  const double gn = gradient.norm();
  if (gn > 1e-12) gradient /= gn;
  return best;
}
}  // namespace

double SurfaceField::sample(const Vec3& p, Vec3& gradient) const noexcept {
  if (!all_finite(p)) {
    gradient.setZero();
    return std::numeric_limits<double>::quiet_NaN();
  }
  return with_ends(impl_->ends, p, impl_->grid(p, gradient), gradient);
}

double SurfaceField::exact_clearance(const Vec3& p) const {
  Vec3 g = Vec3::Zero();
  return with_ends(impl_->ends, p, impl_->sd.query(p).distance, g);
}

double SurfaceField::exact_clearance(const Vec3& p, Vec3& gradient, int& hint) const {
  const auto r = impl_->sd.query(p, hint);
  hint = r.triangle;
  // the distance field's gradient is the unit vector from the closest point, signed by the side
  const Vec3 away = p - r.closest;
  const double len = away.norm();
  gradient = len > 1e-15 ? Vec3((r.distance >= 0 ? 1.0 : -1.0) * away / len) : Vec3::Zero();
  return with_ends(impl_->ends, p, r.distance, gradient);
}

double SurfaceField::exact_surface_distance(const Vec3& p) const {
  return impl_->sd.query(p).distance;
}

void SurfaceField::bounds(Vec3& lo, Vec3& hi) const noexcept {
  lo = impl_->lo;
  hi = impl_->hi;
}

}  // namespace af

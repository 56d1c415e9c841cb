// Surface clean-up: weld, drop degenerate and duplicate triangles, consistent winding with
// normals into the lumen, boundary loops as open ends, caps for the inside test.
#include "angioforce/mesh/surface.hpp"

#include <algorithm>
#include <cstdint>
#include <numeric>
#include <queue>
#include <sstream>
#include <unordered_map>

namespace af {
namespace {

std::string fmt_vec_mm(const Vec3& p) {
  std::ostringstream os;
  os.precision(4);
  os << "(" << p.x() * 1e3 << ", " << p.y() * 1e3 << ", " << p.z() * 1e3 << ") mm";
  return os.str();
}

// welds vertices closer than tol with a spatial hash of cells of size tol: a vertex is merged
// into the first earlier representative within tol found in its 27 neighbouring cells
std::vector<int> weld(const std::vector<Vec3>& v, double tol, std::vector<Vec3>& out) {
  std::vector<int> map(v.size());
  std::unordered_map<std::uint64_t, std::vector<int>> cells;
  cells.reserve(v.size());
  const double inv = 1.0 / tol;
  auto key = [](std::int64_t x, std::int64_t y, std::int64_t z) {
    return (std::uint64_t(x & 0x1fffff) << 42) | (std::uint64_t(y & 0x1fffff) << 21) |
           std::uint64_t(z & 0x1fffff);
  };
  const double tol2 = tol * tol;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::int64_t cx = static_cast<std::int64_t>(std::floor(v[i].x() * inv));
    const std::int64_t cy = static_cast<std::int64_t>(std::floor(v[i].y() * inv));
    const std::int64_t cz = static_cast<std::int64_t>(std::floor(v[i].z() * inv));
    int found = -1;
    for (int dx = -1; dx <= 1 && found < 0; ++dx) {
      for (int dy = -1; dy <= 1 && found < 0; ++dy) {
        for (int dz = -1; dz <= 1 && found < 0; ++dz) {
          auto it = cells.find(key(cx + dx, cy + dy, cz + dz));
          if (it == cells.end()) continue;
          for (int r : it->second) {
            if ((out[r] - v[i]).squaredNorm() <= tol2) {
              found = r;
              break;
            }
          }
        }
      }
    }
    if (found < 0) {
      found = static_cast<int>(out.size());
      out.push_back(v[i]);
      cells[key(cx, cy, cz)].push_back(found);
    }
    map[i] = found;
  }
  return map;
}

struct EdgeUse {
  std::uint64_t key;  // (min << 32) | max
  int tri;
  int local;  // edge local index: (t[local], t[(local+1)%3])
};

std::uint64_t ekey(int a, int b) {
  const auto lo = static_cast<std::uint32_t>(std::min(a, b));
  const auto hi = static_cast<std::uint32_t>(std::max(a, b));
  return (std::uint64_t(lo) << 32) | hi;
}

std::vector<EdgeUse> edge_uses(const std::vector<std::array<int, 3>>& tris) {
  std::vector<EdgeUse> e;
  e.reserve(tris.size() * 3);
  for (std::size_t t = 0; t < tris.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      e.push_back({ekey(tris[t][k], tris[t][(k + 1) % 3]), static_cast<int>(t), k});
    }
  }
  std::sort(e.begin(), e.end(), [](const EdgeUse& a, const EdgeUse& b) {
    return a.key != b.key ? a.key < b.key : a.tri < b.tri;
  });
  return e;
}

Vec3 newell(const std::vector<Vec3>& v, const std::vector<int>& loop) {
  Vec3 n = Vec3::Zero();
  for (std::size_t i = 0; i < loop.size(); ++i) {
    const Vec3& a = v[loop[i]];
    const Vec3& b = v[loop[(i + 1) % loop.size()]];
    n += a.cross(b);
  }
  return 0.5 * n;
}

using Tri = std::array<int, 3>;

// stage 1: what the later stages rely on (triangles, finite coordinates, indices in range)
void check_input(const TriangleMesh& in, const SurfaceOptions& opt, const std::string& name,
                 SurfaceReport& rep) {
  rep.n_vertices_in = static_cast<int>(in.vertices.size());
  rep.n_triangles_in = static_cast<int>(in.triangles.size());
  if (in.triangles.empty()) throw MeshError(name + ": the surface has no triangles");
  if (!(opt.weld_tolerance > 0)) throw MeshError(name + ": weld tolerance must be > 0");
  for (std::size_t i = 0; i < in.vertices.size(); ++i) {
    if (!all_finite(in.vertices[i])) {
      throw MeshError(name + ": vertex " + std::to_string(i) + " has a non-finite coordinate");
    }
  }
  for (const auto& t : in.triangles) {
    for (int k = 0; k < 3; ++k) {
      if (t[k] < 0 || t[k] >= rep.n_vertices_in) {
        throw MeshError(name + ": a triangle refers to vertex " + std::to_string(t[k]) + " of " +
                        std::to_string(rep.n_vertices_in));
      }
    }
  }
}

// stage 2: weld, then drop triangles that collapsed (repeated vertex) or repeat another one
std::vector<Tri> weld_triangles(const TriangleMesh& in, double tol, const std::string& name,
                                std::vector<Vec3>& welded, SurfaceReport& rep) {
  const std::vector<int> map = weld(in.vertices, tol, welded);
  std::vector<Tri> tris;
  tris.reserve(in.triangles.size());
  std::unordered_map<std::uint64_t, std::vector<std::size_t>> seen;
  for (const auto& t0 : in.triangles) {
    const Tri t{map[t0[0]], map[t0[1]], map[t0[2]]};
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      ++rep.n_degenerate;
      continue;
    }
    Tri s = t;
    std::sort(s.begin(), s.end());
    const std::uint64_t h = (std::uint64_t(s[0]) * 73856093u) ^ (std::uint64_t(s[1]) * 19349663u) ^
                            (std::uint64_t(s[2]) * 83492791u);
    bool dup = false;
    for (std::size_t j : seen[h]) {
      Tri o = tris[j];
      std::sort(o.begin(), o.end());
      if (o == s) dup = true;
    }
    if (dup) {
      ++rep.n_duplicate;
      continue;
    }
    seen[h].push_back(tris.size());
    tris.push_back(t);
  }
  if (tris.empty()) throw MeshError(name + ": every triangle is degenerate after welding");
  return tris;
}

// stage 3: drop unused vertices (renumbered in order of first use)
void drop_unused_vertices(std::vector<Tri>& tris, std::vector<Vec3>& welded) {
  std::vector<int> remap(welded.size(), -1);
  std::vector<Vec3> used;
  for (auto& t : tris) {
    for (int& i : t) {
      if (remap[i] < 0) {
        remap[i] = static_cast<int>(used.size());
        used.push_back(welded[i]);
      }
      i = remap[i];
    }
  }
  welded.swap(used);
}

// stage 4: make the winding consistent across manifold edges (breadth first per component);
// returns each triangle's component
std::vector<int> orient_consistently(std::vector<Tri>& tris, const std::string& name,
                                     SurfaceReport& rep) {
  const std::vector<EdgeUse> uses = edge_uses(tris);
  std::vector<std::vector<int>> tri_nbr(tris.size());  // neighbours over manifold edges
  std::vector<int> component(tris.size(), -1);
  for (std::size_t i = 0; i < uses.size();) {
    std::size_t j = i;
    while (j < uses.size() && uses[j].key == uses[i].key) ++j;
    const std::size_t n = j - i;
    if (n == 1) ++rep.n_boundary_edges;
    if (n > 2) ++rep.n_non_manifold_edges;
    if (n == 2) {
      tri_nbr[uses[i].tri].push_back(uses[i + 1].tri);
      tri_nbr[uses[i + 1].tri].push_back(uses[i].tri);
    }
    i = j;
  }
  auto has_directed = [&](int t, int a, int b) {
    for (int k = 0; k < 3; ++k) {
      if (tris[t][k] == a && tris[t][(k + 1) % 3] == b) return true;
    }
    return false;
  };
  int n_conflicts = 0;
  for (std::size_t seed = 0; seed < tris.size(); ++seed) {
    if (component[seed] >= 0) continue;
    const int comp = rep.n_components++;
    std::queue<int> q;
    q.push(static_cast<int>(seed));
    component[seed] = comp;
    while (!q.empty()) {
      const int t = q.front();
      q.pop();
      for (int k = 0; k < 3; ++k) {
        const int a = tris[t][k], b = tris[t][(k + 1) % 3];
        for (int u : tri_nbr[t]) {
          // neighbour across edge (a, b)?
          const auto& tu = tris[u];
          const bool shares =
              (tu[0] == a || tu[1] == a || tu[2] == a) && (tu[0] == b || tu[1] == b || tu[2] == b);
          if (!shares) continue;
          const bool same_dir = has_directed(u, a, b);
          if (component[u] < 0) {
            component[u] = comp;
            if (same_dir) {
              std::swap(tris[u][1], tris[u][2]);
              ++rep.n_flipped_for_consistency;
            }
            q.push(u);
          } else if (same_dir) {
            ++n_conflicts;
          }
        }
      }
    }
  }
  if (n_conflicts > 0) {
    rep.warnings.push_back(name + ": the surface is not orientable (" +
                           std::to_string(n_conflicts / 2) +
                           " edges disagree on the winding after re-orienting)");
  }
  return component;
}

// stage 5: chain boundary edges (directed as in their triangle) into loops
std::vector<std::vector<int>> chain_boundary_loops(const std::vector<Tri>& tris,
                                                   const std::vector<EdgeUse>& uses,
                                                   const std::string& name, SurfaceReport& rep) {
  std::vector<std::vector<int>> loops;
  std::unordered_map<int, std::vector<int>> next;  // start vertex -> end vertices
  for (std::size_t i = 0; i < uses.size();) {
    std::size_t j = i;
    while (j < uses.size() && uses[j].key == uses[i].key) ++j;
    if (j - i == 1) {
      const auto& t = tris[uses[i].tri];
      next[t[uses[i].local]].push_back(t[(uses[i].local + 1) % 3]);
    }
    i = j;
  }
  std::vector<int> starts;
  for (const auto& [a, ends] : next) starts.push_back(a);
  std::sort(starts.begin(), starts.end());
  for (int s : starts) {
    while (!next[s].empty()) {
      std::vector<int> loop{s};
      int cur = s;
      bool closed = false;
      for (std::size_t guard = 0; guard <= uses.size(); ++guard) {
        auto& outs = next[cur];
        if (outs.empty()) break;
        const int nxt = outs.back();
        outs.pop_back();
        if (nxt == s) {
          closed = true;
          break;
        }
        loop.push_back(nxt);
        cur = nxt;
      }
      if (!closed) {
        rep.warnings.push_back(name + ": a boundary chain of " + std::to_string(loop.size()) +
                               " edges does not close (non-manifold boundary)");
        continue;
      }
      if (loop.size() >= 3) loops.push_back(std::move(loop));
    }
  }
  return loops;
}

// a boundary loop described as an end, and the component it bounds (-1: none found)
struct LoopInfo {
  OpenEnd end;
  int component;
};

// stage 6: describe every loop; cap it for the inside test (cap winding opposite to the boundary
// edge). `capped` holds the mesh on entry; `tri_component` gets each capped triangle's component
std::vector<LoopInfo> cap_loops(const std::vector<std::vector<int>>& loops,
                                const std::vector<Vec3>& welded, const std::vector<EdgeUse>& uses,
                                const std::vector<int>& component, TriangleMesh& capped,
                                std::vector<int>& tri_component) {
  std::vector<LoopInfo> infos;
  tri_component = component;
  for (const auto& loop : loops) {
    OpenEnd e;
    for (int i : loop) e.center += welded[i];
    e.center /= static_cast<double>(loop.size());
    e.min_radius = 1e300;
    for (int i : loop) {
      const double r = (welded[i] - e.center).norm();
      e.radius += r;
      e.min_radius = std::min(e.min_radius, r);
      e.max_radius = std::max(e.max_radius, r);
    }
    e.radius /= static_cast<double>(loop.size());
    e.loop = loop;
    const int c = static_cast<int>(capped.vertices.size());
    capped.vertices.push_back(e.center);
    int comp = -1;
    for (std::size_t i = 0; i < loop.size(); ++i) {
      const int a = loop[i], b = loop[(i + 1) % loop.size()];
      capped.triangles.push_back({b, a, c});
      tri_component.push_back(-1);
    }
    // the loop's component: that of any triangle holding its first edge
    const std::uint64_t k = ekey(loop[0], loop[1]);
    auto it = std::lower_bound(uses.begin(), uses.end(), k,
                               [](const EdgeUse& u, std::uint64_t key) { return u.key < key; });
    if (it != uses.end() && it->key == k) comp = component[it->tri];
    for (std::size_t i = 0; i < loop.size(); ++i) {
      tri_component[tri_component.size() - 1 - i] = comp;
    }
    infos.push_back({e, comp});
  }
  return infos;
}

// stage 7: signed volume per component of the capped surface; point every component's normals
// inward. Returns each component's volume before the flip [m^3]
std::vector<double> orient_inward(TriangleMesh& capped, const std::vector<int>& tri_component,
                                  const std::string& name, SurfaceReport& rep) {
  std::vector<double> vol(std::max(rep.n_components, 1), 0.0);
  for (std::size_t t = 0; t < capped.triangles.size(); ++t) {
    const auto& tr = capped.triangles[t];
    const int comp = tri_component[t];
    if (comp < 0) continue;
    const Vec3& a = capped.vertices[tr[0]];
    vol[comp] += (capped.vertices[tr[1]] - a).cross(capped.vertices[tr[2]] - a).dot(a) / 6.0;
  }
  double total = 0.0;
  for (std::size_t t = 0; t < capped.triangles.size(); ++t) {
    const int comp = tri_component[t];
    if (comp >= 0 && vol[comp] > 0) std::swap(capped.triangles[t][1], capped.triangles[t][2]);
  }
  for (int comp = 0; comp < rep.n_components; ++comp) {
    if (vol[comp] > 0) rep.flipped_to_inward = true;
    total -= std::abs(vol[comp]);
  }
  rep.signed_volume = total;
  if (rep.n_components > 1) {
    rep.warnings.push_back(name + ": the surface has " + std::to_string(rep.n_components) +
                           " separate pieces");
  }
  return vol;
}

// stage 8: the loops' outward normals, then open ends (large loops) and holes (small ones);
// open ends sorted by radius, largest first
void classify_loops(std::vector<LoopInfo>& infos, const std::vector<Vec3>& welded,
                    const std::vector<double>& vol, const SurfaceOptions& opt,
                    const std::string& name, PreparedSurface& ps) {
  SurfaceReport& rep = ps.report;
  // outward normal of an end: opposite to its cap's (inward) Newell normal
  double max_r = 0.0;
  for (const auto& li : infos) max_r = std::max(max_r, li.end.radius);
  for (auto& li : infos) {
    std::vector<int> cap_loop(li.end.loop.rbegin(), li.end.loop.rend());
    Vec3 n = newell(welded, cap_loop);
    if (li.component >= 0 && vol[li.component] > 0) n = -n;  // its cap was flipped
    // the cap (oriented like the loop reversed) has its normal inward: outward is -n
    li.end.normal = n.norm() > 0 ? Vec3(-n.normalized()) : Vec3::UnitX();
    // keep the loop in the order of the final winding's boundary edges
    if (li.component >= 0 && vol[li.component] > 0) {
      std::reverse(li.end.loop.begin(), li.end.loop.end());
    }
    const bool is_end =
        li.end.radius >= opt.open_end_fraction * max_r && li.end.radius >= opt.min_open_end_radius;
    if (is_end) {
      ps.open_ends.push_back(li.end);
    } else {
      rep.holes.push_back(li.end);
      rep.warnings.push_back(name + ": hole of " + std::to_string(li.end.loop.size()) +
                             " edges (radius " + std::to_string(li.end.radius * 1e3) + " mm) at " +
                             fmt_vec_mm(li.end.center) +
                             ", too small for an open end; closed for the inside test");
    }
  }
  std::sort(ps.open_ends.begin(), ps.open_ends.end(), [](const OpenEnd& a, const OpenEnd& b) {
    if (a.radius != b.radius) return a.radius > b.radius;
    if (a.center.x() != b.center.x()) return a.center.x() < b.center.x();
    if (a.center.y() != b.center.y()) return a.center.y() < b.center.y();
    return a.center.z() < b.center.z();
  });
}

// the report's closing warnings and counts; a surface without volume is not a lumen
void finish_report(const std::vector<Vec3>& welded, std::size_t n_triangles,
                   const std::string& name, SurfaceReport& rep) {
  if (rep.n_non_manifold_edges > 0) {
    rep.warnings.push_back(name + ": " + std::to_string(rep.n_non_manifold_edges) +
                           " non-manifold edges (shared by more than two triangles)");
  }
  if (rep.n_degenerate > 0) {
    rep.warnings.push_back(name + ": dropped " + std::to_string(rep.n_degenerate) +
                           " degenerate triangles (collapsed by welding)");
  }
  if (rep.n_duplicate > 0) {
    rep.warnings.push_back(name + ": dropped " + std::to_string(rep.n_duplicate) +
                           " duplicate triangles");
  }
  if (!(std::abs(rep.signed_volume) > 0)) {
    throw MeshError(name + ": the surface encloses no volume (not a lumen)");
  }
  rep.n_vertices = static_cast<int>(welded.size());
  rep.n_triangles = static_cast<int>(n_triangles);
  rep.lo = rep.hi = welded[0];
  for (const Vec3& v : welded) {
    rep.lo = rep.lo.cwiseMin(v);
    rep.hi = rep.hi.cwiseMax(v);
  }
}

}  // namespace

void scale_mesh(TriangleMesh& mesh, double factor) {
  for (Vec3& v : mesh.vertices) v *= factor;
}

TriangleMesh subdivide_midpoint(const TriangleMesh& m) {
  TriangleMesh out;
  out.vertices = m.vertices;
  std::unordered_map<std::uint64_t, int> mid;
  auto midpoint = [&](int a, int b) {
    const std::uint64_t k = ekey(a, b);
    auto it = mid.find(k);
    if (it != mid.end()) return it->second;
    const int idx = static_cast<int>(out.vertices.size());
    out.vertices.push_back(0.5 * (m.vertices[a] + m.vertices[b]));
    mid.emplace(k, idx);
    return idx;
  };
  for (const auto& t : m.triangles) {
    const int ab = midpoint(t[0], t[1]), bc = midpoint(t[1], t[2]), ca = midpoint(t[2], t[0]);
    out.triangles.push_back({t[0], ab, ca});
    out.triangles.push_back({ab, t[1], bc});
    out.triangles.push_back({ca, bc, t[2]});
    out.triangles.push_back({ab, bc, ca});
  }
  return out;
}

PreparedSurface prepare_surface(const TriangleMesh& in, const SurfaceOptions& opt,
                                const std::string& name) {
  PreparedSurface ps;
  SurfaceReport& rep = ps.report;
  check_input(in, opt, name, rep);
  std::vector<Vec3> welded;
  std::vector<Tri> tris = weld_triangles(in, opt.weld_tolerance, name, welded, rep);
  drop_unused_vertices(tris, welded);
  const std::vector<int> component = orient_consistently(tris, name, rep);
  const std::vector<EdgeUse> uses = edge_uses(tris);
  const std::vector<std::vector<int>> loops = chain_boundary_loops(tris, uses, name, rep);
  ps.capped.vertices = welded;
  ps.capped.triangles = tris;
  std::vector<int> tri_component;
  std::vector<LoopInfo> infos = cap_loops(loops, welded, uses, component, ps.capped, tri_component);
  const std::vector<double> vol = orient_inward(ps.capped, tri_component, name, rep);
  ps.mesh.vertices = welded;
  ps.mesh.triangles.assign(ps.capped.triangles.begin(), ps.capped.triangles.begin() + tris.size());
  classify_loops(infos, welded, vol, opt, name, ps);
  finish_report(welded, tris.size(), name, rep);
  return ps;
}

}  // namespace af

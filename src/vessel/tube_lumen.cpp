#include "angioforce/vessel/tube_lumen.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <deque>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace af {
namespace {

/// What the inner loop reads per segment: the segment a + u*d with u in [umin, umax]
/// (umin < 0 / umax > 1 where an open end is extended), radius ra + dr*clamp(u, 0, 1).
struct SegHot {
  double ax, ay, az;  // [m] first point
  double dx, dy, dz;  // [m] second point minus first
  double inv_len2;    // [1/m^2]
  double umin, umax;  // [-]
  double ra, dr;      // [m]
};

/// What is only needed to fill the answer once a segment has won.
struct SegCold {
  int branch_index;
  double s0;      // [m] arc length of the first point along its branch
  double len;     // [m]
  double wa, dw;  // [m] wall thickness at u = 0 and its change to u = 1
  Vec3 tangent;   // unit
  double flow;    // [m^3/s] flow_rate * flow_direction
  double slope;   // [-] |dr| / len, the radius' Lipschitz constant
};

/// One segment evaluated at a point: closest point parameter and clearance.
struct SegEval {
  double uc;          // closest-point parameter, clamped to [umin, umax]
  double ur;          // radius parameter, clamped to [0, 1]
  double r;           // [m] local radius
  double ex, ey, ez;  // [m] closest point minus query point
  double d2;          // [m^2] squared distance to the axis segment
};

inline SegEval eval_segment(const SegHot& s, double px, double py, double pz) noexcept {
  SegEval e;
  const double rx = px - s.ax, ry = py - s.ay, rz = pz - s.az;
  const double u = (rx * s.dx + ry * s.dy + rz * s.dz) * s.inv_len2;
  e.uc = std::min(std::max(u, s.umin), s.umax);
  e.ur = std::min(std::max(e.uc, 0.0), 1.0);
  e.r = s.ra + s.dr * e.ur;
  e.ex = s.ax + e.uc * s.dx - px;
  e.ey = s.ay + e.uc * s.dy - py;
  e.ez = s.az + e.uc * s.dz - pz;
  e.d2 = e.ex * e.ex + e.ey * e.ey + e.ez * e.ez;
  return e;
}

/// The clearance of one segment, R(u) - |p - c| (the union's per-member value).
inline double clearance_of(const SegEval& e) noexcept { return e.r - std::sqrt(e.d2); }

/// Union order: larger clearance wins, ties go to the lower segment index (determinism).
inline bool beats(double cl, int j, double best, int best_j) noexcept {
  return cl > best || (cl == best && j < best_j);
}

/// One entry of a grid cell's list: a segment, an upper bound of its clearance anywhere in the
/// cell [m] (rounded up to float) and the segment's bounding sphere. Lists are sorted by decreasing
/// bound, so a scan stops at the first entry whose bound is below the best clearance found so far.
struct Item {
  std::int32_t seg;
  float ub;
  // bounding sphere test without touching the segment: clearance(p) <= reach - |p - m|
  float mx, my, mz;  // [m] midpoint of the (extended) segment, rounded to float
  float reach;       // [m] largest radius + half length + the midpoint's rounding, rounded up
};

/// Absolute slack [m] that keeps the cheap rejection tests conservative against rounding.
constexpr double kSlack = 1e-12;
/// Upper bound on grid cells; the cell edge grows until the grid fits.
constexpr std::int64_t kMaxCells = 4'000'000;

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

}  // namespace

struct TubeLumen::Impl {
  CenterlineTree tree;
  TubeLumenOptions options;
  std::vector<SegHot> hot;
  std::vector<SegCold> cold;
  Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();  // [m] lumen bounds

  // uniform grid: cell (ix, iy, iz) lists items[offsets[c] .. offsets[c+1]) (by decreasing
  // clearance bound, ties by ascending segment index); every cell lists at least one segment
  Vec3 grid_lo = Vec3::Zero();
  double h = 0.0, inv_h = 0.0;  // [m], [1/m]
  int nx = 1, ny = 1, nz = 1;
  std::vector<std::uint32_t> offsets;
  std::vector<Item> items;
  int max_candidates = 0;

  void build_segments();
  void build_grid();

  static int axis_cell(double f, int n) noexcept {
    // NaN and negatives go to cell 0, beyond the grid to the last cell
    if (!(f >= 0.0)) return 0;
    if (f >= static_cast<double>(n)) return n - 1;
    return std::min(static_cast<int>(f), n - 1);
  }
  std::int64_t cell_of(double px, double py, double pz) const noexcept {
    const int ix = axis_cell((px - grid_lo.x()) * inv_h, nx);
    const int iy = axis_cell((py - grid_lo.y()) * inv_h, ny);
    const int iz = axis_cell((pz - grid_lo.z()) * inv_h, nz);
    return (static_cast<std::int64_t>(iz) * ny + iy) * nx + ix;
  }

  /// The winning segment at p; `win` receives its evaluation at p where one was made (else
  /// win.uc is NaN), which fill() then reuses.
  int best_in_cell(double px, double py, double pz, std::int32_t hint, SegEval& win) const noexcept;
  void fill(int j, const Vec3& p, LumenSample& s) const noexcept;
  void fill(const SegEval& e, int j, LumenSample& s) const noexcept;
};

void TubeLumen::Impl::build_segments() {
  const std::size_t nb = tree.branches.size();

  // an end is joined when a child leaves within one lumen radius of it; otherwise it is open
  std::vector<bool> end_joined(nb, false);
  std::vector<double> lengths(nb);
  for (std::size_t b = 0; b < nb; ++b) lengths[b] = branch_length(tree.branches[b]);
  for (std::size_t b = 0; b < nb; ++b) {
    const int p = tree.branches[b].parent_index;
    if (p < 0) continue;
    const Branch& parent = tree.branches[static_cast<std::size_t>(p)];
    if (tree.branches[b].parent_arc_length >=
        lengths[static_cast<std::size_t>(p)] - parent.radius.back())
      end_joined[static_cast<std::size_t>(p)] = true;
  }

  const double ext = options.end_extension;
  for (std::size_t b = 0; b < nb; ++b) {
    const Branch& br = tree.branches[b];
    const bool open_start = br.parent_index < 0;
    const bool open_end = !end_joined[b];
    const std::size_t ns = br.points.size() - 1;
    double s0 = 0.0;
    for (std::size_t i = 0; i < ns; ++i) {
      const Vec3& a = br.points[i];
      const Vec3 d = br.points[i + 1] - a;
      const double len = d.norm();
      SegHot sh{};
      sh.ax = a.x(), sh.ay = a.y(), sh.az = a.z();
      sh.dx = d.x(), sh.dy = d.y(), sh.dz = d.z();
      sh.inv_len2 = 1.0 / (len * len);
      sh.umin = (i == 0 && open_start) ? -ext / len : 0.0;
      sh.umax = (i + 1 == ns && open_end) ? 1.0 + ext / len : 1.0;
      sh.ra = br.radius[i];
      sh.dr = br.radius[i + 1] - br.radius[i];
      SegCold c{};
      c.branch_index = static_cast<int>(b);
      c.s0 = s0;
      c.len = len;
      c.wa = br.wall_thickness[i];
      c.dw = br.wall_thickness[i + 1] - br.wall_thickness[i];
      c.tangent = d / len;
      c.flow = br.flow_rate * static_cast<double>(br.flow_direction);
      c.slope = std::abs(sh.dr) / len;
      hot.push_back(sh);
      cold.push_back(c);
      s0 += len;
    }
  }

  // lumen bounds: every (extended) segment inflated by its larger radius
  lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  hi = -lo;
  for (const SegHot& s : hot) {
    const double r = std::max(s.ra, s.ra + s.dr);
    const Vec3 a(s.ax, s.ay, s.az), d(s.dx, s.dy, s.dz);
    for (const Vec3& q : {Vec3(a + s.umin * d), Vec3(a + s.umax * d)}) {
      lo = lo.cwiseMin(q - Vec3::Constant(r));
      hi = hi.cwiseMax(q + Vec3::Constant(r));
    }
  }
}

void TubeLumen::Impl::build_grid() {
  const double margin = options.query_margin;
  double rmax = 0.0;
  for (const SegHot& s : hot) rmax = std::max({rmax, s.ra, s.ra + s.dr});

  // pick the cell edge, growing it until the grid has at most kMaxCells cells
  h = options.cell_size > 0.0 ? options.cell_size : 0.25 * rmax;
  const double pad = margin;
  for (;;) {
    grid_lo = lo - Vec3::Constant(pad + h);
    const Vec3 ext = (hi - lo) + Vec3::Constant(2.0 * (pad + h));
    const double fx = std::ceil(ext.x() / h), fy = std::ceil(ext.y() / h),
                 fz = std::ceil(ext.z() / h);
    if (fx * fy * fz <= static_cast<double>(kMaxCells)) {
      nx = std::max(1, static_cast<int>(fx));
      ny = std::max(1, static_cast<int>(fy));
      nz = std::max(1, static_cast<int>(fz));
      break;
    }
    h *= std::cbrt(fx * fy * fz / static_cast<double>(kMaxCells)) * 1.01;
  }
  inv_h = 1.0 / h;
  const std::int64_t ncell = static_cast<std::int64_t>(nx) * ny * nz;
  const double hd = 0.5 * std::sqrt(3.0) * h;  // half diagonal of a cell

  // visit the cells whose centre can see segment j within its radius + margin; the clearance
  // is (1 + slope)-Lipschitz, so its value at the centre bounds it over the whole cell
  auto for_cells = [&](int j, auto&& visit) {
    const SegHot& s = hot[static_cast<std::size_t>(j)];
    const double lip = 1.0 + cold[static_cast<std::size_t>(j)].slope;
    const double reach = std::max(s.ra, s.ra + s.dr) + margin + lip * hd + kSlack;
    const Vec3 a(s.ax, s.ay, s.az), d(s.dx, s.dy, s.dz);
    const Vec3 q0 = a + s.umin * d, q1 = a + s.umax * d;
    const Vec3 blo = q0.cwiseMin(q1) - Vec3::Constant(reach);
    const Vec3 bhi = q0.cwiseMax(q1) + Vec3::Constant(reach);
    const int n[3] = {nx, ny, nz};
    int i0[3], i1[3];
    for (int k = 0; k < 3; ++k) {
      i0[k] = std::max(0, static_cast<int>(std::ceil((blo[k] - grid_lo[k]) * inv_h - 0.5)));
      i1[k] = std::min(n[k] - 1, static_cast<int>(std::floor((bhi[k] - grid_lo[k]) * inv_h - 0.5)));
    }
    for (int iz = i0[2]; iz <= i1[2]; ++iz)
      for (int iy = i0[1]; iy <= i1[1]; ++iy)
        for (int ix = i0[0]; ix <= i1[0]; ++ix) {
          const double cx = grid_lo.x() + (ix + 0.5) * h;
          const double cy = grid_lo.y() + (iy + 0.5) * h;
          const double cz = grid_lo.z() + (iz + 0.5) * h;
          const double cl = clearance_of(eval_segment(s, cx, cy, cz));
          const std::int64_t c = (static_cast<std::int64_t>(iz) * ny + iy) * nx + ix;
          visit(c, cl, lip * hd + kSlack);
        }
  };
  const int nseg = static_cast<int>(hot.size());

  // pass 1: a lower bound of the union's clearance over each cell
  std::vector<double> lower(static_cast<std::size_t>(ncell),
                            -std::numeric_limits<double>::infinity());
  for (int j = 0; j < nseg; ++j)
    for_cells(j, [&](std::int64_t c, double cl, double slack) {
      double& l = lower[static_cast<std::size_t>(c)];
      l = std::max(l, cl - slack);
    });

  // pass 2: count the segments that can win somewhere in the cell (upper bound >= the cell's
  // lower bound) and matter (upper bound >= -margin); remember the best one at the centre
  std::vector<std::uint32_t> count(static_cast<std::size_t>(ncell), 0);
  std::vector<std::int32_t> rep(static_cast<std::size_t>(ncell), -1);
  std::vector<double> rep_cl(static_cast<std::size_t>(ncell),
                             -std::numeric_limits<double>::infinity());
  for (int j = 0; j < nseg; ++j)
    for_cells(j, [&](std::int64_t c, double cl, double slack) {
      const std::size_t cu = static_cast<std::size_t>(c);
      if (cl + slack < std::max(lower[cu], -margin)) return;
      ++count[cu];
      if (beats(cl, j, rep_cl[cu], rep[cu] < 0 ? nseg : rep[cu])) {
        rep_cl[cu] = cl;
        rep[cu] = j;
      }
    });

  // empty cells (far from every tube) borrow the segment of the nearest listed cell, found by
  // breadth-first flooding over face neighbours in index order (deterministic)
  {
    std::deque<std::int64_t> queue;
    for (std::int64_t c = 0; c < ncell; ++c)
      if (rep[static_cast<std::size_t>(c)] >= 0) queue.push_back(c);
    while (!queue.empty()) {
      const std::int64_t c = queue.front();
      queue.pop_front();
      const int ix = static_cast<int>(c % nx);
      const int iy = static_cast<int>((c / nx) % ny);
      const int iz = static_cast<int>(c / (static_cast<std::int64_t>(nx) * ny));
      const std::int64_t nb[6] = {ix > 0 ? c - 1 : -1,
                                  ix + 1 < nx ? c + 1 : -1,
                                  iy > 0 ? c - nx : -1,
                                  iy + 1 < ny ? c + nx : -1,
                                  iz > 0 ? c - static_cast<std::int64_t>(nx) * ny : -1,
                                  iz + 1 < nz ? c + static_cast<std::int64_t>(nx) * ny : -1};
      for (std::int64_t m : nb) {
        if (m < 0 || rep[static_cast<std::size_t>(m)] >= 0) continue;
        rep[static_cast<std::size_t>(m)] = rep[static_cast<std::size_t>(c)];
        queue.push_back(m);
      }
    }
  }

  // offsets, then pass 3: fill the lists and sort each by decreasing bound
  offsets.assign(static_cast<std::size_t>(ncell) + 1, 0);
  for (std::int64_t c = 0; c < ncell; ++c) {
    const std::uint32_t k = std::max<std::uint32_t>(count[static_cast<std::size_t>(c)], 1);
    offsets[static_cast<std::size_t>(c) + 1] = offsets[static_cast<std::size_t>(c)] + k;
    max_candidates = std::max(max_candidates, static_cast<int>(k));
  }
  // each segment's bounding sphere, in floats rounded so that the test stays conservative
  const float inf_f = std::numeric_limits<float>::infinity();
  auto round_up = [&](double v) {
    float f = static_cast<float>(v);
    if (static_cast<double>(f) < v) f = std::nextafter(f, inf_f);
    return f;
  };
  std::vector<Item> sphere(static_cast<std::size_t>(nseg));
  for (int j = 0; j < nseg; ++j) {
    const SegHot& sh = hot[static_cast<std::size_t>(j)];
    const Vec3 a(sh.ax, sh.ay, sh.az), d(sh.dx, sh.dy, sh.dz);
    const Vec3 m = a + 0.5 * (sh.umin + sh.umax) * d;
    Item& it = sphere[static_cast<std::size_t>(j)];
    it.seg = j;
    it.mx = static_cast<float>(m.x());
    it.my = static_cast<float>(m.y());
    it.mz = static_cast<float>(m.z());
    const Vec3 mf(it.mx, it.my, it.mz);
    it.reach = round_up(std::max(sh.ra, sh.ra + sh.dr) + 0.5 * (sh.umax - sh.umin) * d.norm() +
                        (m - mf).norm() + 1e-9);
  }
  items.assign(offsets.back(), Item{-1, 0.0f, 0.0f, 0.0f, 0.0f, inf_f});
  std::vector<std::uint32_t> cursor(offsets.begin(), offsets.end() - 1);
  for (int j = 0; j < nseg; ++j)
    for_cells(j, [&](std::int64_t c, double cl, double slack) {
      const std::size_t cu = static_cast<std::size_t>(c);
      if (cl + slack < std::max(lower[cu], -margin)) return;
      Item it = sphere[static_cast<std::size_t>(j)];
      it.ub = round_up(cl + slack);
      items[cursor[cu]++] = it;
    });
  for (std::int64_t c = 0; c < ncell; ++c) {
    const std::size_t cu = static_cast<std::size_t>(c);
    if (count[cu] == 0) {
      items[offsets[cu]] = sphere[static_cast<std::size_t>(rep[cu])];
      items[offsets[cu]].ub = inf_f;
      continue;
    }
    std::sort(items.begin() + offsets[cu], items.begin() + offsets[cu + 1],
              [](const Item& a, const Item& b) {
                return a.ub > b.ub || (a.ub == b.ub && a.seg < b.seg);
              });
  }
}

int TubeLumen::Impl::best_in_cell(double px, double py, double pz, std::int32_t hint,
                                  SegEval& win) const noexcept {
  win.uc = std::numeric_limits<double>::quiet_NaN();
  const std::int64_t c = cell_of(px, py, pz);
  const Item* first = items.data() + offsets[static_cast<std::size_t>(c)];
  const Item* last = items.data() + offsets[static_cast<std::size_t>(c) + 1];
  const int nseg = static_cast<int>(hot.size());
  // a non-finite point has no meaningful answer; give a fixed one (its clearance is NaN)
  if (!(std::isfinite(px) && std::isfinite(py) && std::isfinite(pz))) return first->seg;

  // scan the list in decreasing-bound order; stop where no later entry can reach `best`
  auto scan = [&](double best, int best_j, int skip, SegEval& best_e) {
    for (const Item* it = first; it != last; ++it) {
      if (static_cast<double>(it->ub) < best) break;
      const int j = it->seg;
      if (j == skip) continue;  // already evaluated (the hint)
      // bounding sphere: |p - m| > reach - best + slack means clearance < best
      const double qx = px - static_cast<double>(it->mx), qy = py - static_cast<double>(it->my),
                   qz = pz - static_cast<double>(it->mz);
      const double lim = static_cast<double>(it->reach) - best + kSlack;
      if (qx * qx + qy * qy + qz * qz > lim * lim) continue;
      const SegEval e = eval_segment(hot[static_cast<std::size_t>(j)], px, py, pz);
      // clearance <= radius, and |p - c| > radius - best + slack means clearance < best
      if (e.r < best) continue;
      const double m = e.r - best + kSlack;
      if (e.d2 > m * m) continue;
      const double cl = clearance_of(e);
      if (beats(cl, j, best, best_j)) {
        best = cl;
        best_j = j;
        best_e = e;
      }
    }
    return std::pair<double, int>(best, best_j);
  };
  const double none = -std::numeric_limits<double>::infinity();
  if (!(hint >= 0 && hint < nseg)) return scan(none, first->seg, -1, win).second;

  // the hint (last step's winner) sets the bar, so the scan usually stops at once. An unlisted
  // hint cannot beat the cell's winner where that is > -margin (it was pruned below a listed
  // segment); below that, check that a winning hint is listed, else scan without it
  win = eval_segment(hot[static_cast<std::size_t>(hint)], px, py, pz);
  const double cl_hint = clearance_of(win);
  const auto [best, best_j] = scan(cl_hint, hint, hint, win);
  if (best_j == hint && !(best >= -options.query_margin)) {
    bool listed = false;
    for (const Item* it = first; it != last && !listed; ++it) listed = it->seg == hint;
    if (!listed) {
      win.uc = std::numeric_limits<double>::quiet_NaN();
      return scan(none, first->seg, -1, win).second;
    }
  }
  return best_j;
}

void TubeLumen::Impl::fill(int j, const Vec3& p, LumenSample& s) const noexcept {
  fill(eval_segment(hot[static_cast<std::size_t>(j)], p.x(), p.y(), p.z()), j, s);
}

void TubeLumen::Impl::fill(const SegEval& e, int j, LumenSample& s) const noexcept {
  const SegCold& c = cold[static_cast<std::size_t>(j)];
  const double d = std::sqrt(e.d2);
  s.clearance = e.r - d;
  // wall normal: from the point toward the axis (into the lumen); on the axis any orthogonal
  if (d > 1e-12)
    s.n_wall = (1.0 / d) * Vec3(e.ex, e.ey, e.ez);  // one division, not three
  else
    s.n_wall = any_orthogonal(c.tangent);
  s.branch_index = c.branch_index;
  s.arc_length = c.s0 + e.uc * c.len;
  s.tangent = c.tangent;
  s.radius = e.r;
  s.wall_thickness = c.wa + c.dw * e.ur;
  s.flow_along_tangent = c.flow;
}

TubeLumen::TubeLumen(CenterlineTree tree, const TubeLumenOptions& options)
    : impl_(std::make_unique<Impl>()) {
  validate(tree);
  if (!std::isfinite(options.end_extension) || options.end_extension < 0.0)
    throw std::invalid_argument("TubeLumen: end_extension = " + num(options.end_extension) +
                                " m must be finite and >= 0");
  if (!std::isfinite(options.query_margin) || options.query_margin < 0.0)
    throw std::invalid_argument("TubeLumen: query_margin = " + num(options.query_margin) +
                                " m must be finite and >= 0");
  if (!std::isfinite(options.cell_size) || options.cell_size < 0.0)
    throw std::invalid_argument("TubeLumen: cell_size = " + num(options.cell_size) +
                                " m must be finite and >= 0 (0 = automatic)");
  impl_->tree = std::move(tree);
  impl_->options = options;
  impl_->build_segments();
  impl_->build_grid();
}

TubeLumen::~TubeLumen() = default;

void TubeLumen::query_batch(std::span<const Vec3> points, std::span<LumenSample> out,
                            std::span<std::int32_t> hints) const noexcept {
  const std::size_t n = std::min(points.size(), out.size());
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& p = points[i];
    const std::int32_t hint = i < hints.size() ? hints[i] : -1;
    SegEval win{};
    const int j = impl_->best_in_cell(p.x(), p.y(), p.z(), hint, win);
    // the winner's evaluation at p is reused where the search made one (same numbers)
    if (std::isnan(win.uc)) {
      impl_->fill(j, p, out[i]);
    } else {
      impl_->fill(win, j, out[i]);
    }
    if (i < hints.size()) hints[i] = j;
  }
}

LumenSample TubeLumen::query_exhaustive(const Vec3& p) const noexcept {
  double best = -std::numeric_limits<double>::infinity();
  const int nseg = static_cast<int>(impl_->hot.size());
  int best_j = nseg;
  for (int j = 0; j < nseg; ++j) {
    const double cl =
        clearance_of(eval_segment(impl_->hot[static_cast<std::size_t>(j)], p.x(), p.y(), p.z()));
    if (beats(cl, j, best, best_j)) {
      best = cl;
      best_j = j;
    }
  }
  if (best_j == nseg) best_j = 0;
  LumenSample s;
  impl_->fill(best_j, p, s);
  return s;
}

const CenterlineTree& TubeLumen::centerline() const noexcept { return impl_->tree; }

void TubeLumen::bounds(Vec3& lo, Vec3& hi) const noexcept {
  lo = impl_->lo;
  hi = impl_->hi;
}

int TubeLumen::n_segments() const noexcept { return static_cast<int>(impl_->hot.size()); }

int TubeLumen::max_cell_candidates() const noexcept { return impl_->max_candidates; }

}  // namespace af

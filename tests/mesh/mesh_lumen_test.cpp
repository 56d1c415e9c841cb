// MeshLumen on the shared CT data: the distance field against brute force, centerlines against
// VMTK's own, flow split, open-end entry, allocation-free queries, and load_mesh_vessel errors.
#include "angioforce/mesh/mesh_lumen.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include "../common/alloc_counter.hpp"
#include "angioforce/io/scenario.hpp"
#include "angioforce/mesh/mesh_vessel.hpp"
#include "angioforce/mesh/polydata.hpp"

namespace af {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kData = std::string(AF_DATA_DIR) + "/vessels/";
const char* kAorta = "abdominal-aorta-vmtk/aorta-surface-open-ends.stl";
const char* kAortaCl = "abdominal-aorta-vmtk/aorta-centerline.vtp";
const char* kCarotid = "carotid-bifurcation/carotids.stl";
constexpr int kLeftIliac = 2;  // docs/ct-anatomy.md: how the left iliac end was identified

struct Loaded {
  MeshVessel vessel;
  MeshVesselInfo info;
};

const Loaded& load(const json& j) {
  static std::vector<std::pair<std::string, std::unique_ptr<Loaded>>> cache;
  for (const auto& [k, v] : cache) {
    if (k == j.dump()) return *v;
  }
  auto l = std::make_unique<Loaded>();
  l->vessel = load_mesh_vessel(j, kData, l->info);
  cache.emplace_back(j.dump(), std::move(l));
  return *cache.back().second;
}

json aorta_json(bool with_centerline) {
  json j = {{"type", "mesh"}, {"surface", kAorta},
            {"units", "mm"},  {"access", {{"open_end", kLeftIliac}}},
            {"inlet", 0},     {"inlet_flow_l_per_min", 1.2}};
  if (with_centerline) j["centerline"] = kAortaCl;
  return j;
}

// ---- independent brute force: nearest triangle by projection and edges, sign by ray parity
// through the capped surface

double seg_dist2(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 d = b - a;
  const double t = std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
  return (a + t * d - p).squaredNorm();
}

double tri_dist2(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 n = (b - a).cross(c - a);
  const double n2 = n.squaredNorm();
  if (n2 > 0) {
    const Vec3 q = p - n * ((p - a).dot(n) / n2);  // projection on the plane
    const double u = (b - a).cross(q - a).dot(n), v = (c - b).cross(q - b).dot(n),
                 w = (a - c).cross(q - c).dot(n);
    if (u >= 0 && v >= 0 && w >= 0) return (p - q).squaredNorm();
  }
  return std::min({seg_dist2(p, a, b), seg_dist2(p, b, c), seg_dist2(p, c, a)});
}

double brute_signed_distance(const TriangleMesh& wall, const TriangleMesh& capped, const Vec3& p) {
  double best = 1e300;
  for (const auto& t : capped.triangles) {
    best = std::min(
        best, tri_dist2(p, capped.vertices[t[0]], capped.vertices[t[1]], capped.vertices[t[2]]));
  }
  // inside when a ray crosses the closed surface an odd number of times (Moller-Trumbore); the
  // skewed direction avoids grazing edges and vertices
  const Vec3 dir = Vec3(1.0, 0.0031415, 0.0027183).normalized();
  int crossings = 0;
  for (const auto& t : capped.triangles) {
    const Vec3 a = capped.vertices[t[0]], e1 = capped.vertices[t[1]] - a,
               e2 = capped.vertices[t[2]] - a;
    const Vec3 pv = dir.cross(e2);
    const double det = e1.dot(pv);
    if (std::abs(det) < 1e-30) continue;
    const Vec3 tv = p - a;
    const double u = tv.dot(pv) / det;
    if (u < 0 || u > 1) continue;
    const Vec3 qv = tv.cross(e1);
    const double v = dir.dot(qv) / det;
    if (v < 0 || u + v > 1) continue;
    if (e2.dot(qv) / det > 0) ++crossings;
  }
  (void)wall;
  const bool inside = crossings % 2 == 1;
  return inside ? std::sqrt(best) : -std::sqrt(best);
}

TEST(SurfaceField, AgreesWithBruteForceOn10000RandomPointsWithinItsResolution) {
  TriangleMesh m = read_surface(kData + kAorta);
  scale_mesh(m, 1e-3);
  const PreparedSurface ps = prepare_surface(m, {}, "aorta");
  SdfOptions opt;  // 0.5 mm, band 3 mm
  const SurfaceField f(ps, opt);
  std::mt19937 rng(12345);
  const Vec3 lo = ps.report.lo - Vec3::Constant(2e-3), hi = ps.report.hi + Vec3::Constant(2e-3);
  std::uniform_real_distribution<double> ux(lo.x(), hi.x()), uy(lo.y(), hi.y()), uz(lo.z(), hi.z());
  double max_err = 0, sum_err = 0;
  int n_band = 0, n_far = 0, n_inside = 0;
  for (int i = 0; i < 10000; ++i) {
    const Vec3 p(ux(rng), uy(rng), uz(rng));
    const double truth = brute_signed_distance(ps.mesh, ps.capped, p);
    Vec3 g;
    const double d = f.sample_surface(p, g);
    n_inside += truth > 0;
    if (std::abs(truth) <= f.band()) {
      ++n_band;
      const double err = std::abs(d - truth);
      max_err = std::max(max_err, err);
      sum_err += err;
      ASSERT_LE(err, f.resolution())
          << "at " << p.transpose() << ": field " << d << " truth " << truth;
    } else {
      // beyond the band the sign is right and |d| is at least the band (coarse grid) or within
      // the resolution of the truth (fine grid of a brick that reaches into the band)
      ++n_far;
      ASSERT_EQ(d > 0, truth > 0) << "at " << p.transpose();
      ASSERT_GE(std::abs(d), f.band() - f.resolution()) << "at " << p.transpose();
    }
  }
  RecordProperty("max_error_um", static_cast<int>(max_err * 1e6));
  std::printf(
      "SDF vs brute force: %d points in the band, max |error| %.1f um, mean %.1f um; "
      "%d beyond; %d inside\n",
      n_band, max_err * 1e6, sum_err / n_band * 1e6, n_far, n_inside);
  EXPECT_GT(n_band, 1000);
  EXPECT_GT(n_inside, 500);
  // the exact (BVH) distance agrees with brute force to rounding
  for (int i = 0; i < 200; ++i) {
    const Vec3 p(ux(rng), uy(rng), uz(rng));
    EXPECT_NEAR(f.exact_surface_distance(p), brute_signed_distance(ps.mesh, ps.capped, p), 1e-9);
  }
}

// half a torus (centre-line radius 60 mm) of tube radius 13 -> 6 mm, open at both ends, 64
// vertices a ring every 1 mm: deep inside (up to 13 mm from the wall) and curved
TriangleMesh curved_tube() {
  TriangleMesh m;
  const int na = 64, nr = 189;
  for (int i = 0; i < nr; ++i) {
    const double phi = kPi * i / (nr - 1), r = 13e-3 - 7e-3 * i / (nr - 1);
    const Vec3 c(60e-3 * std::cos(phi), 60e-3 * std::sin(phi), 0.0);
    const Vec3 u = c.normalized(), v(0, 0, 1);
    for (int a = 0; a < na; ++a) {
      const double t = 2 * kPi * a / na;
      m.vertices.push_back(c + r * (std::cos(t) * u + std::sin(t) * v));
    }
  }
  for (int i = 0; i + 1 < nr; ++i) {
    for (int a = 0; a < na; ++a) {
      const int p = i * na, q = (i + 1) * na, a1 = (a + 1) % na;
      m.triangles.push_back({p + a, q + a1, p + a1});
      m.triangles.push_back({p + a, q + a, q + a1});
    }
  }
  return m;
}

// The fast fill (exact BVH search within band + 2h of the wall, a walk over the surface deeper
// inside) against brute force at points near and inside the wall: within the band the error is
// the interpolation's (<= h, as above) and the fill the same as with exact searches everywhere;
// deeper inside the walk's value differs from the exact search's by at most kWalkTolerance.
TEST(SurfaceField, FastFillMatchesBruteForceNearAndInsideTheWall) {
  constexpr double kWalkTolerance = 20e-6;  // [m]
  TriangleMesh aorta = read_surface(kData + kAorta);
  scale_mesh(aorta, 1e-3);
  const std::pair<const char*, TriangleMesh> surfaces[] = {{"aorta", aorta},
                                                           {"curved tube", curved_tube()}};
  for (const auto& [name, mesh] : surfaces) {
    const PreparedSurface ps = prepare_surface(mesh, {}, name);
    SdfOptions exact;
    exact.walk_deep = false;
    const SurfaceField fast(ps, SdfOptions{}), slow(ps, exact);
    EXPECT_GT(fast.stats().n_deep_nodes, 10000u) << name << ": the walk was not used";
    EXPECT_EQ(slow.stats().n_deep_nodes, 0u);
    std::mt19937 rng(2468);
    const Vec3 lo = ps.report.lo, hi = ps.report.hi;
    std::uniform_real_distribution<double> ux(lo.x(), hi.x()), uy(lo.y(), hi.y()),
        uz(lo.z(), hi.z());
    int n_band = 0, n_deep = 0;
    double band_err = 0, deep_err = 0, fill_diff = 0;
    for (int i = 0; i < 40000 && n_band + n_deep < 2500; ++i) {
      const Vec3 p(ux(rng), uy(rng), uz(rng));
      // near the wall or inside: cheap pre-test on the field, then brute force
      Vec3 g;
      if (slow.sample_surface(p, g) < -fast.band()) continue;
      const double truth = brute_signed_distance(ps.mesh, ps.capped, p);
      if (truth < -fast.band()) continue;
      const double vf = fast.sample_surface(p, g), ve = slow.sample_surface(p, g);
      fill_diff = std::max(fill_diff, std::abs(vf - ve));
      ASSERT_NEAR(vf, ve, kWalkTolerance) << name << " at " << p.transpose();
      if (truth <= fast.band()) {
        ++n_band;
        band_err = std::max(band_err, std::abs(vf - truth));
        ASSERT_LE(std::abs(vf - truth), fast.resolution()) << name << " at " << p.transpose();
      } else {
        ++n_deep;
        deep_err = std::max(deep_err, std::abs(vf - truth));
        ASSERT_GT(vf, 0.0) << name << " at " << p.transpose();
        ASSERT_LE(std::abs(vf - truth), std::abs(ve - truth) + kWalkTolerance)
            << name << " at " << p.transpose();
      }
    }
    std::printf(
        "%s: %d points within the band (max |error| %.1f um), %d deeper inside (max |error| "
        "%.1f um); fast vs exact fill max %.3g um; %zu walked, %zu far nodes\n",
        name, n_band, band_err * 1e6, n_deep, deep_err * 1e6, fill_diff * 1e6,
        fast.stats().n_deep_nodes, fast.stats().n_far_nodes);
    EXPECT_GT(n_band, 500) << name;
    EXPECT_GT(n_deep, 200) << name;
  }
}

// mean distance from VMTK's centerline points (not beyond an open end) to our tree, and the
// radius of our tree at the nearest place against MaximumInscribedSphereRadius
struct Deviation {
  double mean = 0, max = 0, max_rel_radius = 0;
  int n = 0;
};
Deviation against_vmtk(const MeshVesselInfo& info, const CenterlineTree& tree) {
  const Polylines pl = read_centerline(kData + kAortaCl);
  Deviation d;
  for (std::size_t l = 0; l < pl.lines.size(); ++l) {
    for (std::size_t i = 0; i < pl.lines[l].size(); ++i) {
      const Vec3 p = pl.lines[l][i] * 1e-3;
      bool beyond = false, near_end = false;
      for (const auto& e : info.open_ends) {
        beyond |= (p - e.center).dot(e.normal) > 0 && (p - e.center).norm() < 2 * e.radius;
        // within one radius of an end VMTK's sphere touches the end's cap: its radius is not
        // the lumen's there
        near_end |= (p - e.center).norm() < e.radius;
      }
      if (beyond) continue;
      double best = 1e300, r = 0;
      for (const auto& b : tree.branches) {
        for (std::size_t k = 0; k + 1 < b.points.size(); ++k) {
          const Vec3 s = b.points[k + 1] - b.points[k];
          const double u = std::clamp((p - b.points[k]).dot(s) / s.squaredNorm(), 0.0, 1.0);
          const double dist = (b.points[k] + u * s - p).norm();
          if (dist < best) {
            best = dist;
            r = b.radius[k] + u * (b.radius[k + 1] - b.radius[k]);
          }
        }
      }
      d.mean += best;
      d.max = std::max(d.max, best);
      ++d.n;
      if (!near_end) {
        const double rv = pl.radius[l][i] * 1e-3;
        d.max_rel_radius = std::max(d.max_rel_radius, std::abs(r - rv) / rv);
      }
    }
  }
  d.mean /= d.n;
  return d;
}

// the exact clearance's gradient, taken from the closest wall point in the same search (what the
// centerline's ridge pull uses), equals central differences of the exact clearance wherever the
// distance is smooth; and the hint changes the search's cost, not its answer
TEST(SurfaceField, ExactClearanceGradientIsTheDerivativeOfTheExactClearance) {
  TriangleMesh m = read_surface(kData + kAorta);
  scale_mesh(m, 1e-3);
  const PreparedSurface ps = prepare_surface(m, {}, "aorta");
  const SurfaceField f(ps, SdfOptions{});
  std::mt19937 rng(777);
  const Vec3 lo = ps.report.lo, hi = ps.report.hi;
  std::uniform_real_distribution<double> ux(lo.x(), hi.x()), uy(lo.y(), hi.y()), uz(lo.z(), hi.z());
  const double e = 1e-6;  // [m] difference step
  int n_checked = 0, hint = -1;
  double worst = 0;
  for (int i = 0; i < 4000 && n_checked < 300; ++i) {
    const Vec3 p(ux(rng), uy(rng), uz(rng));
    Vec3 g;
    int fresh = -1;
    const double c = f.exact_clearance(p, g, fresh);
    EXPECT_EQ(c, f.exact_clearance(p, g, hint)) << "a hint changed the answer at " << p.transpose();
    EXPECT_EQ(c, f.exact_clearance(p));
    Vec3 fd;
    for (int k = 0; k < 3; ++k) {
      Vec3 d = Vec3::Zero();
      d[k] = e;
      fd[k] = (f.exact_clearance(p + d) - f.exact_clearance(p - d)) / (2 * e);
    }
    // skip the ridge (medial axis) and edges of the open-end extensions, where the distance has
    // a kink and central differences average two sides: there |fd| < 1
    if (std::abs(fd.norm() - 1.0) > 1e-4) continue;
    ++n_checked;
    worst = std::max(worst, (g - fd).norm());
    ASSERT_LE((g - fd).norm(), 1e-3)
        << "at " << p.transpose() << ": " << g.transpose() << " vs " << fd.transpose();
  }
  std::printf("exact clearance gradient: %d points, worst |g - central difference| %.2e\n",
              n_checked, worst);
  EXPECT_GE(n_checked, 200);
}

TEST(Centerline, ComputedFromTheOpenAortaMatchesVmtk) {
  const Loaded& l = load(aorta_json(false));
  const CenterlineTree& tree = l.vessel.lumen->centerline();
  ASSERT_EQ(tree.branches.size(), 3u);  // left iliac to the bifurcation, then aorta and right iliac
  const Deviation d = against_vmtk(l.info, tree);
  std::printf(
      "computed vs VMTK: mean %.3f mm, max %.3f mm over %d points; max radius error %.1f %%\n",
      d.mean * 1e3, d.max * 1e3, d.n, d.max_rel_radius * 100);
  EXPECT_GT(d.n, 350);
  EXPECT_LE(d.mean, 0.5e-3);
  EXPECT_LE(d.max_rel_radius, 0.10);
}

std::string error_of(const json& j) {
  try {
    load_mesh_vessel(j, kData);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

// writes lines [mm] with their radius [mm] as a centerline CSV (docs/ct-anatomy.md)
void write_centerline_csv(const fs::path& csv, const std::vector<std::vector<Vec3>>& lines,
                          const std::vector<std::vector<double>>& radius) {
  std::ofstream f(csv);
  f.precision(17);
  f << "x,y,z,radius,line\n";
  for (std::size_t l = 0; l < lines.size(); ++l) {
    for (std::size_t i = 0; i < lines[l].size(); ++i) {
      const Vec3& p = lines[l][i];
      f << p.x() << ',' << p.y() << ',' << p.z() << ',' << radius[l][i] << ',' << l << '\n';
    }
  }
}

// both ends of every supplied line must end on an open end's plane, the root at the access
void expect_clipped_to_the_ends(const Loaded& l) {
  const CenterlineTree& tree = l.vessel.lumen->centerline();
  ASSERT_EQ(tree.branches.size(), 3u);
  const auto& ends = l.info.open_ends;
  EXPECT_LT((tree.branches[0].points.front() - ends[kLeftIliac].center).norm(), 1.5e-3);
  for (int b : {1, 2}) {
    const Vec3 q = tree.branches[b].points.back();
    double plane = 1e300;
    for (int e : {0, 1})
      plane = std::min(plane, std::abs((q - ends[e].center).dot(ends[e].normal)));
    EXPECT_LT(plane, 1e-6) << "branch " << b << " does not end on an open end's plane";
  }
  EXPECT_LE(against_vmtk(l.info, tree).mean, 0.05e-3);
}

TEST(Centerline, SuppliedVmtkLineIsClippedAndReRootedAtTheAccess) {
  const Loaded& l = load(aorta_json(true));
  expect_clipped_to_the_ends(l);
  const CenterlineTree& tree = l.vessel.lumen->centerline();
  // radius comes from MaximumInscribedSphereRadius: 2.78-7.58 mm
  double rmin = 1, rmax = 0;
  for (const auto& b : tree.branches) {
    for (double r : b.radius) {
      rmin = std::min(rmin, r);
      rmax = std::max(rmax, r);
    }
  }
  EXPECT_NEAR(rmin, 2.78e-3, 0.02e-3);
  EXPECT_NEAR(rmax, 7.58e-3, 0.02e-3);
}

TEST(Centerline, OverrunsOfZeroToTenRadiiPastTheOpenEndsAreClipped) {
  // real VMTK lines can run far past an open end (38 mm on a thoracic aorta): extend both ends
  // of the aorta's lines straight on by k radii of the nearest end, and expect the same tree
  const Loaded& base = load(aorta_json(false));
  const auto& ends = base.info.open_ends;
  const Polylines pl = read_centerline(kData + kAortaCl);
  const fs::path dir = fs::path(AF_BINARY_DIR) / "tests-mesh-tmp" / "overrun";
  fs::create_directories(dir);
  for (int k : {0, 1, 3, 5, 10}) {
    SCOPED_TRACE("overrun of " + std::to_string(k) + " radii");
    auto lines = pl.lines;
    auto radius = pl.radius;
    for (std::size_t li = 0; li < lines.size(); ++li) {
      for (int side = 0; side < 2; ++side) {
        auto& pts = lines[li];
        auto& r = radius[li];
        if (side == 1) {
          std::reverse(pts.begin(), pts.end());
          std::reverse(r.begin(), r.end());
        }
        double d = 1e300, end_r = 0;
        for (const auto& e : ends) {
          const double de = (pts.back() * 1e-3 - e.center).norm();
          if (de < d) d = de, end_r = e.radius * 1e3;
        }
        const Vec3 along = (pts.back() - pts[pts.size() - 2]).normalized();
        const Vec3 tail = pts.back();
        for (double s = 0.5; s <= k * end_r; s += 0.5) {
          pts.push_back(tail + s * along);
          r.push_back(r.back());
        }
        if (side == 1) {
          std::reverse(pts.begin(), pts.end());
          std::reverse(r.begin(), r.end());
        }
      }
    }
    const fs::path csv = dir / ("overrun-" + std::to_string(k) + ".csv");
    write_centerline_csv(csv, lines, radius);
    json j = aorta_json(false);
    j["centerline"] = csv.string();
    expect_clipped_to_the_ends(load(j));
  }
}

TEST(Centerline, ALineListFromSeveralFilesGivesTheSameTreeAsOneFile) {
  // VMTK writes one centerline file per network: the aorta's two lines as two files
  const Polylines pl = read_centerline(kData + kAortaCl);
  ASSERT_EQ(pl.lines.size(), 2u);
  const fs::path dir = fs::path(AF_BINARY_DIR) / "tests-mesh-tmp" / "two-files";
  fs::create_directories(dir);
  for (std::size_t l = 0; l < 2; ++l) {
    write_centerline_csv(dir / ("line" + std::to_string(l) + ".csv"), {pl.lines[l]},
                         {pl.radius[l]});
  }
  json j = aorta_json(false);
  j["centerline"] = {(dir / "line0.csv").string(), (dir / "line1.csv").string()};
  const Loaded& two = load(j);
  expect_clipped_to_the_ends(two);
  EXPECT_EQ(two.info.centerline_files.size(), 2u);
  const CenterlineTree& a = two.vessel.lumen->centerline();
  const CenterlineTree& b = load(aorta_json(true)).vessel.lumen->centerline();
  ASSERT_EQ(a.branches.size(), b.branches.size());
  for (std::size_t i = 0; i < a.branches.size(); ++i) {
    EXPECT_NEAR(branch_length(a.branches[i]), branch_length(b.branches[i]), 1e-9);
  }
  // a list must hold file names
  j["centerline"] = json::array();
  EXPECT_NE(error_of(j).find("vessel.centerline must be a file name or a list"), std::string::npos)
      << error_of(j);
  j["centerline"] = {1, 2};
  EXPECT_NE(error_of(j).find("vessel.centerline must be a file name or a list"), std::string::npos)
      << error_of(j);
}

TEST(Centerline, FlowSplitsByMurraysLawAndIsConserved) {
  const Loaded& l = load(aorta_json(false));
  const CenterlineTree& tree = l.vessel.lumen->centerline();
  const double q_in = 1.2 / 60000.0;
  // branch leading to the inlet (end 0) carries all of it, towards the bifurcation
  int inlet_b = -1, right_b = -1;
  for (int b = 0; b < 3; ++b) {
    if (tree.branches[b].name == "to-end-0") inlet_b = b;
    if (tree.branches[b].name == "to-end-1") right_b = b;
  }
  ASSERT_GE(inlet_b, 0);
  ASSERT_GE(right_b, 0);
  EXPECT_NEAR(tree.branches[inlet_b].flow_rate, q_in, 1e-15);
  EXPECT_EQ(tree.branches[inlet_b].flow_direction, -1);  // from its end (the inlet) back
  const auto median = [](std::vector<double> r) {
    std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
    return r[r.size() / 2];
  };
  const double r0 = median(tree.branches[0].radius), r1 = median(tree.branches[right_b].radius);
  const double q_left = tree.branches[0].flow_rate, q_right = tree.branches[right_b].flow_rate;
  EXPECT_NEAR(q_left + q_right, q_in, 1e-15);
  EXPECT_NEAR(q_left / q_right, std::pow(r0 / r1, 3), 1e-9);
  EXPECT_EQ(tree.branches[0].flow_direction, -1);       // towards the left iliac end
  EXPECT_EQ(tree.branches[right_b].flow_direction, 1);  // away from the bifurcation
}

TEST(Centerline, CarotidWithoutCenterlineIsComputedIntoBothBranches) {
  const json j = {{"type", "mesh"}, {"surface", kCarotid}, {"units", "mm"}};
  const Loaded& l = load(j);
  const CenterlineTree& tree = l.vessel.lumen->centerline();
  ASSERT_EQ(tree.branches.size(), 3u);
  EXPECT_EQ(tree.branches[1].parent_index, 0);
  EXPECT_EQ(tree.branches[2].parent_index, 0);
  for (int b : {1, 2}) {
    const Vec3 end = tree.branches[b].points.back();
    bool at_end = false;
    for (int e : {1, 2}) at_end |= (end - l.info.open_ends[e].center).norm() < 1e-9;
    EXPECT_TRUE(at_end) << "branch " << b;
    EXPECT_GT(branch_length(tree.branches[b]), 30e-3);
    // every point of the computed centerline is inside, radius = clearance
    for (std::size_t i = 0; i < tree.branches[b].points.size(); ++i) {
      EXPECT_GT(l.vessel.lumen->query(tree.branches[b].points[i]).clearance, 0.5e-3);
    }
  }
}

TEST(MeshLumen, InstrumentCanEnterAtTheAccessEnd) {
  const Loaded& l = load(aorta_json(true));
  const AccessPort& a = l.vessel.access;
  const OpenEnd& e = l.info.open_ends[kLeftIliac];
  EXPECT_LT((a.point - e.center).norm(), 1e-12);
  EXPECT_NEAR(a.direction.dot(-e.normal), 1.0, 1e-12);
  // on the end's axis outside the surface (where the sheath lies) the tube extension gives the
  // end's radius; just inside, the real wall is a little nearer
  for (double s : {-20e-3, -3e-3, -1e-3, 0.0}) {
    const LumenSample q = l.vessel.lumen->query(a.point + s * a.direction);
    EXPECT_NEAR(q.clearance, e.radius, 1e-9) << "at " << s * 1e3 << " mm along the access";
  }
  for (double s : {1e-3, 3e-3}) {
    const LumenSample q = l.vessel.lumen->query(a.point + s * a.direction);
    EXPECT_GT(q.clearance, 0.5 * e.radius) << "at " << s * 1e3 << " mm along the access";
  }
  // off to the side beyond the end is outside
  const Vec3 side = any_orthogonal(a.direction);
  EXPECT_LT(l.vessel.lumen->query(a.point - 5e-3 * a.direction + 2 * e.radius * side).clearance, 0);
}

TEST(MeshLumen, QueriesMatchTheFieldAndTheCenterlineAndAllocateNothing) {
  const Loaded& l = load(aorta_json(true));
  const Lumen& lumen = *l.vessel.lumen;
  const CenterlineTree& tree = lumen.centerline();
  std::vector<Vec3> pts;
  for (const auto& b : tree.branches) {
    for (std::size_t i = 0; i < b.points.size(); i += 7)
      pts.push_back(b.points[i] + Vec3(0.3e-3, -0.2e-3, 0.1e-3));
  }
  std::vector<LumenSample> out(pts.size());
  std::vector<std::int32_t> hints(pts.size(), -1);
  EXPECT_EQ(allocations_during([&] {
              lumen.query_batch(pts, out, hints);
              lumen.query_batch(pts, out, hints);
            }),
            0);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const LumenSample& s = out[i];
    EXPECT_GT(s.clearance, 0);
    EXPECT_NEAR(s.n_wall.norm(), 1.0, 1e-9);
    ASSERT_GE(s.branch_index, 0);
    const Branch& b = tree.branches[s.branch_index];
    EXPECT_GE(s.arc_length, 0);
    EXPECT_LE(s.arc_length, branch_length(b) + 1e-12);
    EXPECT_NEAR(s.tangent.norm(), 1.0, 1e-9);
    EXPECT_GT(s.radius, 2e-3);
    EXPECT_NEAR(s.wall_thickness, 0.4e-3, 1e-15);
    EXPECT_NEAR(std::abs(s.flow_along_tangent), b.flow_rate, 1e-18);
  }
  // near the wall the normal points into the lumen: a step of 0.1 mm along it gains > 0.06 mm
  int n_near = 0;
  for (const auto& b : tree.branches) {
    for (std::size_t i = 2; i + 2 < b.points.size(); i += 5) {
      const Vec3 t = (b.points[i + 1] - b.points[i]).normalized();
      const Vec3 u = any_orthogonal(t);
      for (double ang : {0.0, 2.0, 4.0}) {
        const Vec3 dir = std::cos(ang) * u + std::sin(ang) * t.cross(u);
        const Vec3 p = b.points[i] + 0.8 * b.radius[i] * dir;
        const LumenSample s0 = lumen.query(p);
        if (s0.clearance > 1.5e-3 || s0.clearance < 0) continue;
        ++n_near;
        const double gain = lumen.query(p + 0.1e-3 * s0.n_wall).clearance - s0.clearance;
        EXPECT_GT(gain, 0.06e-3) << "at " << p.transpose();
      }
    }
  }
  EXPECT_GT(n_near, 50);
  Vec3 lo, hi;
  lumen.bounds(lo, hi);
  EXPECT_NEAR(lo.x(), 205.66e-3, 0.01e-3);
  // non-finite input: NaN clearance, no crash
  const LumenSample bad = lumen.query(Vec3(std::nan(""), 0, 0));
  EXPECT_TRUE(std::isnan(bad.clearance));
}

TEST(MeshLumen, AccelerationStructureStaysSmall) {
  const Loaded& l = load(aorta_json(true));
  // a few MB for the shared aorta at 0.5 mm (docs/ct-anatomy.md has the 220 x 134 x 272 mm case)
  EXPECT_LT(l.info.sdf.bytes_grid, 20u << 20);
  EXPECT_LT(l.info.centerline_index_bytes, 20.0 * (1 << 20));
}

// ---- scenario keys and bad input ----

TEST(LoadMeshVessel, CenterlineOutsideTheSurfaceIsAClearError) {
  const fs::path dir = fs::path(AF_BINARY_DIR) / "tests-mesh-tmp" / "outside";
  fs::create_directories(dir);
  const fs::path csv = dir / "outside.csv";
  {
    // the VMTK centerline moved 40 mm sideways: outside the aorta
    const Polylines pl = read_centerline(kData + kAortaCl);
    std::ofstream f(csv);
    f << "x,y,z,radius,line\n";
    for (std::size_t l = 0; l < pl.lines.size(); ++l) {
      for (std::size_t i = 0; i < pl.lines[l].size(); ++i) {
        const Vec3& p = pl.lines[l][i];
        f << p.x() + 40 << ',' << p.y() << ',' << p.z() << ',' << pl.radius[l][i] << ',' << l
          << '\n';
      }
    }
  }
  json j = aorta_json(false);
  j["centerline"] = csv.string();
  const std::string e = error_of(j);
  EXPECT_NE(e.find("outside.csv"), std::string::npos) << e;
  EXPECT_NE(e.find("outside the surface"), std::string::npos) << e;
}

TEST(LoadMeshVessel, KeysAreValidated) {
  json j = aorta_json(false);
  j.erase("units");
  EXPECT_NE(error_of(j).find("vessel.units is required"), std::string::npos) << error_of(j);
  j["units"] = "inch";
  EXPECT_NE(error_of(j).find("vessel.units"), std::string::npos);
  j = aorta_json(false);
  j["sdf_resolution"] = 1;
  EXPECT_NE(error_of(j).find("vessel.sdf_resolution is not a key"), std::string::npos);
  j = aorta_json(false);
  j["access"]["open_end"] = 7;
  EXPECT_NE(error_of(j).find("3 open ends"), std::string::npos) << error_of(j);
  j = aorta_json(false);
  j["sdf_resolution_m"] = -1;
  EXPECT_NE(error_of(j).find("vessel.sdf_resolution_m"), std::string::npos);
  j = aorta_json(false);
  j["surface"] = "missing.stl";
  EXPECT_NE(error_of(j).find("missing.stl: cannot open"), std::string::npos) << error_of(j);
  j = aorta_json(false);
  j["access"] = {{"point_m", {0.21, 0.103, 0.031}}};
  EXPECT_NE(error_of(j).find("access.direction is required"), std::string::npos);
  // a capped surface has no end to enter
  j = aorta_json(false);
  j["surface"] = "abdominal-aorta-vmtk/aorta-surface.stl";
  EXPECT_NE(error_of(j).find("no open ends"), std::string::npos) << error_of(j);
}

TEST(MeshLumen, GivesItsCleanedSurfaceForDisplay) {
  // the training view draws the segmented wall: the welded surface of the data README
  const json j = {{"type", "mesh"},
                  {"surface", "abdominal-aorta-vmtk/aorta-surface-open-ends.stl"},
                  {"units", "mm"}};
  const MeshVessel mv = load_mesh_vessel(j, std::string(AF_DATA_DIR) + "/vessels/");
  std::vector<float> xyz;
  std::vector<std::uint32_t> tri;
  mv.lumen->display_surface(xyz, tri);
  EXPECT_EQ(xyz.size(), 3u * 6068u);
  EXPECT_EQ(tri.size(), 3u * 11887u);
  for (const std::uint32_t i : tri) ASSERT_LT(i, 6068u);
  // bounding box of the data README, x 205.6-239.9 mm: the surface is in metres
  float x_min = xyz[0], x_max = xyz[0];
  for (std::size_t k = 0; k < xyz.size(); k += 3) {
    x_min = std::min(x_min, xyz[k]);
    x_max = std::max(x_max, xyz[k]);
  }
  EXPECT_NEAR(x_min, 0.2056, 0.0002);
  EXPECT_NEAR(x_max, 0.2399, 0.0002);
}

}  // namespace
}  // namespace af

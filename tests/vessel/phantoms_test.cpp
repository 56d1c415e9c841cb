#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "angioforce/vessel/tube_lumen.hpp"

namespace af {
namespace {

// ---- an independent reading of the lumen definition (for comparison with the grid) ----------
// clearance of one segment: R(u) - |p - c(u)|, u the closest-point parameter (extended at open
// ends), R linear in u and constant beyond the segment's points
double segment_clearance(const Vec3& a, const Vec3& b, double ra, double rb, double umin,
                         double umax, const Vec3& p) {
  const Vec3 d = b - a;
  const double u = std::clamp((p - a).dot(d) / d.squaredNorm(), umin, umax);
  const double ur = std::clamp(u, 0.0, 1.0);
  return ra + (rb - ra) * ur - (p - (a + u * d)).norm();
}

struct Brute {
  double clearance = -1e300, second = -1e300;
  int branch = -1;
};

// union over every segment of the tree; `only_branch` >= 0 restricts it to one branch
Brute brute_force(const CenterlineTree& t, const Vec3& p, double ext, int only_branch = -1) {
  Brute out;
  const int nb = static_cast<int>(t.branches.size());
  for (int bi = 0; bi < nb; ++bi) {
    if (only_branch >= 0 && bi != only_branch) continue;
    const Branch& b = t.branches[bi];
    bool joined = false;  // a child within one radius of the end joins it (closed end)
    for (const Branch& c : t.branches)
      if (&c != &b && c.parent_index == bi &&
          c.parent_arc_length >= branch_length(b) - b.radius.back())
        joined = true;
    const std::size_t ns = b.points.size() - 1;
    for (std::size_t i = 0; i < ns; ++i) {
      const double len = (b.points[i + 1] - b.points[i]).norm();
      const double umin = (i == 0 && b.parent_index < 0) ? -ext / len : 0.0;
      const double umax = (i + 1 == ns && !joined) ? 1.0 + ext / len : 1.0;
      const double cl = segment_clearance(b.points[i], b.points[i + 1], b.radius[i],
                                          b.radius[i + 1], umin, umax, p);
      if (cl > out.clearance) {
        out.second = out.clearance;
        out.clearance = cl;
        out.branch = bi;
      } else if (cl > out.second) {
        out.second = cl;
      }
    }
  }
  return out;
}

// documented adult lumen radius range of each vessel [mm] (docs/anatomy.md)
const std::map<std::string, std::pair<double, double>> kRadiusRange = {
    {"right-external-iliac", {3.5, 5.0}},
    {"right-common-iliac", {4.0, 7.5}},
    {"right-internal-iliac", {2.5, 4.0}},
    {"infrarenal-aorta", {7.0, 10.0}},
    {"left-common-iliac", {4.0, 7.5}},
    {"juxtarenal-aorta", {8.0, 11.0}},
    {"right-renal", {2.0, 3.5}},
    {"left-renal", {2.0, 3.5}},
    {"visceral-aorta", {9.0, 12.0}},
    {"superior-mesenteric", {2.5, 4.0}},
    {"descending-thoracic-aorta", {10.0, 14.0}},
    {"celiac-trunk", {2.5, 4.5}},
    {"distal-arch", {11.0, 15.0}},
    {"left-subclavian", {3.5, 6.0}},
    {"proximal-arch", {12.0, 16.0}},
    {"left-common-carotid", {3.0, 4.5}},
    {"ascending-aorta", {13.0, 18.0}},
    {"brachiocephalic-trunk", {5.0, 7.5}},
};

TEST(Phantoms, EveryPhantomHasAOneLineDescriptionAndAValidTree) {
  for (const Phantom& ph :
       {make_straight({}), make_stenosis({}), make_bend({}), make_aortic_arch({})}) {
    EXPECT_FALSE(ph.description.empty());
    EXPECT_EQ(ph.description.find('\n'), std::string::npos);
    EXPECT_NO_THROW(validate(ph.tree));
    EXPECT_NEAR(ph.access.direction.norm(), 1.0, 1e-12);
  }
}

TEST(Phantoms, BadParametersNameThemselves) {
  StenosisParams sp;
  sp.severity = 1.2;
  try {
    make_stenosis(sp);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("severity = 1.2"), std::string::npos) << e.what();
  }
  BendParams bp;
  bp.bend_radius = -0.01;
  EXPECT_THROW(make_bend(bp), std::invalid_argument);
}

TEST(AorticArch, AccessIsTheRootStartAlongItsTangentWithFlowTowardIt) {
  const Phantom ph = make_aortic_arch({});
  const Branch& root = ph.tree.branches[0];
  EXPECT_EQ(root.parent_index, -1);
  EXPECT_EQ(root.flow_direction, -1);  // blood flows from the heart toward the femoral access
  EXPECT_EQ(ph.access.point, root.points[0]);
  EXPECT_NEAR((ph.access.direction - (root.points[1] - root.points[0]).normalized()).norm(), 0.0,
              1e-15);
}

TEST(AorticArch, RouteFromTheFemoralArteryReachesTheAscendingAorta) {
  const Phantom ph = make_aortic_arch({});
  const auto& br = ph.tree.branches;
  // follow the continuation (flow direction -1) child from the root to the end of the route
  std::vector<std::string> route;
  int k = 0;
  while (k >= 0) {
    route.push_back(br[k].name);
    int next = -1;
    for (std::size_t c = 0; c < br.size(); ++c)
      if (br[c].parent_index == k && br[c].flow_direction == -1) next = static_cast<int>(c);
    k = next;
  }
  const std::vector<std::string> expected = {
      "right-external-iliac", "right-common-iliac", "infrarenal-aorta",
      "juxtarenal-aorta",     "visceral-aorta",     "descending-thoracic-aorta",
      "distal-arch",          "proximal-arch",      "ascending-aorta"};
  EXPECT_EQ(route, expected);
}

TEST(AorticArch, BranchOriginsLieInsideTheParentLumen) {
  const Phantom ph = make_aortic_arch({});
  const auto& br = ph.tree.branches;
  for (std::size_t c = 1; c < br.size(); ++c) {
    const Branch& p = br[static_cast<std::size_t>(br[c].parent_index)];
    const Brute in_parent = brute_force(ph.tree, br[c].points[0], 0.0, br[c].parent_index);
    if (br[c].flow_direction == +1) {
      // a side branch's whole opening (its radius) fits inside the parent lumen at its origin
      EXPECT_GE(in_parent.clearance, br[c].radius[0]) << br[c].name;
    } else {
      // the route continues: same point, same radius (the wall has no step)
      EXPECT_NEAR(in_parent.clearance, p.radius.back(), 1e-15) << br[c].name;
      EXPECT_EQ(br[c].radius[0], p.radius.back()) << br[c].name;
    }
  }
}

TEST(AorticArch, FlowIsConservedAtEveryJunction) {
  AorticArchParams ap;
  const Phantom ph = make_aortic_arch(ap);
  const auto& br = ph.tree.branches;
  int junctions = 0;
  for (std::size_t p = 0; p < br.size(); ++p) {
    // every child leaves at its parent's end: signed inflow into that node sums to zero
    double inflow = br[p].flow_direction * br[p].flow_rate;  // +1: arrives at the end
    bool any = false;
    for (const Branch& c : br)
      if (c.parent_index == static_cast<int>(p)) {
        EXPECT_NEAR(c.parent_arc_length, branch_length(br[p]), 1e-12) << c.name;
        inflow -= c.flow_direction * c.flow_rate;  // +1: leaves the node
        any = true;
      }
    if (!any) continue;
    ++junctions;
    EXPECT_NEAR(inflow, 0.0, 1e-9 * ap.cardiac_output) << br[p].name;
  }
  EXPECT_EQ(junctions, 8);
  // the ascending aorta carries the whole cardiac output
  for (const Branch& b : br)
    if (b.name == "ascending-aorta") {
      EXPECT_NEAR(b.flow_rate, ap.cardiac_output, 1e-15);
    }
}

TEST(AorticArch, RadiiAreInTheDocumentedAdultRanges) {
  const Phantom ph = make_aortic_arch({});
  ASSERT_EQ(ph.tree.branches.size(), kRadiusRange.size());
  for (const Branch& b : ph.tree.branches) {
    const auto it = kRadiusRange.find(b.name);
    ASSERT_NE(it, kRadiusRange.end()) << b.name;
    for (double r : b.radius) {
      EXPECT_GE(r * 1e3, it->second.first) << b.name;
      EXPECT_LE(r * 1e3, it->second.second) << b.name;
    }
  }
}

TEST(AorticArch, CenterlineBendsGentlyComparedWithTheLumenRadius) {
  // curvature kappa = turning angle / mean segment length; kappa * R < 0.6 keeps the inner
  // wall of every bend (radius of curvature 1/kappa > R) far from folding on itself. Checked
  // within branches and across each junction where the route continues.
  const Phantom ph = make_aortic_arch({});
  const auto& br = ph.tree.branches;
  auto kappa_r = [](const Vec3& a, const Vec3& b, const Vec3& c, double r) {
    const Vec3 u = b - a, v = c - b;
    const double ang = std::acos(std::clamp(u.normalized().dot(v.normalized()), -1.0, 1.0));
    return ang / (0.5 * (u.norm() + v.norm())) * r;
  };
  for (const Branch& b : br) {
    for (std::size_t i = 1; i + 1 < b.points.size(); ++i)
      EXPECT_LT(kappa_r(b.points[i - 1], b.points[i], b.points[i + 1], b.radius[i]), 0.6)
          << b.name << " point " << i;
    if (b.parent_index >= 0 && b.flow_direction == -1) {
      const Branch& p = br[b.parent_index];
      EXPECT_LT(kappa_r(p.points[p.points.size() - 2], b.points[0], b.points[1], b.radius[0]), 0.6)
          << "junction " << p.name << " -> " << b.name;
    }
  }
}

TEST(AorticArch, PointCountIsModerate) {
  const Phantom ph = make_aortic_arch({});
  std::size_t n = 0;
  for (const Branch& b : ph.tree.branches) n += b.points.size();
  EXPECT_GT(n, 300u);
  EXPECT_LT(n, 1500u);
}

TEST(AorticArch, ArchSplitIsTheDocumentedOne) {
  // docs/anatomy.md: BCT 15 %, LCCA 7.5 %, LSA 7.5 %, descending aorta 70 % of the output
  AorticArchParams ap;
  ap.cardiac_output = 5.0 / 60000.0;  // 5 L/min
  const Phantom ph = make_aortic_arch(ap);
  std::map<std::string, double> q;
  for (const Branch& b : ph.tree.branches) q[b.name] = b.flow_rate / ap.cardiac_output;
  EXPECT_NEAR(q["brachiocephalic-trunk"], 0.15, 1e-12);
  EXPECT_NEAR(q["left-common-carotid"], 0.075, 1e-12);
  EXPECT_NEAR(q["left-subclavian"], 0.075, 1e-12);
  EXPECT_NEAR(q["descending-thoracic-aorta"], 0.70, 1e-12);
  EXPECT_NEAR(q["right-renal"] + q["left-renal"], 0.20, 1e-12);
}

TEST(AorticArch, WallThicknessIsUniformUnlessAnatomical) {
  AorticArchParams ap;
  ap.wall_thickness = 0.7e-3;
  for (const Branch& b : make_aortic_arch(ap).tree.branches)
    for (double w : b.wall_thickness) EXPECT_EQ(w, 0.7e-3) << b.name;
  ap.anatomical_wall_thickness = true;
  for (const Branch& b : make_aortic_arch(ap).tree.branches) {
    // documented: 0.9 mm (carotid, visceral) to 2.0 mm (thoracic aorta)
    EXPECT_GE(b.wall_thickness[0], 0.9e-3) << b.name;
    EXPECT_LE(b.wall_thickness[0], 2.0e-3) << b.name;
    if (b.name == "ascending-aorta") {
      EXPECT_EQ(b.wall_thickness[0], 2.0e-3);
    }
  }
}

TEST(AorticArch, ScaleScalesLengthsAndRadii) {
  AorticArchParams ap;
  ap.scale = 0.5;
  const Phantom half = make_aortic_arch(ap), full = make_aortic_arch({});
  for (std::size_t b = 0; b < full.tree.branches.size(); ++b) {
    EXPECT_NEAR(branch_length(half.tree.branches[b]), 0.5 * branch_length(full.tree.branches[b]),
                1e-12);
    EXPECT_NEAR(half.tree.branches[b].radius[0], 0.5 * full.tree.branches[b].radius[0], 1e-15);
  }
}

TEST(AorticArch, GridAnswerEqualsBruteForceNearTheLumen) {
  const Phantom ph = make_aortic_arch({});
  const TubeLumenOptions opt;  // 5 mm query margin: exact for clearance > -5 mm
  const TubeLumen lumen(ph.tree, opt);
  Vec3 lo, hi;
  lumen.bounds(lo, hi);
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  // 10,000 uniform points in the bounding box, and 10,000 around the centerlines
  std::vector<Vec3> pts;
  for (int i = 0; i < 10000; ++i)
    pts.push_back(lo + (hi - lo).cwiseProduct(Vec3(u(rng), u(rng), u(rng))));
  for (int i = 0; i < 10000; ++i) {
    const Branch& b = ph.tree.branches[static_cast<std::size_t>(rng() % ph.tree.branches.size())];
    const std::size_t k = static_cast<std::size_t>(rng() % b.points.size());
    pts.push_back(b.points[k] + b.radius[k] * 0.7 * Vec3(g(rng), g(rng), g(rng)));
  }
  std::vector<LumenSample> out(pts.size());
  std::vector<std::int32_t> hints(pts.size(), -1);
  lumen.query_batch(pts, out, hints);
  int checked = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Brute bf = brute_force(ph.tree, pts[i], opt.end_extension);
    if (bf.clearance <= -5e-3) continue;
    ++checked;
    EXPECT_NEAR(out[i].clearance, bf.clearance, 1e-12) << i;
    if (bf.clearance - bf.second > 1e-9) {
      EXPECT_EQ(out[i].branch_index, bf.branch) << i;
    }
    // and bit-identical to the class's own exhaustive scan
    const LumenSample ex = lumen.query_exhaustive(pts[i]);
    EXPECT_EQ(out[i].clearance, ex.clearance);
    EXPECT_EQ(out[i].n_wall, ex.n_wall);
    EXPECT_EQ(out[i].branch_index, ex.branch_index);
    EXPECT_EQ(out[i].arc_length, ex.arc_length);
  }
  EXPECT_GT(checked, 8000);
}

TEST(AorticArch, DeepInsideABranchTheAnswerIsThatBranch) {
  const Phantom ph = make_aortic_arch({});
  const TubeLumen lumen(ph.tree);
  for (std::size_t b = 0; b < ph.tree.branches.size(); ++b) {
    const Branch& br = ph.tree.branches[b];
    const std::size_t k = br.points.size() / 2;
    const LumenSample s = lumen.query(br.points[k]);
    EXPECT_EQ(s.branch_index, static_cast<int>(b)) << br.name;
    EXPECT_NEAR(s.clearance, br.radius[k], 1e-12) << br.name;
    EXPECT_EQ(s.flow_along_tangent, br.flow_rate * br.flow_direction) << br.name;
  }
}

}  // namespace
}  // namespace af

#include "angioforce/vessel/centerline.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

namespace af {
namespace {

// shortest round-trip-ish rendering of a number for error messages
std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

// "centerline branch 2 \"left-iliac\": " prefix of every message about one branch
std::string where(std::size_t index, const Branch& b) {
  return "centerline branch " + std::to_string(index) + " \"" + b.name + "\": ";
}

[[noreturn]] void fail(std::size_t index, const Branch& b, const std::string& what) {
  throw std::invalid_argument(where(index, b) + what);
}

// segments shorter than this are treated as zero-length (their tangent is undefined)
constexpr double kMinSegmentLength = 1e-9;  // [m]

}  // namespace

double branch_length(const Branch& b) {
  double s = 0.0;
  for (std::size_t i = 1; i < b.points.size(); ++i) s += (b.points[i] - b.points[i - 1]).norm();
  return s;
}

void validate(const CenterlineTree& tree) {
  const std::size_t n = tree.branches.size();
  if (n == 0) throw std::invalid_argument("centerline: the tree has no branches");

  for (std::size_t bi = 0; bi < n; ++bi) {
    const Branch& b = tree.branches[bi];
    const std::size_t np = b.points.size();

    // sizes
    if (np < 2) fail(bi, b, "points has " + std::to_string(np) + " entries, needs >= 2");
    if (b.radius.size() != np)
      fail(bi, b,
           "radius has " + std::to_string(b.radius.size()) + " entries, points has " +
               std::to_string(np));
    if (b.wall_thickness.size() != np)
      fail(bi, b,
           "wall_thickness has " + std::to_string(b.wall_thickness.size()) +
               " entries, points has " + std::to_string(np));

    // per-point values
    for (std::size_t i = 0; i < np; ++i) {
      const Vec3& p = b.points[i];
      if (!all_finite(p))
        fail(bi, b,
             "points[" + std::to_string(i) + "] = (" + num(p.x()) + ", " + num(p.y()) + ", " +
                 num(p.z()) + ") m is not finite");
      if (!std::isfinite(b.radius[i]) || !(b.radius[i] > 0.0))
        fail(bi, b, "radius[" + std::to_string(i) + "] = " + num(b.radius[i]) + " m must be > 0");
      if (!std::isfinite(b.wall_thickness[i]) || !(b.wall_thickness[i] > 0.0))
        fail(bi, b,
             "wall_thickness[" + std::to_string(i) + "] = " + num(b.wall_thickness[i]) +
                 " m must be > 0");
      if (i > 0) {
        const double len = (b.points[i] - b.points[i - 1]).norm();
        if (!(len > kMinSegmentLength))
          fail(bi, b,
               "points[" + std::to_string(i - 1) + "]..points[" + std::to_string(i) +
                   "] is a zero-length segment (" + num(len) + " m)");
      }
    }

    // flow
    if (!std::isfinite(b.flow_rate) || b.flow_rate < 0.0)
      fail(bi, b, "flow_rate = " + num(b.flow_rate) + " m^3/s must be finite and >= 0");
    if (b.flow_direction != 1 && b.flow_direction != -1)
      fail(bi, b, "flow_direction = " + std::to_string(b.flow_direction) + " must be +1 or -1");

    // parent link
    if (bi == 0 && b.parent_index != -1)
      fail(bi, b,
           "parent_index = " + std::to_string(b.parent_index) + " but branch 0 is the root (-1)");
    if (b.parent_index < -1 || b.parent_index >= static_cast<int>(n) ||
        b.parent_index == static_cast<int>(bi))
      fail(bi, b,
           "parent_index = " + std::to_string(b.parent_index) +
               " must be -1 or another branch in [0, " + std::to_string(n) + ")");
  }

  // parent arc lengths and cycles (checked once every parent index is known to be in range)
  for (std::size_t bi = 0; bi < n; ++bi) {
    const Branch& b = tree.branches[bi];
    if (b.parent_index < 0) continue;
    const Branch& parent = tree.branches[static_cast<std::size_t>(b.parent_index)];
    const double lp = branch_length(parent);
    if (!std::isfinite(b.parent_arc_length) || b.parent_arc_length < 0.0 ||
        b.parent_arc_length > lp + 1e-9)
      fail(bi, b,
           "parent_arc_length = " + num(b.parent_arc_length) + " m must be in [0, " + num(lp) +
               "] (length of parent branch " + std::to_string(b.parent_index) + " \"" +
               parent.name + "\")");
    // walk up at most n steps: a longer walk means a cycle
    int k = b.parent_index;
    std::size_t steps = 0;
    while (k >= 0 && steps <= n) {
      k = tree.branches[static_cast<std::size_t>(k)].parent_index;
      ++steps;
    }
    if (k >= 0) fail(bi, b, "parent_index = " + std::to_string(b.parent_index) + " forms a cycle");
  }
}

}  // namespace af

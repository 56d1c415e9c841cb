#include "angioforce/vessel/centerline.hpp"

#include <gtest/gtest.h>

#include <functional>
#include <limits>
#include <stdexcept>
#include <string>

namespace af {
namespace {

// a valid two-branch tree: a 3-point root along +x and a child leaving at its end along +y
CenterlineTree good_tree() {
  CenterlineTree t;
  Branch root;
  root.name = "root";
  root.points = {Vec3(0, 0, 0), Vec3(0.01, 0, 0), Vec3(0.02, 0, 0)};
  root.radius = {4e-3, 4e-3, 4e-3};
  root.wall_thickness = {4e-4, 4e-4, 4e-4};
  root.flow_rate = 1e-6;
  Branch child;
  child.name = "side";
  child.points = {Vec3(0.02, 0, 0), Vec3(0.02, 0.01, 0)};
  child.radius = {2e-3, 2e-3};
  child.wall_thickness = {3e-4, 3e-4};
  child.parent_index = 0;
  child.parent_arc_length = 0.02;
  t.branches = {root, child};
  return t;
}

// the error message of validate() on a tree modified by `edit`
std::string error_of(const std::function<void(CenterlineTree&)>& edit) {
  CenterlineTree t = good_tree();
  edit(t);
  try {
    validate(t);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(BranchLength, SumsSegmentLengths) {
  Branch b;
  b.points = {Vec3(0, 0, 0), Vec3(3, 4, 0), Vec3(3, 4, 12)};
  EXPECT_NEAR(branch_length(b), 5.0 + 12.0, 1e-15);
}

TEST(Validate, AcceptsAGoodTree) { EXPECT_NO_THROW(validate(good_tree())); }

TEST(Validate, EachMalformedFieldIsNamedWithBranchAndValue) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Case {
    const char* what;
    std::function<void(CenterlineTree&)> edit;
    std::vector<std::string> expect;  // substrings the message must contain
  };
  const std::vector<Case> cases = {
      {"empty tree", [](CenterlineTree& t) { t.branches.clear(); }, {"no branches"}},
      {"one point",
       [](CenterlineTree& t) {
         auto& b = t.branches[1];
         b.points.resize(1), b.radius.resize(1), b.wall_thickness.resize(1);
       },
       {"branch 1", "\"side\"", "points", ">= 2"}},
      {"radius size",
       [](CenterlineTree& t) { t.branches[0].radius.pop_back(); },
       {"branch 0", "\"root\"", "radius has 2", "points has 3"}},
      {"thickness size",
       [](CenterlineTree& t) { t.branches[0].wall_thickness.push_back(1e-4); },
       {"branch 0", "wall_thickness has 4"}},
      {"non-finite point",
       [=](CenterlineTree& t) { t.branches[0].points[1].y() = nan; },
       {"branch 0", "points[1]", "not finite"}},
      {"negative radius",
       [](CenterlineTree& t) { t.branches[1].radius[0] = -0.001; },
       {"branch 1", "\"side\"", "radius[0] = -0.001", "> 0"}},
      {"zero radius", [](CenterlineTree& t) { t.branches[0].radius[2] = 0.0; }, {"radius[2] = 0"}},
      {"nan radius", [=](CenterlineTree& t) { t.branches[0].radius[2] = nan; }, {"radius[2]"}},
      {"zero thickness",
       [](CenterlineTree& t) { t.branches[0].wall_thickness[1] = 0.0; },
       {"wall_thickness[1] = 0"}},
      {"negative flow",
       [](CenterlineTree& t) { t.branches[0].flow_rate = -1e-6; },
       {"branch 0", "flow_rate = -1e-06"}},
      {"bad flow direction",
       [](CenterlineTree& t) { t.branches[1].flow_direction = 0; },
       {"branch 1", "flow_direction = 0"}},
      {"zero-length segment",
       [](CenterlineTree& t) { t.branches[0].points[2] = t.branches[0].points[1]; },
       {"branch 0", "points[1]..points[2]", "zero-length"}},
      {"root with a parent",
       [](CenterlineTree& t) { t.branches[0].parent_index = 1; },
       {"branch 0", "parent_index = 1", "root"}},
      {"parent out of range",
       [](CenterlineTree& t) { t.branches[1].parent_index = 7; },
       {"branch 1", "parent_index = 7"}},
      {"own parent",
       [](CenterlineTree& t) { t.branches[1].parent_index = 1; },
       {"branch 1", "parent_index = 1"}},
      {"parent arc length beyond parent",
       [](CenterlineTree& t) { t.branches[1].parent_arc_length = 0.05; },
       {"branch 1", "parent_arc_length = 0.05", "[0, 0.02]"}},
      {"negative parent arc length",
       [](CenterlineTree& t) { t.branches[1].parent_arc_length = -0.001; },
       {"parent_arc_length = -0.001"}},
      {"cycle",
       [](CenterlineTree& t) {
         Branch b = t.branches[1];
         b.name = "loop";
         b.parent_index = 1;
         b.parent_arc_length = 0.0;
         t.branches.push_back(b);
         t.branches[1].parent_index = 2;
         t.branches[1].parent_arc_length = 0.0;
       },
       {"cycle"}},
  };
  for (const Case& c : cases) {
    const std::string msg = error_of(c.edit);
    for (const std::string& s : c.expect)
      EXPECT_NE(msg.find(s), std::string::npos)
          << c.what << ": message \"" << msg << "\" lacks \"" << s << "\"";
  }
}

}  // namespace
}  // namespace af

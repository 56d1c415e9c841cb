// Scenario loader (docs/scenario.md): built-in or file JSON -> --set overrides -> validation
// against the known keys -> ModelSpec and Trajectory.
//
// Validation is hand-written: Debian 12 packages no C++ JSON Schema validator for nlohmann
// (`apt-cache search json-schema` lists only Perl, PHP, Ruby and node ones). Each reader call
// below names a key, its default (the C++ struct default) and its rule; docs/scenario.schema.json
// states the same keys for editors and other tools, and a test checks that the two agree.
#include "angioforce/io/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>

#include "angioforce/instrument/instrument.hpp"
#include "angioforce/mesh/mesh_vessel.hpp"
#include "angioforce/vessel/bend_lumen.hpp"
#include "angioforce/vessel/tube_lumen.hpp"
#include "builtin.hpp"
#include "ranges.hpp"
#include "text_io.hpp"

namespace af {

namespace {

using json = nlohmann::json;
namespace fs = std::filesystem;

constexpr double kLitrePerMinute = 1.0e-3 / 60.0;  // [m^3/s]

struct Override {
  std::string path;  // dotted key path
  std::string text;  // as the user wrote it, "key.path=value"
};

struct Ctx {
  std::string file;   // name used in messages: the path, or "<name>.json" for a built-in
  fs::path base_dir;  // relative paths in the scenario resolve against this
  std::vector<Override> overrides;
};

[[noreturn]] void fail(const Ctx& ctx, const std::string& msg) {
  throw InputError(ctx.file + ": " + msg);
}

// A range rule of a numeric key, with its wording for messages.
struct Rule {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;

  bool holds(double v) const noexcept {
    return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
  std::string text() const {
    using io_detail::format_double;
    const bool has_lo = std::isfinite(lo);
    const bool has_hi = std::isfinite(hi);
    if (has_lo && !has_hi)
      return std::string(lo_open ? "must be > " : "must be >= ") + format_double(lo);
    if (!has_lo && has_hi)
      return std::string(hi_open ? "must be < " : "must be <= ") + format_double(hi);
    return "must be in " + std::string(lo_open ? "(" : "[") + format_double(lo) + ", " +
           format_double(hi) + (hi_open ? ")" : "]");
  }
};
Rule any_value() { return {}; }
Rule positive() { return {0.0, std::numeric_limits<double>::infinity(), true, false}; }
Rule non_negative() { return {0.0, std::numeric_limits<double>::infinity(), false, false}; }
Rule range(double lo, double hi, bool lo_open = false, bool hi_open = false) {
  return {lo, hi, lo_open, hi_open};
}
// a ModelSpec field's range, as validate(ModelSpec) checks it (angioforce/sim/model.hpp)
Rule range(const FieldRange& r) { return {r.lo, r.hi, r.lo_open, r.hi_open}; }

const json& empty_object() {
  static const json kEmpty = json::object();
  return kEmpty;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

// Reads the keys of one JSON object, each with its default and rule, writes the values it used
// into `out` (so Scenario::json is the complete scenario), and reports keys nobody asked for.
class Obj {
 public:
  Obj(const Ctx& ctx, const json& j, std::string path, json& out)
      : ctx_(ctx), j_(j), path_(std::move(path)), out_(out) {
    if (!j_.is_object()) fail(ctx_, where() + " must be an object, got " + io_detail::shown(j_));
    if (!out_.is_object()) out_ = json::object();
  }

  const Ctx& ctx() const { return ctx_; }
  std::string key_path(const std::string& key) const {
    return path_.empty() ? key : path_ + "." + key;
  }
  bool has(const std::string& key) const { return j_.contains(key); }

  // the raw value of `key` (nullptr when absent); marks the key as known
  const json* find(const std::string& key) {
    known_.push_back(key);
    const auto it = j_.find(key);
    return it == j_.end() ? nullptr : &*it;
  }

  double number(const std::string& key, double def, Rule rule) {
    const json* v = find(key);
    const double x = v ? as_number(key, *v, rule) : def;
    out_[key] = x;
    return x;
  }
  std::optional<double> opt_number(const std::string& key, Rule rule) {
    const json* v = find(key);
    if (!v) return std::nullopt;
    const double x = as_number(key, *v, rule);
    out_[key] = x;
    return x;
  }
  int integer(const std::string& key, int def, int lo, int hi) {
    const json* v = find(key);
    int x = def;
    if (v) {
      const double d = as_number(key, *v, any_value());
      if (d != std::floor(d)) fail(ctx_, key_path(key) + " = " + v->dump() + " must be an integer");
      as_number(key, *v, range(lo, hi));
      x = static_cast<int>(d);
    }
    out_[key] = x;
    return x;
  }
  bool boolean(const std::string& key, bool def) {
    const json* v = find(key);
    if (v && !v->is_boolean()) {
      fail(ctx_, key_path(key) + " = " + v->dump() + " must be true or false");
    }
    const bool x = v ? v->get<bool>() : def;
    out_[key] = x;
    return x;
  }
  std::optional<std::string> opt_string(const std::string& key) {
    const json* v = find(key);
    if (!v) return std::nullopt;
    if (!v->is_string()) fail(ctx_, key_path(key) + " = " + v->dump() + " must be a string");
    out_[key] = *v;
    return v->get<std::string>();
  }
  std::string string(const std::string& key, const std::string& def) {
    auto s = opt_string(key);
    if (!s) out_[key] = def;
    return s ? *s : def;
  }
  std::string required_string(const std::string& key, const std::string& what) {
    auto s = opt_string(key);
    if (!s) fail(ctx_, key_path(key) + " is required (" + what + ")");
    return *s;
  }
  // a nested object; absent reads as {} (all defaults)
  Obj object(const std::string& key) {
    const json* v = find(key);
    return Obj(ctx_, v ? *v : empty_object(), key_path(key), out_[key]);
  }
  // a flow rate given as <base>_m3_s or <base>_l_per_min (not both) [m^3/s]
  double flow(const std::string& base, double def) {
    const std::string k_si = base + "_m3_s";
    const std::string k_lpm = base + "_l_per_min";
    const bool si = has(k_si);
    const bool lpm = has(k_lpm);
    if (si && lpm) fail(ctx_, "give " + key_path(k_si) + " or " + key_path(k_lpm) + ", not both");
    if (lpm) {
      const double q = *opt_number(k_lpm, non_negative()) * kLitrePerMinute;
      known_.push_back(k_si);
      return q;
    }
    known_.push_back(k_lpm);
    return number(k_si, def, non_negative());
  }
  Vec3 vec3(const std::string& key, const json& v) {
    if (!v.is_array() || v.size() != 3) {
      fail(ctx_, key_path(key) + " = " + io_detail::shown(v) + " must be [x, y, z]");
    }
    Vec3 p;
    for (int i = 0; i < 3; ++i)
      p[i] = as_number(key + "[" + std::to_string(i) + "]", v[i], any_value());
    return p;
  }
  json& out() { return out_; }

  // every key of the object must have been asked for
  void finish() const {
    for (const auto& [key, value] : j_.items()) {
      if (std::find(known_.begin(), known_.end(), key) != known_.end()) continue;
      std::vector<std::string> known = known_;
      std::sort(known.begin(), known.end());
      known.erase(std::unique(known.begin(), known.end()), known.end());
      std::string msg = "unknown key " + key_path(key);
      for (const Override& o : ctx_.overrides) {
        if (o.path == key_path(key) || o.path.rfind(key_path(key) + ".", 0) == 0) {
          msg += " (from --set " + o.text + ")";
          break;
        }
      }
      fail(ctx_, msg + "; known keys here: " + (known.empty() ? "none" : join(known)));
    }
  }

  double as_number(const std::string& key, const json& v, Rule rule) const {
    const std::string kp = key_path(key);
    if (v.is_string()) {
      const auto parsed = io_detail::parse_double(v.get<std::string>());
      if (parsed && !std::isfinite(*parsed))
        fail(ctx_, kp + " = " + io_detail::shown(v) + " is not a finite number");
      fail(ctx_, kp + " = " + io_detail::shown(v) + " must be a number");
    }
    if (!v.is_number()) fail(ctx_, kp + " = " + io_detail::shown(v) + " must be a number");
    const double x = v.get<double>();
    if (!std::isfinite(x)) fail(ctx_, kp + " = " + io_detail::shown(v) + " is not a finite number");
    if (!rule.holds(x)) fail(ctx_, kp + " = " + io_detail::shown(v) + " " + rule.text());
    return x;
  }

 private:
  std::string where() const { return path_.empty() ? "the scenario" : path_; }

  const Ctx& ctx_;
  const json& j_;
  std::string path_;
  json& out_;
  std::vector<std::string> known_;
};

// ---------------------------------------------------------------------------------------------
// vessel

fs::path resolve(const Ctx& ctx, const std::string& p) {
  const fs::path path(p);
  return path.is_absolute() ? path : ctx.base_dir / path;
}

AccessPort read_access(Obj& v, AccessPort access) {
  const json* a = v.find("access");
  if (!a) return access;
  Obj o(v.ctx(), *a, v.key_path("access"), v.out()["access"]);
  if (const json* p = o.find("point_m")) access.point = o.vec3("point_m", *p);
  if (const json* d = o.find("direction")) {
    const Vec3 dir = o.vec3("direction", *d);
    if (!(dir.norm() > 0.0)) fail(v.ctx(), o.key_path("direction") + " must not be zero");
    access.direction = dir.normalized();
  }
  o.out()["point_m"] = {access.point.x(), access.point.y(), access.point.z()};
  o.out()["direction"] = {access.direction.x(), access.direction.y(), access.direction.z()};
  o.finish();
  return access;
}

// per-point values of a branch: one number for all points, or one per point
std::vector<double> per_point(Obj& b, const std::string& key, std::size_t n, double def,
                              Rule rule) {
  const json* v = b.find(key);
  std::vector<double> out(n, def);
  if (!v) {
    b.out()[key] = def;
    return out;
  }
  if (v->is_array()) {
    if (v->size() != n) {
      fail(b.ctx(), b.key_path(key) + " has " + std::to_string(v->size()) + " values for " +
                        std::to_string(n) + " points");
    }
    for (std::size_t i = 0; i < n; ++i) {
      out[i] = b.as_number(key + "[" + std::to_string(i) + "]", (*v)[i], rule);
    }
  } else {
    std::fill(out.begin(), out.end(), b.as_number(key, *v, rule));
  }
  b.out()[key] = out;
  return out;
}

// arc length on `parent` of the point nearest to `p` [m]
double nearest_arc_length(const Branch& parent, const Vec3& p) {
  double best_d2 = std::numeric_limits<double>::infinity();
  double best_s = 0.0;
  double s0 = 0.0;
  for (std::size_t i = 0; i + 1 < parent.points.size(); ++i) {
    const Vec3 a = parent.points[i];
    const Vec3 ab = parent.points[i + 1] - a;
    const double len2 = ab.squaredNorm();
    const double u = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    const double d2 = (a + u * ab - p).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best_s = s0 + u * std::sqrt(len2);
    }
    s0 += std::sqrt(len2);
  }
  return best_s;
}

CenterlineTree read_centerline(Obj& v) {
  const json* bs = v.find("branches");
  if (!bs || !bs->is_array() || bs->empty()) {
    fail(v.ctx(), v.key_path("branches") + " is required: a list of branches");
  }
  CenterlineTree tree;
  json& out_list = v.out()["branches"] = json::array();
  std::vector<json> parents(bs->size());
  for (std::size_t bi = 0; bi < bs->size(); ++bi) {
    out_list.push_back(json::object());
    Obj b(v.ctx(), (*bs)[bi], v.key_path("branches") + "[" + std::to_string(bi) + "]",
          out_list.back());
    Branch br;
    br.name = b.string("name", "branch-" + std::to_string(bi));
    const json* pts = b.find("points_m");
    if (!pts || !pts->is_array() || pts->size() < 2) {
      fail(v.ctx(), b.key_path("points_m") + " is required: at least 2 points [x, y, z]");
    }
    json out_pts = json::array();
    for (std::size_t i = 0; i < pts->size(); ++i) {
      br.points.push_back(b.vec3("points_m[" + std::to_string(i) + "]", (*pts)[i]));
      out_pts.push_back({br.points.back().x(), br.points.back().y(), br.points.back().z()});
    }
    b.out()["points_m"] = out_pts;
    br.radius = per_point(b, "radius_m", br.points.size(), 4.0e-3, positive());
    br.wall_thickness = per_point(b, "wall_thickness_m", br.points.size(), 0.4e-3, positive());
    br.flow_rate = b.flow("flow_rate", 0.0);
    br.flow_direction = b.integer("flow_direction", +1, -1, 1);
    if (br.flow_direction == 0)
      fail(v.ctx(), b.key_path("flow_direction") + " = 0 must be +1 or -1");
    if (const json* p = b.find("parent")) {
      if (!p->is_string() && !p->is_number_integer()) {
        fail(v.ctx(), b.key_path("parent") + " = " + p->dump() + " must be a branch name or index");
      }
      parents[bi] = *p;
      b.out()["parent"] = *p;
    }
    if (auto s = b.opt_number("parent_arc_length_m", non_negative())) {
      br.parent_arc_length = *s;
    } else {
      br.parent_arc_length = -1.0;  // computed below, once the parent is known
    }
    b.finish();
    tree.branches.push_back(std::move(br));
  }

  // parents by name or index; the junction defaults to the parent point nearest to the
  // branch's first point
  for (std::size_t bi = 0; bi < tree.branches.size(); ++bi) {
    Branch& br = tree.branches[bi];
    const json& p = parents[bi];
    const std::string kp = v.key_path("branches") + "[" + std::to_string(bi) + "].parent";
    if (p.is_null()) {
      br.parent_index = -1;
      br.parent_arc_length = 0.0;
      continue;
    }
    int index = -1;
    if (p.is_string()) {
      for (std::size_t k = 0; k < tree.branches.size(); ++k) {
        if (tree.branches[k].name == p.get<std::string>()) index = static_cast<int>(k);
      }
      if (index < 0) fail(v.ctx(), kp + " = " + io_detail::shown(p) + " names no branch");
    } else {
      index = p.get<int>();
      if (index < 0 || index >= static_cast<int>(tree.branches.size())) {
        fail(v.ctx(), kp + " = " + io_detail::shown(p) + " is not a branch index");
      }
    }
    if (index == static_cast<int>(bi))
      fail(v.ctx(), kp + " = " + io_detail::shown(p) + " is the branch itself");
    br.parent_index = index;
    if (br.parent_arc_length < 0.0) {
      br.parent_arc_length =
          nearest_arc_length(tree.branches[static_cast<std::size_t>(index)], br.points.front());
    }
    out_list[bi]["parent_arc_length_m"] = br.parent_arc_length;
  }
  return tree;
}

struct VesselResult {
  std::shared_ptr<const Lumen> lumen;
  AccessPort access;
};

VesselResult read_vessel(Obj& root) {
  const Ctx& ctx = root.ctx();
  const json* vj = root.find("vessel");
  if (!vj) fail(ctx, "vessel is required");
  if (!vj->is_object()) fail(ctx, "vessel must be an object, got " + vj->dump());

  const auto tit = vj->find("type");
  if (tit == vj->end() || !tit->is_string()) {
    fail(ctx,
         "vessel.type is required: one of straight, stenosis, bend, aortic-arch, "
         "centerline, mesh");
  }
  const std::string type = tit->get<std::string>();

  // CT anatomy: its keys belong to the mesh module, which validates them
  if (type == "mesh") {
    root.out()["vessel"] = *vj;
    try {
      MeshVessel mv = load_mesh_vessel(*vj, ctx.base_dir);
      return {std::move(mv.lumen), mv.access};
    } catch (const std::exception& e) {
      // the mesh module's messages name the vessel key or the mesh file themselves
      fail(ctx, e.what());
    }
  }

  Obj v = root.object("vessel");
  v.opt_string("type");
  Phantom ph;
  std::optional<BendParams> bend;  // the bend is answered analytically (BendLumen)
  try {
    if (type == "straight") {
      StraightParams p;
      p.length = v.number("length_m", p.length, positive());
      p.radius = v.number("radius_m", p.radius, positive());
      p.wall_thickness = v.number("wall_thickness_m", p.wall_thickness, positive());
      p.flow_rate = v.flow("flow_rate", p.flow_rate);
      ph = make_straight(p);
    } else if (type == "stenosis") {
      StenosisParams p;
      p.length = v.number("length_m", p.length, positive());
      p.radius = v.number("radius_m", p.radius, positive());
      p.wall_thickness = v.number("wall_thickness_m", p.wall_thickness, positive());
      p.severity = v.number("severity", p.severity, range(0.0, 0.95));
      p.center = v.number("center_m", p.center, range(0.0, p.length, true, true));
      p.stenosis_length = v.number("stenosis_length_m", p.stenosis_length, positive());
      p.flow_rate = v.flow("flow_rate", p.flow_rate);
      ph = make_stenosis(p);
    } else if (type == "bend") {
      BendParams p;
      p.inlet_length = v.number("inlet_length_m", p.inlet_length, positive());
      p.bend_radius = v.number("bend_radius_m", p.bend_radius, positive());
      p.bend_angle = v.number("bend_angle_rad", p.bend_angle, range(0.0, kPi, true, false));
      p.outlet_length = v.number("outlet_length_m", p.outlet_length, positive());
      p.radius = v.number("radius_m", p.radius, range(0.0, p.bend_radius, true, true));
      p.wall_thickness = v.number("wall_thickness_m", p.wall_thickness, positive());
      p.flow_rate = v.flow("flow_rate", p.flow_rate);
      ph = make_bend(p);
      bend = p;
    } else if (type == "aortic-arch") {
      AorticArchParams p;
      p.scale = v.number("scale", p.scale, positive());
      p.cardiac_output = v.flow("cardiac_output", p.cardiac_output);
      p.wall_thickness = v.number("wall_thickness_m", p.wall_thickness, positive());
      p.anatomical_wall_thickness =
          v.boolean("anatomical_wall_thickness", p.anatomical_wall_thickness);
      ph = make_aortic_arch(p);
    } else if (type == "centerline") {
      ph.tree = read_centerline(v);
      const Branch& root_branch = ph.tree.branches.front();
      ph.access.point = root_branch.points.front();
      const Vec3 d = root_branch.points[1] - root_branch.points[0];
      ph.access.direction = d.norm() > 0.0 ? Vec3(d.normalized()) : Vec3(Vec3::UnitX());
    } else {
      fail(ctx, "vessel.type = \"" + type +
                    "\" is not one of straight, stenosis, bend, aortic-arch, centerline, mesh");
    }
  } catch (const std::invalid_argument& e) {
    fail(ctx, std::string("vessel: ") + e.what());
  }
  const AccessPort access = read_access(v, ph.access);
  v.finish();
  try {
    if (bend) return {std::make_shared<const BendLumen>(*bend), access};
    return {std::make_shared<const TubeLumen>(std::move(ph.tree)), access};
  } catch (const std::invalid_argument& e) {
    fail(ctx, std::string("vessel: ") + e.what());
  }
}

// ---------------------------------------------------------------------------------------------
// instrument, forces, fusion, sim, trajectory

// one section of the instrument; defaults from `def` (the preset's section or the last one)
Section read_section(Obj& c, const Section& def) {
  Section x = def;
  x.length = c.number("length_m", def.length, positive());
  x.radius = c.number("radius_m", def.radius, positive());
  x.inner_radius = c.number("inner_radius_m", def.inner_radius, range(0.0, x.radius, false, true));
  x.young_modulus = c.number("young_modulus_pa", def.young_modulus, positive());
  x.density = c.number("density_kg_m3", def.density, positive());
  x.transition = c.number("transition_m", def.transition, non_negative());
  const std::string shape = c.string("shape", rest_shape_name(def.shape));
  if (shape == "straight") {
    x.shape = RestShape::kStraight;
  } else if (shape == "angled") {
    x.shape = RestShape::kAngled;
    x.angle = c.number("angle_rad", def.angle, range(-4.0 * kPi, 4.0 * kPi));
    x.angle_distance = c.number("angle_distance_m", def.angle_distance, non_negative());
    x.bend_length = c.number("bend_length_m", def.bend_length, positive());
  } else if (shape == "j") {
    x.shape = RestShape::kJ;
    x.angle = c.number("angle_rad", def.angle, range(-4.0 * kPi, 4.0 * kPi));
    x.j_radius = c.number("j_radius_m", def.j_radius, positive());
  } else if (shape == "profile") {
    x.shape = RestShape::kProfile;
    const json* pr = c.find("profile");
    if (pr) {
      if (!pr->is_array() || pr->size() < 2)
        fail(c.ctx(), c.key_path("profile") + " must be a list of at least 2 [s_m, kappa_per_m]");
      x.profile.clear();
      for (std::size_t k = 0; k < pr->size(); ++k) {
        const json& pt = (*pr)[k];
        const std::string kp = "profile[" + std::to_string(k) + "]";
        if (!pt.is_array() || pt.size() != 2)
          fail(c.ctx(), c.key_path(kp) + " = " + pt.dump() + " must be [s_m, kappa_per_m]");
        const double sk = c.as_number(kp + "[0]", pt[0], non_negative());
        const double kk = c.as_number(kp + "[1]", pt[1], any_value());
        if (k == 0 ? sk != 0.0 : sk <= x.profile.back().s)
          fail(c.ctx(), c.key_path(kp) + "[0] = " + pt[0].dump() +
                            (k == 0 ? " must be 0" : " must be > the previous s"));
        x.profile.push_back({sk, kk});
      }
    } else if (x.profile.size() < 2) {
      fail(c.ctx(), c.key_path("profile") + " is required for shape \"profile\"");
    }
    json out = json::array();
    for (const auto& pt : x.profile) out.push_back({pt.s, pt.kappa});
    c.out()["profile"] = out;
  } else {
    fail(c.ctx(),
         c.key_path("shape") + " = \"" + shape + "\" is not one of straight, angled, j, profile");
  }
  c.finish();
  return x;
}

InstrumentParams read_instrument_in(Obj& in);
FusionWeights read_fusion(Obj& root);
InstrumentParams read_instrument(Obj& root) {
  Obj in = root.object("instrument");
  return read_instrument_in(in);
}

// instruments: [outer, ..., inner], each read as `instrument` is; coaxial: their contact
void read_instrument_set(Obj& root, Scenario& sc, std::vector<bool>& own_fusion) {
  const json* list = root.find("instruments");
  if (!list->is_array() || list->size() < 2 || list->size() > 3)
    fail(root.ctx(), "instruments must be a list of 2 or 3 instruments, outer first");
  json& out_list = root.out()["instruments"] = json::array();
  for (std::size_t k = 0; k < list->size(); ++k) {
    out_list.push_back(json::object());
    Obj in(root.ctx(), (*list)[k], "instruments[" + std::to_string(k) + "]", out_list.back());
    // its own fusion weights, read as the scenario's `fusion` is; without, the scenario's
    // (filled in by read_scenario once that is read)
    std::optional<FusionWeights> fusion;
    if (in.has("fusion")) fusion = read_fusion(in);
    sc.instruments.push_back(read_instrument_in(in));
    sc.instrument_fusion.push_back(fusion.value_or(FusionWeights{}));
    own_fusion.push_back(fusion.has_value());
  }
  Obj c = root.object("coaxial");
  sc.coaxial.mu = c.number("mu", sc.coaxial.mu, non_negative());
  sc.coaxial.contact_stiffness =
      c.number("contact_stiffness_n_per_m2", sc.coaxial.contact_stiffness, positive());
  sc.coaxial.exit_fade = c.number("exit_fade_m", sc.coaxial.exit_fade, positive());
  c.finish();
}

void check_sample(const Obj& tr, const std::string& key, const Vec3& p);

// the set's trajectory: points [t, insertion_0, rotation_0, insertion_1, ...] or a CSV file
std::vector<Trajectory> read_set_trajectory(Obj& root, int n) {
  std::vector<Trajectory> set(static_cast<std::size_t>(n));
  if (!root.has("trajectory")) {
    root.find("trajectory");
    return {};
  }
  Obj tr = root.object("trajectory");
  if (int(tr.has("file")) + int(tr.has("points")) != 1)
    fail(tr.ctx(), "trajectory of an instrument set: give one of {file}, {points}");
  if (tr.has("file")) {
    const fs::path path = resolve(tr.ctx(), *tr.opt_string("file"));
    tr.out()["file"] = path.string();
    set = load_set_trajectory_csv(path.string(), n);
  } else {
    const json* pts = tr.find("points");
    const std::size_t width = 1 + 2 * static_cast<std::size_t>(n);
    if (!pts->is_array() || pts->empty())
      fail(tr.ctx(),
           "trajectory.points must be a non-empty list of [t_s, insertion_0_m, "
           "rotation_0_rad, insertion_1_m, ...]");
    for (std::size_t i = 0; i < pts->size(); ++i) {
      const std::string key = "points[" + std::to_string(i) + "]";
      const json& row = (*pts)[i];
      if (!row.is_array() || row.size() != width)
        fail(tr.ctx(), tr.key_path(key) + " = " + io_detail::shown(row) + " must have " +
                           std::to_string(width) + " numbers: t and (insertion, rotation) of " +
                           std::to_string(n) + " instruments");
      const double t = tr.as_number(key + "[0]", row[0], range(0.0, io_detail::kMaxDuration));
      if (!set[0].t.empty() && !(t > set[0].t.back()))
        fail(tr.ctx(), tr.key_path(key) + ": t = " + io_detail::format_double(t) +
                           " s is not after the previous " +
                           io_detail::format_double(set[0].t.back()) + " s");
      for (int k = 0; k < n; ++k) {
        const Vec3 p(
            t,
            tr.as_number(key + "[" + std::to_string(1 + 2 * k) + "]", row[1 + 2 * k], any_value()),
            tr.as_number(key + "[" + std::to_string(2 + 2 * k) + "]", row[2 + 2 * k], any_value()));
        check_sample(tr, key, p);
        set[k].t.push_back(p[0]);
        set[k].insertion.push_back(p[1]);
        set[k].rotation.push_back(p[2]);
      }
    }
    tr.out()["points"] = *pts;
  }
  tr.finish();
  for (const Trajectory& t : set) {
    try {
      validate(t);
    } catch (const std::invalid_argument& e) {
      fail(tr.ctx(), e.what());
    }
  }
  return set;
}

InstrumentParams read_instrument_in(Obj& in) {
  InstrumentParams p;
  p.name = "custom";
  if (auto preset = in.opt_string("preset")) {
    try {
      p = instrument_preset(*preset);
    } catch (const std::invalid_argument& e) {
      fail(in.ctx(), in.key_path("preset") + " = \"" + *preset + "\": " + e.what());
    }
  }
  p.name = in.string("name", p.name);
  // sections replace the preset's; without any, the uniform keys describe the whole rod
  if (const json* secs = in.find("sections")) {
    if (!secs->is_array() || secs->empty())
      fail(in.ctx(), in.key_path("sections") + " must be a non-empty list of sections");
    std::vector<Section> read;
    json& out_list = in.out()["sections"] = json::array();
    for (std::size_t j = 0; j < secs->size(); ++j) {
      Section def;
      if (j < p.sections.size()) {
        def = p.sections[j];
      } else if (!read.empty()) {
        def = read.back();
        def.shape = RestShape::kStraight;
        def.profile.clear();
      } else {
        def.radius = p.radius;
        def.inner_radius = p.inner_radius;
        def.young_modulus = p.young_modulus;
        def.density = p.density;
      }
      out_list.push_back(json::object());
      Obj c(in.ctx(), (*secs)[j], in.key_path("sections") + "[" + std::to_string(j) + "]",
            out_list.back());
      read.push_back(read_section(c, def));
    }
    p.sections = std::move(read);
  } else if (!p.sections.empty()) {
    // write the preset's sections out, so the saved scenario says what ran
    json& out_list = in.out()["sections"] = json::array();
    for (std::size_t j = 0; j < p.sections.size(); ++j) {
      out_list.push_back(json::object());
      Obj c(in.ctx(), empty_object(), in.key_path("sections") + "[" + std::to_string(j) + "]",
            out_list.back());
      p.sections[j] = read_section(c, p.sections[j]);
    }
  }
  if (p.sections.empty()) {
    p.radius = in.number("radius_m", p.radius, positive());
    p.inner_radius = in.number("inner_radius_m", p.inner_radius, range(0.0, p.radius, false, true));
    p.young_modulus = in.number("young_modulus_pa", p.young_modulus, positive());
    p.density = in.number("density_kg_m3", p.density, positive());
  } else {
    for (const char* k : {"radius_m", "inner_radius_m", "young_modulus_pa", "density_kg_m3"}) {
      if (in.has(k))
        fail(in.ctx(), in.key_path(k) + " cannot be set on a sectioned instrument; set it on " +
                           in.key_path("sections[i]"));
    }
    const Section& tip = p.sections.front();
    p.radius = tip.radius;
    p.inner_radius = tip.inner_radius;
    p.young_modulus = tip.young_modulus;
    p.density = tip.density;
  }
  p.poisson_ratio = in.number("poisson_ratio", p.poisson_ratio, range(-1.0, 0.5, true, true));
  p.length = in.number("length_m", p.length, range(0.0, io_detail::kMaxInstrumentLength, true));
  p.n_nodes = in.integer("n_nodes", p.n_nodes, 3, 100000);
  p.fine_spacing = in.number("fine_spacing_m", p.fine_spacing, non_negative());
  p.fine_length = in.number("fine_length_m", p.fine_length, positive());
  in.finish();
  try {
    validate(p);
    (void)p.node_arc_lengths();  // the grading fits the node count
  } catch (const std::invalid_argument& e) {
    // the engine names "instrument.<key> ..."; in a set, name the entry (instruments[k].<key>)
    std::string msg = e.what();
    const std::string prefix = "instrument.";
    const std::size_t sp = msg.find(' ');
    if (msg.rfind(prefix, 0) == 0 && sp != std::string::npos)
      msg = in.key_path(msg.substr(prefix.size(), sp - prefix.size())) + msg.substr(sp);
    fail(in.ctx(), msg);
  }
  return p;
}

ForceParams read_forces(Obj& root) {
  Obj f = root.object("forces");
  ForceParams p;
  {
    Obj c = f.object("collision");
    p.collision.wall_modulus = c.number("wall_modulus_pa", p.collision.wall_modulus, positive());
    p.collision.max_deformation =
        c.number("max_deformation_m", p.collision.max_deformation, positive());
    p.collision.damping_ratio =
        c.number("damping_ratio", p.collision.damping_ratio, non_negative());
    p.collision.stiff_wall_stiffness =
        c.number("stiff_wall_stiffness_n_per_m2", p.collision.stiff_wall_stiffness, positive());
    c.finish();
  }
  {
    Obj c = f.object("friction");
    p.friction.mu = c.number("mu", p.friction.mu, non_negative());
    p.friction.stick_velocity =
        c.number("stick_velocity_m_s", p.friction.stick_velocity, range(kStickVelocityRange));
    c.finish();
  }
  {
    Obj c = f.object("blood");
    p.blood.viscosity = c.number("viscosity_pa_s", p.blood.viscosity, non_negative());
    c.finish();
  }
  {
    Obj c = f.object("viscous");
    p.viscous.stokes_k = c.number("stokes_k", p.viscous.stokes_k, non_negative());
    c.finish();
  }
  f.finish();
  return p;
}

// {component: value} of fusion.weights or fusion.variances_n2
void read_components(Obj& fu, const std::string& key, Rule rule,
                     std::array<double, kNumComponents>& value,
                     std::array<bool, kNumComponents>& used) {
  Obj c = fu.object(key);
  for (int i = 0; i < kNumComponents; ++i) {
    if (auto x = c.opt_number(component_name(i), rule)) {
      value[i] = *x;
      used[i] = true;
    }
  }
  c.finish();
  if (std::none_of(used.begin(), used.end(), [](bool u) { return u; })) {
    fail(fu.ctx(), fu.key_path(key) + " names no component (collision, friction, blood, viscous)");
  }
}

FusionWeights read_fusion(Obj& root) {
  Obj fu = root.object("fusion");
  const int n_forms =
      int(fu.has("weights")) + int(fu.has("variances_n2")) + int(fu.has("weights_file"));
  if (n_forms > 1) fail(fu.ctx(), "fusion: give one of weights, variances_n2, weights_file");
  FusionWeights w;
  std::array<double, kNumComponents> value{0.0, 0.0, 0.0, 0.0};
  std::array<bool, kNumComponents> used{false, false, false, false};
  try {
    if (fu.has("weights")) {
      read_components(fu, "weights", non_negative(), value, used);
      w = weights_given(value, used);
    } else if (fu.has("variances_n2")) {
      read_components(fu, "variances_n2", positive(), value, used);
      w = weights_from_variances(value, used);
    } else if (fu.has("weights_file")) {
      const fs::path path = resolve(fu.ctx(), *fu.opt_string("weights_file"));
      fu.out()["weights_file"] = path.string();
      w = load_weights_json(path.string());
    } else {
      // the paper's weights (FusionWeights defaults), written out so the resolved scenario says so
      for (int i = 0; i < kNumComponents; ++i) {
        if (w.used[i]) fu.out()["weights"][component_name(i)] = w.w[i];
      }
    }
  } catch (const std::invalid_argument& e) {
    // the fusion module names "fusion ..."; an instrument's own names its entry
    std::string msg = e.what();
    if (msg.rfind("fusion", 0) == 0) msg = root.key_path("fusion") + msg.substr(6);
    fail(fu.ctx(), msg);
  }
  fu.find("weights");
  fu.find("variances_n2");
  fu.find("weights_file");
  fu.finish();
  return w;
}

// one [t_s, insertion_m, rotation_rad] sample within the ranges of src/io/ranges.hpp
void check_sample(const Obj& tr, const std::string& key, const Vec3& p) {
  static constexpr const char* kWhat[3] = {"t", "insertion", "rotation"};
  static constexpr const char* kUnit[3] = {"s", "m", "rad"};
  const Rule rules[3] = {range(0.0, io_detail::kMaxDuration),
                         range(-io_detail::kMaxInsertion, io_detail::kMaxInsertion),
                         range(-io_detail::kMaxRotation, io_detail::kMaxRotation)};
  for (int i = 0; i < 3; ++i) {
    if (!rules[i].holds(p[i])) {
      fail(tr.ctx(), tr.key_path(key) + ": " + kWhat[i] + " = " + io_detail::format_double(p[i]) +
                         " " + kUnit[i] + " " + rules[i].text());
    }
  }
}

// the instrument cannot be pushed in further than its length, nor pulled back further
void check_insertion_fits(const Ctx& ctx, const Trajectory& traj, double length) {
  for (std::size_t i = 0; i < traj.t.size(); ++i) {
    if (std::abs(traj.insertion[i]) <= length) continue;
    fail(ctx, "trajectory: insertion = " + io_detail::format_double(traj.insertion[i]) +
                  " m at t = " + io_detail::format_double(traj.t[i]) +
                  " s must be within +-instrument.length_m = " + io_detail::format_double(length) +
                  " m");
  }
}

std::optional<Trajectory> read_trajectory(Obj& root) {
  if (!root.has("trajectory")) {
    root.find("trajectory");
    return std::nullopt;
  }
  Obj tr = root.object("trajectory");
  const bool constant = tr.has("speed_m_s") || tr.has("duration_s") || tr.has("start_insertion_m");
  const int n_forms = int(constant) + int(tr.has("file")) + int(tr.has("points"));
  if (n_forms != 1) {
    fail(tr.ctx(),
         "trajectory: give one of {speed_m_s, duration_s[, start_insertion_m]}, "
         "{file}, {points}");
  }
  Trajectory traj;
  if (constant) {
    const auto speed =
        tr.opt_number("speed_m_s", range(-io_detail::kMaxSpeed, io_detail::kMaxSpeed));
    const auto duration = tr.opt_number("duration_s", range(0.0, io_detail::kMaxDuration, true));
    if (!speed) fail(tr.ctx(), "trajectory.speed_m_s is required with duration_s");
    if (!duration) fail(tr.ctx(), "trajectory.duration_s is required with speed_m_s");
    const double start = tr.number("start_insertion_m", 0.0,
                                   range(-io_detail::kMaxInsertion, io_detail::kMaxInsertion));
    traj = make_constant_speed(*speed, *duration, start);
  } else if (tr.has("file")) {
    const fs::path path = resolve(tr.ctx(), *tr.opt_string("file"));
    tr.out()["file"] = path.string();
    traj = load_trajectory_csv(path.string());
  } else {
    const json* pts = tr.find("points");
    if (!pts->is_array() || pts->empty()) {
      fail(tr.ctx(),
           "trajectory.points must be a non-empty list of [t_s, insertion_m, rotation_rad]");
    }
    for (std::size_t i = 0; i < pts->size(); ++i) {
      const std::string key = "points[" + std::to_string(i) + "]";
      const Vec3 p = tr.vec3(key, (*pts)[i]);
      check_sample(tr, key, p);
      if (traj.t.empty() && p[0] < 0.0) {
        fail(tr.ctx(),
             tr.key_path(key) + ": t = " + io_detail::format_double(p[0]) + " s must be >= 0");
      }
      if (!traj.t.empty() && !(p[0] > traj.t.back())) {
        fail(tr.ctx(), tr.key_path(key) + ": t = " + io_detail::format_double(p[0]) +
                           " s is not after the previous " +
                           io_detail::format_double(traj.t.back()) + " s");
      }
      traj.t.push_back(p[0]);
      traj.insertion.push_back(p[1]);
      traj.rotation.push_back(p[2]);
    }
    tr.out()["points"] = *pts;
  }
  tr.finish();
  try {
    validate(traj);
  } catch (const std::invalid_argument& e) {
    fail(tr.ctx(), e.what());
  }
  return traj;
}

// ---------------------------------------------------------------------------------------------
// task (docs/scenario.md "task"): a target depth in a named branch of the vessel's centerline

std::optional<TaskSpec> read_task(Obj& root, const CenterlineTree& tree) {
  if (!root.has("task")) {
    root.find("task");
    return std::nullopt;
  }
  Obj t = root.object("task");
  TaskSpec task;
  {
    Obj g = t.object("target");
    std::string names;
    for (const Branch& b : tree.branches) names += (names.empty() ? "" : ", ") + b.name;
    task.target_branch = g.required_string("branch", "a centerline branch: " + names);
    for (std::size_t i = 0; i < tree.branches.size(); ++i) {
      if (tree.branches[i].name == task.target_branch) {
        task.target_branch_index = static_cast<int>(i);
        break;
      }
    }
    if (task.target_branch_index < 0) {
      if (names.size() > 400) names = names.substr(0, 400) + "...";
      fail(t.ctx(), g.key_path("branch") + " = \"" + task.target_branch +
                        "\" names no branch of the vessel (branches: " + names + ")");
    }
    const double len =
        branch_length(tree.branches[static_cast<std::size_t>(task.target_branch_index)]);
    task.target_depth = g.number("depth_m", task.target_depth, range(0.0, len));
    task.tolerance = g.number("tolerance_m", task.tolerance, range(0.0, 0.1, true));
    g.finish();
  }
  task.name = t.string("name", "Reach " + task.target_branch);
  task.description = t.string("description", "");
  task.time_allowed =
      t.number("time_allowed_s", task.time_allowed, range(0.0, io_detail::kMaxDuration, true));
  task.wall_force_limit =
      t.number("wall_force_limit_n", task.wall_force_limit, range(0.0, 100.0, true));
  task.hold_time = t.number("hold_s", task.hold_time, range(0.0, 60.0, true));
  if (task.hold_time >= task.time_allowed)
    fail(t.ctx(), t.key_path("hold_s") + " = " + io_detail::format_double(task.hold_time) +
                      " must be less than task.time_allowed_s = " +
                      io_detail::format_double(task.time_allowed));
  t.finish();
  return task;
}

// ---------------------------------------------------------------------------------------------
// overrides

std::vector<std::string> split_path(const std::string& path) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  for (;;) {
    const std::size_t dot = path.find('.', start);
    parts.push_back(path.substr(start, dot == std::string::npos ? std::string::npos : dot - start));
    if (dot == std::string::npos) return parts;
    start = dot + 1;
  }
}

// Applies "key.path=value" to the raw scenario JSON. The value is JSON when it parses as JSON
// (numbers, true/false, null, [..], {..}, "..."), else a plain string. Missing objects on the
// way are created; keys nobody knows are reported by validation, naming the override.
Override apply_override(json& root, const std::string& text, const std::string& file) {
  const std::size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw InputError("--set " + text + ": expected key.path=value");
  }
  Override o{text.substr(0, eq), text};
  const std::string value_text = text.substr(eq + 1);
  const auto parts = split_path(o.path);
  for (const auto& p : parts) {
    if (p.empty()) throw InputError("--set " + text + ": empty key in the path " + o.path);
  }
  io_detail::check_json_depth(value_text, "--set " + o.path);
  json value = json::parse(value_text, nullptr, false);
  if (value.is_discarded()) value = value_text;

  json* node = &root;
  std::string walked;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const std::string& key = parts[i];
    const bool last = i + 1 == parts.size();
    if (node->is_array()) {
      std::size_t index = 0;
      const bool numeric = !key.empty() && key.find_first_not_of("0123456789") == std::string::npos;
      if (numeric) index = std::stoul(key);
      if (!numeric || index >= node->size()) {
        throw InputError(file + ": --set " + text + ": " + walked + " has no element " + key);
      }
      node = &(*node)[index];
    } else {
      if (node->is_null()) *node = json::object();
      if (!node->is_object()) {
        throw InputError(file + ": --set " + text + ": " + walked + " = " +
                         io_detail::shown(*node) + " is not an object");
      }
      node = &(*node)[key];
    }
    walked += (walked.empty() ? "" : ".") + key;
    if (last) *node = value;
  }
  return o;
}

// ---------------------------------------------------------------------------------------------

bool is_builtin_name(const std::string& s) {
  return s.find('/') == std::string::npos &&
         !(s.size() >= 5 && s.compare(s.size() - 5, 5, ".json") == 0);
}

const io_detail::BuiltinScenarioText* find_builtin(const std::string& name) {
  for (std::size_t i = 0; i < io_detail::kNumBuiltinScenarioTexts; ++i) {
    if (name == io_detail::kBuiltinScenarioTexts[i].name)
      return &io_detail::kBuiltinScenarioTexts[i];
  }
  return nullptr;
}

}  // namespace

std::vector<std::pair<std::string, std::string>> builtin_scenarios() {
  std::vector<std::pair<std::string, std::string>> list;
  for (std::size_t i = 0; i < io_detail::kNumBuiltinScenarioTexts; ++i) {
    const auto& b = io_detail::kBuiltinScenarioTexts[i];
    const json j =
        io_detail::parse_json_text(std::string(b.text, b.size), std::string(b.name) + ".json");
    list.emplace_back(b.name, j.value("description", std::string()));
  }
  std::sort(list.begin(), list.end());
  return list;
}

namespace {
Scenario load_scenario_from(Scenario sc, Ctx ctx, const std::string& text,
                            const std::string& default_name,
                            const std::vector<std::string>& overrides);
}  // namespace

Scenario load_scenario_text(const std::string& text, const std::vector<std::string>& overrides) {
  Scenario sc;
  Ctx ctx;
  ctx.file = "<json>";
  ctx.base_dir = fs::current_path();
  sc.source = "<json>";
  return load_scenario_from(std::move(sc), std::move(ctx), text, "unnamed", overrides);
}

Scenario load_scenario(const std::string& name_or_path, const std::vector<std::string>& overrides) {
  Scenario sc;
  Ctx ctx;
  std::string text;
  std::string default_name;

  // the text: compiled in, or from the file
  if (is_builtin_name(name_or_path)) {
    const auto* b = find_builtin(name_or_path);
    if (!b) {
      std::string names;
      for (const auto& [n, d] : builtin_scenarios()) names += (names.empty() ? "" : ", ") + n;
      throw InputError("unknown scenario '" + name_or_path + "' (built-in: " + names +
                       "; a scenario file needs a '/' in its path or the .json suffix)");
    }
    text.assign(b->text, b->size);
    ctx.file = name_or_path + ".json";
    ctx.base_dir = fs::current_path();
    sc.source = "built-in";
    default_name = name_or_path;
  } else {
    text = io_detail::read_text_file(name_or_path);
    ctx.file = name_or_path;
    ctx.base_dir = fs::absolute(fs::path(name_or_path)).parent_path();
    sc.source = name_or_path;
    default_name = fs::path(name_or_path).stem().string();
  }
  return load_scenario_from(std::move(sc), std::move(ctx), text, default_name, overrides);
}

namespace {
// the shared part of load_scenario and load_scenario_text: parse, override, validate
Scenario load_scenario_from(Scenario sc, Ctx ctx, const std::string& text,
                            const std::string& default_name,
                            const std::vector<std::string>& overrides) {
  json raw = io_detail::parse_json_text(text, ctx.file);
  if (!raw.is_object()) throw InputError(ctx.file + ": the scenario must be a JSON object");

  // --set overrides, on the raw JSON before validation
  for (const std::string& o : overrides) ctx.overrides.push_back(apply_override(raw, o, ctx.file));

  // validate and convert, section by section
  json out = json::object();
  Obj root(ctx, raw, "", out);
  root.opt_string("$schema");
  sc.name = root.string("name", default_name);
  sc.description = root.string("description", "");
  const VesselResult vessel = read_vessel(root);
  ModelSpec& spec = sc.spec;
  spec.name = sc.name;
  spec.lumen = vessel.lumen;
  spec.access = vessel.access;
  std::vector<bool> own_fusion;  // instruments[k] has its own fusion key
  if (root.has("instruments")) {
    if (root.has("instrument")) fail(ctx, "give instrument or instruments, not both");
    read_instrument_set(root, sc, own_fusion);
    spec.instrument = sc.instruments.front();
  } else {
    if (root.has("coaxial")) fail(ctx, "coaxial is only for an instrument set (instruments)");
    spec.instrument = read_instrument(root);
  }
  spec.forces = read_forces(root);
  spec.fusion = read_fusion(root);
  for (std::size_t k = 0; k < sc.instrument_fusion.size(); ++k)
    if (!own_fusion[k]) sc.instrument_fusion[k] = spec.fusion;
  {
    Obj s = root.object("sim");
    spec.dt = s.number("dt_s", spec.dt, range(kDtRange));
    spec.gravity = s.number("gravity_m_s2", spec.gravity, any_value());
    spec.mass_damping = s.number("mass_damping_per_s", spec.mass_damping, non_negative());
    spec.stiffness_damping =
        s.number("stiffness_damping_s", spec.stiffness_damping, non_negative());
    spec.apply_flow_forces = s.boolean("apply_flow_forces", spec.apply_flow_forces);
    s.finish();
  }
  if (sc.coaxial_set()) {
    sc.trajectories = read_set_trajectory(root, static_cast<int>(sc.instruments.size()));
    if (!sc.trajectories.empty()) sc.trajectory = sc.trajectories.front();
  } else {
    sc.trajectory = read_trajectory(root);
  }
  sc.task = read_task(root, spec.lumen->centerline());
  root.finish();
  if (sc.trajectory && !sc.coaxial_set())
    check_insertion_fits(ctx, *sc.trajectory, spec.instrument.length);
  for (std::size_t k = 0; k < sc.trajectories.size(); ++k)
    check_insertion_fits(ctx, sc.trajectories[k], sc.instruments[k].length);

  // the engine's own checks of the whole spec (the same as build_model's), with the scenario's
  // name in front
  try {
    // a set's own check names the instrument (instruments[k]: ...) and covers spec's
    if (sc.coaxial_set())
      validate(coaxial_spec_of(sc));
    else
      validate(spec);
  } catch (const std::invalid_argument& e) {
    fail(ctx, e.what());
  }
  sc.json = std::move(out);
  return sc;
}
}  // namespace

CoaxialSpec coaxial_spec_of(const Scenario& sc) {
  CoaxialSpec cs = make_coaxial_spec(sc.spec, sc.instruments, sc.coaxial);
  for (std::size_t k = 0; k < cs.instruments.size() && k < sc.instrument_fusion.size(); ++k)
    cs.instruments[k].fusion = sc.instrument_fusion[k];
  return cs;
}

}  // namespace af

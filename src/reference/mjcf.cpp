// The reference model as MJCF: a static wall of box rings around the lumen's centerline, a
// straight frictionless sheath behind the access point, and the instrument as a chain of capsules
// on a driven slide + roll joint. docs/reference-engine.md maps every parameter.
#include "mjcf.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "angioforce/forces/forces.hpp"
#include "angioforce/vessel/bend_lumen.hpp"
#include "angioforce/vessel/tube_lumen.hpp"

namespace af::reference_detail {
namespace {

// the chain nests one body per capsule; the MJCF parser (tinyxml2) refuses elements nested
// deeper than 100, so the chain is split into <include>d files of at most kChunkSegments bodies
// (MuJoCo splices included files in after parsing, without that limit)
constexpr int kChunkSegments = 80;
constexpr int kMaxSegments = 400;
constexpr double kContactsPerElement = 2.0;

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("reference: " + what);
}

// shortest text that reads back within 1e-12 relative
std::string num(double v) {
  std::ostringstream s;
  s << std::setprecision(12) << v;
  return s.str();
}
// a name fit for an XML comment: letters, digits and a few safe marks, the rest as '_'
std::string xml_comment_safe(const std::string& in) {
  std::string out = in;
  for (char& ch : out)
    if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '.' && ch != '_' && ch != ' ')
      ch = '_';
  return out;
}
std::string vec(const Vec3& v) { return num(v.x()) + " " + num(v.y()) + " " + num(v.z()); }
// MuJoCo quaternion (w x y z) of a rotation matrix whose columns are the frame's axes
std::string quat(const Mat3& r) {
  const Eigen::Quaterniond q(r);
  return num(q.w()) + " " + num(q.x()) + " " + num(q.y()) + " " + num(q.z());
}

// one static box: centre, axes (columns: radial, tangential, axial) and half-sizes
struct Box {
  Vec3 centre;
  Mat3 axes;
  Vec3 half;
  // the face's sector around its piece's axis (for the one-face contact filter)
  Vec3 radial = Vec3::Zero();      // unit, from the axis to the face's centre line
  Vec3 axis_point = Vec3::Zero();  // [m] a point on the piece's axis
  Vec3 axis_dir = Vec3::Zero();    // unit axis
  double cos_half_sector = 0.0;    // cos(pi / sides)
};

// a convex wall piece: a straight centerline run [a, b] with linearly varying radius
struct Piece {
  Vec3 a, b;
  double ra = 0.0, rb = 0.0;                          // [m] lumen radius at a and b
  Vec3 t_prev = Vec3::Zero(), t_next = Vec3::Zero();  // neighbours' tangents, 0 at branch ends
};

// splits each branch into pieces: consecutive collinear segments whose radius keeps its slope
// are merged, so that a straight run is one seamless piece (seams make capsules chatter)
std::vector<Piece> calc_pieces(const Branch& br) {
  std::vector<Piece> out;
  const auto& p = br.points;
  for (std::size_t i = 0; i + 1 < p.size(); ++i) {
    const Vec3 d = p[i + 1] - p[i];
    const double len = d.norm();
    const double slope = (br.radius[i + 1] - br.radius[i]) / len;
    if (!out.empty()) {
      Piece& last = out.back();
      const Vec3 dl = last.b - last.a;
      const double slope_last = (last.rb - last.ra) / dl.norm();
      if (dl.normalized().dot(d / len) > 1.0 - 1e-10 && std::abs(slope - slope_last) < 1e-9) {
        last.b = p[i + 1];
        last.rb = br.radius[i + 1];
        continue;
      }
    }
    out.push_back(
        Piece{p[i], p[i + 1], br.radius[i], br.radius[i + 1], Vec3::Zero(), Vec3::Zero()});
  }
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (i > 0) out[i].t_prev = (out[i - 1].b - out[i - 1].a).normalized();
    if (i + 1 < out.size()) out[i].t_next = (out[i + 1].b - out[i + 1].a).normalized();
  }
  return out;
}

// how far a box must reach past a joint with the neighbouring piece so that the outside of the
// turn has no gap: rho tan(turn/2), rho = the box's largest distance on the outside of the turn
double calc_joint_extension(const Vec3& t, const Vec3& t_other, const Vec3& u, const Vec3& v,
                            double apothem, double thickness, double half_width) {
  if (t_other.squaredNorm() == 0.0) return 0.0;
  const double c = std::clamp(t.dot(t_other), -1.0, 1.0);
  const double turn = std::acos(c);
  if (turn < 1e-9) return 0.0;
  Vec3 bend = t_other - c * t;  // toward the inside of the turn (either end: same side)
  bend.normalize();
  const double rho =
      std::max(0.0, -u.dot(bend)) * (apothem + thickness) + std::abs(v.dot(bend)) * half_width;
  return rho * std::tan(0.5 * turn);
}

// the ring of `sides` boxes of one layer around a piece; the boxes' inner faces form a polygon
// with apothem radius + offset (a cone when the radius varies)
std::vector<Box> calc_ring(const Piece& pc, int sides, double offset, double thickness) {
  std::vector<Box> out;
  const Vec3 axis = pc.b - pc.a;
  const double len = axis.norm();
  const Vec3 t = axis / len;
  const Vec3 e1 = any_orthogonal(t);
  const Vec3 e2 = t.cross(e1);
  const double ra = pc.ra + offset, rb = pc.rb + offset;
  const double slope = (rb - ra) / len;
  const double r_max = std::max(ra, rb);
  // wide enough that neighbouring boxes meet at the outer face too (no wedge gaps)
  const double half_width = (r_max + thickness) * std::tan(kPi / sides) * 1.02;
  for (int k = 0; k < sides; ++k) {
    const double phi = 2.0 * kPi * k / sides;
    const Vec3 u = std::cos(phi) * e1 + std::sin(phi) * e2;  // radial
    const Vec3 v = t.cross(u);                               // tangential
    const Vec3 g = (t + slope * u).normalized();             // along the cone's generator
    const Vec3 n = (u - slope * t).normalized();             // outward normal of the face
    const double e_start = calc_joint_extension(t, pc.t_prev, u, v, r_max, thickness, half_width);
    const double e_end = calc_joint_extension(t, pc.t_next, u, v, r_max, thickness, half_width);
    const Vec3 face_a = pc.a + ra * u, face_b = pc.b + rb * u;
    const double glen = (face_b - face_a).norm();
    Box bx;
    bx.centre = 0.5 * (face_a + face_b) + 0.5 * thickness * n + 0.5 * (e_end - e_start) * g;
    bx.axes.col(0) = n;
    bx.axes.col(1) = v;
    bx.axes.col(2) = g;
    bx.half = Vec3(0.5 * thickness, half_width, 0.5 * glen + 0.5 * (e_start + e_end));
    bx.radial = u;
    bx.axis_point = pc.a;
    bx.axis_dir = t;
    bx.cos_half_sector = std::cos(kPi / sides);
    out.push_back(bx);
  }
  return out;
}

struct AABB {
  Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
  void add(const Box& b) {
    for (int c = 0; c < 8; ++c) {
      const Vec3 s((c & 1) ? 1 : -1, (c & 2) ? 1 : -1, (c & 4) ? 1 : -1);
      const Vec3 p = b.centre + b.axes * s.cwiseProduct(b.half);
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  }
  bool overlaps(const AABB& o, double margin) const {
    return (lo.array() - margin <= o.hi.array()).all() &&
           (o.lo.array() - margin <= hi.array()).all();
  }
};

// one static body of the wall (a ring of one piece, both layers, or the sheath)
struct WallBody {
  std::string name;
  Vec3 pos;
  std::string geoms;
  AABB box;
};

void add_boxes(WallBody& wb, const std::vector<Box>& boxes, const std::string& prefix,
               const Lumen* drop_inside, bool sector_user, const std::string& solref = "") {
  int k = 0;
  for (const Box& bx : boxes) {
    // a box whose inner face lies inside the lumen (another branch at a bifurcation) would block
    // it: leave it out
    if (drop_inside != nullptr) {
      const Vec3 probe = bx.centre - bx.axes.col(0) * (bx.half.x() - 2.0e-4);
      if (drop_inside->query(probe).clearance > 1.0e-4) continue;
    }
    wb.geoms += "      <geom name=\"" + prefix + std::to_string(k++) + "\" class=\"" +
                prefix.substr(0, prefix.find('_')) + "\" type=\"box\" size=\"" + vec(bx.half) +
                "\" pos=\"" + vec(bx.centre - wb.pos) + "\" quat=\"" + quat(bx.axes) + "\"" +
                (sector_user ? " user=\"" + vec(bx.radial) + " " + vec(bx.axis_point) + " " +
                                   vec(bx.axis_dir) + " " + num(bx.cos_half_sector) + "\""
                             : std::string()) +
                (solref.empty() ? std::string() : " solref=\"" + solref + "\"") + "/>\n";
    wb.box.add(bx);
  }
}

}  // namespace

std::string MjcfFiles::joined() const {
  std::string out = main;
  for (const MjcfFile& f : includes) out += "<!-- included file " + f.name + " -->\n" + f.text;
  return out;
}

GeomKind geom_kind_from_name(const char* name) noexcept {
  if (name == nullptr) return GeomKind::kOther;
  if (std::strncmp(name, "wire", 4) == 0) return GeomKind::kWire;
  if (std::strncmp(name, "soft", 4) == 0) return GeomKind::kSoftWall;
  if (std::strncmp(name, "stiff", 5) == 0) return GeomKind::kStiffWall;
  if (std::strncmp(name, "sheath", 6) == 0) return GeomKind::kSheath;
  return GeomKind::kOther;
}

ChainLayout calc_layout(const Model& m, const ReferenceOptions& opt, double max_insertion) {
  require(opt.n_segments >= 2 && opt.n_segments <= kMaxSegments,
          "n_segments = " + std::to_string(opt.n_segments) + " must be in [2, " +
              std::to_string(kMaxSegments) +
              "] (one body per capsule; the step cost grows as N^2-N^3)");
  require(opt.wall_sides >= 6 && opt.wall_sides <= 64,
          "wall_sides = " + std::to_string(opt.wall_sides) + " must be in [6, 64]");
  require(std::isfinite(opt.sheath_margin) && opt.sheath_margin >= 0.0,
          "sheath_margin = " + num(opt.sheath_margin) + " m must be >= 0");
  require(std::isfinite(opt.sheath_stiffness) && opt.sheath_stiffness > 0.0,
          "sheath_stiffness = " + num(opt.sheath_stiffness) + " N/m^2 must be > 0");
  require(std::isfinite(opt.sheath_clearance) && opt.sheath_clearance > 0.0,
          "sheath_clearance = " + num(opt.sheath_clearance) + " m must be > 0");
  require(std::isfinite(opt.armature_time) && opt.armature_time >= 0.0,
          "armature_time = " + num(opt.armature_time) + " s must be >= 0");
  require(std::isfinite(opt.impratio) && opt.impratio >= 1.0,
          "impratio = " + num(opt.impratio) + " must be >= 1");
  require(opt.solver_iterations >= 1, "solver_iterations must be >= 1");
  require(std::isfinite(max_insertion) && max_insertion >= 0.0,
          "largest insertion = " + num(max_insertion) + " m must be finite and >= 0");
  require(m.spec.dt > 0.0 && std::isfinite(m.spec.dt), "model dt must be > 0 (use build_model)");
  if (opt.with_wall) {
    require(m.spec.lumen != nullptr, "the model has no vessel lumen");
    require(dynamic_cast<const TubeLumen*>(m.spec.lumen.get()) != nullptr ||
                dynamic_cast<const BendLumen*>(m.spec.lumen.get()) != nullptr,
            "only procedural (tube) lumens can be rebuilt in MuJoCo; mesh/CT lumens are out of "
            "scope of the reference engine");
  }

  const InstrumentParams& ip = m.spec.instrument;
  const CollisionParams& col = m.spec.forces.collision;
  ChainLayout c;
  c.n_segments = opt.n_segments;
  c.chain_length = opt.chain_length > 0.0 ? opt.chain_length : max_insertion + opt.sheath_margin;
  require(std::isfinite(c.chain_length) && c.chain_length > 0.0,
          "chain length = " + num(c.chain_length) + " m must be > 0");
  require(c.chain_length >= max_insertion,
          "chain length = " + num(c.chain_length) + " m is shorter than the largest insertion " +
              num(max_insertion) + " m: the driven end would enter the vessel");
  c.segment_length = c.chain_length / c.n_segments;
  c.segment_mass = ip.density * ip.area() * c.segment_length;
  require(c.segment_mass > 0.0 && std::isfinite(c.segment_mass),
          "segment mass = " + num(c.segment_mass) + " kg must be > 0");
  // contact element: the paper's element K = E S / X (eq. 2, S = pi r^2) covers a rod length 2r,
  // so a capsule of length l carries K l / (2 r), as a node of our engine does (docs/physics.md);
  // X is the wall thickness at the access (the phantoms have one thickness)
  double x_wall = 0.4e-3;
  if (m.spec.lumen && !m.spec.lumen->centerline().branches.empty() &&
      !m.spec.lumen->centerline().branches[0].wall_thickness.empty())
    x_wall = m.spec.lumen->centerline().branches[0].wall_thickness[0];
  const double k_paper = calc_wall_stiffness(col.wall_modulus, kPi * ip.radius * ip.radius, x_wall);
  c.k_soft = k_paper * c.segment_length / (2.0 * ip.radius);
  c.d_soft = col.damping_ratio * 2.0 * std::sqrt(c.k_soft * c.segment_mass);
  // beyond max_deformation our engine's slope becomes stiff_wall_stiffness l; contacts add, so
  // the second layer carries the difference (none when the "stiff" wall is softer)
  c.k_stiff = std::max(0.0, col.stiff_wall_stiffness * c.segment_length - c.k_soft);
  c.d_stiff = col.damping_ratio * 2.0 * std::sqrt(c.k_stiff * c.segment_mass);
  c.impedance = 0.9;
  c.inv_weight = 1.0 / c.segment_mass;
  c.direction = m.spec.access.direction.normalized();
  c.access = m.spec.access.point;
  return c;
}

MjcfFiles make_mjcf(const Model& m, const ReferenceOptions& opt, const ChainLayout& c) {
  const InstrumentParams& ip = m.spec.instrument;
  const double r = ip.radius;
  const double l = c.segment_length;
  const double mu = m.spec.forces.friction.mu;
  const double max_def = m.spec.forces.collision.max_deformation;
  const int n = c.n_segments;

  // MuJoCo's static contact force is K_mj r / ((1 - d) A), A = body_invweight0 of the capsule
  // (measured; docs/reference-engine.md): solref = -(K, D) (1 - d) A gives K and D in N/m, N s/m
  // a capsule lying on a box face touches it with both end caps (two contacts), and each joint
  // of a chain lying on the wall is touched by the two capsules that share it: each contact
  // carries half of the element's K and D
  const double scale = (1.0 - c.impedance) * c.inv_weight / kContactsPerElement;
  const std::string imp = num(c.impedance) + " " + num(c.impedance) + " 0.001";
  const std::string condim = mu > 0.0 ? "3" : "1";
  const std::string fric = num(mu) + " 0 0";

  // joint stiffness: bending EI/l and torsion GJ/l per joint; the first joint (at the driven
  // end) lumps half a segment of rod, so 2 EI / l (this makes the cantilever exact to O(1/N^2))
  const double k_bend = ip.bending_stiffness() / l;
  const double k_twist = ip.torsional_stiffness() / l;
  const double tau = opt.armature_time;
  const double beta = m.spec.stiffness_damping;
  const double alpha = m.spec.mass_damping;
  auto joint_attrs = [&](double k) {
    // Rayleigh damping beta k, plus the mass damping alpha applied to the armature (the
    // artificial inertia that the armature adds is damped like the rod's mass)
    const double arm = k * tau * tau;
    return "stiffness=\"" + num(k) + "\" damping=\"" + num(beta * k + alpha * arm) +
           "\" armature=\"" + num(arm) + "\"";
  };

  // frame of the chain: local x along the access direction
  Mat3 rot;
  rot.col(0) = c.direction;
  rot.col(1) = any_orthogonal(c.direction);
  rot.col(2) = c.direction.cross(rot.col(1));
  const Vec3 p_driver = c.access - c.chain_length * c.direction;

  // the wall: one static body per piece (soft layer at the lumen radius, stiff layer offset out
  // by max_deformation), and the sheath
  std::vector<WallBody> bodies;
  if (opt.with_wall) {
    const Lumen& lumen = *m.spec.lumen;
    const double t_soft = std::max(2.0e-3, 2.0 * (max_def + 0.5e-3 - r) + 2.0e-3);
    const double t_stiff = 2.0e-3 + r;
    const auto& branches = lumen.centerline().branches;
    for (std::size_t bi = 0; bi < branches.size(); ++bi) {
      const std::vector<Piece> pieces = calc_pieces(branches[bi]);
      for (std::size_t pi = 0; pi < pieces.size(); ++pi) {
        WallBody wb;
        wb.name = "ring_" + std::to_string(bi) + "_" + std::to_string(pi);
        wb.pos = 0.5 * (pieces[pi].a + pieces[pi].b);
        const std::string tag = std::to_string(bi) + "_" + std::to_string(pi) + "_";
        const Lumen* drop = branches.size() > 1 ? &lumen : nullptr;
        // a capsule lying on a piece shorter than itself (the finely sampled arc of a bend)
        // touches several pieces, each with its two contacts: a piece carries the stiffness of
        // the rod length it holds, so its contacts get K and D scaled by piece length / l
        const double share =
            opt.scale_short_pieces
                ? std::min(1.0, (pieces[pi].b - pieces[pi].a).norm() / c.segment_length)
                : 1.0;
        auto solref_of = [&](double k, double d) {
          return share < 1.0 ? num(-k * scale * share) + " " + num(-d * scale * share)
                             : std::string();
        };
        add_boxes(wb, calc_ring(pieces[pi], opt.wall_sides, 0.0, t_soft), "soft_" + tag, drop,
                  opt.one_face_per_capsule, solref_of(c.k_soft, c.d_soft));
        if (c.k_stiff > 0.0)
          add_boxes(wb, calc_ring(pieces[pi], opt.wall_sides, max_def, t_stiff), "stiff_" + tag,
                    drop, opt.one_face_per_capsule, solref_of(c.k_stiff, c.d_stiff));
        if (!wb.geoms.empty()) bodies.push_back(std::move(wb));
      }
    }
    Piece sh;
    sh.a = c.access - (c.chain_length + 2.0 * l) * c.direction;
    sh.b = c.access;
    sh.ra = sh.rb = r + opt.sheath_clearance;
    WallBody wb;
    wb.name = "sheath";
    wb.pos = 0.5 * (sh.a + sh.b);
    add_boxes(wb, calc_ring(sh, 8, 0.0, 2.0e-3), "sheath_", nullptr, false);
    bodies.push_back(std::move(wb));
  }

  // the sheath: our engine's is rigid; as stiff as the options say, at least 10 K
  const double k_sheath = std::max(10.0 * c.k_soft, opt.sheath_stiffness * c.segment_length);
  const double d_sheath = 2.0 * std::sqrt(k_sheath * c.segment_mass);

  // contact buffer sizes: a capsule pressing into a polygonal wall touches a few boxes per layer
  const int ncon = 16 * n + 64;
  std::ostringstream x;
  x << "<mujoco model=\"angioforce-reference\">\n"
    << "  <!-- generated by af::build_mjcf for scenario '" << xml_comment_safe(m.spec.name)
    << "'; at load every capsule's body_invweight0 is set to " << num(c.inv_weight)
    << " 1/kg (= 1/segment mass) so that the negative solref below means N/m and N s/m,\n"
    << "       halved per contact (two contacts per capsule element); per capsule:\n"
    << "       soft wall K = " << num(c.k_soft) << " N/m, D = " << num(c.d_soft)
    << " N s/m; stiff wall (beyond " << num(max_def) << " m) K = " << num(c.k_stiff)
    << " N/m, D = " << num(c.d_stiff) << " N s/m -->\n"
    << "  <compiler angle=\"radian\"/>\n"
    << "  <option timestep=\"" << num(m.spec.dt) << "\" gravity=\"0 0 " << num(-m.spec.gravity)
    << "\" integrator=\"Euler\" solver=\"" << (opt.newton_solver ? "Newton" : "CG")
    << "\" iterations=\"" << opt.solver_iterations << "\" tolerance=\"1e-10\" cone=\""
    << (opt.elliptic_cone ? "elliptic" : "pyramidal") << "\" impratio=\"" << num(opt.impratio)
    << "\" jacobian=\"dense\"/>\n"
    << "  <size nconmax=\"" << ncon << "\" njmax=\"" << 4 * ncon + 16 << "\""
    << (opt.one_face_per_capsule ? " nuser_geom=\"" + std::to_string(kSectorUserSize) + "\""
                                 : std::string())
    << "/>\n"
    << "  <default>\n"
    << "    <geom contype=\"0\" conaffinity=\"0\" rgba=\"0.8 0.3 0.3 0.3\"/>\n"
    << "    <default class=\"soft\"><geom conaffinity=\"1\" priority=\"1\" condim=\"" << condim
    << "\" friction=\"" << fric << "\" solref=\"" << num(-c.k_soft * scale) << " "
    << num(-c.d_soft * scale) << "\" solimp=\"" << imp << "\"/></default>\n"
    << (c.k_stiff > 0.0
            ? "    <default class=\"stiff\"><geom conaffinity=\"1\" priority=\"1\" condim=\"" +
                  condim + "\" friction=\"" + fric + "\" solref=\"" + num(-c.k_stiff * scale) +
                  " " + num(-c.d_stiff * scale) + "\" solimp=\"" + imp + "\"/></default>\n"
            : std::string())
    << "    <default class=\"sheath\"><geom conaffinity=\"1\" priority=\"1\" condim=\"1\" "
    << "friction=\"0 0 0\" solref=\"" << num(-k_sheath * scale) << " " << num(-d_sheath * scale)
    << "\" solimp=\"" << imp << "\"/></default>\n"
    << "  </default>\n"
    << "  <worldbody>\n";
  for (const WallBody& wb : bodies)
    x << "    <body name=\"" << wb.name << "\" pos=\"" << vec(wb.pos) << "\">\n"
      << wb.geoms << "    </body>\n";

  // the driven end: slide along the access direction and roll about it; no geom (a body whose
  // normal motion is locked by the slide must not collide: MuJoCo notes)
  x << "    <body name=\"driver\" pos=\"" << vec(p_driver) << "\" quat=\"" << quat(rot) << "\">\n"
    << "      <joint name=\"insert\" type=\"slide\" axis=\"1 0 0\"/>\n"
    << "      <joint name=\"roll\" type=\"hinge\" axis=\"1 0 0\"/>\n"
    << "      <inertial pos=\"0 0 0\" mass=\"" << num(c.segment_mass) << "\" diaginertia=\""
    << vec(Vec3::Constant(c.segment_mass * l * l)) << "\"/>\n";
  // the chain, one nested body per capsule; the MJCF parser refuses nesting deeper than 100,
  // so every kChunkSegments capsules continue in an <include>d file (spliced in after parsing)
  std::vector<MjcfFile> chunks;
  auto write_chain = [&](std::ostringstream& out, int first, int last, std::string indent) {
    for (int i = first; i < last; ++i) {
      const double kb = i == 0 ? 2.0 * k_bend : k_bend;
      out << indent << "<body name=\"seg" << i << "\" pos=\"" << (i == 0 ? 0.0 : l) << " 0 0\">\n"
          << indent << "  <joint name=\"bend_y" << i << "\" type=\"hinge\" axis=\"0 1 0\" "
          << joint_attrs(kb) << "/>\n"
          << indent << "  <joint name=\"bend_z" << i << "\" type=\"hinge\" axis=\"0 0 1\" "
          << joint_attrs(kb) << "/>\n"
          << indent << "  <joint name=\"twist" << i << "\" type=\"hinge\" axis=\"1 0 0\" "
          << joint_attrs(k_twist) << "/>\n"
          << indent << "  <geom name=\"wire" << i << "\" type=\"capsule\" fromto=\"0 0 0 " << num(l)
          << " 0 0\" size=\"" << num(r) << "\" mass=\"" << num(c.segment_mass)
          << "\" contype=\"1\" conaffinity=\"0\" rgba=\"0.2 0.4 0.9 1\"/>\n";
      if (i == n - 1) out << indent << "  <site name=\"tip\" pos=\"" << num(l) << " 0 0\"/>\n";
      indent += "  ";
    }
    if (last < n) {
      const std::string name = "chain_" + std::to_string(last) + ".xml";
      out << indent << "<include file=\"" << name << "\"/>\n";
      chunks.push_back(MjcfFile{name, std::string()});
    }
    for (int i = last - 1; i >= first; --i) {
      indent.resize(indent.size() - 2);
      out << indent << "</body>\n";
    }
  };
  write_chain(x, 0, std::min(n, kChunkSegments), "      ");
  x << "    </body>\n  </worldbody>\n";
  for (int first = kChunkSegments; first < n; first += kChunkSegments) {
    std::ostringstream cx;
    cx << "<mujoco>\n";
    const std::size_t slot = chunks.size() - 1;
    write_chain(cx, first, std::min(n, first + kChunkSegments), "  ");
    cx << "</mujoco>\n";
    chunks[slot].text = cx.str();
  }

  // static wall bodies never collide with each other, but MuJoCo 2.2 would still test all geom
  // pairs of overlapping static bodies: exclude them body by body
  std::ostringstream ex;
  for (std::size_t i = 0; i < bodies.size(); ++i)
    for (std::size_t j = i + 1; j < bodies.size(); ++j)
      if (bodies[i].box.overlaps(bodies[j].box, 1e-3))
        ex << "    <exclude body1=\"" << bodies[i].name << "\" body2=\"" << bodies[j].name
           << "\"/>\n";
  if (!ex.str().empty()) x << "  <contact>\n" << ex.str() << "  </contact>\n";

  // the trajectory drives the slide and the roll through joint equalities whose targets
  // (polycoef[0]) are set every step: their forces are the proximal reaction force and torque
  const std::string eq_ref = num(2.0 * m.spec.dt) + " 1";
  x << "  <equality>\n"
    << "    <joint name=\"drive_insert\" joint1=\"insert\" polycoef=\"0 0 0 0 0\" solref=\""
    << eq_ref << "\" solimp=\"0.99 0.99 0.001\"/>\n"
    << "    <joint name=\"drive_roll\" joint1=\"roll\" polycoef=\"0 0 0 0 0\" solref=\"" << eq_ref
    << "\" solimp=\"0.99 0.99 0.001\"/>\n";
  // the clamp at the access point (the sheath's; none without the wall): every joint of the
  // chain has an equality holding it at 0, switched on while the joint lies behind the access
  // point (reference.cpp)
  if (opt.clamp_at_access && opt.with_wall)
    for (int i = 0; i < n; ++i)
      for (const char* j : {"bend_y", "bend_z", "twist"})
        x << "    <joint name=\"clamp_" << j << i << "\" joint1=\"" << j << i
          << "\" polycoef=\"0 0 0 0 0\" active=\"false\" solref=\"" << eq_ref
          << "\" solimp=\"0.99 0.99 0.001\"/>\n";
  x << "  </equality>\n"
    << "</mujoco>\n";
  MjcfFiles files;
  files.main = x.str();
  files.includes = std::move(chunks);
  return files;
}

}  // namespace af::reference_detail

// The reference simulation: compiles the MJCF of mjcf.cpp with MuJoCo 2.2, drives the slide and
// roll joints along the trajectory and measures contact and proximal forces every step.
#include "angioforce/reference/reference.hpp"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <stdexcept>

#include "angioforce/sim/simulate.hpp"
#include "mjcf.hpp"

namespace af {
namespace {

using reference_detail::GeomKind;

// MuJoCo reports fatal errors through a process-wide hook that must not return; by default it
// prints and calls exit(). We turn them into exceptions (x86-64 Linux unwinds through C frames)
// and keep warnings silent: the library never prints, divergence is checked from mjData.
// MuJoCo's contact filter, replaced by one that keeps its contype/conaffinity rule and lets a
// capsule touch a wall face only when the capsule's centre lies in that face's angular sector
// around its piece's axis (the sector data sit in geom_user; geoms without it are not
// filtered). Stateless: it reads only the model and the positions of this step.
int one_face_filter(const mjModel* m, mjData* d, int g1, int g2) {
  if (!((m->geom_contype[g1] & m->geom_conaffinity[g2]) ||
        (m->geom_contype[g2] & m->geom_conaffinity[g1])))
    return 1;
  const int nu = m->nuser_geom;
  if (nu < reference_detail::kSectorUserSize) return 0;
  for (int pass = 0; pass < 2; ++pass) {
    const int face = pass == 0 ? g1 : g2;
    const int other = pass == 0 ? g2 : g1;
    const mjtNum* u = m->geom_user + static_cast<std::ptrdiff_t>(nu) * face;
    if (!(u[9] > 0.0)) continue;
    const Vec3 radial(u[0], u[1], u[2]), a(u[3], u[4], u[5]), t(u[6], u[7], u[8]);
    const Vec3 p(d->geom_xpos[3 * other], d->geom_xpos[3 * other + 1], d->geom_xpos[3 * other + 2]);
    Vec3 q = p - a;
    q -= q.dot(t) * t;
    const double len = q.norm();
    // a hair of overlap at the sector edges, so that no centre falls between two sectors
    return radial.dot(q) >= (u[9] - 1e-9) * len ? 0 : 1;
  }
  return 0;
}

void install_mujoco_hooks() {
  static std::once_flag once;
  std::call_once(once, [] {
    mjcb_contactfilter = one_face_filter;
    mju_user_error = [](const char* msg) {
      throw std::runtime_error(std::string("MuJoCo: ") + msg);
    };
    mju_user_warning = [](const char*) {};
  });
}

struct ModelDeleter {
  void operator()(mjModel* p) const noexcept { mj_deleteModel(p); }
};
struct DataDeleter {
  void operator()(mjData* p) const noexcept { mj_deleteData(p); }
};
struct VfsDeleter {
  void operator()(mjVFS* p) const noexcept {
    mj_deleteVFS(p);
    delete p;
  }
};

double max_insertion_of(const Trajectory& traj) {
  double mx = 0.0;
  for (double q : traj.insertion) mx = std::max(mx, q);
  return mx;
}

}  // namespace

struct ReferenceSim::Impl {
  reference_detail::ChainLayout layout;
  std::string xml;
  std::unique_ptr<mjModel, ModelDeleter> model;
  std::unique_ptr<mjData, DataDeleter> data;
  double max_deformation = 0.0;  // [m]
  double mass_damping = 0.0;     // [1/s]
  std::vector<GeomKind> geom_kind;
  std::vector<int> wire_body;     // body id of capsule i
  std::vector<int> body_segment;  // segment index of a body, -1 if not a capsule
  std::vector<char> touched;      // per segment, scratch
  bool by_rod_length = true;
  std::vector<int> clamp_eq;  // first of the three clamp equalities of capsule i, or -1
  bool ease_reentry = true;
  std::vector<char> was_behind;  // per capsule: its joints lay behind the access point last step
  // per capsule and clamp equality (bend_y, bend_z, twist): [rad] joint angle when it last
  // re-entered the sheath, the clamp's target at the access point (0: never re-entered)
  std::vector<std::array<double, 3>> entry_angle;
  std::vector<int> wire_geom;   // geom id of capsule i
  std::vector<int> cell_order;  // scratch: contact indices of one capsule and layer
  int slide_qpos = 0, roll_qpos = 0, tip_site = 0;
  Vec3 tip_force = Vec3::Zero();
  int bad_qacc_seen = 0;
  // [N m s/rad] per dof: joint damping applied explicitly (empty: MuJoCo's implicit damping)
  std::vector<double> dof_damping;

  /// Calls fn(contact, force[6] in the contact frame (normal first), wire segment or -1, stiff
  /// wall?, depth [m]) for each contact of the wire with a wall; sheath contacts are skipped.
  template <class Fn>
  void for_each_wall_contact(Fn&& fn) const {
    const mjModel* mm = model.get();
    mjData* d = data.get();
    for (int ci = 0; ci < d->ncon; ++ci) {
      const mjContact& con = d->contact[ci];
      const GeomKind k1 = geom_kind[static_cast<std::size_t>(con.geom1)];
      const GeomKind k2 = geom_kind[static_cast<std::size_t>(con.geom2)];
      const GeomKind wall = k1 == GeomKind::kWire ? k2 : k1;
      const int wire = k1 == GeomKind::kWire ? con.geom1 : con.geom2;
      if (wall != GeomKind::kSoftWall && wall != GeomKind::kStiffWall) continue;
      mjtNum f[6];
      mj_contactForce(mm, d, ci, f);
      const bool stiff = wall == GeomKind::kStiffWall;
      fn(con, f, body_segment[static_cast<std::size_t>(mm->geom_bodyid[wire])], stiff,
         -con.dist + (stiff ? max_deformation : 0.0));
    }
  }
};

ReferenceSim::ReferenceSim(const Model& m, const ReferenceOptions& opt, double max_insertion,
                           double initial_insertion)
    : impl_(std::make_unique<Impl>()) {
  install_mujoco_hooks();
  Impl& s = *impl_;
  s.layout = reference_detail::calc_layout(m, opt, std::max(max_insertion, initial_insertion));
  const reference_detail::MjcfFiles files = reference_detail::make_mjcf(m, opt, s.layout);
  s.xml = files.joined();
  s.max_deformation = m.spec.forces.collision.max_deformation;
  s.mass_damping = m.spec.mass_damping;

  // compile from memory through a virtual file system
  std::unique_ptr<mjVFS, VfsDeleter> vfs(new mjVFS);
  mj_defaultVFS(vfs.get());
  const char* fname = "angioforce-reference.xml";
  auto add_file = [&](const std::string& name, const std::string& text) {
    if (mj_makeEmptyFileVFS(vfs.get(), name.c_str(), static_cast<int>(text.size())) != 0)
      throw std::runtime_error("reference: MuJoCo virtual file system refused " + name);
    const int fi = mj_findFileVFS(vfs.get(), name.c_str());
    std::memcpy(vfs->filedata[fi], text.data(), text.size());
  };
  add_file(fname, files.main);
  for (const reference_detail::MjcfFile& f : files.includes) add_file(f.name, f.text);
  char err[1000] = "";
  s.model.reset(mj_loadXML(fname, vfs.get(), err, sizeof err));
  if (!s.model) throw std::runtime_error(std::string("reference: MuJoCo compile error: ") + err);
  mjModel* mm = s.model.get();

  // classify geoms and bodies; give every capsule the same body_invweight0 (the A of the
  // solref mapping, see mjcf.cpp)
  s.geom_kind.resize(static_cast<std::size_t>(mm->ngeom));
  for (int g = 0; g < mm->ngeom; ++g)
    s.geom_kind[static_cast<std::size_t>(g)] =
        reference_detail::geom_kind_from_name(mj_id2name(mm, mjOBJ_GEOM, g));
  s.body_segment.assign(static_cast<std::size_t>(mm->nbody), -1);
  for (int i = 0; i < s.layout.n_segments; ++i) {
    const std::string name = "seg" + std::to_string(i);
    const int b = mj_name2id(mm, mjOBJ_BODY, name.c_str());
    s.wire_body.push_back(b);
    s.body_segment[static_cast<std::size_t>(b)] = i;
    mm->body_invweight0[2 * b] = s.layout.inv_weight;
  }
  s.touched.assign(static_cast<std::size_t>(s.layout.n_segments), 0);
  s.by_rod_length = opt.contacts_by_rod_length;
  s.clamp_eq.assign(static_cast<std::size_t>(s.layout.n_segments), -1);
  if (opt.clamp_at_access)
    for (int i = 0; i < s.layout.n_segments; ++i) {
      const std::string name = "clamp_bend_y" + std::to_string(i);
      s.clamp_eq[static_cast<std::size_t>(i)] = mj_name2id(mm, mjOBJ_EQUALITY, name.c_str());
    }
  // the chain starts straight: a joint behind the access point has nothing to ease in
  s.ease_reentry = opt.ease_reentry;
  s.was_behind.assign(static_cast<std::size_t>(s.layout.n_segments), 1);
  s.entry_angle.assign(static_cast<std::size_t>(s.layout.n_segments), {0.0, 0.0, 0.0});
  for (int i = 0; i < s.layout.n_segments; ++i) {
    const std::string name = "wire" + std::to_string(i);
    s.wire_geom.push_back(mj_name2id(mm, mjOBJ_GEOM, name.c_str()));
  }
  s.slide_qpos = mm->jnt_qposadr[mj_name2id(mm, mjOBJ_JOINT, "insert")];
  s.roll_qpos = mm->jnt_qposadr[mj_name2id(mm, mjOBJ_JOINT, "roll")];
  s.tip_site = mj_name2id(mm, mjOBJ_SITE, "tip");

  // joint damping: explicit unless asked for MuJoCo's implicit one (its second factorization of
  // the dense chain mass matrix every step; docs/reference-engine.md "Cost of a step")
  if (!opt.implicit_damping) {
    s.dof_damping.assign(mm->dof_damping, mm->dof_damping + mm->nv);
    std::fill(mm->dof_damping, mm->dof_damping + mm->nv, 0.0);
  }

  s.data.reset(mj_makeData(mm));
  if (!s.data) throw std::runtime_error("reference: MuJoCo could not allocate mjData");
  s.data->qpos[s.slide_qpos] = initial_insertion;
  mm->eq_data[0] = initial_insertion;
  mj_forward(mm, s.data.get());
}

ReferenceSim::~ReferenceSim() = default;

void ReferenceSim::set_tip_force(const Vec3& f_W) { impl_->tip_force = f_W; }

double ReferenceSim::time() const noexcept { return impl_->data->time; }
int ReferenceSim::n_segments() const noexcept { return impl_->layout.n_segments; }
double ReferenceSim::segment_length() const noexcept { return impl_->layout.segment_length; }
double ReferenceSim::chain_length() const noexcept { return impl_->layout.chain_length; }
const std::string& ReferenceSim::mjcf() const noexcept { return impl_->xml; }

std::vector<Vec3> ReferenceSim::capsule_centres() const {
  std::vector<Vec3> out;
  for (int b : impl_->wire_body) {
    const mjtNum* p = impl_->data->xipos + 3 * b;
    out.emplace_back(p[0], p[1], p[2]);
  }
  return out;
}

Vec3 ReferenceSim::tip_position() const {
  const mjtNum* p = impl_->data->site_xpos + 3 * impl_->tip_site;
  return {p[0], p[1], p[2]};
}

std::vector<ReferenceContact> ReferenceSim::contacts() const {
  const Impl& s = *impl_;
  std::vector<ReferenceContact> out;
  s.for_each_wall_contact(
      [&](const mjContact& con, const mjtNum* f, int seg, bool stiff, double depth) {
        ReferenceContact c;
        c.segment = seg;
        c.position = Vec3(con.pos[0], con.pos[1], con.pos[2]);
        c.normal = Vec3(con.frame[0], con.frame[1], con.frame[2]);
        c.stiff = stiff;
        c.depth = depth;
        c.normal_force = std::abs(f[0]);
        c.friction_force = con.dim >= 3 ? std::hypot(f[1], f[2]) : 0.0;
        out.push_back(c);
      });
  return out;
}

namespace {

// Each wall contact of capsule i carries the wall stiffness of the rod length it stands for:
// the contacts of one capsule on one wall layer are ordered by where their points project onto
// the capsule's axis, t in [0, l]; contact j gets the cell between the midpoints to its
// neighbours, at most l/2 to either side of its own t and clipped to [0, l], and K and D of
// the layer scaled by cell / l (docs/reference-engine.md "Contacts by rod length"). Two end
// contacts of a capsule lying on a long face get l/2 each (the fixed mapping's K/2); the many
// contacts of a capsule on the short pieces of a bend's arc share l instead of each taking
// K/2, and the end caps reaching a neighbour's pieces add nothing there.
void set_contact_stiffness(const mjModel* mm, mjData* d, const reference_detail::ChainLayout& lay,
                           const std::vector<GeomKind>& kind, const std::vector<int>& body_segment,
                           const std::vector<int>& wire_geom, std::vector<int>& order) {
  const double l = lay.segment_length;
  const double scale = (1.0 - lay.impedance) * lay.inv_weight;
  // projection of contact ci onto its capsule's axis, [m] from the capsule's start
  auto t_of = [&](int ci, int g) {
    const mjContact& con = d->contact[ci];
    const mjtNum* c = d->geom_xpos + 3 * g;
    const mjtNum* r = d->geom_xmat + 9 * g;  // row-major: column 2 is the capsule's axis
    double t = 0.0;
    for (int k = 0; k < 3; ++k) t += (con.pos[k] - c[k]) * r[3 * k + 2];
    return t + 0.5 * l;
  };
  struct Key {
    int seg;
    GeomKind layer;
  };
  auto key_of = [&](int ci, int& g_wire) -> Key {
    const mjContact& con = d->contact[ci];
    const GeomKind k1 = kind[static_cast<std::size_t>(con.geom1)];
    const GeomKind k2 = kind[static_cast<std::size_t>(con.geom2)];
    const GeomKind wall = k1 == GeomKind::kWire ? k2 : k1;
    g_wire = k1 == GeomKind::kWire ? con.geom1 : con.geom2;
    if (wall != GeomKind::kSoftWall && wall != GeomKind::kStiffWall) return {-1, wall};
    return {body_segment[static_cast<std::size_t>(mm->geom_bodyid[g_wire])], wall};
  };
  std::vector<double> ts;
  for (int seg = 0; seg < lay.n_segments; ++seg) {
    for (const GeomKind layer : {GeomKind::kSoftWall, GeomKind::kStiffWall}) {
      order.clear();
      for (int ci = 0; ci < d->ncon; ++ci) {
        int g = -1;
        const Key k = key_of(ci, g);
        if (k.seg == seg && k.layer == layer) order.push_back(ci);
      }
      if (order.empty()) continue;
      const int g = wire_geom[static_cast<std::size_t>(seg)];
      ts.resize(order.size());
      for (std::size_t j = 0; j < order.size(); ++j) ts[j] = t_of(order[j], g);
      std::vector<std::size_t> idx(order.size());
      for (std::size_t j = 0; j < idx.size(); ++j) idx[j] = j;
      std::sort(idx.begin(), idx.end(),
                [&](std::size_t a, std::size_t b) { return ts[a] < ts[b]; });
      const double k_layer = layer == GeomKind::kSoftWall ? lay.k_soft : lay.k_stiff;
      const double d_layer = layer == GeomKind::kSoftWall ? lay.d_soft : lay.d_stiff;
      for (std::size_t q = 0; q < idx.size(); ++q) {
        const double t = ts[idx[q]];
        double lo = t - 0.5 * l, hi = t + 0.5 * l;
        if (q > 0) lo = std::max(lo, 0.5 * (ts[idx[q - 1]] + t));
        if (q + 1 < idx.size()) hi = std::min(hi, 0.5 * (t + ts[idx[q + 1]]));
        lo = std::max(lo, 0.0);
        hi = std::min(hi, l);
        const double share = std::max(0.0, hi - lo) / l;
        mjContact& con = d->contact[order[idx[q]]];
        // a zero share would be a stiffness of zero (MuJoCo needs a stiffness): a hair of it
        const double w = std::max(share, 1e-6);
        con.solref[0] = -k_layer * w * scale;
        con.solref[1] = -d_layer * w * scale;
      }
    }
  }
}

}  // namespace

StepReport ReferenceSim::step(const DeviceInput& input) {
  Impl& s = *impl_;
  const mjModel* mm = s.model.get();
  mjData* d = s.data.get();

  // drive targets: polycoef[0] of the two joint equalities
  s.model->eq_data[0] = input.insertion;
  s.model->eq_data[mjNEQDATA] = input.rotation;

  // the clamp: a capsule's joints (at its body's origin) are held while they lie behind the
  // access point, so the chain there is straight and turns with the driver. A joint that
  // re-enters is held at its angle of entry, eased to 0 over its first capsule length behind
  // the access point (docs/reference-engine.md "The clamp at the access point")
  for (int i = 0; i < s.layout.n_segments; ++i) {
    const auto iu = static_cast<std::size_t>(i);
    const int e = s.clamp_eq[iu];
    if (e < 0) continue;
    const int b = s.wire_body[iu];
    const Vec3 org(d->xpos[3 * b], d->xpos[3 * b + 1], d->xpos[3 * b + 2]);
    const double depth = -(org - s.layout.access).dot(s.layout.direction);  // [m] behind it
    const mjtByte behind = depth > 0.0 ? 1 : 0;
    std::array<double, 3>& q_entry = s.entry_angle[iu];
    if (behind && !s.was_behind[iu])
      for (int k = 0; k < 3; ++k) {
        const int q = mm->jnt_qposadr[mm->eq_obj1id[e + k]];
        q_entry[static_cast<std::size_t>(k)] = s.ease_reentry ? d->qpos[q] - mm->qpos0[q] : 0.0;
      }
    s.was_behind[iu] = behind;
    const double keep = std::max(0.0, 1.0 - depth / s.layout.segment_length);
    for (int k = 0; k < 3; ++k) {
      s.model->eq_active[e + k] = behind;
      s.model->eq_data[static_cast<std::ptrdiff_t>(e + k) * mjNEQDATA] =
          keep * q_entry[static_cast<std::size_t>(k)];
    }
  }

  // mass damping -alpha m v at every capsule's centre of mass, and the test tip load (applied
  // at the tip: force at the centre of mass plus its moment)
  for (int i = 0; i < s.layout.n_segments; ++i) {
    const int b = s.wire_body[static_cast<std::size_t>(i)];
    mjtNum vel[6];
    mj_objectVelocity(mm, d, mjOBJ_BODY, b, vel, 0);  // [rot; lin] at the body origin, world
    const Vec3 w(vel[0], vel[1], vel[2]);
    const Vec3 v0(vel[3], vel[4], vel[5]);
    const Vec3 com(d->xipos[3 * b], d->xipos[3 * b + 1], d->xipos[3 * b + 2]);
    const Vec3 org(d->xpos[3 * b], d->xpos[3 * b + 1], d->xpos[3 * b + 2]);
    const Vec3 v_com = v0 + w.cross(com - org);
    Vec3 f = -s.mass_damping * mm->body_mass[b] * v_com;
    Vec3 tq = Vec3::Zero();
    if (i == s.layout.n_segments - 1) {
      f += s.tip_force;
      tq = (tip_position() - com).cross(s.tip_force);
    }
    for (int k = 0; k < 3; ++k) {
      d->xfrc_applied[6 * b + k] = f[k];
      d->xfrc_applied[6 * b + 3 + k] = tq[k];
    }
  }

  // explicit joint damping at this step's velocity (what mj_passive would add)
  for (std::size_t k = 0; k < s.dof_damping.size(); ++k)
    d->qfrc_applied[k] = -s.dof_damping[k] * d->qvel[k];

  if (s.by_rod_length) {
    // mj_step with the per-contact stiffness set between the collision and the constraint
    // stages (MuJoCo 2.2's mj_step1 / mj_fwdPosition order; mj_step2 integrates)
    mj_checkPos(mm, d);
    mj_checkVel(mm, d);
    mj_kinematics(mm, d);
    mj_comPos(mm, d);
    mj_camlight(mm, d);
    mj_tendon(mm, d);
    mj_crb(mm, d);
    mj_factorM(mm, d);
    mj_collision(mm, d);
    set_contact_stiffness(mm, d, s.layout, s.geom_kind, s.body_segment, s.wire_geom, s.cell_order);
    mj_makeConstraint(mm, d);
    mj_transmission(mm, d);
    mj_projectConstraint(mm, d);
    mj_fwdVelocity(mm, d);
    mj_step2(mm, d);
  } else {
    mj_step(mm, d);
  }

  // MuJoCo resets the state silently on a bad acceleration: that is a failed reference run
  const int bad = d->warning[mjWARN_BADQACC].number + d->warning[mjWARN_BADQPOS].number +
                  d->warning[mjWARN_BADQVEL].number;
  if (bad != s.bad_qacc_seen)
    throw std::runtime_error("reference: MuJoCo diverged at t = " + std::to_string(d->time) +
                             " s (non-finite acceleration); try more segments or a smaller dt");
  if (d->warning[mjWARN_CONTACTFULL].number > 0 || d->warning[mjWARN_CNSTRFULL].number > 0)
    throw std::runtime_error(
        "reference: MuJoCo contact buffer full at t = " + std::to_string(d->time) + " s");

  // contact forces on the wire against the wall (sheath contacts act but are not reported:
  // they lie outside the body, as in our engine)
  StepReport rep;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  rep.t = d->time;
  rep.insertion = input.insertion;
  rep.rotation = input.rotation;
  rep.p_tip = tip_position();
  rep.f_blood = nan;
  rep.f_viscous = nan;
  rep.f_fused = nan;
  std::fill(s.touched.begin(), s.touched.end(), 0);
  s.for_each_wall_contact(
      [&](const mjContact& con, const mjtNum* f, int seg, bool /*stiff*/, double depth) {
        rep.f_collision += std::abs(f[0]);
        if (con.dim >= 3) rep.f_friction += std::hypot(f[1], f[2]);
        rep.max_deformation = std::max(rep.max_deformation, depth);
        if (seg >= 0) s.touched[static_cast<std::size_t>(seg)] = 1;
      });
  rep.contacts = static_cast<int>(std::count(s.touched.begin(), s.touched.end(), 1));
  if (rep.max_deformation > s.max_deformation) rep.events |= kEventExcessiveDeformation;
  rep.f_sum = rep.f_collision + rep.f_friction;

  // the drive equalities' forces: what the hand applies to keep the slide on its target;
  // > 0 along +insertion when the rod resists
  for (int e = 0; e < d->nefc; ++e) {
    if (d->efc_type[e] != mjCNSTR_EQUALITY) continue;
    if (d->efc_id[e] == 0) rep.f_proximal = d->efc_force[e];
    if (d->efc_id[e] == 1) rep.torque_proximal = d->efc_force[e];
  }
  return rep;
}

std::string build_mjcf(const Model& m, const ReferenceOptions& opt, double max_insertion) {
  const reference_detail::ChainLayout c = reference_detail::calc_layout(m, opt, max_insertion);
  return reference_detail::make_mjcf(m, opt, c).joined();
}

std::vector<StepReport> run_reference(const Model& m, const Trajectory& traj,
                                      const ReferenceOptions& opt) {
  validate(traj);
  if (opt.record_every < 1) throw std::invalid_argument("reference: record_every must be >= 1");
  const double dt = m.spec.dt;
  ReferenceSim sim(m, opt, max_insertion_of(traj), 0.0);

  // feed the chain to the trajectory's first sample quasi-statically and let it settle (not
  // recorded), as simulate() does
  const double t_first = traj.t.front();
  const DeviceInput first = traj.at(t_first);
  if (first.insertion > 0.0 || first.rotation != 0.0) {
    if (!(opt.feed_speed > 0.0)) throw std::invalid_argument("reference: feed_speed must be > 0");
    const double feed_time = std::max(0.1, first.insertion / opt.feed_speed);
    const long n_feed = std::max(1L, std::lround(feed_time / dt));
    for (long i = 1; i <= n_feed; ++i) {
      const double a = static_cast<double>(i) / static_cast<double>(n_feed);
      sim.step(DeviceInput{a * first.insertion, a * first.rotation});
    }
    const long n_settle = std::lround(0.2 / dt);
    for (long i = 0; i < n_settle; ++i) sim.step(first);
  }

  // the same cap on steps (and kept reports) as simulate, checked before allocating
  const long n_steps = static_cast<long>(simulate_step_count(traj.duration() - t_first, dt));
  std::vector<StepReport> out;
  out.reserve(static_cast<std::size_t>(n_steps / opt.record_every + 1));
  const long progress_every = std::max(1L, n_steps / 100);
  for (long i = 1; i <= n_steps; ++i) {
    const double t = t_first + static_cast<double>(i) * dt;
    StepReport r = sim.step(traj.at(t));
    r.t = t;
    if (i % opt.record_every == 0) out.push_back(r);
    if (opt.progress && i % progress_every == 0)
      opt.progress(static_cast<double>(i) / static_cast<double>(n_steps));
  }
  if (opt.progress) opt.progress(1.0);
  return out;
}

}  // namespace af

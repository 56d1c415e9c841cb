// The C ABI's library functions and simulations: a thin layer over af::load_scenario,
// af::build_model and af::step (no physics here). include/angioforce/angioforce.h.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "angioforce/angioforce.h"
#include "angioforce/io/scenario.hpp"
#include "angioforce/sim/model.hpp"
#include "capi_internal.hpp"

#ifndef AF_VERSION_STRING
#define AF_VERSION_STRING "0.0.0"
#endif

namespace af::capi {

namespace {
thread_local std::string t_last_error;
}  // namespace

int fail(int status, const std::string& message) noexcept {
  try {
    t_last_error = message;
  } catch (...) {
    t_last_error.clear();  // out of memory for the message: keep the status
  }
  return status;
}

namespace {

struct SimObj {
  Scenario scenario;
  Model model;
  State state;
  Workspace work;
  std::vector<float> surface_xyz;  // [m] display surface, built once
  std::vector<std::uint32_t> surface_tri;
};

HandleTable<SimObj>& sims() {
  static auto* t = new HandleTable<SimObj>();  // never destroyed: handles stay valid at exit
  return *t;
}

std::uintptr_t key(af_sim h) noexcept { return reinterpret_cast<std::uintptr_t>(h); }

std::vector<std::string> to_overrides(const char* const* overrides, std::size_t n) {
  std::vector<std::string> out;
  for (std::size_t i = 0; i < n; ++i) {
    if (!overrides[i]) throw std::invalid_argument("overrides[" + std::to_string(i) + "] is NULL");
    out.emplace_back(overrides[i]);
  }
  return out;
}

// a procedural lumen has no surface mesh: tubes of the lumen radius around each branch
// (kTubeSides vertices per centerline point), for display only
constexpr int kTubeSides = 16;
void tube_surface(const CenterlineTree& tree, std::vector<float>& xyz,
                  std::vector<std::uint32_t>& tri) {
  for (const Branch& b : tree.branches) {
    const std::size_t n = b.points.size();
    if (n < 2) continue;
    const auto base = static_cast<std::uint32_t>(xyz.size() / 3);
    Vec3 t_prev = (b.points[1] - b.points[0]).normalized();
    Vec3 u = std::abs(t_prev.z()) < 0.9 ? Vec3::UnitZ() : Vec3::UnitX();
    u = (u - u.dot(t_prev) * t_prev).normalized();
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3 d = b.points[std::min(i + 1, n - 1)] - b.points[i == 0 ? 0 : i - 1];
      const Vec3 t = d.norm() > 0 ? Vec3(d.normalized()) : t_prev;
      const Vec3 axis = t_prev.cross(t);
      const double sn = axis.norm(), cs = t_prev.dot(t);
      if (sn > 1e-12) {
        const Vec3 k = axis / sn;
        u = u * cs + k.cross(u) * sn + k * k.dot(u) * (1 - cs);
      }
      u = (u - u.dot(t) * t).normalized();
      t_prev = t;
      const Vec3 w = t.cross(u);
      const double r = i < b.radius.size() ? b.radius[i] : 0.0;
      for (int k = 0; k < kTubeSides; ++k) {
        const double a = 2.0 * 3.14159265358979323846 * k / kTubeSides;
        const Vec3 p = b.points[i] + r * (std::cos(a) * u + std::sin(a) * w);
        xyz.insert(xyz.end(), {static_cast<float>(p.x()), static_cast<float>(p.y()),
                               static_cast<float>(p.z())});
      }
    }
    for (std::size_t i = 0; i + 1 < n; ++i)
      for (int k = 0; k < kTubeSides; ++k) {
        const auto a = base + static_cast<std::uint32_t>(i * kTubeSides + k);
        const auto bq = base + static_cast<std::uint32_t>(i * kTubeSides + (k + 1) % kTubeSides);
        tri.insert(tri.end(), {a, bq, a + kTubeSides, bq, bq + kTubeSides, a + kTubeSides});
      }
  }
}

int create(Scenario sc, af_sim* out) {
  auto obj = std::make_shared<SimObj>();
  obj->scenario = std::move(sc);
  obj->model = build_model(obj->scenario.spec);
  obj->state = make_state(obj->model);
  obj->work = make_workspace(obj->model);
  if (obj->model.spec.lumen) {
    obj->model.spec.lumen->display_surface(obj->surface_xyz, obj->surface_tri);
    if (obj->surface_tri.empty())
      tube_surface(obj->model.spec.lumen->centerline(), obj->surface_xyz, obj->surface_tri);
  }
  const std::uintptr_t h = sims().add(std::move(obj));
  if (h == 0) return fail(AF_ERR_INTERNAL, "af_sim_create: too many simulations");
  *out = reinterpret_cast<af_sim>(h);
  return AF_OK;
}

// looks the handle up or returns AF_ERR_HANDLE from the calling function
#define AF_SIM(var, handle)                                                                      \
  std::shared_ptr<SimObj> var##_ptr = sims().get(key(handle));                                   \
  if (!var##_ptr)                                                                                \
    return fail(AF_ERR_HANDLE, std::string(fn) + ": " +                                          \
                                   (handle ? "invalid or destroyed af_sim" : "af_sim is NULL")); \
  SimObj& var = *var##_ptr

static_assert(sizeof(af_report) == 16 * sizeof(double) + 4 * sizeof(std::int32_t),
              "af_report must have no padding (callers compare reports with memcmp)");

void fill_report(const StepReport& r, af_report& o) noexcept {
  o.t = r.t;
  o.insertion = r.insertion;
  o.rotation = r.rotation;
  o.tip[0] = r.p_tip.x();
  o.tip[1] = r.p_tip.y();
  o.tip[2] = r.p_tip.z();
  o.f_collision = r.f_collision;
  o.f_friction = r.f_friction;
  o.f_blood = r.f_blood;
  o.f_viscous = r.f_viscous;
  o.f_sum = r.f_sum;
  o.f_fused = r.f_fused;
  o.f_proximal = r.f_proximal;
  o.torque_proximal = r.torque_proximal;
  o.max_deformation = r.max_deformation;
  o.contacts = r.contacts;
  o.events = r.events;
  o.tip_rotation = r.tip_rotation;
  o.tip_branch = r.tip_branch;
  o.reserved = 0;
}

inline void do_step(SimObj& s, double insertion, double rotation) noexcept {
  step(s.model, s.state, s.work, DeviceInput{insertion, rotation});  // t = n_steps dt
}

int size_error(const char* where, const char* what, std::size_t given, std::size_t needed) {
  return fail(AF_ERR_SIZE, std::string(where) + ": " + what + " holds " + std::to_string(given) +
                               ", needs " + std::to_string(needed));
}

}  // namespace

void fill_report_public(const StepReport& r, af_report& o) noexcept { fill_report(r, o); }

}  // namespace af::capi

using namespace af;
using namespace af::capi;

extern "C" {

int af_abi_version(void) { return AF_ABI_VERSION; }
const char* af_version(void) { return AF_VERSION_STRING; }
const char* af_last_error(void) { return t_last_error.c_str(); }

const char* af_status_name(int status) {
  switch (status) {
    case AF_OK:
      return "AF_OK";
    case AF_ERR_NULL:
      return "AF_ERR_NULL";
    case AF_ERR_HANDLE:
      return "AF_ERR_HANDLE";
    case AF_ERR_SIZE:
      return "AF_ERR_SIZE";
    case AF_ERR_INPUT:
      return "AF_ERR_INPUT";
    case AF_ERR_ARGUMENT:
      return "AF_ERR_ARGUMENT";
    case AF_ERR_STATE:
      return "AF_ERR_STATE";
    case AF_ERR_DEVICE:
      return "AF_ERR_DEVICE";
    case AF_ERR_INTERNAL:
      return "AF_ERR_INTERNAL";
    default:
      return "AF_ERR_UNKNOWN";
  }
}

int af_builtin_scenarios(char* buf, size_t capacity, size_t* needed) {
  return guard(__func__, [&](const char* fn) -> int {
    std::string names;
    for (const auto& [n, d] : builtin_scenarios()) names += (names.empty() ? "" : ",") + n;
    if (needed) *needed = names.size() + 1;
    if (!buf && capacity == 0 && needed) return AF_OK;
    AF_CHECK_PTR(buf);
    if (capacity < names.size() + 1) return size_error(fn, "buf", capacity, names.size() + 1);
    std::memcpy(buf, names.c_str(), names.size() + 1);
    return AF_OK;
  });
}

int af_sim_create(const char* scenario, const char* const* overrides, size_t n_overrides,
                  af_sim* out) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_CHECK_PTR(out);
    *out = nullptr;
    AF_CHECK_PTR(scenario);
    if (n_overrides > 0) AF_CHECK_PTR(overrides);
    return create(load_scenario(scenario, to_overrides(overrides, n_overrides)), out);
  });
}

int af_sim_create_json(const char* json, const char* const* overrides, size_t n_overrides,
                       af_sim* out) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_CHECK_PTR(out);
    *out = nullptr;
    AF_CHECK_PTR(json);
    if (n_overrides > 0) AF_CHECK_PTR(overrides);
    return create(load_scenario_text(json, to_overrides(overrides, n_overrides)), out);
  });
}

int af_sim_destroy(af_sim sim) {
  if (!sim) return AF_OK;
  return guard(__func__, [&](const char* fn) -> int {
    std::shared_ptr<SimObj> p = sims().remove(key(sim));
    if (!p) return fail(AF_ERR_HANDLE, std::string(fn) + ": invalid or destroyed af_sim");
    return AF_OK;  // freed here, or by the last call in flight
  });
}

int af_sim_reset(af_sim sim) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SIM(s, sim);
    s.state = make_state(s.model);
    return AF_OK;
  });
}

int af_sim_step(af_sim sim, double insertion, double rotation) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SIM(s, sim);
    do_step(s, insertion, rotation);
    return AF_OK;
  });
}

int af_sim_run(af_sim sim, const double* inputs, size_t n_steps, af_report* reports,
               size_t reports_capacity) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SIM(s, sim);
    if (n_steps == 0) return AF_OK;
    AF_CHECK_PTR(inputs);
    if (reports && reports_capacity < n_steps)
      return size_error(fn, "reports", reports_capacity, n_steps);
    for (std::size_t i = 0; i < n_steps; ++i) {
      do_step(s, inputs[2 * i], inputs[2 * i + 1]);
      if (reports) fill_report(s.state.report, reports[i]);
    }
    return AF_OK;
  });
}

int af_sim_trajectory(af_sim sim, double* inputs, size_t capacity_steps, size_t* n_steps) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SIM(s, sim);
    AF_CHECK_PTR(n_steps);
    *n_steps = 0;
    if (!s.scenario.trajectory)
      return fail(AF_ERR_INPUT,
                  "af_sim_trajectory: scenario '" + s.scenario.name + "' has no trajectory");
    const Trajectory& tr = *s.scenario.trajectory;
    const DeviceInput first = tr.at(tr.t.front());
    if (tr.t.front() != 0.0 || first.insertion != 0.0 || first.rotation != 0.0)
      return fail(AF_ERR_INPUT, "af_sim_trajectory: scenario '" + s.scenario.name +
                                    "': the trajectory does not start at t = 0 with insertion "
                                    "0 and rotation 0");
    const double dt = s.model.spec.dt;
    const auto n = static_cast<std::size_t>(std::llround((tr.t.back() - tr.t.front()) / dt));
    *n_steps = n;
    if (!inputs && capacity_steps == 0) return AF_OK;
    AF_CHECK_PTR(inputs);
    if (capacity_steps < n) return size_error(fn, "inputs (steps)", capacity_steps, n);
    for (std::size_t j = 1; j <= n; ++j) {
      const DeviceInput in = tr.at(tr.t.front() + static_cast<double>(j) * dt);
      inputs[2 * (j - 1)] = in.insertion;
      inputs[2 * (j - 1) + 1] = in.rotation;
    }
    return AF_OK;
  });
}

int af_sim_report(af_sim sim, af_report* out, size_t out_size) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SIM(s, sim);
    AF_CHECK_PTR(out);
    if (out_size != sizeof(af_report))
      return size_error(fn, "out_size (bytes)", out_size, sizeof(af_report));
    fill_report(s.state.report, *out);
    return AF_OK;
  });
}

int af_sim_dt(af_sim sim, double* dt) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SIM(s, sim);
    AF_CHECK_PTR(dt);
    *dt = s.model.spec.dt;
    return AF_OK;
  });
}

int af_sim_node_count(af_sim sim, int32_t* n_nodes) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SIM(s, sim);
    AF_CHECK_PTR(n_nodes);
    *n_nodes = static_cast<int32_t>(s.state.x.size());
    return AF_OK;
  });
}

int af_sim_nodes(af_sim sim, double* xyz, size_t capacity) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SIM(s, sim);
    AF_CHECK_PTR(xyz);
    const std::size_t n = s.state.x.size();
    if (capacity < 3 * n) return size_error(fn, "xyz (doubles)", capacity, 3 * n);
    for (std::size_t i = 0; i < n; ++i) {
      xyz[3 * i] = s.state.x[i].x();
      xyz[3 * i + 1] = s.state.x[i].y();
      xyz[3 * i + 2] = s.state.x[i].z();
    }
    return AF_OK;
  });
}

int af_sim_frames(af_sim sim, double* frames, size_t frames_capacity, double* radius,
                  size_t radius_capacity) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SIM(s, sim);
    if (!frames && !radius)
      return fail(AF_ERR_NULL, "af_sim_frames: frames and radius are both NULL");
    const std::size_t n = s.state.x.size();
    if (frames && frames_capacity < 9 * n)
      return size_error(fn, "frames (doubles)", frames_capacity, 9 * n);
    if (radius && radius_capacity < n)
      return size_error(fn, "radius (doubles)", radius_capacity, n);
    if (radius) std::copy(s.model.radius.begin(), s.model.radius.end(), radius);
    if (!frames || n < 2) return AF_OK;
    // the rod's own material frame (docs/physics.md §1): node i takes edge min(i, n - 2), its
    // tangent and the reference director the step transports, turned by the edge's twist
    const auto& x = s.state.x;
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t e = std::min(i, n - 2);
      Vec3 t = x[e + 1] - x[e];
      const double len = t.norm();
      t = len > 0 && std::isfinite(len) ? Vec3(t / len) : s.model.spec.access.direction;
      const Vec3& a = s.state.ref_dir[e];
      const double th = s.state.twist[e];
      const Vec3 d1 = std::cos(th) * a + std::sin(th) * t.cross(a);
      const Vec3 d2 = t.cross(d1);
      double* f = frames + 9 * i;
      for (int k = 0; k < 3; ++k) {
        f[k] = t[k];
        f[3 + k] = d1[k];
        f[6 + k] = d2[k];
      }
    }
    return AF_OK;
  });
}

int af_sim_surface(af_sim sim, float* vertices, size_t vertices_capacity, uint32_t* triangles,
                   size_t triangles_capacity, size_t* n_vertices, size_t* n_triangles) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SIM(s, sim);
    AF_CHECK_PTR(n_vertices);
    AF_CHECK_PTR(n_triangles);
    const std::size_t nv = s.surface_xyz.size() / 3, nt = s.surface_tri.size() / 3;
    *n_vertices = nv;
    *n_triangles = nt;
    if (!vertices && !triangles && vertices_capacity == 0 && triangles_capacity == 0) return AF_OK;
    AF_CHECK_PTR(vertices);
    AF_CHECK_PTR(triangles);
    if (vertices_capacity < 3 * nv)
      return size_error(fn, "vertices (floats)", vertices_capacity, 3 * nv);
    if (triangles_capacity < 3 * nt)
      return size_error(fn, "triangles (indices)", triangles_capacity, 3 * nt);
    std::copy(s.surface_xyz.begin(), s.surface_xyz.end(), vertices);
    std::copy(s.surface_tri.begin(), s.surface_tri.end(), triangles);
    return AF_OK;
  });
}

int af_sim_centerline_branches(af_sim sim, int32_t* n_branches) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SIM(s, sim);
    AF_CHECK_PTR(n_branches);
    *n_branches = s.model.spec.lumen
                      ? static_cast<int32_t>(s.model.spec.lumen->centerline().branches.size())
                      : 0;
    return AF_OK;
  });
}

int af_sim_centerline(af_sim sim, int32_t branch, double* xyzr, size_t capacity, size_t* n_points,
                      int32_t* parent) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SIM(s, sim);
    AF_CHECK_PTR(n_points);
    *n_points = 0;
    const auto n_br = s.model.spec.lumen ? s.model.spec.lumen->centerline().branches.size() : 0;
    if (branch < 0 || static_cast<std::size_t>(branch) >= n_br)
      return fail(AF_ERR_ARGUMENT, "af_sim_centerline: branch " + std::to_string(branch) +
                                       " not in [0, " + std::to_string(n_br) + ")");
    const Branch& b = s.model.spec.lumen->centerline().branches[static_cast<std::size_t>(branch)];
    const std::size_t n = b.points.size();
    *n_points = n;
    if (parent) *parent = b.parent_index;
    if (!xyzr && capacity == 0) return AF_OK;
    AF_CHECK_PTR(xyzr);
    if (capacity < 4 * n) return size_error(fn, "xyzr (doubles)", capacity, 4 * n);
    for (std::size_t i = 0; i < n; ++i) {
      xyzr[4 * i] = b.points[i].x();
      xyzr[4 * i + 1] = b.points[i].y();
      xyzr[4 * i + 2] = b.points[i].z();
      xyzr[4 * i + 3] = i < b.radius.size() ? b.radius[i] : 0.0;
    }
    return AF_OK;
  });
}

int af_sim_load_weights(af_sim sim, const char* path) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SIM(s, sim);
    AF_CHECK_PTR(path);
    ModelSpec spec = s.model.spec;
    spec.fusion = load_weights_json(path);
    s.model = build_model(std::move(spec));
    return AF_OK;
  });
}

int af_sim_set_weights(af_sim sim, const double* weights, size_t n) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SIM(s, sim);
    AF_CHECK_PTR(weights);
    if (n != kNumComponents)
      return size_error(fn, "n (weights)", n, static_cast<std::size_t>(kNumComponents));
    FusionWeights w;
    double sum = 0.0;
    for (int i = 0; i < kNumComponents; ++i) {
      const double v = weights[i];
      if (!(std::isfinite(v) && v >= 0.0))
        return fail(AF_ERR_ARGUMENT, "af_sim_set_weights: weights[" + std::to_string(i) +
                                         "] = " + std::to_string(v) + " must be finite and >= 0");
      w.w[static_cast<std::size_t>(i)] = v;
      w.used[static_cast<std::size_t>(i)] = v > 0.0;
      sum += v;
    }
    if (std::abs(sum - 1.0) > 1e-9)
      return fail(AF_ERR_ARGUMENT,
                  "af_sim_set_weights: the weights sum to " + std::to_string(sum) + ", not 1");
    w.source = "given";
    ModelSpec spec = s.model.spec;
    spec.fusion = w;
    s.model = build_model(std::move(spec));
    return AF_OK;
  });
}

int af_sim_weights(af_sim sim, double* weights, size_t n) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SIM(s, sim);
    AF_CHECK_PTR(weights);
    if (n != kNumComponents)
      return size_error(fn, "n (weights)", n, static_cast<std::size_t>(kNumComponents));
    for (int i = 0; i < kNumComponents; ++i)
      weights[i] = s.model.spec.fusion.w[static_cast<std::size_t>(i)];
    return AF_OK;
  });
}

}  // extern "C"

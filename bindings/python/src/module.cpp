// angioforce._core: the pybind11 module under the Python package (docs/embedding.md, "Python").
// Simulation binds Engine; _NavTask and _NavBatch back angioforce.env.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <array>
#include <cstring>
#include <string>
#include <vector>

#include "angioforce/io/scenario.hpp"
#include "engine.hpp"

namespace py = pybind11;

namespace af::python {

namespace {

constexpr int kTraceColumns = 15;
constexpr std::array<const char*, kTraceColumns> kTraceNames = {
    "t",     "insertion",   "rotation",   "tip_x",           "tip_y",
    "tip_z", "f_collision", "f_friction", "f_blood",         "f_viscous",
    "f_sum", "f_fused",     "f_proximal", "torque_proximal", "contacts"};

// the double columns of a report in trace order (contacts, the last column, is separate)
std::array<double, kTraceColumns - 1> double_columns(const StepReport& r) {
  return {r.t,         r.insertion,   r.rotation,   r.p_tip.x(),      r.p_tip.y(),
          r.p_tip.z(), r.f_collision, r.f_friction, r.f_blood,        r.f_viscous,
          r.f_sum,     r.f_fused,     r.f_proximal, r.torque_proximal};
}

// "key.path=value" strings from a mapping (values as JSON) or a sequence of such strings
std::vector<std::string> to_overrides(const py::object& o) {
  std::vector<std::string> out;
  if (o.is_none()) return out;
  if (py::isinstance<py::dict>(o) || py::hasattr(o, "items")) {
    const py::object dumps = py::module_::import("json").attr("dumps");
    for (const auto& kv : o.attr("items")()) {
      const auto pair = kv.cast<py::tuple>();
      const std::string key = py::str(pair[0]);
      out.push_back(key + "=" + dumps(pair[1]).cast<std::string>());
    }
    return out;
  }
  if (py::isinstance<py::str>(o)) {
    throw py::type_error(
        "overrides: expected a mapping {key.path: value} or a list of "
        "'key.path=value' strings, got a str");
  }
  for (const auto& item : o) out.push_back(py::str(item));
  return out;
}

// a path-like or a name
std::string to_scenario(const py::object& o) {
  return py::str(py::module_::import("os").attr("fspath")(o));
}

py::dict report_dict(const StepReport& r) {
  py::dict d;
  const auto v = double_columns(r);
  for (int c = 0; c < kTraceColumns - 1; ++c) d[kTraceNames[c]] = v[c];
  d["contacts"] = r.contacts;
  d["max_deformation"] = r.max_deformation;
  d["events"] = r.events;
  return d;
}

// the trace columns as numpy arrays (float64; contacts int32, events uint32)
py::dict trace_dict(const std::vector<StepReport>& reports) {
  const auto n = static_cast<py::ssize_t>(reports.size());
  py::dict d;
  std::vector<py::array_t<double>> cols;
  for (int c = 0; c < kTraceColumns - 1; ++c) cols.emplace_back(n);
  py::array_t<std::int32_t> contacts(n);
  py::array_t<double> max_def(n);
  py::array_t<std::uint32_t> events(n);
  std::vector<double*> p;
  for (auto& a : cols) p.push_back(a.mutable_data());
  auto* pc = contacts.mutable_data();
  auto* pd = max_def.mutable_data();
  auto* pe = events.mutable_data();
  for (py::ssize_t i = 0; i < n; ++i) {
    const StepReport& r = reports[static_cast<std::size_t>(i)];
    const auto v = double_columns(r);
    for (int c = 0; c < kTraceColumns - 1; ++c) p[static_cast<std::size_t>(c)][i] = v[c];
    pc[i] = r.contacts;
    pd[i] = r.max_deformation;
    pe[i] = r.events;
  }
  for (int c = 0; c < kTraceColumns - 1; ++c) d[kTraceNames[c]] = cols[static_cast<std::size_t>(c)];
  d["contacts"] = contacts;
  d["max_deformation"] = max_def;
  d["events"] = events;
  return d;
}

// a trajectory from None (the scenario's own), an (N, 3) array of t, insertion, rotation, or a
// mapping with those keys
Trajectory to_trajectory(const Engine& e, const py::object& o) {
  if (o.is_none()) {
    if (!e.scenario().trajectory) {
      throw InputError(e.scenario().name +
                       ": the scenario has no trajectory; pass run(trajectory) an (N, 3) array "
                       "of t [s], insertion [m], rotation [rad]");
    }
    return *e.scenario().trajectory;
  }
  Trajectory tr;
  auto column = [](const py::object& v) {
    const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(v);
    if (!a || a.ndim() != 1) throw InputError("trajectory: each column must be a 1-D sequence");
    return std::vector<double>(a.data(), a.data() + a.size());
  };
  if (py::hasattr(o, "keys")) {
    for (const char* k : {"t", "insertion", "rotation"}) {
      if (!o.attr("__contains__")(k).cast<bool>()) {
        throw InputError(std::string("trajectory: missing key '") + k +
                         "' (expected t [s], insertion [m], rotation [rad])");
      }
    }
    tr.t = column(o[py::str("t")]);
    tr.insertion = column(o[py::str("insertion")]);
    tr.rotation = column(o[py::str("rotation")]);
    return tr;
  }
  const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(o);
  if (!a || a.ndim() != 2 || a.shape(1) != 3) {
    throw InputError(
        "trajectory: expected an (N, 3) array of t [s], insertion [m], rotation "
        "[rad] or a mapping with those keys");
  }
  const double* d = a.data();
  for (py::ssize_t i = 0; i < a.shape(0); ++i) {
    tr.t.push_back(d[3 * i]);
    tr.insertion.push_back(d[3 * i + 1]);
    tr.rotation.push_back(d[3 * i + 2]);
  }
  return tr;
}

// the numeric settings of NavConfig by name (target_branch and max_episode_steps are separate)
struct NumericSetting {
  const char* name;
  double NavConfig::*field;
};
constexpr NumericSetting kNumericSettings[] = {
    {"target_depth", &NavConfig::target_depth},
    {"target_tolerance", &NavConfig::target_tolerance},
    {"control_dt", &NavConfig::control_dt},
    {"max_insertion_speed", &NavConfig::max_insertion_speed},
    {"max_rotation_speed", &NavConfig::max_rotation_speed},
    {"start_insertion", &NavConfig::start_insertion},
    {"start_insertion_jitter", &NavConfig::start_insertion_jitter},
    {"start_rotation_jitter", &NavConfig::start_rotation_jitter},
    {"safe_force", &NavConfig::safe_force},
    {"progress_reward", &NavConfig::progress_reward},
    {"force_penalty", &NavConfig::force_penalty},
    {"success_reward", &NavConfig::success_reward},
};

NavConfig to_config(const py::dict& kw) {
  NavConfig c;
  for (const auto& kv : kw) {
    const std::string k = py::str(kv.first);
    const py::handle v = kv.second;
    try {
      if (k == "target_branch") {
        c.target_branch = v.cast<std::string>();
        continue;
      }
      if (k == "max_episode_steps") {
        c.max_episode_steps = v.cast<int>();
        continue;
      }
      bool known = false;
      for (const NumericSetting& s : kNumericSettings) {
        if (k != s.name) continue;
        c.*s.field = v.cast<double>();
        known = true;
      }
      if (!known) throw py::type_error("navigation env: unknown setting '" + k + "'");
    } catch (const py::cast_error&) {
      throw py::type_error("navigation env: setting '" + k + "' = " + std::string(py::repr(v)) +
                           " has the wrong type");
    }
  }
  return c;
}

py::dict config_dict(const NavConfig& c) {
  py::dict d;
  d["target_branch"] = c.target_branch;
  for (const NumericSetting& s : kNumericSettings) d[s.name] = c.*s.field;
  d["max_episode_steps"] = c.max_episode_steps;
  return d;
}

// a read-only (n, 3) float64 view of a vector of Vec3, kept alive by `owner`
py::array vec3_view(const std::vector<Vec3>& v, const py::object& owner) {
  static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 must be three packed doubles");
  py::array a(py::dtype::of<double>(),
              {static_cast<py::ssize_t>(v.size()), static_cast<py::ssize_t>(3)},
              {static_cast<py::ssize_t>(sizeof(Vec3)), static_cast<py::ssize_t>(sizeof(double))},
              v.empty() ? nullptr : v.front().data(), owner);
  a.attr("setflags")(py::arg("write") = false);
  return a;
}

py::array_t<double> obs_array(const NavTask& t) {
  py::array_t<double> a(kObsSize);
  t.observe(a.mutable_data());
  return a;
}

py::dict info_dict(const NavTask& t) {
  double v[kInfoSize];
  t.info_values(v);
  py::dict d;
  for (int i = 0; i < kInfoSize; ++i) d[kInfoNames[i]] = v[i];
  d["contacts"] = static_cast<int>(v[8]);
  d["tip_branch"] = t.engine()
                        .model()
                        .spec.lumen->centerline()
                        .branches.at(static_cast<std::size_t>(t.tip_branch()))
                        .name;
  d["success"] = v[12] != 0.0;
  d["events"] = static_cast<std::uint32_t>(v[13]);
  d["episode_steps"] = t.episode_steps();
  return d;
}

}  // namespace

}  // namespace af::python

PYBIND11_MODULE(_core, m) {
  using namespace af;
  using namespace af::python;
  m.doc() = "angioforce engine bindings (docs/embedding.md)";

  // every engine input problem arrives as angioforce.InputError (a ValueError) with the
  // engine's one-line message; std::invalid_argument as ValueError
  static py::exception<InputError> input_error(m, "InputError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      input_error(e.what());
    } catch (const std::invalid_argument& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });

  py::tuple names(kTraceColumns);
  for (int c = 0; c < kTraceColumns; ++c) names[c] = kTraceNames[c];
  m.attr("TRACE_COLUMNS") = names;
  m.def(
      "_nav_defaults", [] { return config_dict(NavConfig{}); },
      "The navigation task's default settings (one source for Python and C++).");
  m.def("builtin_scenarios", &builtin_scenarios, "(name, description) of every built-in scenario");

  py::class_<Engine>(m, "Simulation", R"(One engine instance: a scenario, its model and state.

Simulation(scenario, overrides={}): scenario is a built-in name or a JSON file path;
overrides maps 'key.path' to a value (written as JSON), as `angioforce simulate --set`.
Units are SI: m, rad, s, N.)")
      .def(py::init([](const py::object& scenario, const py::object& overrides) {
             return new Engine(to_scenario(scenario), to_overrides(overrides));
           }),
           py::arg("scenario"), py::arg("overrides") = py::dict())
      .def(
          "step", [](Engine& e, double insertion, double rotation) { e.step(insertion, rotation); },
          py::arg("insertion"), py::arg("rotation") = 0.0,
          "One step of dt with the proximal input: insertion [m], rotation [rad].")
      .def(
          "run",
          [](Engine& e, const py::object& trajectory) {
            const Trajectory tr = to_trajectory(e, trajectory);
            std::vector<StepReport> reports;
            {
              py::gil_scoped_release release;
              reports = e.run(tr);
            }
            return trace_dict(reports);
          },
          py::arg("trajectory") = py::none(),
          R"(Plays a trajectory ((N, 3) array of t [s], insertion [m], rotation [rad], a mapping
with those keys, or None for the scenario's own) and returns the trace: a dict of numpy arrays
keyed by TRACE_COLUMNS (plus max_deformation and events). From a fresh simulation this is
exactly `angioforce simulate`.)")
      .def("reset", &Engine::reset, "Back to the initial state (t = 0, insertion 0).")
      .def_property_readonly(
          "report", [](const Engine& e) { return report_dict(e.state().report); },
          "The last step's report: a dict keyed by the trace columns.")
      .def_property_readonly(
          "nodes",
          [](py::object self) {
            const Engine& e = self.cast<const Engine&>();
            return vec3_view(e.state().x, self);
          },
          "Node positions [m], an (n, 3) read-only view of the engine's buffer (no copy; "
          "valid while the Simulation lives, updated by every step).")
      .def_property_readonly(
          "velocities",
          [](py::object self) {
            const Engine& e = self.cast<const Engine&>();
            return vec3_view(e.state().v, self);
          },
          "Node velocities [m/s], an (n, 3) read-only view.")
      .def_property_readonly(
          "time", [](const Engine& e) { return e.state().t; }, "[s]")
      .def_property_readonly("n_steps", [](const Engine& e) { return e.state().n_steps; })
      .def_property_readonly(
          "dt", [](const Engine& e) { return e.model().spec.dt; }, "[s]")
      .def_property_readonly("n_nodes", [](const Engine& e) { return e.model().n_nodes; })
      .def_property_readonly("name", [](const Engine& e) { return e.scenario().name; })
      .def_property_readonly(
          "scenario_json", [](const Engine& e) { return e.scenario().json.dump(); },
          "The scenario after defaults and overrides, as JSON text.")
      .def_property_readonly(
          "branches",
          [](const Engine& e) {
            std::vector<std::string> out;
            for (const Branch& b : e.model().spec.lumen->centerline().branches)
              out.push_back(b.name);
            return out;
          },
          "Names of the lumen's centerline branches (branch 0 is the root).");

  py::class_<NavTask>(m, "_NavTask")
      .def(py::init([](const py::object& scenario, const py::object& overrides,
                       const py::dict& config) {
             return new NavTask(to_scenario(scenario), to_overrides(overrides), to_config(config));
           }),
           py::arg("scenario"), py::arg("overrides"), py::arg("config"))
      .def("reset", &NavTask::reset, py::arg("seed"))
      .def("step",
           [](NavTask& t, double v, double w) {
             const NavStep r = t.step(v, w);
             return py::make_tuple(r.reward, r.terminated, r.truncated);
           })
      .def("observe", [](const NavTask& t) { return obs_array(t); })
      .def("info", [](const NavTask& t) { return info_dict(t); })
      .def("bounds",
           [](const NavTask& t) {
             py::array_t<double> lo(kObsSize), hi(kObsSize);
             t.observation_bounds(lo.mutable_data(), hi.mutable_data());
             return py::make_tuple(lo, hi);
           })
      .def("config", [](const NavTask& t) { return config_dict(t.config()); })
      .def("path_distance", &NavTask::path_distance)
      .def_property_readonly("nodes",
                             [](py::object self) {
                               const NavTask& t = self.cast<const NavTask&>();
                               return vec3_view(t.engine().state().x, self);
                             })
      .def_property_readonly(
          "report", [](const NavTask& t) { return report_dict(t.engine().state().report); })
      .def_property_readonly("target_branch_index", &NavTask::target_index);

  py::class_<NavBatch>(m, "_NavBatch")
      .def(py::init([](const py::object& scenario, const py::object& overrides,
                       const py::dict& config, int k, int threads) {
             return new NavBatch(to_scenario(scenario), to_overrides(overrides), to_config(config),
                                 k, threads);
           }),
           py::arg("scenario"), py::arg("overrides"), py::arg("config"), py::arg("k"),
           py::arg("threads"))
      .def_property_readonly("size", &NavBatch::size)
      .def_property_readonly("threads", &NavBatch::n_threads)
      .def("reset",
           [](NavBatch& b, std::int64_t seed) {
             py::array_t<double> obs({b.size(), kObsSize});
             double* p = obs.mutable_data();
             {
               py::gil_scoped_release release;
               b.reset(seed, p);
             }
             return obs;
           })
      .def("step",
           [](NavBatch& b,
              const py::array_t<double, py::array::c_style | py::array::forcecast>& actions) {
             const py::ssize_t k = b.size();
             if (actions.ndim() != 2 || actions.shape(0) != k || actions.shape(1) != 2) {
               std::string got;
               for (py::ssize_t d = 0; d < actions.ndim(); ++d)
                 got += (d ? ", " : "") + std::to_string(actions.shape(d));
               throw InputError("vector env: actions must have shape (" + std::to_string(k) +
                                ", 2), got (" + got + ")");
             }
             py::array_t<double> obs({k, static_cast<py::ssize_t>(kObsSize)});
             py::array_t<double> final_obs({k, static_cast<py::ssize_t>(kObsSize)});
             py::array_t<double> reward(k);
             py::array_t<bool> terminated(k), truncated(k);
             py::array_t<double> info({k, static_cast<py::ssize_t>(kInfoSize)});
             const double* a = actions.data();
             double* po = obs.mutable_data();
             double* pf = final_obs.mutable_data();
             double* pr = reward.mutable_data();
             bool* pt = terminated.mutable_data();
             bool* pu = truncated.mutable_data();
             double* pi = info.mutable_data();
             {
               py::gil_scoped_release release;
               std::memset(pf, 0, sizeof(double) * static_cast<std::size_t>(k) * kObsSize);
               b.step(a, po, pf, pr, pt, pu, pi);
             }
             return py::make_tuple(obs, reward, terminated, truncated, info, final_obs);
           })
      .def("bounds", [](const NavBatch& b) {
        py::array_t<double> lo(kObsSize), hi(kObsSize);
        b.task(0).observation_bounds(lo.mutable_data(), hi.mutable_data());
        return py::make_tuple(lo, hi);
      });

  py::tuple info_names(kInfoSize);
  for (int i = 0; i < kInfoSize; ++i) info_names[i] = kInfoNames[i];
  m.attr("INFO_NAMES") = info_names;
  m.attr("OBS_SIZE") = kObsSize;
  m.attr("__version__") = AF_VERSION;
}

#include "scene.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace af::detail {

void feed_like_simulate(const Model& m, State& s, Workspace& w, const DeviceInput& first) {
  // the same two feeds as af::simulate, so a virtual trajectory reproduces `simulate`
  if (first.insertion > 0.0 || first.rotation != 0.0) {
    const double feed_speed = 0.02;  // [m/s]
    feed_to(m, s, w, first, std::max(0.1, first.insertion / feed_speed));
    feed_to(m, s, w, first, 0.2);
  }
}

namespace {

// an instrument set: the coaxial model, fed like af::simulate of a set
// (each instrument with its own fusion weights, unless the session's `weights` replace them all)
void build_set(Scene& sc, const ModelSpec& ms, bool session_weights) {
  const Scenario& scn = sc.scenario;
  sc.set = std::make_unique<SetScene>();
  SetScene& set = *sc.set;
  CoaxialSpec cs = make_coaxial_spec(ms, scn.instruments, scn.coaxial);
  for (std::size_t k = 0;
       !session_weights && k < cs.instruments.size() && k < scn.instrument_fusion.size(); ++k)
    cs.instruments[k].fusion = scn.instrument_fusion[k];
  set.model = build_coaxial_model(std::move(cs));
  set.state = make_coaxial_state(set.model);
  set.workspace = make_coaxial_workspace(set.model);
  for (const Model& m : set.model.models)
    set.node_arc.push_back(m.spec.instrument.node_arc_lengths());
  const auto& feed = sc.spec.set_feed;
  if (!feed.empty()) {
    if (static_cast<int>(feed.size()) != set.model.size())
      throw std::invalid_argument("set_feed has " + std::to_string(feed.size()) +
                                  " inputs for a set of " + std::to_string(set.model.size()));
    // the same two feeds as af::simulate of a set
    bool inside = false;
    double deepest = 0.0;
    for (const DeviceInput& in : feed) {
      inside = inside || in.insertion > 0.0 || in.rotation != 0.0;
      deepest = std::max(deepest, in.insertion);
    }
    if (inside) {
      const double feed_speed = 0.02;  // [m/s]
      feed_to(set.model, set.state, set.workspace, feed, std::max(0.1, deepest / feed_speed));
      feed_to(set.model, set.state, set.workspace, feed, 0.2);
    }
  }
  for (State& s : set.state.s) set_time(s, sc.spec.t0);
}

}  // namespace

std::unique_ptr<Scene> build_scene(const SceneSpec& spec, const std::string& device_name) {
  if (!(spec.rate > 0 && std::isfinite(spec.rate)))
    throw std::invalid_argument("rate " + std::to_string(spec.rate) + " Hz must be > 0");
  auto sc =
      std::unique_ptr<Scene>(new Scene{spec, load_scenario(spec.scenario, spec.overrides), Model{},
                                       State{}, Workspace{}, nullptr, "", TaskTracker{}, nullptr});
  ModelSpec ms = sc->scenario.spec;
  ms.dt = 1.0 / spec.rate;
  if (spec.weights) ms.fusion = *spec.weights;
  if (sc->scenario.coaxial_set()) {
    build_set(*sc, ms, spec.weights.has_value());
  } else {
    sc->model = build_model(std::move(ms));
    sc->state = make_state(sc->model);
    sc->workspace = make_workspace(sc->model);
    if (spec.feed) feed_like_simulate(sc->model, sc->state, sc->workspace, *spec.feed);
    set_time(sc->state, spec.t0);
  }
  // the view's static description of the scene
  auto info = std::make_shared<SceneInfo>();
  info->generation = spec.generation;
  info->scenario_name = sc->scenario.name;
  info->device_name = device_name;
  const Model& m0 = sc->model_of(0);
  info->instrument_radius = m0.spec.instrument.radius;
  for (int k = 0; k < sc->n_instruments(); ++k) {
    const InstrumentParams& ip = sc->model_of(k).spec.instrument;
    info->instruments.push_back(InstrumentInfo{ip.name, ip.inner_radius > 0.0, ip.radius,
                                               ip.inner_radius, ip.length,
                                               sc->model_of(k).n_nodes});
  }
  const auto& vessel = sc->vessel();
  if (vessel) {
    info->centerline = vessel->centerline();
    vessel->display_surface(info->surface_vertices, info->surface_triangles);
  }
  info->max_deformation = m0.spec.forces.collision.max_deformation;
  info->task = sc->scenario.task;
  // without a task, exceedances count above the default limit of task.wall_force_limit_n
  if (vessel)
    sc->task = TaskTracker(sc->scenario.task, vessel->centerline(), TaskSpec{}.wall_force_limit);
  sc->info = std::move(info);
  nlohmann::json j = scene_spec_to_json(spec);
  j["scenario_json"] = sc->scenario.json;
  j["scenario_name"] = sc->scenario.name;
  sc->json = j.dump();
  return sc;
}

nlohmann::json weights_to_json(const FusionWeights& w) {
  nlohmann::json j;
  j["w"] = w.w;
  j["used"] = w.used;
  j["source"] = w.source;
  if (w.sigma2_min) j["sigma2_min"] = *w.sigma2_min;
  j["component_gains"] = w.component_gains;
  return j;
}

FusionWeights weights_from_json(const nlohmann::json& j) {
  FusionWeights w;
  w.w = j.at("w").get<std::array<double, kNumComponents>>();
  w.used = j.at("used").get<std::array<bool, kNumComponents>>();
  w.source = j.value("source", std::string("recording"));
  if (j.contains("sigma2_min")) w.sigma2_min = j["sigma2_min"].get<double>();
  if (j.contains("component_gains"))
    w.component_gains = j["component_gains"].get<std::array<double, kNumComponents>>();
  return w;
}

nlohmann::json scene_spec_to_json(const SceneSpec& s) {
  nlohmann::json j;
  j["generation"] = s.generation;
  j["scenario"] = s.scenario;
  j["overrides"] = s.overrides;
  j["rate"] = s.rate;
  j["t0"] = s.t0;
  j["weights"] = s.weights ? weights_to_json(*s.weights) : nlohmann::json(nullptr);
  if (s.feed)
    j["feed"] = {{"insertion", s.feed->insertion}, {"rotation", s.feed->rotation}};
  else
    j["feed"] = nullptr;
  if (!s.set_feed.empty()) {
    nlohmann::json f = nlohmann::json::array();
    for (const DeviceInput& in : s.set_feed)
      f.push_back({{"insertion", in.insertion}, {"rotation", in.rotation}});
    j["set_feed"] = std::move(f);
  }
  return j;
}

SceneSpec scene_spec_from_json(const nlohmann::json& j) {
  SceneSpec s;
  s.generation = j.at("generation").get<std::uint64_t>();
  s.scenario = j.at("scenario").get<std::string>();
  s.overrides = j.at("overrides").get<std::vector<std::string>>();
  s.rate = j.at("rate").get<double>();
  s.t0 = j.value("t0", 0.0);
  if (!j.at("weights").is_null()) s.weights = weights_from_json(j["weights"]);
  if (!j.at("feed").is_null())
    s.feed = DeviceInput{j["feed"].at("insertion").get<double>(),
                         j["feed"].at("rotation").get<double>()};
  if (j.contains("set_feed"))
    for (const auto& f : j["set_feed"])
      s.set_feed.push_back(
          DeviceInput{f.at("insertion").get<double>(), f.at("rotation").get<double>()});
  return s;
}

}  // namespace af::detail

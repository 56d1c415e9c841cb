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

std::unique_ptr<Scene> build_scene(const SceneSpec& spec, const std::string& device_name) {
  if (!(spec.rate > 0 && std::isfinite(spec.rate)))
    throw std::invalid_argument("rate " + std::to_string(spec.rate) + " Hz must be > 0");
  auto sc =
      std::unique_ptr<Scene>(new Scene{spec, load_scenario(spec.scenario, spec.overrides), Model{},
                                       State{}, Workspace{}, nullptr, "", TaskTracker{}});
  ModelSpec ms = sc->scenario.spec;
  ms.dt = 1.0 / spec.rate;
  if (spec.weights) ms.fusion = *spec.weights;
  sc->model = build_model(std::move(ms));
  sc->state = make_state(sc->model);
  sc->workspace = make_workspace(sc->model);
  if (spec.feed) feed_like_simulate(sc->model, sc->state, sc->workspace, *spec.feed);
  set_time(sc->state, spec.t0);
  // the view's static description of the scene
  auto info = std::make_shared<SceneInfo>();
  info->generation = spec.generation;
  info->scenario_name = sc->scenario.name;
  info->device_name = device_name;
  info->instrument_radius = sc->model.spec.instrument.radius;
  if (sc->model.spec.lumen) {
    info->centerline = sc->model.spec.lumen->centerline();
    sc->model.spec.lumen->display_surface(info->surface_vertices, info->surface_triangles);
  }
  info->max_deformation = sc->model.spec.forces.collision.max_deformation;
  info->task = sc->scenario.task;
  // without a task, exceedances count above the default limit of task.wall_force_limit_n
  if (sc->model.spec.lumen)
    sc->task = TaskTracker(sc->scenario.task, sc->model.spec.lumen->centerline(),
                           TaskSpec{}.wall_force_limit);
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
  return s;
}

}  // namespace af::detail

#pragma once
// A scene: one built scenario (model, state, workspace) ready for the haptic thread; built off
// the haptic thread by the session's scene builder and by replay, in the same way.
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "angioforce/io/scenario.hpp"
#include "angioforce/runtime/live.hpp"
#include "angioforce/runtime/task.hpp"
#include "angioforce/sim/model.hpp"

namespace af::detail {

/// What is needed to build a scene again, bit for bit (recorded as a kScene record).
struct SceneSpec {
  std::uint64_t generation = 0;
  std::string scenario;  ///< built-in name or path
  std::vector<std::string> overrides;
  std::optional<FusionWeights> weights;
  double rate = 1000.0;  ///< [Hz] dt = 1/rate
  /// feed the rod to this input before the first tick (as af::simulate does)
  std::optional<DeviceInput> feed;
  double t0 = 0.0;  ///< [s] session time of the scene's first tick (a trajectory's t.front())
};

struct Scene {
  SceneSpec spec;
  Scenario scenario;
  Model model;
  State state;
  Workspace workspace;
  std::shared_ptr<const SceneInfo> info;
  std::string json;  ///< the scene record
  TaskTracker
      task;  ///< the scenario's task and the procedure metrics (updated by the haptic thread)
};

/// Loads, builds and prepares a scene. Throws af::InputError / std::invalid_argument.
std::unique_ptr<Scene> build_scene(const SceneSpec& spec, const std::string& device_name);

/// The feed of af::simulate: quasi-static to `first`, then 0.2 s settling.
void feed_like_simulate(const Model& m, State& s, Workspace& w, const DeviceInput& first);

nlohmann::json weights_to_json(const FusionWeights& w);
FusionWeights weights_from_json(const nlohmann::json& j);
nlohmann::json scene_spec_to_json(const SceneSpec& s);
SceneSpec scene_spec_from_json(const nlohmann::json& j);

}  // namespace af::detail

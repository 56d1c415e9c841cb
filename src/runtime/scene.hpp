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
#include "angioforce/sim/coaxial.hpp"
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
  /// an instrument set: feed every instrument to these inputs first (outer first; as
  /// af::simulate of a set does); empty: no feed
  std::vector<DeviceInput> set_feed;
};

/// The instrument set of a scene (docs/runtime.md "Instrument sets"), stepped by the coaxial
/// step; `node_arc` [m] is each instrument's rest arc length from its tip per node (node 0
/// proximal), for telling the nodes outside the instrument around it.
struct SetScene {
  CoaxialModel model;
  CoaxialState state;
  CoaxialWorkspace workspace;
  std::vector<std::vector<double>> node_arc;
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
  /// an instrument set; null for one instrument. With a set, `model`, `state` and `workspace`
  /// are unused (default-constructed) and the set's instruments are stepped instead
  std::unique_ptr<SetScene> set;

  /// instruments in the scene (1 without a set)
  int n_instruments() const noexcept { return set ? set->model.size() : 1; }
  const Model& model_of(int k) const noexcept {
    return set ? set->model.models[static_cast<std::size_t>(k)] : model;
  }
  const State& state_of(int k) const noexcept {
    return set ? set->state.s[static_cast<std::size_t>(k)] : state;
  }
  /// the vessel (a set's inner instruments have composite lumens)
  const std::shared_ptr<const Lumen>& vessel() const noexcept { return model_of(0).spec.lumen; }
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

#pragma once
/// Scenario files (JSON, docs/scenario.md): vessel, instrument, forces, fusion, sim, trajectory,
/// task.
/// Built-in scenarios are compiled into the library from scenarios/*.json.

#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "angioforce/input_error.hpp"
#include "angioforce/motion.hpp"
#include "angioforce/sim/coaxial.hpp"
#include "angioforce/sim/model.hpp"
#include "angioforce/task_spec.hpp"

namespace af {

struct Scenario {
  std::string name;
  std::string description;
  std::string source;                    ///< "built-in" or the file path
  nlohmann::json json;                   ///< the scenario after defaults and --set overrides
  ModelSpec spec;                        ///< ready for build_model
  std::optional<Trajectory> trajectory;  ///< the scenario's own trajectory, if it has one
  /// a coaxial set (docs/scenario.md "Instrument sets"), outer first; empty for one instrument.
  /// spec.instrument is then the outer one, and `trajectory` the outer one's motion
  std::vector<InstrumentParams> instruments;
  CoaxialParams coaxial;                 ///< contact between the instruments of the set
  std::vector<Trajectory> trajectories;  ///< one per instrument of the set, if it has a trajectory
  /// the fusion weights of each instrument of the set: its own `instruments[k].fusion`, else
  /// the scenario's `fusion` (spec.fusion)
  std::vector<FusionWeights> instrument_fusion;
  bool coaxial_set() const noexcept { return !instruments.empty(); }
  std::optional<TaskSpec> task;  ///< the training task, if it has one (docs/scenario.md)
};

/// The coaxial spec of a scenario with an instrument set (make_coaxial_spec of its spec,
/// instruments and coaxial parameters), each instrument with its own fusion weights.
CoaxialSpec coaxial_spec_of(const Scenario& scenario);

/// (name, one-line description) of every built-in scenario, sorted by name.
std::vector<std::pair<std::string, std::string>> builtin_scenarios();

/// Loads a built-in scenario by name or a JSON file by path, applies `overrides`
/// ("key.path=value", value parsed as JSON, else as a string), validates everything.
/// Throws InputError.
Scenario load_scenario(const std::string& name_or_path,
                       const std::vector<std::string>& overrides = {});

/// The same from a scenario's JSON text (the C ABI and Python); messages name "<json>" and
/// relative paths inside resolve against the current directory. Throws InputError.
Scenario load_scenario_text(const std::string& text,
                            const std::vector<std::string>& overrides = {});

/// Reads a trajectory CSV with header `t,insertion,rotation` (s, m, rad). Throws InputError
/// naming file and line.
Trajectory load_trajectory_csv(const std::string& path);

/// Reads the trajectory CSV of an instrument set of `n` instruments, header
/// `t,insertion_0,rotation_0,...,insertion_{n-1},rotation_{n-1}` (s, m, rad; instrument 0 the
/// outer one): one Trajectory per instrument. Throws InputError naming file and line.
std::vector<Trajectory> load_set_trajectory_csv(const std::string& path, int n);

/// Loads fusion weights written by `angioforce calibrate` (weights.json). Throws InputError.
FusionWeights load_weights_json(const std::string& path);

}  // namespace af

#pragma once
// Shared set-up of the session tests: a small, fast scene and an offline reference.
#include <unistd.h>

#include <filesystem>
#include <string>

#include "angioforce/io/scenario.hpp"
#include "angioforce/runtime/session.hpp"
#include "angioforce/sim/simulate.hpp"

namespace aft {

// the paper's bend with a coarse catheter: contact from ~3 cm, fast enough for tests
inline const char* kScenario = "bend";
inline std::vector<std::string> overrides() { return {"instrument.n_nodes=40"}; }

inline std::string temp_path(const std::string& name) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("af-rt-test-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

// generous safety limits so that the command equals the engine's force
inline af::SafetyLimits wide_limits() {
  af::SafetyLimits l;
  l.max_force = af::kMaxForceLimit;
  l.max_torque = af::kMaxTorqueLimit;
  l.force_slew = af::kMaxForceSlewLimit;
  l.torque_slew = af::kMaxTorqueSlewLimit;
  return l;
}

inline af::SessionOptions base_options() {
  af::SessionOptions o;
  o.scenario = kScenario;
  o.overrides = overrides();
  o.realtime = false;
  o.safety = wide_limits();
  o.feedback = af::FeedbackForce::kFused;  // these tests compare the command with f_fused
  return o;
}

// the same model as the session builds (dt = 1/rate)
inline af::Model offline_model(double rate = 1000.0) {
  af::Scenario sc = af::load_scenario(kScenario, overrides());
  sc.spec.dt = 1.0 / rate;
  return af::build_model(sc.spec);
}

}  // namespace aft

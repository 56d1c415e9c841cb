// Replay: re-run a recording's inputs through the engine and the safety filter and compare.
#include <cmath>
#include <cstring>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "angioforce/runtime/recording.hpp"
#include "angioforce/runtime/safety.hpp"
#include "scene.hpp"

namespace af {
namespace {

bool same_bits(double a, double b) noexcept { return std::memcmp(&a, &b, sizeof a) == 0; }

// compares the forces and the state summary bit for bit; returns the largest |difference|
bool same_report(const StepReport& a, const StepReport& b, double& max_diff) noexcept {
  bool same = a.contacts == b.contacts && a.events == b.events;
  const double xa[] = {a.f_collision, a.f_friction, a.f_blood,    a.f_viscous,
                       a.f_sum,       a.f_fused,    a.f_proximal, a.torque_proximal,
                       a.p_tip.x(),   a.p_tip.y(),  a.p_tip.z(),  a.max_deformation};
  const double xb[] = {b.f_collision, b.f_friction, b.f_blood,    b.f_viscous,
                       b.f_sum,       b.f_fused,    b.f_proximal, b.torque_proximal,
                       b.p_tip.x(),   b.p_tip.y(),  b.p_tip.z(),  b.max_deformation};
  for (int i = 0; i < 12; ++i) {
    if (!same_bits(xa[i], xb[i])) {
      same = false;
      if (i < 8) max_diff = std::max(max_diff, std::abs(xa[i] - xb[i]));
    }
  }
  return same;
}

}  // namespace

ReplayResult replay_recording(const std::string& path) {
  const Recording rec = read_recording(path);
  ReplayResult out;
  out.truncated = rec.truncated;
  out.complete = rec.complete;
  out.problem = rec.problem;
  out.metrics_json = rec.metrics_json;
  const auto header = nlohmann::json::parse(rec.header_json, nullptr, false);
  if (header.is_discarded()) throw std::runtime_error(path + ": header is not valid JSON");
  const std::string device = header.value("device", std::string("virtual"));

  // safety filter as configured in the session
  SafetyLimits limits;
  if (header.contains("safety")) {
    const auto& s = header["safety"];
    limits.max_force = s.value("max_force", limits.max_force);
    limits.max_torque = s.value("max_torque", limits.max_torque);
    limits.force_slew = s.value("force_slew", limits.force_slew);
    limits.torque_slew = s.value("torque_slew", limits.torque_slew);
    limits.ramp_down_time = s.value("ramp_down_time", limits.ramp_down_time);
  }
  const double rate = header.value("rate", 1000.0);
  if (const std::string why = safety_limits_problem(limits); !why.empty())
    throw std::runtime_error(path + ": header: " + why);
  SafetyFilter safety(limits);
  const std::string feedback = header.value("feedback", std::string("fused"));

  std::map<std::uint64_t, std::string> scene_json;
  for (const auto& s : rec.scenes) scene_json[s.generation] = s.json;

  std::unique_ptr<detail::Scene> scene;
  std::uint64_t generation = ~0ull;
  out.reports.reserve(rec.ticks.size());
  for (const TickRecord& t : rec.ticks) {
    ++out.ticks;
    // the scene this tick ran in, rebuilt exactly as the session built it
    if (t.generation != generation) {
      const auto it = scene_json.find(t.generation);
      if (it == scene_json.end())
        throw std::runtime_error(path + ": tick " + std::to_string(t.tick) +
                                 " refers to scene generation " + std::to_string(t.generation) +
                                 " that has no scene record");
      const auto spec = detail::scene_spec_from_json(nlohmann::json::parse(it->second));
      scene = detail::build_scene(spec, device);
      generation = t.generation;
    }
    if (t.flags & kTickStepped) {
      step(scene->model, scene->state, scene->workspace, DeviceInput{t.insertion, t.rotation});
      scene->state.t = t.report.t;  // the session sets t without drift, as simulate does
      scene->state.report.t = t.report.t;
      ++out.steps;
      double diff = 0.0;
      if (!same_report(scene->state.report, t.report, diff)) {
        ++out.mismatches;
        if (out.first_mismatch_tick < 0)
          out.first_mismatch_tick = static_cast<std::int64_t>(t.tick);
        out.max_abs_difference = std::max(out.max_abs_difference, diff);
      }
      out.reports.push_back(scene->state.report);
    }
    // the safety filter, with the limits and activity of that tick
    SafetyLimits l = limits;
    l.max_force = t.max_force;
    l.max_torque = t.max_torque;
    safety.set_limits(l);
    const bool active = (t.flags & kTickSafetyActive) != 0;
    const StepReport& r = scene->state.report;
    double fb = r.f_fused;
    if (feedback == "proximal") fb = r.f_proximal;
    if (feedback == "hand")
      fb = calc_hand_force(r.f_proximal, r.proximal_motion_parts, scene->model.spec.fusion);
    safety.apply(fb, scene->state.report.torque_proximal, 1.0 / rate, active);
    if (!same_bits(safety.force(), t.force_command) ||
        !same_bits(safety.torque(), t.torque_command)) {
      ++out.mismatches;
      if (out.first_mismatch_tick < 0) out.first_mismatch_tick = static_cast<std::int64_t>(t.tick);
      out.max_abs_difference =
          std::max(out.max_abs_difference, std::abs(safety.force() - t.force_command));
    }
  }
  return out;
}

}  // namespace af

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

// nlohmann's message without its "[json.exception.type_error.302] " prefix
std::string json_reason(const nlohmann::json::exception& e) {
  const std::string w = e.what();
  const std::size_t close = w.find("] ");
  return close == std::string::npos ? w : w.substr(close + 2);
}

// one value of the header record, of the type asked for, or a one-line error naming it
class HeaderReader {
 public:
  HeaderReader(const std::string& path, const nlohmann::json& j) : path_(path), j_(j) {}
  double number(const nlohmann::json& obj, const char* key, const std::string& where,
                double def) const {
    if (!obj.contains(key)) return def;
    const nlohmann::json& v = obj[key];
    if (!v.is_number()) bad(where + key, v, "a number");
    return v.get<double>();
  }
  std::string string(const char* key, const std::string& def) const {
    if (!j_.contains(key)) return def;
    const nlohmann::json& v = j_[key];
    if (!v.is_string()) bad(key, v, "a string");
    return v.get<std::string>();
  }
  [[noreturn]] void bad(const std::string& key, const nlohmann::json& v, const char* what) const {
    std::string shown = v.dump();
    if (shown.size() > 40) shown = shown.substr(0, 40) + "...";
    throw std::runtime_error(path_ + ": record 0 (header): " + key + " = " + shown + " must be " +
                             what);
  }

 private:
  const std::string& path_;
  const nlohmann::json& j_;
};

}  // namespace

ReplayResult replay_recording(const std::string& path) {
  const Recording rec = read_recording(path);
  // a cut-off end is what a killed session leaves; damage inside is never "reproduced"
  if (rec.damaged) throw std::runtime_error(rec.problem);
  ReplayResult out;
  out.truncated = rec.truncated;
  out.complete = rec.complete;
  out.problem = rec.problem;
  out.metrics_json = rec.metrics_json;
  const auto header = nlohmann::json::parse(rec.header_json, nullptr, false);
  if (header.is_discarded() || !header.is_object())
    throw std::runtime_error(path + ": record 0 (header): not a JSON object");
  const HeaderReader hr(path, header);
  const std::string device = hr.string("device", "virtual");

  // safety filter as configured in the session
  SafetyLimits limits;
  if (header.contains("safety")) {
    const auto& s = header["safety"];
    if (!s.is_object()) hr.bad("safety", s, "an object");
    limits.max_force = hr.number(s, "max_force", "safety.", limits.max_force);
    limits.max_torque = hr.number(s, "max_torque", "safety.", limits.max_torque);
    limits.force_slew = hr.number(s, "force_slew", "safety.", limits.force_slew);
    limits.torque_slew = hr.number(s, "torque_slew", "safety.", limits.torque_slew);
    limits.ramp_down_time = hr.number(s, "ramp_down_time", "safety.", limits.ramp_down_time);
  }
  const double rate = hr.number(header, "rate", "", 1000.0);
  if (!(rate > 0.0) || !std::isfinite(rate)) hr.bad("rate", header["rate"], "a positive number");
  if (const std::string why = safety_limits_problem(limits); !why.empty())
    throw std::runtime_error(path + ": header: " + why);
  SafetyFilter safety(limits);
  const std::string feedback = hr.string("feedback", "fused");

  std::map<std::uint64_t, const Recording::Scene*> scene_json;
  for (const auto& s : rec.scenes) scene_json[s.generation] = &s;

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
      const std::string where = path + ": record " + std::to_string(it->second->record) +
                                " (scene of generation " + std::to_string(t.generation) + "): ";
      try {
        const auto spec = detail::scene_spec_from_json(nlohmann::json::parse(it->second->json));
        scene = detail::build_scene(spec, device);
        // the tick records hold the driven instrument's input only (docs/runtime.md)
        if (scene->set)
          throw std::runtime_error(
              "an instrument set's session cannot be replayed (its ticks record the driven "
              "instrument only)");
      } catch (const nlohmann::json::exception& e) {
        throw std::runtime_error(where + json_reason(e));
      } catch (const std::exception& e) {
        throw std::runtime_error(where + e.what());
      }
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

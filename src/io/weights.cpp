// Reader of the weights.json that `angioforce calibrate` writes (docs/scenario.md "Fusion").
#include <array>
#include <cmath>
#include <stdexcept>

#include "angioforce/io/scenario.hpp"
#include "text_io.hpp"

namespace af {

namespace {

int component_index(const std::string& name) {
  for (int i = 0; i < kNumComponents; ++i) {
    if (name == component_name(i)) return i;
  }
  return -1;
}

std::string known_components() {
  std::string s;
  for (int i = 0; i < kNumComponents; ++i) s += (i ? ", " : "") + std::string(component_name(i));
  return s;
}

}  // namespace

FusionWeights load_weights_json(const std::string& path) {
  const nlohmann::json j = io_detail::parse_json_text(io_detail::read_text_file(path), path);
  const std::string at = path + ": ";
  if (!j.is_object()) throw InputError(at + "expected a JSON object with \"weights\"");

  if (const auto fit = j.find("format"); fit != j.end() && *fit != "angioforce-weights") {
    throw InputError(at + "format = " + fit->dump() + " is not \"angioforce-weights\"");
  }

  // weights: {component: W_i}; the file may carry more (errors, variances, provenance), which
  // is ignored here
  const auto wit = j.find("weights");
  if (wit == j.end() || !wit->is_object() || wit->empty()) {
    throw InputError(at + "missing \"weights\" object {\"collision\": W, \"friction\": W, ...}");
  }
  std::array<double, kNumComponents> w{0.0, 0.0, 0.0, 0.0};
  std::array<bool, kNumComponents> present{false, false, false, false};
  for (const auto& [name, value] : wit->items()) {
    const int c = component_index(name);
    if (c < 0) {
      throw InputError(at + "unknown key weights." + name + " (known: " + known_components() + ")");
    }
    if (!value.is_number() || !std::isfinite(value.get<double>())) {
      throw InputError(at + "weights." + name + " = " + io_detail::shown(value) +
                       " must be a finite number");
    }
    w[c] = value.get<double>();
    present[c] = true;
  }

  // used: {component: bool} or [names]; absent = the components that have a weight
  std::array<bool, kNumComponents> used = present;
  if (const auto uit = j.find("used"); uit != j.end()) {
    used.fill(false);
    if (uit->is_object()) {
      for (const auto& [name, value] : uit->items()) {
        const int c = component_index(name);
        if (c < 0) throw InputError(at + "unknown key used." + name);
        if (!value.is_boolean()) {
          throw InputError(at + "used." + name + " = " + io_detail::shown(value) +
                           " must be true or false");
        }
        used[c] = value.get<bool>();
      }
    } else if (uit->is_array()) {
      for (const auto& value : *uit) {
        const int c = value.is_string() ? component_index(value.get<std::string>()) : -1;
        if (c < 0)
          throw InputError(at + "used: " + io_detail::shown(value) + " is not a component name");
        used[c] = true;
      }
    } else {
      throw InputError(at + "used must be an object {component: bool} or a list of names");
    }
    for (int c = 0; c < kNumComponents; ++c) {
      if (used[c] && !present[c]) {
        throw InputError(at + "used." + component_name(c) + " is true but weights." +
                         component_name(c) + " is missing");
      }
      if (!used[c]) w[c] = 0.0;
    }
  }

  FusionWeights fw;
  try {
    fw = weights_given(w, used);
  } catch (const std::invalid_argument& e) {
    throw InputError(at + e.what());
  }

  // sigma^2_min of eq. (15) [N^2], optional; calib writes "sigma2_min_N2", the scenario docs
  // spell units in lower case: both are read
  for (const char* key : {"sigma2_min_N2", "sigma2_min_n2"}) {
    const auto sit = j.find(key);
    if (sit == j.end() || sit->is_null()) continue;
    if (!sit->is_number() || !std::isfinite(sit->get<double>()) || sit->get<double>() < 0.0) {
      throw InputError(at + key + " = " + sit->dump() + " must be a finite number >= 0");
    }
    fw.sigma2_min = sit->get<double>();
  }
  // component_gains: {component: g}, optional (1 when absent or null): each component's
  // calibrated scale, which the hand feedback applies to its motion share
  if (const auto git = j.find("component_gains"); git != j.end() && !git->is_null()) {
    if (!git->is_object())
      throw InputError(at + "component_gains must be an object {component: g}");
    for (const auto& [name, value] : git->items()) {
      const int c = component_index(name);
      if (c < 0) throw InputError(at + "unknown key component_gains." + name);
      if (value.is_null()) continue;
      if (!value.is_number() || !std::isfinite(value.get<double>()) || value.get<double>() < 0.0)
        throw InputError(at + "component_gains." + name + " = " + value.dump() +
                         " must be a finite number >= 0");
      fw.component_gains[c] = value.get<double>();
    }
  }
  fw.source = path;
  return fw;
}

}  // namespace af

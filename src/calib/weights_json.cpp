// weights.json writer and reader (schema in docs/calibration.md).
#include "angioforce/calib/weights_json.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "angioforce/io/scenario.hpp"

namespace af::calib {

namespace {

using nlohmann::json;

json stats_json(const ErrorStats& e) {
  return json{{"mean_abs_N", e.mean_abs},
              {"max_abs_N", e.max_abs},
              {"rms_N", e.rms},
              {"n_samples", e.n_samples}};
}

json set_json(const SetErrors& s) {
  json j{{"fused", stats_json(s.fused)},
         {"unfused", stats_json(s.unfused)},
         {"least_squares", stats_json(s.least_squares)}};
  j["proximal"] = s.proximal ? stats_json(*s.proximal) : json(nullptr);
  return j;
}

// component name -> value, null for unused components
template <typename T>
json per_component(const std::array<T, kNumComponents>& v,
                   const std::array<bool, kNumComponents>& used) {
  json j = json::object();
  for (int i = 0; i < kNumComponents; ++i) j[component_name(i)] = used[i] ? json(v[i]) : json();
  return j;
}

}  // namespace

json weights_to_json(const CalibResult& r, const Provenance& p) {
  json doc;
  doc["format"] = kWeightsFormat;
  doc["version"] = kWeightsVersion;
  // the fusion weights, 0 for unused components (what simulate and the live loop read)
  json w = json::object();
  json used = json::object();
  for (int i = 0; i < kNumComponents; ++i) {
    w[component_name(i)] = r.used[i] ? r.weights.w[i] : 0.0;
    used[component_name(i)] = r.used[i];
  }
  doc["weights"] = w;
  doc["used"] = used;
  doc["variances_N2"] = per_component(r.variance, r.used);
  doc["sigma2_min_N2"] = r.weights.sigma2_min ? json(*r.weights.sigma2_min) : json();
  doc["gains"] = per_component(r.gains, r.used);
  doc["reference_total"] = r.ref_total_is_f_sum ? "f_sum" : "sum of reference components";
  // errors against the reference total, pooled over each set, and per trace
  json errors;
  errors["train"] = set_json(r.train);
  errors["test"] = r.test ? set_json(*r.test) : json();
  json per = json::array();
  for (const TraceErrors& t : r.per_trace) {
    json e = set_json(t.all);
    e["file"] = t.name;
    e["set"] = t.held_out ? "test" : "train";
    per.push_back(e);
  }
  errors["per_trace"] = per;
  doc["errors"] = errors;
  // the paper's numbers, for comparison (§V)
  doc["paper"] = json{{"weights", {{"collision", 0.856}, {"friction", 0.144}}},
                      {"mean_abs_fused_N", 0.0098},
                      {"mean_abs_unfused_N", 0.014}};
  doc["provenance"] = json{{"tool", "angioforce calibrate"},
                           {"scenario", p.scenario},
                           {"scenario_source", p.scenario_source},
                           {"overrides", p.overrides},
                           {"train", p.train},
                           {"test", p.test},
                           {"instrument", p.instrument},
                           {"n_nodes", p.n_nodes},
                           {"dt_s", p.dt}};
  return doc;
}

FusionWeights weights_from_json(const json& doc, const std::string& name) {
  // shape: an object with "weights" and "used" objects keyed by component name
  if (!doc.is_object()) throw InputError(name + ": expected a JSON object");
  if (doc.contains("format") && doc["format"] != kWeightsFormat)
    throw InputError(name + ": format = " + doc["format"].dump() + " must be \"" + kWeightsFormat +
                     "\"");
  for (const char* key : {"weights", "used"})
    if (!doc.contains(key) || !doc[key].is_object())
      throw InputError(name + ": missing object \"" + key + "\"");
  auto index_of = [&](const std::string& comp, const char* key) {
    for (int i = 0; i < kNumComponents; ++i)
      if (comp == component_name(i)) return i;
    throw InputError(name + ": " + key + "." + comp +
                     ": unknown component (known: collision, friction, blood, viscous)");
  };
  std::array<double, kNumComponents> w{};
  std::array<bool, kNumComponents> used{};
  for (const auto& [comp, v] : doc["used"].items()) {
    if (!v.is_boolean())
      throw InputError(name + ": used." + comp + " = " + v.dump() + " must be true or false");
    used[index_of(comp, "used")] = v.get<bool>();
  }
  for (const auto& [comp, v] : doc["weights"].items()) {
    const int i = index_of(comp, "weights");
    if (!v.is_number())
      throw InputError(name + ": weights." + comp + " = " + v.dump() + " must be a number");
    w[i] = v.get<double>();
  }
  for (int i = 0; i < kNumComponents; ++i)
    if (used[i] && !doc["weights"].contains(component_name(i)))
      throw InputError(name + ": weights." + component_name(i) + " missing for a used component");

  // sum to one, finite, >= 0 (eq. 13)
  FusionWeights out;
  try {
    out = weights_given(w, used);
  } catch (const std::invalid_argument& e) {
    throw InputError(name + ": " + e.what());
  }
  if (doc.contains("sigma2_min_N2") && doc["sigma2_min_N2"].is_number())
    out.sigma2_min = doc["sigma2_min_N2"].get<double>();
  out.source = name;
  return out;
}

FusionWeights read_weights_json(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open: " + std::strerror(errno));
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::parse_error& e) {
    // line and column of the parser's byte position
    const std::size_t pos = std::min<std::size_t>(e.byte == 0 ? 0 : e.byte - 1, text.size());
    std::size_t line = 1, col = 1;
    for (std::size_t k = 0; k < pos; ++k) {
      if (text[k] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    std::string what = e.what();
    const auto colon = what.rfind(": ");
    if (colon != std::string::npos) what = what.substr(colon + 2);
    throw InputError(path + ":" + std::to_string(line) + ":" + std::to_string(col) + ": " + what);
  }
  return weights_from_json(doc, path);
}

void write_file_atomic(const std::string& path, const std::string& text) {
  // write path.tmp, then rename over path: never a half-written file
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(path + ": cannot write: " + std::strerror(errno));
    out << text;
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      throw InputError(path + ": cannot write: " + std::strerror(errno));
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw InputError(path + ": cannot write: " + ec.message());
  }
}

}  // namespace af::calib

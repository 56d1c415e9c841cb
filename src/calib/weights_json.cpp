// weights.json writer and reader (schema in docs/calibration.md).
#include "angioforce/calib/weights_json.hpp"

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
         {"least_squares", stats_json(s.least_squares)},
         {"fused_relative", stats_json(s.fused_relative)}};
  j["proximal"] = s.proximal ? stats_json(*s.proximal) : json(nullptr);
  j["hand"] = s.hand ? stats_json(*s.hand) : json(nullptr);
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
  // beside eq. 16: weights from the variances of the relative error, and each component's own
  // scale against its reference (read back as the hand feedback's gains)
  json wr = json::object();
  for (int i = 0; i < kNumComponents; ++i)
    wr[component_name(i)] = r.used[i] ? r.weights_relative.w[i] : 0.0;
  doc["weights_relative"] = wr;
  doc["variances_relative"] = per_component(r.variance_relative, r.used);
  doc["component_gains"] = per_component(r.component_gains, r.used);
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
  if (p.instrument_index >= 0) doc["provenance"]["instrument_index"] = p.instrument_index;
  return doc;
}

}  // namespace af::calib

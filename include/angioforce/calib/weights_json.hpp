#pragma once
/// weights.json, the file `angioforce calibrate` writes and `simulate` / the live loop read
/// (schema in docs/calibration.md, "weights.json").

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "angioforce/calib/calibrate.hpp"
#include "angioforce/fusion/fusion.hpp"

namespace af::calib {

/// Where a calibration came from (written under "provenance").
struct Provenance {
  std::string scenario;                ///< scenario name
  std::string scenario_source;         ///< "built-in" or the scenario file path
  std::vector<std::string> overrides;  ///< --set key=value, in order
  std::vector<std::string> train;      ///< training reference files
  std::vector<std::string> test;       ///< held-out reference files
  std::string instrument;              ///< instrument name of the model
  int n_nodes = 0;
  double dt = 0.0;  ///< [s]
};

/// Format tag and version written into every weights.json.
constexpr const char* kWeightsFormat = "angioforce-weights";
constexpr int kWeightsVersion = 1;

/// The weights.json document of a calibration.
nlohmann::json weights_to_json(const CalibResult& result, const Provenance& provenance);

/// Fusion weights from a weights.json document (`name` prefixes messages). Reads "weights" and
/// "used" (component name -> number / bool; missing components are unused) and
/// "sigma2_min_N2" when present; checks them with weights_given (finite, >= 0, sum 1). Throws
/// InputError naming the key.
FusionWeights weights_from_json(const nlohmann::json& doc, const std::string& name);

/// Reads and parses a weights.json file. Throws InputError naming file, line and column for
/// malformed JSON and the key for bad content. `source` of the result is the path.
FusionWeights read_weights_json(const std::string& path);

/// Writes `text` to `path` atomically (path.tmp, then rename). Throws InputError.
void write_file_atomic(const std::string& path, const std::string& text);

}  // namespace af::calib

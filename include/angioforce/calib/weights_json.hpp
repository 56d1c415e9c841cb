#pragma once
/// weights.json, the file `angioforce calibrate` writes and `simulate` / the live loop read
/// (schema in docs/calibration.md, "weights.json").

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "angioforce/calib/calibrate.hpp"
#include "angioforce/output/output_file.hpp"

namespace af::calib {

/// Where a calibration came from (written under "provenance").
struct Provenance {
  std::string scenario;                ///< scenario name
  std::string scenario_source;         ///< "built-in" or the scenario file path
  std::vector<std::string> overrides;  ///< --set key=value, in order
  std::vector<std::string> train;      ///< training reference files
  std::vector<std::string> test;       ///< held-out reference files
  std::string instrument;              ///< instrument name of the model
  int instrument_index = -1;           ///< k of an instrument set's instrument, -1 for one
  int n_nodes = 0;
  double dt = 0.0;  ///< [s]
};

/// Format tag and version written into every weights.json.
constexpr const char* kWeightsFormat = "angioforce-weights";
constexpr int kWeightsVersion = 1;

/// The weights.json document of a calibration.
nlohmann::json weights_to_json(const CalibResult& result, const Provenance& provenance);

/// weights.json is read back by af::load_weights_json (io/scenario.hpp, owned by io): one
/// reader for simulate, the live loop and the tests here.

/// weights.json and the report are written with af::write_file_atomic / af::OutputFile
/// (output/output_file.hpp, docs/output-files.md).

}  // namespace af::calib

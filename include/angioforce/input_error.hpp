#pragma once
/// The one error type of untrusted input, below every module that reads any (surfaces,
/// scenarios, CSV, weights, recordings, messages).

#include <stdexcept>

namespace af {

/// Every input problem (files, JSON, values, trajectories): a one-line message that names the
/// place ("bend.json:12:5: ...", "scenario.json: instrument.radius_m = -0.001 must be > 0").
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace af

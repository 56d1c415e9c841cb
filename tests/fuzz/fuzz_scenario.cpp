// libFuzzer target: a scenario file (JSON) through load_scenario, validation and model build.
// An InputError (or MeshError from a mesh vessel) is the expected answer to bad input.
#include "angioforce/io/scenario.hpp"
#include "angioforce/mesh/surface.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = af::fuzz::write_input("scenario.json", data, size);
  try {
    (void)af::load_scenario(path);
  } catch (const af::InputError&) {
  } catch (const af::MeshError&) {
  }
  return 0;
}

// libFuzzer target: the weights.json reader. An InputError is the expected answer.
#include "angioforce/io/scenario.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = af::fuzz::write_input("weights.json", data, size);
  try {
    (void)af::load_weights_json(path);
  } catch (const af::InputError&) {
  }
  return 0;
}

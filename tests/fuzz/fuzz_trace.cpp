// libFuzzer target: the trace CSV reader (simulate's output, calibrate's input). An
// InputError is the expected answer.
#include "angioforce/io/scenario.hpp"
#include "angioforce/io/trace.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = af::fuzz::write_input("trace.csv", data, size);
  try {
    (void)af::read_trace_csv(path);
  } catch (const af::InputError&) {
  }
  return 0;
}

// libFuzzer target: the OBJ reader on arbitrary bytes. A MeshError is the
// expected answer to bad input; any other exception, a crash or a sanitizer report is a bug.
#include "angioforce/mesh/surface.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = af::fuzz::write_input("input.obj", data, size);
  try {
    (void)af::read_obj(path);
  } catch (const af::MeshError&) {
  }
  return 0;
}

// libFuzzer target: the VTK XML PolyData reader (every encoding, zlib) on arbitrary bytes, as
// a surface and as a centerline. A MeshError is the expected answer to bad input.
#include "angioforce/mesh/polydata.hpp"
#include "angioforce/mesh/surface.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = af::fuzz::write_input("input.vtp", data, size);
  try {
    (void)af::read_vtp_surface(path);
  } catch (const af::MeshError&) {
  }
  try {
    (void)af::read_centerline(path);
  } catch (const af::MeshError&) {
  }
  return 0;
}

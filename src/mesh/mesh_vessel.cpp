// Temporary until the CT anatomy module lands (issue 3): refuses mesh vessels clearly.
#include "angioforce/mesh/mesh_vessel.hpp"

#include "angioforce/io/scenario.hpp"

namespace af {
MeshVessel load_mesh_vessel(const nlohmann::json&, const std::filesystem::path&) {
  throw InputError("vessel.type = \"mesh\" is not supported by this build");
}
}  // namespace af

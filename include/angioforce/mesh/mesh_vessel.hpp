#pragma once
/// Entry point from the scenario loader into CT anatomy (issue 3).

#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>

#include "angioforce/vessel/lumen.hpp"

namespace af {

struct MeshVessel {
  std::shared_ptr<const Lumen> lumen;
  AccessPort access;
};

/// Builds a mesh-backed lumen from a scenario's "vessel" object of type "mesh" (surface file,
/// optional centerline, units, access, flows; docs/scenario.md). Relative paths resolve against
/// `base_dir`. Throws af::InputError naming the file and the problem.
MeshVessel load_mesh_vessel(const nlohmann::json& vessel, const std::filesystem::path& base_dir);

}  // namespace af

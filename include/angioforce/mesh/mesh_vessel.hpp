#pragma once
/// Entry point from the scenario loader into CT anatomy (issue 3). The keys of a vessel object
/// of type "mesh" are documented in docs/ct-anatomy.md.

#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "angioforce/mesh/mesh_lumen.hpp"
#include "angioforce/vessel/lumen.hpp"

namespace af {

struct MeshVessel {
  std::shared_ptr<const Lumen> lumen;
  AccessPort access;
};

/// Builds a mesh-backed lumen from a scenario's "vessel" object of type "mesh" (surface file,
/// optional centerline, units, access, flows; docs/ct-anatomy.md). Relative paths resolve against
/// `base_dir`. Throws af::InputError naming the file and the problem.
MeshVessel load_mesh_vessel(const nlohmann::json& vessel, const std::filesystem::path& base_dir);

/// What loading found, for `angioforce inspect` and tests.
struct MeshVesselInfo {
  std::filesystem::path surface_file;
  std::vector<std::filesystem::path> centerline_files;  ///< none when computed from the surface
  std::string units;                                    ///< "mm" or "m", as declared
  SurfaceReport report;                                 ///< counts, bounding box [m], warnings
  std::vector<OpenEnd> open_ends;                       ///< [m]
  int access_end = 0;                                   ///< open end the instrument enters
  int inlet_end = 0;                                    ///< open end where the inlet flow enters
  double sdf_resolution = 0.0;                          ///< [m]
  SurfaceField::Stats sdf;
  double centerline_index_bytes = 0.0;
  double load_seconds = 0.0;        ///< [s] wall: reading, clean-up, field, centerline, index
  double read_seconds = 0.0;        ///< [s] wall: reading the surface file
  double surface_seconds = 0.0;     ///< [s] wall: weld, winding, open ends (prepare_surface)
  double centerline_seconds = 0.0;  ///< [s] wall: reading/clipping or computing the centerline
  double index_seconds = 0.0;       ///< [s] wall: centerline tree and its nearest-place index
  std::shared_ptr<const MeshLumen> mesh_lumen;
};

/// As above, and fills `info`.
MeshVessel load_mesh_vessel(const nlohmann::json& vessel, const std::filesystem::path& base_dir,
                            MeshVesselInfo& info);

}  // namespace af

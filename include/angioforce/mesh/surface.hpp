#pragma once
/// CT lumen surfaces (issue 3): readers for STL (ASCII and binary), OBJ and VTK XML PolyData,
/// and the clean-up every surface goes through before it becomes a lumen: weld, drop degenerate
/// triangles, make the winding consistent and point the normals INTO the lumen, and find the open
/// ends (inlets/outlets) as boundary loops. Not for the haptic path (allocates, throws).

#include <array>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "angioforce/math.hpp"

namespace af {

/// Every problem with a mesh or centerline file: a one-line message naming the file and the
/// problem ("carotids.stl: binary STL says 2289 triangles (84 + 50*2289 = 114534 bytes) but the
/// file has 1000 bytes"). load_mesh_vessel rethrows it as af::InputError.
class MeshError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Plain triangle soup or indexed mesh. Coordinates in the file's units until scaled.
struct TriangleMesh {
  std::vector<Vec3> vertices;
  std::vector<std::array<int, 3>> triangles;
};

/// Reads an STL file, ASCII or binary (detected from the file size, not from the "solid"
/// keyword, which some binary writers also put in the header). Each triangle gets three fresh
/// vertices (no welding). Throws MeshError naming the file: truncated file, triangle count that
/// does not match the size (84 + 50 n bytes), non-finite coordinates, parse errors with line.
TriangleMesh read_stl(const std::filesystem::path& path);

/// Reads the `v` and `f` statements of a Wavefront OBJ (everything else, `mtllib` included, is
/// ignored); polygons are fan-triangulated from their first vertex. Throws MeshError
/// "<file>:<line>: OBJ: ..." for a non-finite or malformed coordinate, an index of no vertex.
TriangleMesh read_obj(const std::filesystem::path& path);

/// Reads the Polys of a VTK XML PolyData file (.vtp); polygons are fan-triangulated.
TriangleMesh read_vtp_surface(const std::filesystem::path& path);

/// Dispatches on the extension (.stl, .obj, .vtp; case-insensitive). Throws MeshError.
TriangleMesh read_surface(const std::filesystem::path& path);

/// Writes a binary STL (tests and tools; float32 coordinates in the mesh's units).
void write_stl_binary(const std::filesystem::path& path, const TriangleMesh& mesh,
                      const std::string& header = "angioforce");
/// Writes an ASCII STL ("%.9g" coordinates).
void write_stl_ascii(const std::filesystem::path& path, const TriangleMesh& mesh);

/// One open end of the lumen (an inlet or outlet): a boundary loop of the surface.
struct OpenEnd {
  Vec3 center = Vec3::Zero();   ///< [m] mean of the loop's vertices
  Vec3 normal = Vec3::UnitX();  ///< unit normal of the loop's plane, pointing OUT of the lumen
  double radius = 0.0;          ///< [m] mean distance of the loop's vertices to `center`
  double min_radius = 0.0;      ///< [m] smallest such distance
  double max_radius = 0.0;      ///< [m] largest such distance
  std::vector<int> loop;        ///< vertex indices of the loop, in order
};

/// Options of `prepare_surface`.
struct SurfaceOptions {
  /// [m] vertices closer than this are merged (spatial hash with cells of this size). 0.1 um:
  /// merges the copies of a vertex that STL stores per triangle (bit-identical or float32
  /// rounding apart) but keeps the shared aorta's real sub-0.01 mm edges (README counts).
  double weld_tolerance = 1.0e-7;
  /// a boundary loop is an open end when its radius is at least this fraction of the largest
  /// loop's radius and at least `min_open_end_radius`; smaller loops are holes (warned about and
  /// closed like the ends for the inside test, but no instrument passes them).
  double open_end_fraction = 0.2;
  double min_open_end_radius = 0.5e-3;  ///< [m]
};

/// What `prepare_surface` found and did.
struct SurfaceReport {
  int n_vertices_in = 0;
  int n_triangles_in = 0;
  int n_vertices = 0;                 ///< after welding (unused vertices removed)
  int n_triangles = 0;                ///< after dropping degenerate and duplicate triangles
  int n_degenerate = 0;               ///< triangles dropped: repeated vertex or zero area
  int n_duplicate = 0;                ///< triangles dropped: same three vertices as another
  int n_flipped_for_consistency = 0;  ///< triangles re-oriented to agree with their neighbours
  int n_non_manifold_edges = 0;       ///< edges shared by more than two triangles
  int n_boundary_edges = 0;
  int n_components = 0;            ///< connected components of the surface
  bool flipped_to_inward = false;  ///< the whole winding was reversed to point normals inward
  double signed_volume = 0.0;      ///< [m^3] of the capped surface, after normalising (< 0)
  Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();  ///< [m] bounding box
  std::vector<OpenEnd> holes;                 ///< boundary loops too small to be open ends
  std::vector<std::string> warnings;
};

/// A surface ready for distance queries: welded, consistently wound with normals INTO the
/// lumen (negative signed volume, as in the shared data), open ends sorted by radius (largest
/// first; ties by x, y, z of the centre). `capped` = `mesh` plus a fan cap over every boundary
/// loop (open ends and holes), closing the surface for the inside/outside test; cap triangles
/// come after the mesh's own, from index mesh.triangles.size().
struct PreparedSurface {
  TriangleMesh mesh;    ///< [m]
  TriangleMesh capped;  ///< [m]
  std::vector<OpenEnd> open_ends;
  SurfaceReport report;
};

/// Cleans up a surface whose coordinates are already in metres. `name` (the file) goes into
/// error messages. Throws MeshError: no triangles, non-finite coordinates, no closed volume.
PreparedSurface prepare_surface(const TriangleMesh& mesh, const SurfaceOptions& opt,
                                const std::string& name);

/// Scales every coordinate (e.g. 1e-3 for millimetres to metres).
void scale_mesh(TriangleMesh& mesh, double factor);

/// Loop (1-to-4) subdivision without smoothing: each triangle split at its edge midpoints
/// (shared midpoints are shared vertices). Used to make large test meshes from real ones.
TriangleMesh subdivide_midpoint(const TriangleMesh& mesh);

}  // namespace af

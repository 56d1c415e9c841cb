#pragma once
/// Contact against a real CT surface at haptic rates (issue 3): a sparse signed distance field
/// of the capped surface, opened at the vessel's open ends by short tube extensions, and a
/// nearest-centerline index; together they answer af::Lumen queries in bounded time without
/// allocating. docs/ct-anatomy.md describes the structure, its resolution and its memory.

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "angioforce/mesh/surface.hpp"
#include "angioforce/vessel/lumen.hpp"

namespace af {

/// Options of the signed distance field.
struct SdfOptions {
  double resolution = 0.5e-3;  ///< [m] node spacing h of the fine grid (bricks of 8^3 cells)
  /// [m] half-width of the band around the wall where the fine grid is exact to within the
  /// interpolation error; beyond it a coarse grid (spacing 8 h) keeps the sign and |d| >= band
  double band = 3.0e-3;
  /// [m] how far each open end's tube extension reaches out of the surface (0 = not opened)
  double end_extension = 0.05;
  /// [-] the tube extension starts this many end radii inside the surface
  double end_depth = 2.0;
  int threads = 2;  ///< threads used to fill the grid (1 = none started)
  /// fine nodes certainly deeper inside than band + 2 resolution take the distance to the
  /// triangle that a walk over the surface reaches from their neighbours' closest triangles
  /// (docs/ct-anatomy.md, "Performance"); false = an exact BVH search there too
  bool walk_deep = true;
};

/// Signed distance to the lumen wall, > 0 inside: max(SDF of the capped surface, open-end tube
/// extensions). Immutable after construction; queries are noexcept, allocation-free, O(1) plus
/// one term per open end.
class SurfaceField {
 public:
  /// Throws MeshError when the resolution would need more than 2^31 nodes or is not > 0.
  SurfaceField(const PreparedSurface& surface, const SdfOptions& opt);
  ~SurfaceField();
  SurfaceField(const SurfaceField&) = delete;
  SurfaceField& operator=(const SurfaceField&) = delete;

  /// [m] clearance at p and its gradient (unit or zero): the direction in which clearance grows.
  double sample(const Vec3& p, Vec3& gradient) const noexcept;
  /// Only the capped surface's SDF (no open-end extensions), trilinear from the grid.
  double sample_surface(const Vec3& p, Vec3& gradient) const noexcept;
  /// Exact signed distance to the capped surface by a BVH search (slow; for tests and the
  /// build). > 0 inside.
  double exact_surface_distance(const Vec3& p) const;
  /// Exact clearance: max(exact_surface_distance, open-end extensions). Slow, as above.
  double exact_clearance(const Vec3& p) const;
  /// Exact clearance and its gradient (unit or zero) in one BVH search: away from the closest
  /// wall point inside, toward it outside, or along the winning open-end extension. `hint`
  /// (a triangle index or -1) seeds the search and returns the closest triangle, so that a
  /// caller walking along a path reuses it.
  double exact_clearance(const Vec3& p, Vec3& gradient, int& hint) const;

  const std::vector<OpenEnd>& open_ends() const noexcept { return ends_; }
  void bounds(Vec3& lo, Vec3& hi) const noexcept;
  double resolution() const noexcept { return h_; }
  double band() const noexcept { return band_; }

  struct Stats {
    std::array<int, 3> bricks = {0, 0, 0};  ///< bricks per axis
    std::size_t n_bricks_active = 0;
    std::size_t bytes_grid = 0;  ///< fine bricks + brick index + coarse grid: what queries touch
    std::size_t bytes_bvh = 0;   ///< the BVH and mesh kept for exact queries
    double build_seconds = 0.0;
    double coarse_seconds = 0.0;   ///< of build_seconds: the coarse grid (one node per brick)
    std::size_t n_far_nodes = 0;   ///< fine nodes certainly outside beyond band + 2h: coarse values
    std::size_t n_deep_nodes = 0;  ///< fine nodes certainly inside beyond band + 2h: surface walk
  };
  const Stats& stats() const noexcept { return stats_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::vector<OpenEnd> ends_;
  double h_ = 0.0;
  double band_ = 0.0;
  Stats stats_;
};

/// Lumen of a CT surface: clearance and wall normal from a SurfaceField, centerline place
/// (branch, arc length, tangent, radius, wall thickness, flow) from the nearest segment of the
/// centerline tree, found through a uniform grid of candidate lists built once.
class MeshLumen final : public Lumen {
 public:
  /// Validates the tree (std::invalid_argument) and builds the centerline index.
  MeshLumen(std::shared_ptr<const SurfaceField> field, CenterlineTree tree);
  ~MeshLumen() override;

  void query_batch(std::span<const Vec3> points, std::span<LumenSample> out,
                   std::span<std::int32_t> hints) const noexcept override;
  const CenterlineTree& centerline() const noexcept override;
  void bounds(Vec3& lo, Vec3& hi) const noexcept override;

  const SurfaceField& field() const noexcept { return *field_; }
  std::size_t centerline_index_bytes() const noexcept;

  /// Keeps a copy of `mesh` [m] (the cleaned, uncapped surface) for display_surface.
  void set_display_surface(const TriangleMesh& mesh);
  void display_surface(std::vector<float>& xyz,
                       std::vector<std::uint32_t>& triangles) const override;

 private:
  struct Index;
  std::vector<float> display_xyz_;  ///< [m]
  std::vector<std::uint32_t> display_triangles_;
  std::shared_ptr<const SurfaceField> field_;
  CenterlineTree tree_;
  std::unique_ptr<Index> index_;
};

// ---- centerlines from surfaces (not for the haptic path) ----

/// Options of `compute_centerline_paths`.
struct CenterlineOptions {
  double voxel = 0.0;                ///< [m] search grid spacing; 0 = smallest end radius / 6
  double power = 2.0;                ///< cost per length 1 / clearance^power
  double spacing = 0.5e-3;           ///< [m] point spacing of the result
  std::size_t max_voxels = 4000000;  ///< the grid is coarsened until it fits
  int threads = 2;                   ///< threads for the voxel grid and the ridge pull (1 = none)
};

/// Paths of maximal wall clearance from open end `access_end` to every other open end: a
/// shortest path on a voxel grid (cost 1/clearance^p), pulled onto the ridge of the distance
/// field in each cross-section, smoothed and resampled. Radius = clearance. Every path starts at
/// the access end's centre. Throws MeshError when an end cannot be reached.
struct CenterlinePaths {
  std::vector<std::vector<Vec3>> paths;     ///< [m], one per other open end
  std::vector<std::vector<double>> radius;  ///< [m]
  std::vector<int> end_index;               ///< open end each path leads to (-1: none)
  int access_end = 0;                       ///< open end where every path starts
};
CenterlinePaths compute_centerline_paths(const SurfaceField& field, int access_end,
                                         const CenterlineOptions& opt = {});

/// Clips polylines to the surface's open ends (the part beyond an end's plane near that end is
/// cut, the cut point interpolated) and orients them into paths from the access end, one per
/// other end they reach; lines that share a source are re-rooted at the access end.
/// Throws MeshError (with `name`) when no line reaches the access end or a point lies outside.
CenterlinePaths centerline_paths_from_lines(const SurfaceField& field,
                                            std::vector<std::vector<Vec3>> lines,
                                            std::vector<std::vector<double>> radius, int access_end,
                                            const std::string& name);

/// Options of `build_centerline_tree`.
struct TreeOptions {
  double wall_thickness = 0.4e-3;  ///< [m] X at every point (paper §III.A)
  double inlet_flow = 0.0;         ///< [m^3/s] flow entering at `inlet_end`
  int inlet_end = 0;               ///< open end where blood enters
  double merge_tolerance = 0.25;   ///< [-] paths closer than this times the radius are merged
};

/// Merges paths that share their start into a tree: branch 0 starts at the access end, a branch
/// ends at each bifurcation (where a path leaves the others by more than merge_tolerance * R) and
/// at each open end. Flow: `inlet_flow` enters at `inlet_end`; at each bifurcation it splits over
/// the downstream branches in proportion to r^3 (Murray's law, r = median branch radius).
CenterlineTree build_centerline_tree(const CenterlinePaths& paths, const TreeOptions& opt,
                                     const std::vector<OpenEnd>& ends);

}  // namespace af

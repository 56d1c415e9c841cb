// `angioforce inspect <mesh|scenario.json> [--units mm|m]`: what the CT anatomy loader finds in a
// surface (counts, bounding box, open ends, warnings) and what it builds from it (centerline
// branches, distance field), without simulating anything.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "angioforce/input_limits.hpp"
#include "angioforce/io/scenario.hpp"
#include "angioforce/mesh/mesh_vessel.hpp"
#include "angioforce/mesh/surface.hpp"
#include "commands.hpp"

namespace af::cli {
namespace {

namespace fs = std::filesystem;

void print_surface(const MeshVesselInfo& info) {
  const SurfaceReport& r = info.report;
  std::printf("surface:    %s\n", info.surface_file.string().c_str());
  std::printf("units:      %s\n", info.units.c_str());
  std::printf("vertices:   %d read, %d after welding\n", r.n_vertices_in, r.n_vertices);
  std::printf("triangles:  %d read, %d kept (%d degenerate, %d duplicate dropped)\n",
              r.n_triangles_in, r.n_triangles, r.n_degenerate, r.n_duplicate);
  std::printf("winding:    %s; %d triangles re-oriented for consistency; capped volume %.3f cm^3\n",
              r.flipped_to_inward ? "reversed to point normals into the lumen"
                                  : "normals already point into the lumen",
              r.n_flipped_for_consistency, -r.signed_volume * 1e6);
  std::printf("bounds:     x %.2f..%.2f  y %.2f..%.2f  z %.2f..%.2f mm\n", r.lo.x() * 1e3,
              r.hi.x() * 1e3, r.lo.y() * 1e3, r.hi.y() * 1e3, r.lo.z() * 1e3, r.hi.z() * 1e3);
  std::printf("edges:      %d boundary, %d non-manifold; %d piece(s); %zu hole(s)\n",
              r.n_boundary_edges, r.n_non_manifold_edges, r.n_components, r.holes.size());
  std::printf("open ends:  %zu (index: centre [mm], outward normal, radius mean [min-max] mm)\n",
              info.open_ends.size());
  for (std::size_t i = 0; i < info.open_ends.size(); ++i) {
    const OpenEnd& e = info.open_ends[i];
    std::printf("  %zu: (%.2f, %.2f, %.2f)  n (%.3f, %.3f, %.3f)  r %.2f [%.2f-%.2f]  %zu edges\n",
                i, e.center.x() * 1e3, e.center.y() * 1e3, e.center.z() * 1e3, e.normal.x(),
                e.normal.y(), e.normal.z(), e.radius * 1e3, e.min_radius * 1e3, e.max_radius * 1e3,
                e.loop.size());
  }
}

void print_branches(const CenterlineTree& tree) {
  std::printf("branches:   %zu (index name parent: length, radius min-max, flow)\n",
              tree.branches.size());
  for (std::size_t b = 0; b < tree.branches.size(); ++b) {
    const Branch& br = tree.branches[b];
    double rmin = 1e300, rmax = 0;
    for (double r : br.radius) {
      rmin = std::min(rmin, r);
      rmax = std::max(rmax, r);
    }
    std::printf("  %zu %-12s parent %2d: %6.1f mm, r %.2f-%.2f mm, %.3f L/min %s\n", b,
                br.name.c_str(), br.parent_index, branch_length(br) * 1e3, rmin * 1e3, rmax * 1e3,
                br.flow_rate * 60000.0,
                br.flow_rate > 0 ? (br.flow_direction > 0 ? "(start->end)" : "(end->start)") : "");
  }
}

void print_lumen(const MeshVesselInfo& info, const MeshVessel& mv) {
  std::printf(
      "access:     open end %d, point (%.2f, %.2f, %.2f) mm, direction (%.3f, %.3f, %.3f)\n",
      info.access_end, mv.access.point.x() * 1e3, mv.access.point.y() * 1e3,
      mv.access.point.z() * 1e3, mv.access.direction.x(), mv.access.direction.y(),
      mv.access.direction.z());
  std::printf("inlet:      open end %d\n", info.inlet_end);
  if (info.centerline_files.empty()) {
    std::printf("centerline: computed from the surface (maximal wall clearance)\n");
  }
  for (const auto& f : info.centerline_files) std::printf("centerline: %s\n", f.string().c_str());
  print_branches(mv.lumen->centerline());
  const auto& s = info.sdf;
  std::printf(
      "distance field: %.3f mm grid, %d x %d x %d bricks of 8^3 cells, %zu fine; %.2f MB "
      "(+ %.2f MB BVH, %.2f MB centerline index)\n",
      info.sdf_resolution * 1e3, s.bricks[0], s.bricks[1], s.bricks[2], s.n_bricks_active,
      s.bytes_grid / 1048576.0, s.bytes_bvh / 1048576.0, info.centerline_index_bytes / 1048576.0);
  std::printf("loaded in:  %.2f s (distance field %.2f s)\n", info.load_seconds, s.build_seconds);
}

// a built-in scenario (procedural vessel): its centerline tree, the branch names of `tip_branch`
void run_builtin(const std::string& name) {
  const Scenario sc = load_scenario(name);
  std::printf("scenario:   %s (built-in): %s\n", sc.name.c_str(), sc.description.c_str());
  std::printf("vessel:     %s (procedural)\n",
              sc.json.at("vessel").value("type", std::string("?")).c_str());
  print_branches(sc.spec.lumen->centerline());
}

void run(const std::string& path, const std::string& units, bool units_given) {
  for (const auto& [name, description] : builtin_scenarios()) {
    if (name == path && !fs::exists(path)) {
      if (units_given) throw std::runtime_error("--units is for a mesh file, not for " + path);
      run_builtin(path);
      return;
    }
  }
  nlohmann::json vessel;
  fs::path base;
  std::string ext = fs::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".json") {
    if (units_given) {
      throw std::runtime_error("--units is for a mesh file; " + path +
                               " declares its units in vessel.units");
    }
    const std::string text = read_regular_file<std::runtime_error>(path);
    if (const std::size_t at = json_too_deep_at(text); at != std::string::npos) {
      throw std::runtime_error(path + ": JSON nested deeper than " + std::to_string(kMaxJsonDepth) +
                               " levels (at byte " + std::to_string(at + 1) + ")");
    }
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
      throw std::runtime_error(path + ": " + e.what());
    }
    if (!j.contains("vessel") || !j["vessel"].is_object()) {
      throw std::runtime_error(path + ": no vessel object");
    }
    vessel = j["vessel"];
    if (vessel.value("type", std::string()) != "mesh") {
      throw std::runtime_error(path + ": vessel.type is \"" + vessel.value("type", std::string()) +
                               "\", not \"mesh\"; inspect looks at CT surfaces");
    }
    base = fs::path(path).parent_path();
  } else {
    if (units != "mm" && units != "m") throw std::runtime_error("--units must be mm or m");
    vessel = {{"type", "mesh"}, {"surface", fs::absolute(path).string()}, {"units", units}};
    if (!units_given)
      std::printf("note: --units not given, reading %s as millimetres\n", path.c_str());
  }
  MeshVesselInfo info;
  MeshVessel mv;
  try {
    mv = load_mesh_vessel(vessel, base, info);
  } catch (const InputError&) {
    // a surface that reads but cannot become a lumen (e.g. capped): still show what it is
    if (info.report.n_triangles > 0) {
      print_surface(info);
      for (const auto& w : info.report.warnings) std::printf("warning: %s\n", w.c_str());
    }
    throw;
  }
  print_surface(info);
  print_lumen(info, mv);
  if (info.report.warnings.empty()) std::printf("warnings:   none\n");
  for (const auto& w : info.report.warnings) std::printf("warning: %s\n", w.c_str());
}

}  // namespace

void register_inspect(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "inspect",
      "Show what a CT surface (STL/OBJ/VTP), a mesh scenario or a built-in scenario "
      "contains: counts, bounds, open ends, centerline branches, warnings");
  auto path = std::make_shared<std::string>();
  auto units = std::make_shared<std::string>("mm");
  cmd->add_option("path", *path,
                  "surface file (.stl, .obj, .vtp), scenario (.json) or built-in scenario name")
      ->required();
  auto* u = cmd->add_option("--units", *units,
                            "units of a surface file's coordinates (mm or m; "
                            "default mm)");
  cmd->callback([path, units, u] { run(*path, *units, u->count() > 0); });
}

}  // namespace af::cli

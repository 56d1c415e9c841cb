// The "mesh" vessel of a scenario: keys validated here (docs/ct-anatomy.md), then surface ->
// clean-up -> signed distance field -> centerline (supplied or computed) -> tree -> MeshLumen.
#include "angioforce/mesh/mesh_vessel.hpp"

#include <chrono>
#include <set>
#include <sstream>

#include "angioforce/input_error.hpp"
#include "angioforce/mesh/polydata.hpp"

namespace af {
namespace {

using nlohmann::json;

[[noreturn]] void bad(const std::string& key, const std::string& what) {
  throw InputError("vessel." + key + " " + what);
}

double number(const json& v, const char* key, double def, double lo, double hi) {
  if (!v.contains(key)) return def;
  const json& x = v.at(key);
  if (!x.is_number()) bad(key, "must be a number");
  const double d = x.get<double>();
  if (!std::isfinite(d) || d < lo || d > hi) {
    std::ostringstream os;
    os << "= " << d << " must be in [" << lo << ", " << hi << "]";
    bad(key, os.str());
  }
  return d;
}

// "centerline": one file, or a list of files (VMTK writes one per network), each a path
std::vector<std::string> centerline_keys(const json& v) {
  if (!v.contains("centerline")) return {};
  const json& c = v.at("centerline");
  std::vector<std::string> out;
  if (c.is_string()) {
    out.push_back(c.get<std::string>());
  } else if (c.is_array() && !c.empty() && c.size() <= 64) {
    for (const json& x : c) {
      if (!x.is_string()) bad("centerline", "must be a file name or a list of 1-64 file names");
      out.push_back(x.get<std::string>());
    }
  } else {
    bad("centerline", "must be a file name or a list of 1-64 file names");
  }
  for (const std::string& f : out) {
    if (f.empty()) bad("centerline", "names an empty file name");
  }
  return out;
}

std::string string_key(const json& v, const char* key, bool required) {
  if (!v.contains(key)) {
    if (required) bad(key, "is required");
    return {};
  }
  if (!v.at(key).is_string()) bad(key, "must be a string");
  return v.at(key).get<std::string>();
}

Vec3 vec3(const json& v, const std::string& key) {
  if (!v.is_array() || v.size() != 3) bad(key, "must be an array of 3 numbers");
  Vec3 p;
  for (int k = 0; k < 3; ++k) {
    if (!v[k].is_number()) bad(key, "must be an array of 3 numbers");
    p[k] = v[k].get<double>();
  }
  if (!all_finite(p)) bad(key, "must be finite");
  return p;
}

// an open end given as an index or "auto"
int end_key(const json& x, const std::string& key, int n_ends, int auto_value) {
  if (x.is_string()) {
    if (x.get<std::string>() == "auto") return auto_value;
    bad(key, "= \"" + x.get<std::string>() + "\" must be an open end index or \"auto\"");
  }
  if (!x.is_number_integer()) bad(key, "must be an open end index or \"auto\"");
  const int i = x.get<int>();
  if (i < 0 || i >= n_ends) {
    bad(key, "= " + std::to_string(i) + " but the surface has " + std::to_string(n_ends) +
                 " open ends (0.." + std::to_string(n_ends - 1) + "; see `angioforce inspect`)");
  }
  return i;
}

}  // namespace

MeshVessel load_mesh_vessel(const json& vessel, const std::filesystem::path& base_dir) {
  MeshVesselInfo info;
  return load_mesh_vessel(vessel, base_dir, info);
}

MeshVessel load_mesh_vessel(const json& v, const std::filesystem::path& base_dir,
                            MeshVesselInfo& info) {
  const auto t0 = std::chrono::steady_clock::now();
  auto lap = [t = t0]() mutable {  // [s] since the last lap
    const auto now = std::chrono::steady_clock::now();
    const double s = std::chrono::duration<double>(now - t).count();
    t = now;
    return s;
  };
  if (!v.is_object()) throw InputError("vessel must be an object");
  static const std::set<std::string> known = {"type",
                                              "surface",
                                              "centerline",
                                              "units",
                                              "access",
                                              "inlet",
                                              "inlet_flow_l_per_min",
                                              "wall_thickness_m",
                                              "sdf_resolution_m",
                                              "sdf_band_m",
                                              "weld_tolerance_m",
                                              "end_extension_m",
                                              "centerline_voxel_m",
                                              "description"};
  for (const auto& [key, val] : v.items()) {
    if (!known.count(key)) {
      throw InputError("vessel." + key +
                       " is not a key of a mesh vessel (known: type, surface, "
                       "centerline, units, access, inlet, inlet_flow_l_per_min, "
                       "wall_thickness_m, sdf_resolution_m, sdf_band_m, weld_tolerance_m, "
                       "end_extension_m, centerline_voxel_m, description)");
    }
  }
  if (string_key(v, "type", false) != "mesh" && v.contains("type")) bad("type", "must be \"mesh\"");
  const std::string surface = string_key(v, "surface", true);
  const std::vector<std::string> centerlines = centerline_keys(v);
  const std::string units = string_key(v, "units", true);
  double scale = 0;
  if (units == "mm") {
    scale = 1e-3;
  } else if (units == "m") {
    scale = 1.0;
  } else {
    bad("units", "= \"" + units + "\" must be \"mm\" or \"m\"");
  }
  SurfaceOptions sopt;
  sopt.weld_tolerance = number(v, "weld_tolerance_m", 1e-7, 1e-12, 1e-3);
  SdfOptions fopt;
  fopt.resolution = number(v, "sdf_resolution_m", 0.5e-3, 0.05e-3, 5e-3);
  fopt.band = number(v, "sdf_band_m", 3e-3, 0.5e-3, 50e-3);
  fopt.end_extension = number(v, "end_extension_m", 0.05, 0.0, 1.0);
  TreeOptions topt;
  topt.wall_thickness = number(v, "wall_thickness_m", 0.4e-3, 1e-6, 0.01);
  topt.inlet_flow = number(v, "inlet_flow_l_per_min", 0.0, 0.0, 100.0) / 60000.0;
  CenterlineOptions copt;
  copt.voxel = number(v, "centerline_voxel_m", 0.0, 0.0, 0.01);

  // surface: read, scale to metres, clean up
  const std::filesystem::path sfile = base_dir / surface;
  info.surface_file = sfile;
  info.units = units;
  PreparedSurface ps;
  try {
    lap();
    TriangleMesh m = read_surface(sfile);
    info.read_seconds = lap();
    scale_mesh(m, scale);
    ps = prepare_surface(m, sopt, sfile.string());
    info.surface_seconds = lap();
  } catch (const MeshError& e) {
    throw InputError(e.what());
  }
  info.report = ps.report;
  info.open_ends = ps.open_ends;
  const int n_ends = static_cast<int>(ps.open_ends.size());
  if (n_ends == 0) {
    throw InputError(sfile.string() +
                     ": the surface has no open ends (a capped surface); the "
                     "instrument needs an open end to enter");
  }
  info.report = ps.report;
  info.open_ends = ps.open_ends;

  // access: an open end (index or "auto" = largest) or a point and direction
  AccessPort access;
  int access_end = 0;
  if (v.contains("access")) {
    const json& a = v.at("access");
    if (!a.is_object()) bad("access", "must be an object");
    for (const auto& [key, val] : a.items()) {
      if (key != "open_end" && key != "point_m" && key != "direction") {
        bad("access." + key, "is not a key of access (open_end, point_m, direction)");
      }
    }
    if (a.contains("point_m")) {
      if (a.contains("open_end")) bad("access", "takes either open_end or point_m, not both");
      access.point = vec3(a.at("point_m"), "access.point_m");
      if (!a.contains("direction")) bad("access.direction", "is required with access.point_m");
      access.direction = vec3(a.at("direction"), "access.direction");
      if (!(access.direction.norm() > 1e-12)) bad("access.direction", "must not be zero");
      access.direction.normalize();
      double best = 1e300;
      for (int e = 0; e < n_ends; ++e) {
        const double d = (ps.open_ends[e].center - access.point).norm();
        if (d < best) {
          best = d;
          access_end = e;
        }
      }
    } else {
      if (a.contains("direction")) bad("access.direction", "is only used with access.point_m");
      access_end =
          a.contains("open_end") ? end_key(a.at("open_end"), "access.open_end", n_ends, 0) : 0;
      access.point = ps.open_ends[access_end].center;
      access.direction = -ps.open_ends[access_end].normal;
    }
  } else {
    access.point = ps.open_ends[0].center;
    access.direction = -ps.open_ends[0].normal;
  }
  topt.inlet_end = v.contains("inlet") ? end_key(v.at("inlet"), "inlet", n_ends, 0) : 0;
  info.access_end = access_end;
  info.inlet_end = topt.inlet_end;

  // distance field, centerline, tree, lumen
  std::shared_ptr<SurfaceField> field;
  try {
    lap();
    field = std::make_shared<SurfaceField>(ps, fopt);
    lap();
  } catch (const MeshError& e) {
    throw InputError(sfile.string() + ": " + e.what());
  }
  info.sdf_resolution = fopt.resolution;
  info.sdf = field->stats();
  CenterlinePaths paths;
  std::string centerline_name;  // the files, for messages
  if (!centerlines.empty()) {
    try {
      // every file's lines, in file order, in metres
      std::vector<std::vector<Vec3>> lines;
      std::vector<std::vector<double>> radius;
      for (const std::string& c : centerlines) {
        const std::filesystem::path cfile = base_dir / c;
        info.centerline_files.push_back(cfile);
        centerline_name += (centerline_name.empty() ? "" : " + ") + cfile.string();
        Polylines pl = read_centerline(cfile);
        // a file without a radius column gives radius 0: filled from the wall clearance
        const bool has_r = !pl.radius.empty();
        for (std::size_t l = 0; l < pl.lines.size(); ++l) {
          for (Vec3& p : pl.lines[l]) p *= scale;
          std::vector<double> r =
              has_r ? std::move(pl.radius[l]) : std::vector<double>(pl.lines[l].size(), 0.0);
          for (double& x : r) x *= scale;
          lines.push_back(std::move(pl.lines[l]));
          radius.push_back(std::move(r));
        }
      }
      paths = centerline_paths_from_lines(*field, std::move(lines), std::move(radius), access_end,
                                          centerline_name);
    } catch (const MeshError& e) {
      throw InputError(e.what());
    }
  } else {
    try {
      paths = compute_centerline_paths(*field, access_end, copt);
    } catch (const MeshError& e) {
      throw InputError(sfile.string() + ": computing the centerline: " + e.what());
    }
  }
  info.centerline_seconds = lap();
  std::shared_ptr<MeshLumen> lumen;
  try {
    CenterlineTree tree = build_centerline_tree(paths, topt, ps.open_ends);
    lumen = std::make_shared<MeshLumen>(field, std::move(tree));
    lumen->set_display_surface(ps.mesh);
  } catch (const std::exception& e) {
    throw InputError((centerline_name.empty() ? sfile.string() : centerline_name) +
                     ": centerline tree: " + e.what());
  }
  info.index_seconds = lap();
  info.centerline_index_bytes = static_cast<double>(lumen->centerline_index_bytes());
  info.mesh_lumen = lumen;
  info.load_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return {lumen, access};
}

}  // namespace af
